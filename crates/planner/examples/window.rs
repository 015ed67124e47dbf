//! Diagnostics for the first window of paper fields, as `POST /plan` sees it
//! (no remembered map: the guide is built from the request):
//! `cargo run --release --example window -- [dir/prefix-] [seeds]`.
use planner::horizon::{guide_for, plan_window, State, WindowRequest};
use planner::scenario::Scenario;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let prefix = args.get(1).cloned();
    let seeds: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(10);
    for seed in 1..=seeds {
        let s: Scenario = match &prefix {
            Some(p) => serde_json::from_str(
                &std::fs::read_to_string(format!("{p}{seed}.json")).expect("a scenario file"),
            )
            .expect("a scenario document"),
            None => Scenario::paper_random(seed),
        };
        let m = s.mission();
        let t = Instant::now();
        let guide = guide_for(m.goal, &m.field, 0.0).expect("paper fields have no zones");
        let guide_ms = t.elapsed().as_secs_f64() * 1e3;
        let req = WindowRequest {
            state: State {
                position: m.start,
                velocity: None,
                time: 0.0,
            },
            goal: m.goal,
            field: &m.field,
            config: &m.config,
            guide: Some(&guide),
            guide_cache: None,
            warm_start: None,
            deadline: None,
            leg: None,
            solves_left: None,
            resume_after: 0,
        };
        let plan = plan_window(&req).expect("a plan");
        let starts: Vec<String> = plan
            .starts
            .iter()
            .map(|st| format!("{:?}:{}/{}", st.kind, st.feasible as u8, st.stats.solves))
            .collect();
        println!(
            "seed {seed:>3}: guide {guide_ms:.2} ms, window {:.2} ms (clarabel {:.2} ms), view {}, starts {}",
            plan.wall_time_ms,
            plan.stats.solver_ms,
            plan.obstacles_in_view,
            starts.join(" ")
        );
    }
}
