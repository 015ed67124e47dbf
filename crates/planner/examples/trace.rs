//! Per-window trace of one field: `cargo run --release --example trace -- SEED|trapK|denseK [objective] [guidance] [first]`.
#[path = "common/knobs.rs"]
mod knobs;

use planner::mission::plan_mission;
use planner::scenario::Scenario;
use planner::{Guidance, Objective};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).map(String::as_str).unwrap_or("1");
    let mut s = match which.strip_prefix("trap") {
        _ if which == "baffle" => Scenario::baffle(),
        _ if which.ends_with(".json") => {
            let text = std::fs::read_to_string(which).expect("a readable scenario file");
            serde_json::from_str(&text).expect("a scenario document")
        }
        Some(k) => Scenario::trap_set()[k.parse::<usize>().unwrap_or(0)].clone(),
        None => match which.strip_prefix("dense") {
            Some(k) => Scenario::dense_random(k.parse().unwrap_or(1)),
            None => Scenario::paper_random(which.parse().unwrap_or(1)),
        },
    };
    if let Some(g) = args.get(3).and_then(|g| Guidance::parse(g)) {
        s.guidance = g;
    }
    if args.get(4).map(String::as_str) == Some("first") {
        s.start_policy = planner::horizon::StartPolicy::FirstFeasible;
    }
    s.objective = args
        .get(2)
        .and_then(|s| Objective::parse(s))
        .unwrap_or_default();
    if let Some(t) = std::env::var("BAR_TAIL").ok().and_then(|v| v.parse().ok()) {
        s.viability_tail = t;
    }
    let mut mission = s.mission();
    knobs::tune(&mut mission.config.scp);
    let r = plan_mission(&mission, None).expect("valid scenario");
    if std::env::var("TRACE_ENERGY").is_ok() {
        for (i, seg) in r.segments.iter().enumerate() {
            let slowest = (0..=1000)
                .map(|k| seg.curve.derivative(k as f64 / 1000.0).norm() / seg.duration)
                .fold(f64::INFINITY, f64::min);
            println!(
                "seg {i:>2}: length {:.3} m, slowest {slowest:.3} m/s, fastest {:.3} m/s, energy {:.1} J, p {:?}",
                seg.length(),
                seg.curve.derivative(0.0).norm().max(seg.curve.derivative(1.0).norm()) / seg.duration,
                planner::objectives::segment_energy(&s.aircraft, &seg.curve, seg.duration),
                seg.curve.p
            );
        }
    }
    for (w, seg) in r.windows.iter().zip(&r.segments) {
        println!(
            "win {:>2} ({:.1},{:.1}) {:?} starts {}/{} iters {} solves {} rows {} {:.2}ms (clarabel {:.2}ms, ipm {}) len {:.3} win {:?} hold {:?}",
            w.index,
            seg.curve.p[0].x,
            seg.curve.p[0].y,
            w.outcome,
            w.starts_feasible,
            w.starts_tried,
            w.stats.iterations,
            w.stats.solves,
            w.stats.max_rows,
            w.wall_time_ms,
            w.stats.solver_ms,
            w.stats.ipm_iterations,
            seg.length(),
            w.winning_start,
            w.room_to_hold
        );
    }
    println!("{:?} reroutes {} {:?}", r.status, r.reroutes, r.metrics);
}
