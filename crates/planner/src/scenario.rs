//! The scenario document shared by Rust, Python, HTTP, CLI files and the
//! benchmarks, and the paper's scenario generators.

use crate::aircraft::Aircraft;
use crate::bezier::Vec2;
use crate::error::{invalid, PlanError};
use crate::guidance::{Circle, Guidance, GuideMap};
use crate::horizon::{PlannerConfig, StartPolicy};
use crate::keepout::{Flight, Keepout, Track};
use crate::limits::Limits;
use crate::mission::Mission;
use crate::objectives::Objective;
use crate::obstacles::{Obstacle, ObstacleField, ObstacleId, ObstacleKind};
use crate::zone::NoFlyZone;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// A circle that never moves, as `static_obstacles` lists them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StaticObstacleDoc {
    /// Centre [x, y], m.
    pub center: [f64; 2],
    /// Radius, m, > 0; `safety_margin` is added on top.
    pub radius: f64,
}

/// A circle moving in a straight line at constant velocity, as
/// `dynamic_obstacles` lists them: its centre at mission time t is
/// `center + velocity · t`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DynamicObstacleDoc {
    /// Centre at mission time 0.
    pub center: [f64; 2],
    /// Radius, m, > 0; `safety_margin` is added on top.
    pub radius: f64,
    /// Velocity [vx, vy], m/s; [0, 0] makes it a static obstacle in effect.
    pub velocity: [f64; 2],
    /// How fast its radius grows, m/s, ≥ 0, from mission time 0 (when its
    /// centre was predicted): the keep-out radius at time t is
    /// `radius + radius_growth · t`. Planned around exactly (see `keepout`).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub radius_growth: f64,
}

/// A convex polygon no-fly zone, as `no_fly_zones` lists them: its corners
/// [x, y], m, in order (either winding), none repeated or collinear.
/// Planned around exactly (see `zone`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoFlyZoneDoc {
    /// The corners, at least 3.
    pub vertices: Vec<[f64; 2]>,
}

/// A via point, as `waypoints` lists them: passed in order before the goal
/// when the flown path comes within `radius` of `position`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaypointDoc {
    /// [x, y], m.
    pub position: [f64; 2],
    /// Acceptance radius, m, > 0.
    #[serde(default = "default_acceptance_radius")]
    pub radius: f64,
}

impl WaypointDoc {
    /// The planner's waypoint.
    pub fn waypoint(&self) -> crate::waypoint::Waypoint {
        crate::waypoint::Waypoint {
            position: v(self.position),
            radius: self.radius,
        }
    }
}

fn default_acceptance_radius() -> f64 {
    crate::waypoint::DEFAULT_ACCEPTANCE_RADIUS
}

/// Another aircraft's predicted flight, as `trajectory_obstacles` lists
/// them: a chain of segments flown one after another from the first's
/// `start_time`, each over `limits.segment_time`, whose last `lap` segments
/// are a closed lap flown again and again (0: the flight ends with its last
/// segment). It must share the plan's segment grid (joints at the same
/// times). Planned around exactly (see `keepout`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryObstacleDoc {
    /// The segments: `control_points` and the first's `start_time` are read.
    pub segments: Vec<crate::api::SegmentDoc>,
    /// Segments at the end of `segments` that form a closed lap.
    #[serde(default)]
    pub lap: usize,
    /// The distance to keep from it, m, > 0; `safety_margin` is added.
    pub radius: f64,
    /// How fast that distance grows, m/s, ≥ 0, from the first segment's
    /// start (the uncertainty of the prediction).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub radius_growth: f64,
}

