//! Diagnostics for one window of a paper field: every start's iterations.
use planner::horizon::{plan_window, State, WindowRequest};
use planner::scenario::Scenario;
use planner::Vec2;

fn main() {
    let s = Scenario::paper_random(1);
    let m = s.mission();
    let req = WindowRequest {
        state: State {
            position: Vec2::new(0.0, 0.0),
            velocity: None,
            time: 0.0,
        },
        goal: m.goal,
        field: &m.field,
        config: &m.config,
        guide: None,
        warm_start: None,
        deadline: None,
    };
    let plan = plan_window(&req).unwrap();
    println!(
        "wall {:.2} ms, view {}",
        plan.wall_time_ms, plan.obstacles_in_view
    );
    for st in &plan.starts {
        println!(
            "{:?} feasible={} obj={:.3} {:?}",
            st.kind, st.feasible, st.objective, st.stats
        );
    }
}
