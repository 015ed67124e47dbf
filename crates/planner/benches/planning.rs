//! Criterion benchmarks: one warm-started window and one whole mission on the
//! paper's random fields (m = 3). Run with `cargo bench -p uavplan-planner`.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use planner::horizon::{plan_window, StartPolicy, State, WindowRequest};
use planner::mission::plan_mission;
use planner::scenario::Scenario;
use planner::Guidance;
use std::hint::black_box;

fn mission(c: &mut Criterion) {
    let mut group = c.benchmark_group("mission");
    group.sample_size(10);
    for policy in [StartPolicy::Paper, StartPolicy::FirstFeasible] {
        let mut s = Scenario::paper_random(3);
        s.start_policy = policy;
        let m = s.mission();
        group.bench_function(format!("paper_random_3_{policy:?}"), |b| {
            b.iter(|| black_box(plan_mission(&m, None).map(|r| r.segments.len())))
        });
    }
    group.finish();
}

fn window(c: &mut Criterion) {
    // A mid-mission window with its warm start, as the receding horizon sees it.
    let s = Scenario::paper_random(3);
    let m = s.mission();
    let flown = plan_mission(&m, None).expect("valid scenario");
    let mut group = c.benchmark_group("window");
    group.sample_size(20);
    let cases = [
        (StartPolicy::Paper, Guidance::Paper),
        (StartPolicy::FirstFeasible, Guidance::Paper),
        (StartPolicy::FirstFeasible, Guidance::ShortestPath),
    ];
    for (policy, guidance) in cases {
        let config = planner::horizon::PlannerConfig {
            start_policy: policy,
            guidance,
            ..m.config
        };
        // With a guide, the window builds it from every static obstacle of
        // the request, as `POST /plan` does.
        group.bench_function(
            format!("paper_random_3_window_4_{policy:?}_{guidance:?}"),
            |b| {
                b.iter_batched(
                    || flown.segments[3],
                    |seg| {
                        let req = WindowRequest {
                            state: State {
                                position: seg.curve.p[2],
                                velocity: Some(seg.end_velocity()),
                                time: seg.end_time(),
                            },
                            goal: m.goal,
                            field: &m.field,
                            config: &config,
                            guide: None,
                            guide_cache: None,
                            warm_start: Some(&flown.segments[4..7]),
                            deadline: None,
                            leg: None,
                            solves_left: None,
                            resume_after: 0,
                        };
                        black_box(plan_window(&req).map(|p| p.segments.len()))
                    },
                    BatchSize::SmallInput,
                )
            },
        );
    }
    group.finish();
}

criterion_group!(benches, window, mission);
criterion_main!(benches);