impl TrajectoryObstacleDoc {
    /// The keep-out disc along the flight, its segments of `dt` each.
    pub fn keepout(&self, dt: f64) -> Keepout {
        let start_time = self.segments.first().map_or(0.0, |s| s.start_time);
        let flight = Flight {
            start_time,
            segment_time: dt,
            curves: self.segments.iter().map(|s| s.to_segment().curve).collect(),
            lap_len: self.lap,
        };
        Keepout {
            track: Track::Flight(std::sync::Arc::new(flight)),
            radius: self.radius,
            radius_growth: self.radius_growth,
            growth_from: start_time,
        }
    }
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// The scenario document. Omitted fields take the paper's defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scenario {
    /// A label for reports and benchmarks; the planner ignores it.
    pub name: Option<String>,
    /// Where the mission starts [x, y], m, at mission time 0; must lie
    /// outside every obstacle.
    pub start: [f64; 2],
    /// Where the path must end [x, y], m; must lie outside every static
    /// obstacle (grown by `safety_margin`).
    pub goal: [f64; 2],
    /// Velocity at the start [vx, vy], m/s, non-zero; `None` leaves the
    /// initial heading and speed to the planner.
    pub start_velocity: Option<[f64; 2]>,
    /// Circles that never move.
    pub static_obstacles: Vec<StaticObstacleDoc>,
    /// Circles moving at constant velocity from mission time 0.
    pub dynamic_obstacles: Vec<DynamicObstacleDoc>,
    /// Other aircraft's predicted flights (see `TrajectoryObstacleDoc`).
    pub trajectory_obstacles: Vec<TrajectoryObstacleDoc>,
    /// Convex polygons that never move (see `NoFlyZoneDoc`).
    pub no_fly_zones: Vec<NoFlyZoneDoc>,
    /// Via points passed in order before the goal (see `WaypointDoc`).
    pub waypoints: Vec<WaypointDoc>,
    /// Segment duration, length (hence speed) and turn-radius limits.
    pub limits: Limits,
    /// How many segments each window plans (the paper's m; bounds: `bounds::SEGMENTS_PER_WINDOW`); only the first is flown.
    pub segments_per_window: usize,
    /// What each window minimises.
    pub objective: Objective,
    /// Drag and efficiency model; only the energy objective uses it.
    pub aircraft: Aircraft,
    /// How far the aircraft sees, m: a window ignores obstacles whose
    /// boundary stays farther than this from its start throughout it.
    /// `None` means m·ℓ_max.
    pub field_of_view: Option<f64>,
    /// Added to every obstacle radius, m (≥ 0).
    pub safety_margin: f64,
    /// How many starting guesses each window solves.
    pub start_policy: StartPolicy,
    /// How a window scores the way from its end to the goal.
    pub guidance: Guidance,
    /// Prefer plans that end with room to hold (a clear loiter circle at
    /// their end): a soft preference that costs planning time and objective.
    pub room_to_hold: bool,
    /// Unscored segments (bounds: `bounds::VIABILITY_TAIL`) each window must also find flyable past
    /// its m against the obstacles in view; 0 is the paper's method.
    pub viability_tail: usize,
    /// Every plan must end in a verified backup (a way to hold inside the
    /// space seen); false is the paper's method.
    pub backup: bool,
    /// How long a backup must stay clear of the known moving obstacles, s
    /// (bounds: `bounds::HOLD_HORIZON`).
    pub hold_horizon: f64,
    /// The most convex subproblems a window solves when it has a plan to
    /// fly on (bounds: `bounds::SOLVE_BUDGET`); the first window has none.
    pub solve_budget: usize,
    /// Windows before the mission gives up (`step_budget_exhausted`); `None`
    /// picks a bound from the straight-line distance.
    pub max_steps: Option<usize>,
}

impl Default for Scenario {
    fn default() -> Self {
        let config = PlannerConfig::default();
        Scenario {
            name: None,
            start: [0.0, 0.0],
            goal: [100.0, 100.0],
            start_velocity: None,
            static_obstacles: Vec::new(),
            dynamic_obstacles: Vec::new(),
            trajectory_obstacles: Vec::new(),
            no_fly_zones: Vec::new(),
            waypoints: Vec::new(),
            limits: config.limits,
            segments_per_window: config.segments_per_window,
            objective: config.objective,
            aircraft: config.aircraft,
            field_of_view: config.field_of_view,
            safety_margin: config.safety_margin,
            start_policy: config.start_policy,
            guidance: config.guidance,
            room_to_hold: config.room_to_hold,
            viability_tail: config.viability_tail,
            backup: config.backup,
            hold_horizon: config.hold_horizon,
            solve_budget: config.solve_budget,
            max_steps: None,
        }
    }
}

