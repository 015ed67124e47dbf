//! Safety per mission: how missions end (arrived, holding, no safe plan,
//! budget, deadline), how many windows flew on an earlier plan or held, and
//! whether the flown path and the backup left at the end clear every
//! obstacle of the mission and every limit, checked exactly.
//!
//! `cargo run --release --example safety -- [set: paper|dense|traps|narrow] [count] [first seed]`
//!
//! SAFETY_BACKUP, SAFETY_INST (0 or 1), SAFETY_WEIGHT (backup steering),
//! SAFETY_TAIL (viability tail) and SAFETY_KEEP (0 or 1: keep a warm start
//! that still verifies) override the defaults; SAFETY_OBJ picks one
//! objective. SAFETY_FK=1 also plans every field with full knowledge, for
//! each objective, and counts the fields where a receding objective
//! arrived and full knowledge did not.
//!
//! Tune on the first seeds; report on seeds never tuned on (e.g. 10001).
use planner::check::{check_chain, Tolerance};
use planner::mission::{plan_full_knowledge, plan_mission, Mission, MissionStatus, WindowOutcome};
use planner::scenario::Scenario;
use planner::{Objective, QuadBezier};

/// Dead ends 10–14 m wide between the circles' edges, 45–70 m deep, their
/// mouth toward the start, the goal reachable around them.
fn narrow_dead_ends() -> Vec<Scenario> {
    let mut out = Vec::new();
    for (i, width) in [16.0, 17.0, 18.0, 19.0, 20.0, 16.5].into_iter().enumerate() {
        for (j, depth) in [45.0, 70.0].into_iter().enumerate() {
            let turn = [-0.2, 0.0, 0.2][(i + j) % 3];
            out.push(Scenario::dead_end(width, depth, turn));
        }
    }
    out
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let set = args.get(1).map(String::as_str).unwrap_or("paper");
    let count: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(100);
    let first: u64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1);
    let scenarios: Vec<Scenario> = match set {
        "dense" => (first..first + count).map(Scenario::dense_random).collect(),
        "traps" => Scenario::trap_set(),
        "narrow" => narrow_dead_ends(),
        _ => (first..first + count).map(Scenario::paper_random).collect(),
    };
    let mut receding_arrived = vec![false; scenarios.len()];
    let only = std::env::var("SAFETY_OBJ")
        .ok()
        .and_then(|o| Objective::parse(&o));
    for objective in [Objective::Length, Objective::Time, Objective::Energy] {
        if only.is_some_and(|o| o != objective) {
            continue;
        }
        let mut tally = std::collections::BTreeMap::<String, usize>::new();
        let (mut violations, mut flew_on, mut held, mut windows_all) = (0, 0, 0, 0);
        let (mut starts, mut solves) = (0usize, 0usize);
        let mut window_ms = Vec::new();
        let mut solves_per_window = Vec::new();
        // Each window's time and Clarabel's own part of it, in flight order.
        let (mut each_ms, mut each_solver_ms) = (Vec::new(), Vec::new());
        // Windows after a mission's first: the ones a solve budget binds.
        let mut later_ms = Vec::new();
        let mut objective_sum = 0.0;
        for (field, sc) in scenarios.iter().enumerate() {
            let mission = configured(sc, objective);
            let r = plan_mission(&mission, None).expect("valid scenario");
            *tally.entry(format!("{:?}", r.status)).or_default() += 1;
            receding_arrived[field] |= r.status == MissionStatus::ReachedGoal;
            if std::env::var("SAFETY_EACH").is_ok() {
                println!(
                    "  each {:?} {:?} {:.2} {}",
                    sc.name,
                    r.status,
                    r.metrics.length,
                    r.windows.len()
                );
            }
            if r.status == MissionStatus::ReachedGoal {
                objective_sum += match objective {
                    Objective::Length => r.metrics.length,
                    Objective::Time => r.metrics.time,
                    Objective::Energy => r.metrics.energy,
                };
            } else if std::env::var("SAFETY_VERBOSE").is_ok() {
                println!("  {:?} {:?}: {:?}", sc.name, r.status, r.reason);
            }
            let mut chain: Vec<QuadBezier> = r.segments.iter().map(|s| s.curve).collect();
            chain.extend(r.backup.iter().map(|s| s.curve));
            let obstacles: Vec<_> = mission
                .field
                .obstacles
                .iter()
                .map(|o| planner::Obstacle {
                    radius: o.radius + mission.config.safety_margin,
                    ..*o
                })
                .collect();
            let verdict = check_chain(
                &chain,
                0.0,
                &mission.config.limits,
                &obstacles,
                r.status == MissionStatus::ReachedGoal,
                &Tolerance::default(),
            );
            violations += (!verdict.is_feasible()) as usize;
            for w in &r.windows {
                windows_all += 1;
                starts += w.starts_tried;
                solves += w.stats.solves;
                window_ms.push(w.wall_time_ms);
                each_ms.push(w.wall_time_ms);
                each_solver_ms.push(w.stats.solver_ms);
                solves_per_window.push(w.stats.solves);
                if w.index > 0 {
                    later_ms.push(w.wall_time_ms);
                }
                match w.outcome {
                    WindowOutcome::FlewPreviousPlan => flew_on += 1,
                    WindowOutcome::Held => held += 1,
                    _ => {}
                }
            }
        }
        window_ms.sort_by(f64::total_cmp);
        let q = |p: f64| window_ms[((window_ms.len() - 1) as f64 * p) as usize];
        println!(
            "  window ms p50 {:.3} p90 {:.3} p99 {:.2} p99.9 {:.2} max {:.2} | solves {}",
            q(0.5),
            q(0.9),
            q(0.99),
            q(0.999),
            window_ms[window_ms.len() - 1],
            histogram(&solves_per_window)
        );
        later_ms.sort_by(f64::total_cmp);
        let later = |p: f64| later_ms[((later_ms.len() - 1) as f64 * p) as usize];
        if std::env::var("SAFETY_JSON").is_ok() {
            let record = serde_json::json!({
                "set": set,
                "objective": objective,
                "solve_budget": configured(&scenarios[0], objective).config.solve_budget,
                "missions": scenarios.len(),
                "statuses": tally,
                "violations": violations,
                "windows": windows_all,
                "flew_on": flew_on,
                "held": held,
                "window_ms": {
                    "p50": q(0.5), "p90": q(0.9), "p99": q(0.99), "p999": q(0.999),
                    "max": window_ms[window_ms.len() - 1],
                },
                "later_window_ms": {
                    "p50": later(0.5), "p99": later(0.99), "p999": later(0.999),
                    "max": later_ms[later_ms.len() - 1],
                },
                "solves": solves_per_window,
                "each_window_ms": each_ms,
                "each_solver_ms": each_solver_ms,
                "objective_sum_arrived": objective_sum,
            });
            println!("JSON {record}");
        }
        let reached = tally.get("ReachedGoal").copied().unwrap_or(0).max(1);
        println!(
            "{set} {objective:?}: {tally:?} violations {violations} | windows {windows_all}, flew on {flew_on}, held {held}, starts/window {:.2}, solves/window {:.1} | window p50 {:.2} ms p99 {:.1} ms | mean objective (arrived) {:.2}",
            starts as f64 / windows_all as f64,
            solves as f64 / windows_all as f64,
            q(0.5),
            q(0.99),
            objective_sum / reached as f64
        );
    }
    if std::env::var("SAFETY_FK").is_ok() {
        full_knowledge(&scenarios, &receding_arrived, only);
    }
}

