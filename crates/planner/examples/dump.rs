use planner::mission::plan_mission;
use planner::scenario::Scenario;
fn main() {
    let seed: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2);
    let s = Scenario::paper_random(seed);
    let r = plan_mission(&s.mission(), None).unwrap();
    for seg in &r.segments {
        println!(
            "seg {:?} v1={:?}",
            seg.curve.p.map(|p| (p.x, p.y)),
            (seg.end_velocity().x, seg.end_velocity().y)
        );
    }
    let last = r.segments.last().unwrap().curve.p[2];
    for o in &s.static_obstacles {
        let d = ((o.center[0] - last.x).powi(2) + (o.center[1] - last.y).powi(2)).sqrt() - o.radius;
        if d < 30.0 {
            println!("obs {:?} r={:.2} edge_dist={:.2}", o.center, o.radius, d);
        }
    }
}