/// The kinds of scenario [`Scenario::generated`] builds, by the names its
/// callers (the Python module, the service, the CLI) use.
pub const GENERATED_KINDS: [&str; 4] = ["paper", "dense", "figure9", "figure10"];

/// The figures' velocity variants: as printed in the paper, or as in the
/// authors' code.
pub const FIGURE_VARIANTS: [&str; 2] = ["paper", "code"];

fn variant_name(code_velocities: bool) -> &'static str {
    FIGURE_VARIANTS[usize::from(code_velocities)]
}

fn one_of(field: &str, allowed: &[&str], got: &str) -> PlanError {
    invalid(
        field,
        format!("must be one of {}, got {got:?}", allowed.join(", ")),
    )
}

fn v(p: [f64; 2]) -> Vec2 {
    Vec2::new(p[0], p[1])
}

/// `n` circles with centres uniform in [5, 95]² and radii uniform in
/// `radii`, each redrawn until it stays `keep_clear` metres off start and goal.
fn random_circles(
    rng: &mut ChaCha8Rng,
    n: usize,
    radii: (f64, f64),
    keep_clear: f64,
    start: [f64; 2],
    goal: [f64; 2],
) -> Vec<StaticObstacleDoc> {
    let mut obstacles = Vec::with_capacity(n);
    while obstacles.len() < n {
        let c = [rng.random_range(5.0..95.0), rng.random_range(5.0..95.0)];
        let r: f64 = rng.random_range(radii.0..radii.1);
        let clear = |p: [f64; 2]| (v(c) - v(p)).norm() > r + keep_clear;
        if clear(start) && clear(goal) {
            obstacles.push(StaticObstacleDoc {
                center: c,
                radius: r,
            });
        }
    }
    obstacles
}

fn circles_at(centres: &[Vec2], radius: f64) -> Vec<StaticObstacleDoc> {
    centres
        .iter()
        .map(|c| StaticObstacleDoc {
            center: [c.x, c.y],
            radius,
        })
        .collect()
}

impl Scenario {
    /// Both obstacle lists as one field, static first, each obstacle keeping
    /// its list and index for error messages.
    /// A mover whose radius grows is a keep-out disc, still named by its
    /// place in `dynamic_obstacles`.
    pub fn field(&self) -> ObstacleField {
        let statics: Vec<Obstacle> = self
            .static_obstacles
            .iter()
            .map(|o| Obstacle::fixed(v(o.center), o.radius))
            .collect();
        let mut field = ObstacleField::new(&statics, &[]);
        for (index, o) in self.dynamic_obstacles.iter().enumerate() {
            let id = ObstacleId {
                kind: ObstacleKind::Dynamic,
                index,
            };
            if o.radius_growth == 0.0 {
                field
                    .obstacles
                    .push(Obstacle::moving(v(o.center), o.radius, v(o.velocity)));
                field.ids.push(id);
                continue;
            }
            let keepout = Keepout {
                track: Track::Linear {
                    center: v(o.center),
                    velocity: v(o.velocity),
                },
                radius: o.radius,
                radius_growth: o.radius_growth,
                growth_from: 0.0,
            };
            field.push_keepout(keepout, id);
        }
        for (index, o) in self.trajectory_obstacles.iter().enumerate() {
            let id = ObstacleId {
                kind: ObstacleKind::Trajectory,
                index,
            };
            field.push_keepout(o.keepout(self.limits.segment_time), id);
        }
        for (index, z) in self.no_fly_zones.iter().enumerate() {
            let id = ObstacleId {
                kind: ObstacleKind::NoFlyZone,
                index,
            };
            let zone = NoFlyZone::unvalidated(z.vertices.iter().copied().map(v).collect());
            field.push_zone(zone, id);
        }
        field
    }

