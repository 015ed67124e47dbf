//! Table 1 (Figure 10 scenario, each objective) and the sec. III.D
//! full-knowledge gap over 10 static fields, beside the paper's figures.
//! `cargo run --release --example paper_tables`
use planner::mission::{plan_full_knowledge, plan_mission};
use planner::scenario::Scenario;
use planner::Objective;

fn main() {
    println!("Table 1 (paper: length 14.0 s / 141.42 m / 634.96 J, time 10.0 s / 148.14 m / 554.26 J, energy 11.0 s / 141.42 m / 515.55 J)");
    for code in [false, true] {
        for objective in [Objective::Length, Objective::Time, Objective::Energy] {
            let mut s = Scenario::figure_10(code);
            s.objective = objective;
            let r = plan_mission(&s.mission(), None).expect("valid scenario");
            println!(
                "  {:<16} minimise {:<6}: {:?} {:.1} s  {:.2} m  {:.2} J  clearance {:.3} m",
                s.name.clone().unwrap_or_default(),
                objective.name(),
                r.status,
                r.metrics.time,
                r.metrics.length,
                r.metrics.energy,
                r.metrics.min_clearance
            );
        }
    }
    println!("Full-knowledge gap over 10 fields (paper: length 3.3%, time 0.9%, energy 2.6%)");
    for objective in [Objective::Length, Objective::Time, Objective::Energy] {
        let mut gaps = Vec::new();
        for seed in 1..=10 {
            let mut s = Scenario::paper_random(seed);
            s.objective = objective;
            let m = s.mission();
            let rh = plan_mission(&m, None).expect("valid scenario");
            if !rh.reached_goal() {
                continue;
            }
            let fk = plan_full_knowledge(&m, None).expect("valid scenario");
            let value = |r: &planner::mission::MissionResult| match objective {
                Objective::Length => r.metrics.length,
                Objective::Time => r.metrics.time,
                Objective::Energy => r.metrics.energy,
            };
            gaps.push((value(&rh) - value(&fk)) / value(&rh) * 100.0);
        }
        let mean = gaps.iter().sum::<f64>() / gaps.len().max(1) as f64;
        println!(
            "  {:<6}: mean gap {mean:.2}% over {} arriving fields {:?}",
            objective.name(),
            gaps.len(),
            gaps.iter().map(|g| format!("{g:.1}")).collect::<Vec<_>>()
        );
    }
}
