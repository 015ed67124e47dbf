//! Waypoint routes, checked apart from `planner::waypoint`: the flown path
//! sampled densely must come within each acceptance radius, in order, and
//! every flown segment must keep the limits (`planner::check` on the
//! whole path, its joints C1).

use planner::check::{check_chain, Tolerance};
use planner::mission::{plan_full_knowledge, plan_mission, MissionStatus};
use planner::scenario::Scenario;
use planner::{QuadBezier, Vec2};
use serde_json::json;

/// The sample index at which the path first comes within `radius` of each
/// waypoint in turn, each found after the previous one; `None` for one
/// never reached in order.
fn passes(curves: &[QuadBezier], waypoints: &[(Vec2, f64)]) -> Vec<Option<usize>> {
    let samples: Vec<Vec2> = curves
        .iter()
        .flat_map(|c| (0..=2000).map(move |k| c.point(k as f64 / 2000.0)))
        .collect();
    let mut from = 0;
    waypoints
        .iter()
        .map(|(w, r)| {
            let hit = samples[from..]
                .iter()
                .position(|p| (p - w).norm() <= *r)
                .map(|k| k + from);
            if let Some(k) = hit {
                from = k;
            }
            hit
        })
        .collect()
}

fn fly(doc: serde_json::Value) -> (Vec<QuadBezier>, planner::mission::MissionResult, Scenario) {
    let scenario: Scenario = serde_json::from_value(doc).expect("a scenario document");
    let mission = scenario.mission();
    let result = plan_mission(&mission, None).expect("valid mission");
    let curves = result.segments.iter().map(|s| s.curve).collect();
    (curves, result, scenario)
}

#[test]
fn a_zigzag_route_is_flown_through_every_waypoint_in_order() {
    let route = [
        ([80.0, 10.0], 5.0),
        ([15.0, 60.0], 5.0),
        ([90.0, 70.0], 8.0),
    ];
    let doc = json!({
        "start": [0.0, 0.0],
        "goal": [100.0, 100.0],
        "waypoints": route.iter().map(|(p, r)| json!({"position": p, "radius": r})).collect::<Vec<_>>(),
    });
    let (curves, result, scenario) = fly(doc);
    assert_eq!(
        result.status,
        MissionStatus::ReachedGoal,
        "{:?}",
        result.reason
    );
    let wanted: Vec<(Vec2, f64)> = route
        .iter()
        .map(|(p, r)| (Vec2::new(p[0], p[1]), *r))
        .collect();
    let hits = passes(&curves, &wanted);
    assert!(
        hits.iter().all(Option::is_some),
        "waypoints passed in order: {hits:?}"
    );
    // The result reports each pass, in order, within its radius, at a time
    // when the path is that close.
    let reported = &result.waypoints_passed;
    assert_eq!(
        reported.iter().map(|p| p.index).collect::<Vec<_>>(),
        vec![0, 1, 2]
    );
    for (p, (w, r)) in reported.iter().zip(&wanted) {
        assert!(p.distance <= *r, "{p:?}");
        let seg = result
            .segments
            .iter()
            .find(|s| s.start_time <= p.time && p.time <= s.end_time())
            .expect("a segment flown then");
        let u = (p.time - seg.start_time) / (seg.end_time() - seg.start_time);
        assert!(((seg.curve.point(u) - w).norm() - p.distance).abs() < 1e-6);
    }
    assert!(reported.windows(2).all(|w| w[0].time < w[1].time));
    // The route is much longer than the straight line: it was not cut.
    assert!(result.metrics.length > 230.0, "{}", result.metrics.length);
    let verdict = check_chain(
        &curves,
        0.0,
        &scenario.limits,
        &[],
        true,
        &Tolerance::default(),
    );
    assert!(verdict.is_feasible(), "{:?}", verdict.violations);
    let end = curves.last().expect("flown").p[2];
    assert!((end - Vec2::new(100.0, 100.0)).norm() < 1e-9);
}

#[test]
fn a_waypoint_behind_obstacles_and_a_zone_is_reached_and_they_are_kept_clear_of() {
    let doc = json!({
        "start": [0.0, 0.0],
        "goal": [100.0, 100.0],
        "static_obstacles": [{"center": [50.0, 20.0], "radius": 8.0}, {"center": [30.0, 55.0], "radius": 6.0}],
        "no_fly_zones": [{"vertices": [[55.0, 45.0], [75.0, 45.0], [75.0, 60.0], [55.0, 60.0]]}],
        "waypoints": [{"position": [70.0, 25.0]}, {"position": [60.0, 80.0]}],
    });
    let (curves, result, _) = fly(doc);
    assert_eq!(
        result.status,
        MissionStatus::ReachedGoal,
        "{:?}",
        result.reason
    );
    let hits = passes(
        &curves,
        &[(Vec2::new(70.0, 25.0), 5.0), (Vec2::new(60.0, 80.0), 5.0)],
    );
    assert!(hits.iter().all(Option::is_some), "{hits:?}");
    let samples = curves
        .iter()
        .flat_map(|c| (0..=400).map(move |k| c.point(k as f64 / 400.0)));
    for p in samples {
        assert!((p - Vec2::new(50.0, 20.0)).norm() >= 8.0 - 1e-6);
        assert!((p - Vec2::new(30.0, 55.0)).norm() >= 6.0 - 1e-6);
        let inside =
            p.x > 55.0 + 1e-6 && p.x < 75.0 - 1e-6 && p.y > 45.0 + 1e-6 && p.y < 60.0 - 1e-6;
        assert!(!inside, "{p:?} enters the zone");
    }
}

#[test]
fn bad_waypoints_are_refused_by_name() {
    for (doc, field) in [
        (
            json!({"waypoints": [{"position": [50.0, 50.0], "radius": -1.0}]}),
            "waypoints[0].radius",
        ),
        (
            json!({"static_obstacles": [{"center": [50.0, 50.0], "radius": 10.0}],
                   "waypoints": [{"position": [20.0, 20.0]}, {"position": [50.0, 50.0]}]}),
            "waypoints[1]",
        ),
    ] {
        let scenario: Scenario = serde_json::from_value(doc).expect("a scenario document");
        let e = plan_mission(&scenario.mission(), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains(field), "{e}");
    }
    let scenario: Scenario =
        serde_json::from_value(json!({"waypoints": [{"position": [20.0, 80.0]}]})).expect("doc");
    let e = plan_full_knowledge(&scenario.mission(), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("waypoints"), "{e}");
}