    /// The planner settings the scenario names; the SCP settings, which the
    /// document does not carry, at their defaults.
    pub fn config(&self) -> PlannerConfig {
        PlannerConfig {
            limits: self.limits,
            aircraft: self.aircraft,
            objective: self.objective,
            segments_per_window: self.segments_per_window,
            field_of_view: self.field_of_view,
            safety_margin: self.safety_margin,
            start_policy: self.start_policy,
            guidance: self.guidance,
            room_to_hold: self.room_to_hold,
            viability_tail: self.viability_tail,
            backup: self.backup,
            hold_horizon: self.hold_horizon,
            solve_budget: self.solve_budget,
            ..PlannerConfig::default()
        }
    }

    /// The mission to plan; not validated here (planning validates it).
    pub fn mission(&self) -> Mission {
        Mission {
            start: v(self.start),
            goal: v(self.goal),
            start_velocity: self.start_velocity.map(v),
            field: self.field(),
            config: self.config(),
            max_steps: self.max_steps,
            waypoints: self.waypoints.iter().map(WaypointDoc::waypoint).collect(),
        }
    }

    /// A generated scenario by name, as the Python module, the service and
    /// the CLI ask for one: `kind` is one of [`GENERATED_KINDS`]; `seed`
    /// draws the `paper` and `dense` fields and `variant` (one of
    /// [`FIGURE_VARIANTS`]) picks the figures' velocities, each ignored where
    /// it does not apply. The scenario minimises `objective`; for any
    /// objective but length its name says which (`paper_random-3-energy`), so
    /// that one field's documents under the three objectives keep apart.
    pub fn generated(
        kind: &str,
        seed: u64,
        variant: &str,
        objective: &str,
    ) -> Result<Scenario, PlanError> {
        let build: fn(u64, bool) -> Scenario = match kind {
            "paper" => |seed, _| Scenario::paper_random(seed),
            "dense" => |seed, _| Scenario::dense_random(seed),
            "figure9" => |_, code_velocities| Scenario::figure_9(code_velocities),
            "figure10" => |_, code_velocities| Scenario::figure_10(code_velocities),
            _ => return Err(one_of("kind", &GENERATED_KINDS, kind)),
        };
        let code_velocities = match variant {
            "paper" => false,
            "code" => true,
            _ => return Err(one_of("variant", &FIGURE_VARIANTS, variant)),
        };
        let Some(objective) = Objective::parse(objective) else {
            return Err(one_of(
                "objective",
                &["length", "time", "energy"],
                objective,
            ));
        };
        let mut scenario = build(seed, code_velocities);
        scenario.objective = objective;
        if objective != Objective::Length {
            scenario.name = scenario
                .name
                .map(|name| format!("{name}-{}", objective.name()));
        }
        Ok(scenario)
    }

    /// A field like the paper's (sec. II.A): 40–60 circles of radius 4–7 with
    /// centres uniform in [5, 95]², start (0, 0), goal (100, 100); circles
    /// that would cover the start or the goal (with 1 m to spare) are drawn
    /// again.
    pub fn paper_random(seed: u64) -> Scenario {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = rng.random_range(40..=60);
        let start = [0.0, 0.0];
        let goal = [100.0, 100.0];
        let obstacles = random_circles(&mut rng, n, (4.0, 7.0), 1.0, start, goal);
        Scenario {
            name: Some(format!("paper_random-{seed}")),
            start,
            goal,
            static_obstacles: obstacles,
            ..Scenario::default()
        }
    }

