//! The bar on the paper's random fields: arrival rate, exact
//! violations, per-window latency (median, p99) and mission time (median).
//! Knobs: see examples/common/knobs.rs; BAR_HOLD=0 turns the room-to-hold
//! preference off and BAR_TAIL=n sets the viability tail.
//! `cargo run --release --example bar -- [fields] [policy: paper|first] [m] [guidance: paper|shortest_path] [set: paper|dense|traps|dir/prefix-]`
use planner::check::{check_chain, Tolerance};
use planner::horizon::StartPolicy;
use planner::mission::plan_mission;
use planner::scenario::Scenario;
use planner::{Guidance, Objective, QuadBezier};

fn pct(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[((v.len() as f64 - 1.0) * q).round() as usize]
}

#[path = "common/knobs.rs"]
mod knobs;
use knobs::tune;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let fields: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(100);
    let policy = if args.get(2).map(String::as_str) == Some("first") {
        StartPolicy::FirstFeasible
    } else {
        StartPolicy::Paper
    };
    let m: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(3);
    let guidance = args
        .get(4)
        .and_then(|s| Guidance::parse(s))
        .unwrap_or_default();
    let set = args.get(5).map(String::as_str).unwrap_or("paper");
    let scenarios: Vec<Scenario> = match set {
        "dense" => (1..=fields).map(Scenario::dense_random).collect(),
        "traps" => Scenario::trap_set(),
        // A directory of scenario documents named <prefix><seed>.json (the
        // bench writes its fields as paper_random-<seed>.json).
        _ if set.contains('/') => (1..=fields)
            .map(|seed| {
                let text =
                    std::fs::read_to_string(format!("{set}{seed}.json")).expect("a scenario file");
                serde_json::from_str(&text).expect("a scenario document")
            })
            .collect(),
        _ => (1..=fields).map(Scenario::paper_random).collect(),
    };
    let fields = scenarios.len();
    let only = std::env::var("BAR_OBJ")
        .ok()
        .and_then(|o| Objective::parse(&o));
    for objective in [Objective::Length, Objective::Time, Objective::Energy] {
        if only.is_some_and(|o| o != objective) {
            continue;
        }
        let (mut reached, mut violations) = (0, 0);
        let mut windows = Vec::new();
        let mut missions = Vec::new();
        let mut solves = Vec::new();
        let mut failed: Vec<String> = Vec::new();
        let mut flown: Vec<f64> = Vec::new();
        let mut scored: Vec<f64> = Vec::new();
        let mut probe = [0.0f64; 6];
        let mut breakdown: std::collections::BTreeMap<String, (usize, f64, usize)> =
            Default::default();
        for base in &scenarios {
            let mut s = base.clone();
            s.guidance = guidance;
            s.objective = objective;
            s.start_policy = policy;
            s.segments_per_window = m;
            let mut mission = s.mission();
            tune(&mut mission.config.scp);
            if let Some(t) = std::env::var("BAR_TAIL").ok().and_then(|v| v.parse().ok()) {
                mission.config.viability_tail = t;
            }
            if std::env::var("BAR_HOLD").is_ok_and(|v| v == "0") {
                mission.config.room_to_hold = false;
            }
            let r = plan_mission(&mission, None).expect("valid scenario");
            reached += r.reached_goal() as usize;
            if r.reached_goal() {
                flown.push(r.metrics.length);
                scored.push(match objective {
                    Objective::Length => r.metrics.length,
                    Objective::Time => r.metrics.time,
                    Objective::Energy => r.metrics.energy,
                });
            }
            if !r.reached_goal() {
                failed.push(format!(
                    "{}:{:?}",
                    s.name.clone().unwrap_or_default(),
                    r.status
                ));
            }
            let curves: Vec<QuadBezier> = r.segments.iter().map(|x| x.curve).collect();
            let short = r
                .segments
                .last()
                .is_some_and(|x| x.length() < s.limits.min_length);
            let v = check_chain(
                &curves,
                0.0,
                &s.limits,
                &s.field().obstacles,
                short,
                &Tolerance::default(),
            );
            violations += v.violations.len();
            windows.extend(r.windows.iter().map(|w| w.wall_time_ms));
            missions.push(r.wall_time_ms);
            if std::env::var("BAR_MISSIONS").is_ok() {
                let inside: f64 = r.windows.iter().map(|w| w.wall_time_ms).sum();
                let solves: usize = r.windows.iter().map(|w| w.stats.solves).sum();
                eprintln!(
                    "    mission {:<18} wall {:>7.1} ms, windows {:>3} sum {:>7.1} ms, solves {:>4}, energy {:.1}",
                    s.name.clone().unwrap_or_default(),
                    r.wall_time_ms,
                    r.windows.len(),
                    inside,
                    solves,
                    r.metrics.energy
                );
            }
            solves.extend(r.windows.iter().map(|w| w.stats.solves as f64));
            for w in &r.windows {
                let key = format!("{}:{:?}", w.starts_tried, w.winning_start);
                let e = breakdown.entry(key).or_insert((0usize, 0.0f64, 0usize));
                e.0 += 1;
                e.1 += w.wall_time_ms;
                e.2 += w.stats.solves;
                probe[0] += w.stats.solves as f64;
                probe[1] += w.stats.solver_ms;
                probe[2] += w.stats.ipm_iterations as f64;
                probe[3] += w.wall_time_ms;
                probe[4] += w.stats.max_rows as f64;
                probe[5] += 1.0;
            }
        }
        println!(
            "{:<7} {policy:?} {guidance:?} m={m}: reached {reached}/{fields}, violations {violations}, window median {:.2} ms p99 {:.2} ms, mission median {:.1} ms, solves/window median {} mean {:.1}, length mean {:.2} m",
            objective.name(),
            pct(&mut windows, 0.5),
            pct(&mut windows, 0.99),
            pct(&mut missions, 0.5),
            pct(&mut solves, 0.5),
            solves.iter().sum::<f64>() / solves.len() as f64,
            flown.iter().sum::<f64>() / flown.len().max(1) as f64
        );
        eprintln!(
            "  solves/window p95 {} p99 {}",
            pct(&mut solves, 0.95),
            pct(&mut solves, 0.99)
        );
        eprintln!(
            "  objective over arrivals: median {:.2}, mean {:.2}",
            pct(&mut scored.clone(), 0.5),
            scored.iter().sum::<f64>() / scored.len().max(1) as f64
        );
        eprintln!("  per solve: clarabel ms/solve {:.3}, ipm/solve {:.1}, wall ms/solve {:.3}, max rows mean {:.0}", probe[1]/probe[0], probe[2]/probe[0], probe[3]/probe[0], probe[4]/probe[5]);
        if std::env::var("BAR_BREAKDOWN").is_ok() {
            let total: f64 = breakdown.values().map(|v| v.1).sum();
            for (k, (n, ms, sv)) in &breakdown {
                eprintln!("    starts:winner {k:<22} windows {n:>5}  time share {:>5.1}%  ms/window {:>7.2}  solves/window {:>5.1}", 100.0 * ms / total, ms / *n as f64, *sv as f64 / *n as f64);
            }
        }
        if !failed.is_empty() {
            println!("  failed: {}", failed.join(" "));
        }
    }
}
