//! A behaviour fingerprint: one line per mission with everything a
//! refactor must leave unchanged, to the last bit: status, segments,
//! windows, solves, SCP iterations, the winning start of every window, and
//! the flown length, time, energy and clearance printed exactly.
//!
//! `cargo run --release --example fingerprint -- [fields] [dir/prefix-] > after.txt`,
//! then `diff before.txt after.txt`: no output means identical behaviour.
//! It covers the paper fields 1..=fields, the dense fields, the trap set and
//! the paper's figures, under the defaults and under the paper's method,
//! each with all three objectives, plus full knowledge on a few; with a
//! scenario directory it adds those documents (say edited ones, named
//! `<prefix><seed>.json`). `FINGERPRINT_SOLVE_BUDGET=n` sets every
//! mission's solve budget (10000 takes it out of the way, as before it
//! existed).
use planner::guidance::Guidance;
use planner::horizon::StartPolicy;
use planner::mission::{plan_full_knowledge, plan_mission, MissionResult};
use planner::scenario::Scenario;
use planner::Objective;
use std::hash::{DefaultHasher, Hash, Hasher};

fn line(tag: &str, s: &Scenario, r: &MissionResult) -> String {
    let mut starts = DefaultHasher::new();
    for w in &r.windows {
        format!("{:?}{:?}{}", w.outcome, w.winning_start, w.starts_tried).hash(&mut starts);
    }
    let solves: usize = r.windows.iter().map(|w| w.stats.solves).sum();
    let iterations: usize = r.windows.iter().map(|w| w.stats.iterations).sum();
    let m = &r.metrics;
    format!(
        "{tag} {} {} {:?} seg={} win={} solves={solves} iters={iterations} reroutes={} starts={:016x} len={:e} time={:e} energy={:e} clear={:e}",
        s.name.clone().unwrap_or_default(),
        s.objective.name(),
        r.status,
        r.segments.len(),
        r.windows.len(),
        r.reroutes,
        starts.finish(),
        m.length,
        m.time,
        m.energy,
        m.min_clearance,
    )
}

fn paper_method(s: &Scenario) -> Scenario {
    let mut s = s.clone();
    s.start_policy = StartPolicy::Paper;
    s.guidance = Guidance::Paper;
    s.viability_tail = 0;
    // The paper's flight model: mean speeds per segment, no backup.
    s.limits.instantaneous_speed_limits = false;
    s.backup = false;
    s
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let fields: u64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(100);
    let mut sets: Vec<(&str, Vec<Scenario>)> = vec![
        ("paper", (1..=fields).map(Scenario::paper_random).collect()),
        (
            "dense",
            (1..=fields.min(60)).map(Scenario::dense_random).collect(),
        ),
        ("traps", Scenario::trap_set()),
        (
            "figures",
            vec![
                Scenario::figure_9(false),
                Scenario::figure_9(true),
                Scenario::figure_10(false),
                Scenario::figure_10(true),
            ],
        ),
    ];
    if let Some(prefix) = args.get(2) {
        let docs = (1..=fields)
            .filter_map(|seed| std::fs::read_to_string(format!("{prefix}{seed}.json")).ok())
            .map(|text| serde_json::from_str(&text).expect("a scenario document"))
            .collect();
        sets.push(("files", docs));
    }
    let budget: Option<usize> = std::env::var("FINGERPRINT_SOLVE_BUDGET")
        .ok()
        .and_then(|v| v.parse().ok());
    for (tag, scenarios) in &sets {
        for base in scenarios {
            for objective in [Objective::Length, Objective::Time, Objective::Energy] {
                let mut s = base.clone();
                s.objective = objective;
                if let Some(b) = budget {
                    s.solve_budget = b;
                }
                let r = plan_mission(&s.mission(), None).expect("a valid scenario");
                println!("{}", line(tag, &s, &r));
                if *tag != "dense" {
                    let paper = paper_method(&s);
                    let r = plan_mission(&paper.mission(), None).expect("a valid scenario");
                    println!("{}", line(&format!("{tag}/paper-method"), &paper, &r));
                }
            }
        }
    }
    for seed in 1..=fields.min(10) {
        for objective in [Objective::Length, Objective::Time, Objective::Energy] {
            let mut s = Scenario::paper_random(seed);
            s.objective = objective;
            // Full knowledge starts from the receding mission's path too.
            if let Some(b) = budget {
                s.solve_budget = b;
            }
            let r = plan_full_knowledge(&s.mission(), None).expect("a valid scenario");
            println!("{}", line("full-knowledge", &s, &r));
        }
    }
}