    /// A dense field: 80–120 circles of radius 2–5, centres uniform in
    /// [5, 95]², kept 2 m from start and goal, redrawn until a corridor of
    /// 1 m clearance joins them (the shortest path around the circles grown
    /// by 1 m exists). Flyability under the turn and speed limits is not
    /// checked.
    pub fn dense_random(seed: u64) -> Scenario {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xD15E);
        let (start, goal) = ([0.0, 0.0], [100.0, 100.0]);
        loop {
            let n = rng.random_range(80..=120);
            let obstacles = random_circles(&mut rng, n, (2.0, 5.0), 2.0, start, goal);
            let grown: Vec<Circle> = obstacles
                .iter()
                .map(|o| Circle {
                    center: v(o.center),
                    radius: o.radius + 1.0,
                })
                .collect();
            if GuideMap::new(v(goal), grown).cost_to_go(v(start)).is_some() {
                return Scenario {
                    name: Some(format!("dense-{seed}")),
                    start,
                    goal,
                    static_obstacles: obstacles,
                    ..Scenario::default()
                };
            }
        }
    }

    /// A U of overlapping circles (radius 3, 4 m apart) across the straight
    /// line, opening toward the start: `width` between the arms, `depth`
    /// along the line, its mouth at the middle of the mission. The paper's
    /// straight-line cost-to-go leads straight into it.
    pub fn u_trap(width: f64, depth: f64) -> Scenario {
        let along = Vec2::new(1.0, 1.0) / 2f64.sqrt();
        let mouth = Vec2::new(50.0, 50.0) - along * (0.25 * depth);
        Scenario::u_of_circles(
            format!("u-trap-{width:.0}x{depth:.0}"),
            mouth,
            along,
            width,
            depth,
        )
    }

    /// A dead end: a U like `u_trap` whose mouth is 40 m from the start on
    /// the straight line, its axis turned `turn` rad from that line, and
    /// deeper than the field of view, so the aircraft is inside before it
    /// sees the end and must turn round in the corridor (`width` − 6 m wide
    /// between the circles' edges).
    pub fn dead_end(width: f64, depth: f64, turn: f64) -> Scenario {
        let diagonal = std::f64::consts::FRAC_PI_4;
        let mouth = Vec2::new(1.0, 1.0) * (40.0 / 2f64.sqrt());
        Scenario::u_of_circles(
            format!("dead-end-{width:.0}x{depth:.0}"),
            mouth,
            Vec2::new((diagonal + turn).cos(), (diagonal + turn).sin()),
            width,
            depth,
        )
    }

    fn u_of_circles(name: String, mouth: Vec2, along: Vec2, width: f64, depth: f64) -> Scenario {
        let across = Vec2::new(-along.y, along.x);
        let mut centres = Vec::new();
        let mut line = |a: Vec2, b: Vec2| {
            let n = ((b - a).norm() / 4.0).ceil().max(1.0) as usize;
            for k in 0..=n {
                let c = a + (b - a) * (k as f64 / n as f64);
                if centres.iter().all(|q: &Vec2| (q - c).norm() > 1e-9) {
                    centres.push(c);
                }
            }
        };
        let half = 0.5 * width;
        let (l0, r0) = (mouth + across * half, mouth - across * half);
        let (l1, r1) = (l0 + along * depth, r0 + along * depth);
        line(l0, l1);
        line(r0, r1);
        line(l1, r1);
        Scenario {
            name: Some(name),
            start: [0.0, 0.0],
            goal: [100.0, 100.0],
            static_obstacles: circles_at(&centres, 3.0),
            ..Scenario::default()
        }
    }

    /// The trap scenarios of the guidance study: U-traps of several sizes,
    /// walls with a gap near one end, the baffle, and dead ends deeper than
    /// the field of view.
    pub fn trap_set() -> Vec<Scenario> {
        let mut out: Vec<Scenario> = [
            (16.0, 12.0),
            (24.0, 16.0),
            (30.0, 20.0),
            (40.0, 25.0),
            (50.0, 30.0),
        ]
        .into_iter()
        .map(|(w, d)| Scenario::u_trap(w, d))
        .collect();
        out.extend([6.0, 8.0, 12.0].map(Scenario::wall_with_gap));
        out.push(Scenario::baffle());
        out.extend(
            [(30.0, 70.0, -0.25), (34.0, 50.0, 0.3), (38.0, 60.0, 0.15)]
                .map(|(w, d, turn)| Scenario::dead_end(w, d, turn)),
        );
        out
    }

    /// A wall of overlapping circles across the straight line, 100 m long,
    /// with one gap of `gap` metres (edge to edge) near one end.
    pub fn wall_with_gap(gap: f64) -> Scenario {
        let (start, goal) = ([0.0, 0.0], [100.0, 100.0]);
        let along = Vec2::new(1.0, 1.0) / 2f64.sqrt();
        let across = Vec2::new(-along.y, along.x);
        let middle = Vec2::new(50.0, 50.0);
        let r = 3.0;
        let gap_at = 38.0;
        let mut centres = Vec::new();
        let mut s: f64 = -50.0;
        while s <= 50.0 {
            if (s - gap_at).abs() >= 0.5 * gap + r {
                centres.push(middle + across * s);
            }
            s += 4.0;
        }
        Scenario {
            name: Some(format!("wall-gap-{gap:.0}")),
            start,
            goal,
            static_obstacles: circles_at(&centres, r),
            ..Scenario::default()
        }
    }

    /// A baffle: a wall across the straight line with a 6 m gap in its
    /// middle, and 7 m behind the gap a short second wall that leaves only
    /// a 1 m channel sideways. The shortest path for a point threads it; an
    /// aircraft with a 5 m turn radius cannot, and must give the gap up and
    /// go round the wall's end.
    pub fn baffle() -> Scenario {
        let (start, goal) = ([0.0, 0.0], [100.0, 100.0]);
        let along = Vec2::new(1.0, 1.0) / 2f64.sqrt();
        let across = Vec2::new(-along.y, along.x);
        let middle = Vec2::new(50.0, 50.0);
        let mut centres = Vec::new();
        let mut s: f64 = -50.0;
        while s <= 50.0 {
            if s.abs() > 5.5 {
                centres.push(middle + across * s);
            }
            if s.abs() <= 14.0 {
                centres.push(middle + along * 7.0 + across * s);
            }
            s += 4.0;
        }
        Scenario {
            name: Some("baffle".into()),
            start,
            goal,
            static_obstacles: circles_at(&centres, 3.0),
            ..Scenario::default()
        }
    }

    /// The paper's Figure 9: three r = 7 circles at (75,25), (95,25), (75,5)
    /// moving at (−6.25, −6.25) m/s as printed, or at (−6.25, +6.25) as in
    /// the authors' code (`code_velocities`), which sweeps them across the
    /// path. The one static obstacle the paper mentions stands off the path.
    pub fn figure_9(code_velocities: bool) -> Scenario {
        let vel = if code_velocities {
            [-6.25, 6.25]
        } else {
            [-6.25, -6.25]
        };
        let dynamic_obstacles = [[75.0, 25.0], [95.0, 25.0], [75.0, 5.0]]
            .into_iter()
            .map(|c| DynamicObstacleDoc {
                radius_growth: 0.0,
                center: c,
                radius: 7.0,
                velocity: vel,
            })
            .collect();
        Scenario {
            name: Some(format!("figure9-{}", variant_name(code_velocities))),
            static_obstacles: vec![StaticObstacleDoc {
                center: [10.0, 90.0],
                radius: 4.0,
            }],
            dynamic_obstacles,
            ..Scenario::default()
        }
    }

    /// The paper's Figure 10 / Table 1: r = 10 circles at (75,25) and (25,75)
    /// moving at (−4, 4) and (4, −4) m/s as printed, or ±5 as in the code.
    pub fn figure_10(code_velocities: bool) -> Scenario {
        let s = if code_velocities { 5.0 } else { 4.0 };
        Scenario {
            name: Some(format!("figure10-{}", variant_name(code_velocities))),
            static_obstacles: vec![StaticObstacleDoc {
                center: [10.0, 90.0],
                radius: 4.0,
            }],
            dynamic_obstacles: vec![
                DynamicObstacleDoc {
                    radius_growth: 0.0,
                    center: [75.0, 25.0],
                    radius: 10.0,
                    velocity: [-s, s],
                },
                DynamicObstacleDoc {
                    radius_growth: 0.0,
                    center: [25.0, 75.0],
                    radius: 10.0,
                    velocity: [s, -s],
                },
            ],
            ..Scenario::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
        (v(a) - v(b)).norm()
    }

    /// Every circle of `s` has its centre in [5, 95]², a radius in
    /// `radii` and `keep_clear` metres to spare at the start and the goal.
    fn assert_drawn_as(
        s: &Scenario,
        count: std::ops::RangeInclusive<usize>,
        radii: (f64, f64),
        keep_clear: f64,
    ) {
        assert!(count.contains(&s.static_obstacles.len()), "{:?}", s.name);
        assert!(s.dynamic_obstacles.is_empty());
        for o in &s.static_obstacles {
            assert!(o.center.iter().all(|c| (5.0..=95.0).contains(c)), "{o:?}");
            assert!((radii.0..=radii.1).contains(&o.radius), "{o:?}");
            for end in [s.start, s.goal] {
                assert!(distance(o.center, end) - o.radius > keep_clear, "{o:?}");
            }
        }
    }

    #[test]
    fn paper_fields_follow_the_recipe_and_the_seed() {
        for seed in 0..20 {
            let s = Scenario::paper_random(seed);
            assert_drawn_as(&s, 40..=60, (4.0, 7.0), 1.0);
            assert_eq!((s.start, s.goal), ([0.0, 0.0], [100.0, 100.0]));
            assert_eq!(s, Scenario::paper_random(seed));
            assert_ne!(
                s.static_obstacles,
                Scenario::paper_random(seed + 1).static_obstacles
            );
        }
    }

    #[test]
    fn dense_fields_follow_the_recipe_and_leave_a_corridor() {
        for seed in 0..10 {
            let s = Scenario::dense_random(seed);
            assert_drawn_as(&s, 80..=120, (2.0, 5.0), 2.0);
            assert_eq!(s, Scenario::dense_random(seed));
            let grown = s
                .static_obstacles
                .iter()
                .map(|o| Circle {
                    center: v(o.center),
                    radius: o.radius + 1.0,
                })
                .collect();
            let guide = GuideMap::new(v(s.goal), grown);
            assert!(guide.cost_to_go(v(s.start)).is_some(), "{:?}", s.name);
        }
    }

    #[test]
    fn generated_scenarios_are_the_generators_under_their_names() {
        let cases = [
            ("paper", Scenario::paper_random(7), "paper_random-7"),
            ("dense", Scenario::dense_random(7), "dense-7"),
            ("figure9", Scenario::figure_9(true), "figure9-code"),
            ("figure10", Scenario::figure_10(true), "figure10-code"),
        ];
        assert_eq!(cases.each_ref().map(|c| c.0), GENERATED_KINDS);
        for (kind, expected, name) in cases {
            let s = Scenario::generated(kind, 7, "code", "length").expect("a known kind");
            assert_eq!(s, expected);
            assert_eq!(s.name.as_deref(), Some(name));
            let energy = Scenario::generated(kind, 7, "code", "energy").expect("a known kind");
            assert_eq!(energy.objective, Objective::Energy);
            assert_eq!(energy.name, Some(format!("{name}-energy")));
            assert_eq!(energy.static_obstacles, expected.static_obstacles);
        }
        let printed = Scenario::generated("figure10", 0, "paper", "time").expect("known names");
        assert_eq!(
            printed.dynamic_obstacles,
            Scenario::figure_10(false).dynamic_obstacles
        );
    }

    #[test]
    fn generated_refuses_unknown_names_naming_the_argument() {
        for (kind, variant, objective, field) in [
            ("sparse", "paper", "length", "kind"),
            ("figure9", "printed", "length", "variant"),
            ("paper", "", "length", "variant"),
            ("paper", "paper", "speed", "objective"),
        ] {
            match Scenario::generated(kind, 1, variant, objective) {
                Err(PlanError::InvalidInput { field: f, reason }) => {
                    assert_eq!(f, field);
                    assert!(reason.starts_with("must be one of"), "{reason}");
                }
                other => panic!("{kind} {variant} {objective}: {other:?}"),
            }
        }
    }
}
