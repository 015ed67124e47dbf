//! Plans the paper's missions and prints a one-line summary of each:
//! `cargo run --release --example mission -- [seeds] [objective]`.

use planner::mission::plan_mission;
use planner::scenario::Scenario;
use planner::Objective;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seeds: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let objective = args
        .get(2)
        .and_then(|s| Objective::parse(s))
        .unwrap_or_default();
    let mut scenarios: Vec<Scenario> = (1..=seeds).map(Scenario::paper_random).collect();
    scenarios.extend([
        Scenario::figure_9(false),
        Scenario::figure_9(true),
        Scenario::figure_10(false),
        Scenario::figure_10(true),
    ]);
    let policy = match args.get(3).map(String::as_str) {
        Some("first") => planner::horizon::StartPolicy::FirstFeasible,
        _ => planner::horizon::StartPolicy::Paper,
    };
    let segments: usize = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(3);
    let (mut reached, mut total) = (0, 0);
    for mut s in scenarios {
        s.objective = objective;
        s.start_policy = policy;
        s.segments_per_window = segments;
        s.field_of_view = args.get(5).and_then(|s| s.parse().ok());
        let result = plan_mission(&s.mission(), None).expect("valid scenario");
        total += 1;
        reached += result.reached_goal() as usize;
        let mut times: Vec<f64> = result.windows.iter().map(|w| w.wall_time_ms).collect();
        times.sort_by(|a, b| a.total_cmp(b));
        let median = times.get(times.len() / 2).copied().unwrap_or(0.0);
        let solves: usize = result.windows.iter().map(|w| w.stats.solves).sum();
        println!(
            "{:<22} {:?} segs={} len={:.2} t={:.1} E={:.1} clear={:.3} win_med={:.2}ms total={:.1}ms solves/win={:.1} {}",
            s.name.clone().unwrap_or_default(),
            result.status,
            result.metrics.segments,
            result.metrics.length,
            result.metrics.time,
            result.metrics.energy,
            result.metrics.min_clearance,
            median,
            result.wall_time_ms,
            solves as f64 / result.windows.len().max(1) as f64,
            result.reason.unwrap_or_default()
        );
    }
    println!("reached {reached}/{total}");
}
