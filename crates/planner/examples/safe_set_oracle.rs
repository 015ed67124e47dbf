//! Could today's paths have been flown under the backup rule? Plans each
//! paper field with backups off (the planner before the safety issue:
//! mean-speed or instantaneous limits as set, viability tail 1), then asks,
//! at every segment end of the flown path short of the last
//! `m + 1` (which an arriving window plans without a backup), whether any
//! backup verifies that flies on along the path itself for up to `max_on`
//! segments and then closes into a holding pattern, inside the disk the
//! aircraft had sensed when it planned that segment.
//!
//! `cargo run --release --example safe_set_oracle -- [count] [first seed] [max_on]`
//!
//! A step where none does is one that the backup rule forbids, whatever
//! backup shapes the planner tries: the path must differ there.
use planner::backup::{backup_along, BackupCheck, Patterns, Sensed};
use planner::mission::plan_mission;
use planner::scenario::Scenario;
use planner::{Objective, QuadBezier};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let count: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(30);
    let first: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let max_on: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(6);
    let (mut fields_with, mut forbidden, mut steps) = (0, 0, 0);
    for seed in first..first + count {
        let mut mission = Scenario::paper_random(seed).mission();
        mission.config.objective = Objective::Length;
        let mut with_backup = mission.config;
        mission.config.backup = false;
        mission.config.viability_tail = 1;
        let flown = plan_mission(&mission, None).expect("valid scenario");
        let path: Vec<QuadBezier> = flown.segments.iter().map(|s| s.curve).collect();
        with_backup.backup = true;
        let sensed_radius = with_backup.field_of_view();
        let patterns = Patterns::new(&mission.config.limits);
        let arriving = mission.config.segments_per_window + 1;
        let mut here = 0;
        for i in 0..path.len().saturating_sub(arriving) {
            let check = BackupCheck {
                obstacles: &mission.field.obstacles,
                keepouts: &[],
                zones: &[],
                sensed: Sensed {
                    centre: path[i].p[0],
                    radius: sensed_radius,
                },
                horizon: with_backup.hold_horizon,
                deadline: None,
            };
            let on = &path[i + 1..(i + 1 + max_on).min(path.len())];
            steps += 1;
            if backup_along(&path[i], on, 0.0, &patterns, &check).is_none() {
                here += 1;
            }
        }
        fields_with += (here > 0) as usize;
        forbidden += here;
        println!(
            "seed {seed}: {:?}, {:.1} m, {} segments, {here} forbidden",
            flown.status,
            flown.metrics.length,
            path.len()
        );
    }
    println!(
        "fields with a forbidden step: {fields_with}/{count}; forbidden steps: {forbidden}/{steps} ({:.0}%)",
        100.0 * forbidden as f64 / steps.max(1) as f64
    );
}
