//! Per-window trace of one paper field: `cargo run --release --example trace -- SEED [objective]`.
use planner::mission::plan_mission;
use planner::scenario::Scenario;
use planner::Objective;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seed: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let mut s = Scenario::paper_random(seed);
    s.objective = args
        .get(2)
        .and_then(|s| Objective::parse(s))
        .unwrap_or_default();
    let r = plan_mission(&s.mission(), None).expect("valid scenario");
    for (w, seg) in r.windows.iter().zip(&r.segments) {
        println!(
            "win {:>2} {:?} starts {}/{} iters {} solves {} rows {} {:.2}ms len {:.3} win {:?}",
            w.index,
            w.outcome,
            w.starts_feasible,
            w.starts_tried,
            w.stats.iterations,
            w.stats.solves,
            w.stats.max_rows,
            w.wall_time_ms,
            seg.length(),
            w.winning_start
        );
    }
    println!("{:?} {:?}", r.status, r.metrics);
}
