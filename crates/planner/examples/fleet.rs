//! A fleet mission from the command line, for exploring and profiling:
//! antipodal swaps of N aircraft on a circle, or a fleet mission document.
//!
//!     cargo run --release --example fleet -- swap 8 [RADIUS [MAX_STEPS]]
//!     cargo run --release --example fleet -- FLEET.json
//!
//! `FLEET_SOLVE_BUDGET=n` sets a swap's solve budget (10000 takes it out of
//! the way).
//! Prints each aircraft's status and the fleet's closest approach and step
//! times; the tests and `bench/fleet.py` verify independently.

use planner::fleet::doc::fleet_mission;
use planner::fleet::{plan_fleet_mission, FleetAircraft, FleetMission};
use planner::horizon::PlannerConfig;
use planner::{ObstacleField, Vec2};

fn swap(n: usize, radius: f64, max_steps: Option<usize>) -> FleetMission {
    let mut config = PlannerConfig::default();
    if let Some(b) = std::env::var("FLEET_SOLVE_BUDGET")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        config.solve_budget = b;
    }
    let aircraft = (0..n)
        .map(|i| {
            let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
            let p = Vec2::new(a.cos(), a.sin()) * radius;
            FleetAircraft {
                start: p,
                start_velocity: None,
                goal: -p,
                priority: 0,
                altitude: None,
                config,
                waypoints: Vec::new(),
            }
        })
        .collect();
    FleetMission {
        aircraft,
        field: ObstacleField::default(),
        separation: 10.0,
        max_steps,
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let kind = args.first().map_or("swap", |s| s.as_str());
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(8);
    let mission = match kind {
        "swap" => swap(
            n,
            args.get(2).and_then(|s| s.parse().ok()).unwrap_or(100.0),
            args.get(3).and_then(|s| s.parse().ok()),
        ),
        path => {
            let text = std::fs::read_to_string(path).expect("a fleet mission document");
            let doc: serde_json::Value = serde_json::from_str(&text).expect("JSON");
            fleet_mission(doc).expect("a valid fleet mission").0
        }
    };
    let result = plan_fleet_mission(&mission, None, &|_, _| false).expect("valid fleet");
    for (i, m) in result.members.iter().enumerate() {
        println!(
            "{i:3} {:?} flown {} planned {} flew_on {} waited {} {}",
            m.status,
            m.segments.len(),
            m.planned,
            m.flew_on,
            m.waited,
            m.reason.clone().unwrap_or_default()
        );
    }
    if std::env::var_os("FLEET_STEPS").is_some() {
        for s in &result.steps {
            println!(
                "step {:3} t {:5.1} active {:3} planned {:3} flew_on {:3} {:8.1} ms",
                s.index, s.time, s.active, s.planned, s.flew_on, s.wall_time_ms
            );
        }
    }
    let mut times: Vec<f64> = result.steps.iter().map(|s| s.wall_time_ms).collect();
    times.sort_by(f64::total_cmp);
    println!(
        "closest {:?}; steps {} median {:.1} ms max {:.1} ms; total {:.0} ms",
        result.closest,
        times.len(),
        times.get(times.len() / 2).copied().unwrap_or(0.0),
        times.last().copied().unwrap_or(0.0),
        result.wall_time_ms
    );
}