/// Windows by solve count, in doubling buckets: "1:n 2:n 3-4:n …".
fn histogram(solves: &[usize]) -> String {
    let mut buckets = std::collections::BTreeMap::<usize, usize>::new();
    for &n in solves {
        *buckets.entry(n.max(1).next_power_of_two()).or_default() += 1;
    }
    buckets
        .iter()
        .map(|(hi, n)| match hi {
            1 | 2 => format!("{hi}:{n}"),
            _ => format!("{}-{hi}:{n}", hi / 2 + 1),
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// `sc`'s mission for `objective`, with the environment's overrides.
fn configured(sc: &Scenario, objective: Objective) -> Mission {
    let mut mission = sc.mission();
    mission.config.objective = objective;
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    if let Some(b) = env("SAFETY_BACKUP") {
        mission.config.backup = b > 0.0;
    }
    if let Some(i) = env("SAFETY_INST") {
        mission.config.limits.instantaneous_speed_limits = i > 0.0;
    }
    if let Some(w) = env("SAFETY_WEIGHT") {
        mission.config.scp.backup_weight = w;
    }
    if let Some(t) = env("SAFETY_TAIL") {
        mission.config.viability_tail = t as usize;
    }
    if let Some(k) = env("SAFETY_KEEP") {
        mission.config.scp.keep_feasible_warm_start = k > 0.0;
    }
    if let Some(b) = env("SAFETY_BUDGET") {
        mission.config.solve_budget = b as usize;
    }
    mission
}

/// Full knowledge on every field and objective, against the receding runs.
fn full_knowledge(scenarios: &[Scenario], receding_arrived: &[bool], only: Option<Objective>) {
    let (mut compared, mut missed) = (0, Vec::new());
    for (field, sc) in scenarios.iter().enumerate() {
        let fk_arrived = [Objective::Length, Objective::Time, Objective::Energy]
            .into_iter()
            .filter(|o| only.is_none_or(|x| x == *o))
            .map(|o| plan_full_knowledge(&configured(sc, o), None).expect("valid scenario"))
            .map(|r| r.status == MissionStatus::ReachedGoal)
            .collect::<Vec<bool>>();
        if receding_arrived[field] {
            compared += fk_arrived.len();
            missed.extend(fk_arrived.iter().filter(|a| !**a).map(|_| sc.name.clone()));
        }
    }
    println!(
        "full knowledge: {} of {compared} (field, objective) pairs reached the goal where a receding objective did; missed: {missed:?}",
        compared - missed.len()
    );
}
