//! How long full knowledge, a receding mission and one window take against
//! their time budget on large random fields: each must answer at its
//! deadline, a single solve included (Clarabel's own time limit stops one
//! that would outlast it). A window reports how long it spent before
//! giving up the guide (the shortest-path cost-to-go) when the guide's
//! build could not finish in the budget: the build gives up as soon as
//! its rate says so.
//!
//! `cargo run --release --example budget -- [obstacles] [budget ms] [repeats]`
use planner::horizon::{plan_window, State, WindowRequest};
use planner::mission::{plan_full_knowledge, plan_mission, Mission};
use planner::obstacles::ObstacleField;
use planner::scenario::Scenario;
use planner::{Obstacle, Vec2};
use std::time::{Duration, Instant};

/// `n` circles of radius 1–3 m, seeded, over a 300 m square, clear of the
/// start and the goal.
fn large_field(n: usize, seed: u64) -> Mission {
    let mut mission = Scenario::paper_random(1).mission();
    mission.goal = Vec2::new(300.0, 300.0);
    let mut state = seed.max(1);
    let mut uniform = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % 1_000_000) as f64 / 1e6
    };
    let mut circles = Vec::new();
    while circles.len() < n {
        let c = Vec2::new(5.0 + 290.0 * uniform(), 5.0 + 290.0 * uniform());
        let r = 1.0 + 2.0 * uniform();
        if (c - mission.start).norm() > r + 5.0 && (c - mission.goal).norm() > r + 5.0 {
            circles.push(Obstacle::fixed(c, r));
        }
    }
    mission.field = ObstacleField::new(&circles, &[]);
    mission
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(500);
    let budget_ms: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(200);
    let repeats: u64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(3);
    for seed in 1..=repeats {
        let mission = large_field(n, seed);
        window(&mission, budget_ms);
        for (name, full) in [("mission", false), ("full_knowledge", true)] {
            let began = Instant::now();
            let deadline = Some(began + Duration::from_millis(budget_ms));
            let result = if full {
                plan_full_knowledge(&mission, deadline)
            } else {
                plan_mission(&mission, deadline)
            };
            let took = began.elapsed().as_secs_f64() * 1e3;
            println!(
                "{n} obstacles, seed {seed}, {name}: {took:.0} ms against {budget_ms} ms ({:.2}x), {:?}",
                took / budget_ms as f64,
                result.map(|r| r.status)
            );
        }
    }
}

/// One window from the mission's start, with no guide given: it builds one
/// within the budget or falls back to the straight line.
fn window(mission: &Mission, budget_ms: u64) {
    let began = Instant::now();
    let req = WindowRequest {
        state: State {
            position: mission.start,
            velocity: mission.start_velocity,
            time: 0.0,
        },
        goal: mission.goal,
        field: &mission.field,
        config: &mission.config,
        guide: None,
        guide_cache: None,
        warm_start: None,
        deadline: Some(began + Duration::from_millis(budget_ms)),
        leg: None,
        solves_left: None,
        resume_after: 0,
    };
    let plan = plan_window(&req);
    let took = began.elapsed().as_secs_f64() * 1e3;
    println!(
        "{} obstacles, window: {took:.0} ms against {budget_ms} ms, guidance {:?}, planning itself {:.1} ms",
        mission.field.len(),
        plan.as_ref().map(|p| p.guidance),
        plan.as_ref().map_or(f64::NAN, |p| p.stats.solver_ms),
    );
}
