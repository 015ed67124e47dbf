//! Missions among convex no-fly zones, checked by a verifier written apart
//! from `planner::zone`: every flown and committed segment sampled densely,
//! each sample tested against each polygon by its edges' cross products.

use planner::mission::{plan_mission, MissionStatus};
use planner::obstacles::{ObstacleId, ObstacleKind};
use planner::scenario::Scenario;
use planner::zone::NoFlyZone;
use planner::{QuadBezier, Vec2};

fn regular(centre: Vec2, r: f64, sides: usize, phase: f64) -> Vec<Vec2> {
    (0..sides)
        .map(|k| {
            let a = phase + std::f64::consts::TAU * k as f64 / sides as f64;
            centre + Vec2::new(a.cos(), a.sin()) * r
        })
        .collect()
}

/// Least distance from `p` to the polygon `v` (any winding), negative inside.
fn signed_distance(p: Vec2, v: &[Vec2]) -> f64 {
    let n = v.len();
    let side = |k: usize| {
        let (a, b) = (v[k], v[(k + 1) % n]);
        (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)
    };
    let inside = (0..n).all(|k| side(k) >= 0.0) || (0..n).all(|k| side(k) <= 0.0);
    let to_edge = |k: usize| {
        let (a, b) = (v[k], v[(k + 1) % n]);
        let d = b - a;
        let t = ((p - a).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
        (p - (a + d * t)).norm()
    };
    let d = (0..n).map(to_edge).fold(f64::INFINITY, f64::min);
    if inside {
        -d
    } else {
        d
    }
}

fn least_clearance(curves: &[QuadBezier], zones: &[Vec<Vec2>]) -> f64 {
    curves
        .iter()
        .flat_map(|c| (0..=400).map(move |k| c.point(k as f64 / 400.0)))
        .flat_map(|p| zones.iter().map(move |z| signed_distance(p, z)))
        .fold(f64::INFINITY, f64::min)
}

/// The flown and committed curves of a mission that must have arrived.
fn arrived_curves(result: &planner::mission::MissionResult, what: &str) -> Vec<QuadBezier> {
    assert_eq!(
        result.status,
        MissionStatus::ReachedGoal,
        "{what}: {:?}",
        result.reason
    );
    result
        .segments
        .iter()
        .chain(&result.backup)
        .map(|s| s.curve)
        .collect()
}

/// The default scenario's mission with `zones` as its no-fly zones.
fn default_mission_among(zones: &[Vec<Vec2>]) -> planner::mission::Mission {
    let mut mission = Scenario::default().mission();
    for (i, v) in zones.iter().enumerate() {
        let id = ObstacleId {
            kind: ObstacleKind::NoFlyZone,
            index: i,
        };
        mission
            .field
            .push_zone(NoFlyZone::new(v.clone(), id).expect("convex"), id);
    }
    mission
}

#[test]
fn missions_fly_round_convex_zones_across_their_path_and_never_enter() {
    let layouts: Vec<Vec<Vec<Vec2>>> = vec![
        vec![regular(Vec2::new(50.0, 50.0), 15.0, 4, 0.3)],
        vec![regular(Vec2::new(45.0, 45.0), 12.0, 6, 0.0)],
        vec![
            regular(Vec2::new(30.0, 32.0), 8.0, 5, 0.1),
            regular(Vec2::new(70.0, 66.0), 10.0, 3, 1.0),
        ],
        // A long thin wall across the path: the guide leads round its end.
        vec![vec![
            Vec2::new(20.0, 75.0),
            Vec2::new(75.0, 20.0),
            Vec2::new(80.0, 25.0),
            Vec2::new(25.0, 80.0),
        ]],
    ];
    for (k, zones) in layouts.iter().enumerate() {
        let mission = default_mission_among(zones);
        let result = plan_mission(&mission, None).expect("valid mission");
        let curves = arrived_curves(&result, &format!("layout {k}"));
        let straight = QuadBezier::new(
            mission.start,
            (mission.start + mission.goal) * 0.5,
            mission.goal,
        );
        assert!(
            least_clearance(&[straight], zones) < 0.0,
            "layout {k}: the zones must lie across the straight path"
        );
        let clearance = least_clearance(&curves, zones);
        assert!(
            clearance >= mission.config.safety_margin - 1e-6,
            "layout {k}: {clearance}"
        );
    }
}

#[test]
fn a_scenario_document_lists_zones_and_a_non_convex_one_is_refused_by_name() {
    let doc = serde_json::json!({
        "start": [0.0, 0.0],
        "goal": [100.0, 100.0],
        "no_fly_zones": [{"vertices": [[40.0, 40.0], [60.0, 40.0], [60.0, 60.0], [40.0, 60.0]]}],
    });
    let scenario: Scenario = serde_json::from_value(doc.clone()).expect("a scenario document");
    let mission = scenario.mission();
    let result = plan_mission(&mission, None).expect("valid mission");
    assert_eq!(result.status, MissionStatus::ReachedGoal);
    let square = vec![
        Vec2::new(40.0, 40.0),
        Vec2::new(60.0, 40.0),
        Vec2::new(60.0, 60.0),
        Vec2::new(40.0, 60.0),
    ];
    let curves: Vec<QuadBezier> = result.segments.iter().map(|s| s.curve).collect();
    assert!(least_clearance(&curves, &[square]) >= 0.0);

    let mut dart = doc;
    dart["no_fly_zones"][0]["vertices"] =
        serde_json::json!([[40.0, 40.0], [60.0, 40.0], [45.0, 45.0], [40.0, 60.0]]);
    let scenario: Scenario = serde_json::from_value(dart).expect("a scenario document");
    match plan_mission(&scenario.mission(), None) {
        Err(planner::PlanError::InvalidInput { field, .. }) => {
            assert_eq!(field, "no_fly_zones[0].vertices")
        }
        other => panic!("expected a refusal naming the zone, got {other:?}"),
    }
}

/// A rectangle in the frame of the mission's diagonal: `s` along the way
/// from (0, 0) to (100, 100), `t` across it, about the field's centre.
fn across_the_diagonal(s: [f64; 2], t: [f64; 2]) -> Vec<Vec2> {
    let along = Vec2::new(1.0, 1.0) / 2f64.sqrt();
    let across = Vec2::new(-1.0, 1.0) / 2f64.sqrt();
    let at = |s: f64, t: f64| Vec2::new(50.0, 50.0) + along * s + across * t;
    vec![
        at(s[0], t[0]),
        at(s[1], t[0]),
        at(s[1], t[1]),
        at(s[0], t[1]),
    ]
}

#[test]
fn the_guide_routes_round_a_cup_of_zones_open_toward_the_start() {
    // A cup of three convex pieces whose mouth faces the start: the straight
    // way to the goal runs into its bottom.
    let cup = vec![
        across_the_diagonal([10.0, 16.0], [-25.0, 25.0]),
        across_the_diagonal([-20.0, 10.0], [19.0, 25.0]),
        across_the_diagonal([-20.0, 10.0], [-25.0, -19.0]),
    ];
    let mission = default_mission_among(&cup);
    let margin = mission.config.safety_margin;
    let guide = planner::horizon::guide_for(mission.goal, &mission.field, margin)
        .expect("a small cup is covered");
    let straight = (mission.goal - mission.start).norm();
    // Round the cup's rim and back: at least the rim's half-width more than
    // the straight line, which a guide blind to zones would give.
    let guided = guide
        .cost_to_go(mission.start)
        .expect("a way round exists")
        .distance_from(mission.start);
    assert!(
        guided > straight + 5.0,
        "guide {guided} vs straight {straight}"
    );
    // From inside the cup the guide leads out of the mouth, not through the
    // bottom: its first waypoint lies back toward the start.
    let inside = Vec2::new(50.0, 50.0);
    let to_go = guide.cost_to_go(inside).expect("a way out exists");
    let along = Vec2::new(1.0, 1.0) / 2f64.sqrt();
    let back = (to_go.waypoint - inside).dot(&along);
    assert!(
        back < 0.0,
        "first waypoint {:?} is not toward the mouth",
        to_go.waypoint
    );
    assert!(to_go.distance_from(inside) > (mission.goal - inside).norm() + 20.0);
    let result = plan_mission(&mission, None).expect("valid mission");
    let curves = arrived_curves(&result, "cup");
    let clearance = least_clearance(&curves, &cup);
    assert!(clearance >= margin - 1e-6, "{clearance}");
}
