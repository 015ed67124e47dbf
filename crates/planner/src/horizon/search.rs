//! The solve phase of a window: SCP from each start in turn within the time
//! budget, keeping the best feasible plan, those that end with room to hold
//! ranked first when asked.

use super::{StartKind, StartReport};
use crate::backup::{find_backup, Backup, BackupCheck, Patterns};
use crate::bezier::{QuadBezier, Vec2};
use crate::scp::{ScpOutcome, ScpStats, Solver, WindowProblem};
use std::cell::RefCell;
use std::time::Instant;

/// Whether the chain ends where the aircraft could hold: a circle of the
/// loiter radius, tangent to the final heading on either side, clear of every
/// static obstacle in view. A plan that ends without one may have flown into
/// a pocket that no later window can leave, so among the starts solved such
/// plans are kept only when no other is feasible. A heuristic, not a proof of recursive
/// feasibility: moving obstacles and unseen ones are not considered.
fn ends_with_room_to_hold(
    curves: &[QuadBezier],
    obstacles: &[crate::Obstacle],
    radius: f64,
) -> bool {
    let Some(last) = curves.last() else {
        return true;
    };
    let d = last.derivative(1.0);
    if d.norm() < 1e-9 {
        return false;
    }
    let normal = Vec2::new(-d.y, d.x) / d.norm();
    [1.0, -1.0].iter().any(|side| {
        let centre = last.p[2] + normal * (side * radius);
        obstacles
            .iter()
            .filter(|o| o.is_static())
            .all(|o| (o.center - centre).norm() >= o.radius + radius)
    })
}

/// The best feasible plan found so far.
pub(super) struct Best {
    pub curves: Vec<QuadBezier>,
    /// Ranks as safe: holds, or the preference is off.
    pub safe: bool,
    /// Terminal, or ends with room to hold (see `ends_with_room_to_hold`).
    pub holds: bool,
    pub objective: f64,
    pub kind: StartKind,
    /// Segments before the viability tail.
    pub planned: usize,
    pub terminal: bool,
    pub short_last: bool,
    pub min_clearance: f64,
    /// The verified backup after the chain; `None` for an arrival or when
    /// backups are off.
    pub backup: Option<Backup>,
}

/// How a window finds and verifies the backup of each plan.
pub(super) struct BackupSpec<'a> {
    pub check: BackupCheck<'a>,
    /// The holding patterns the limits admit.
    pub patterns: Patterns,
}

/// What a window's search has found so far, over every start it solved.
pub(super) struct Search<'a> {
    deadline: Option<Instant>,
    /// Subproblems the window may solve over all its starts.
    solve_budget: usize,
    /// `None` when plans need no backup.
    backup: Option<BackupSpec<'a>>,
    /// Radius of the holding circle that `room_to_hold` checks.
    loiter: f64,
    pub best: Option<Best>,
    pub reports: Vec<StartReport>,
    pub stats: ScpStats,
    pub deadline_reached: bool,
    /// The solve budget ran out before every start was tried.
    pub budget_spent: bool,
}

impl<'a> Search<'a> {
    /// Nothing found yet; every solve stops at `deadline`, and all of them
    /// together at `solve_budget`; every receding plan needs a backup when
    /// `backup` says how to check one.
    pub fn new(
        deadline: Option<Instant>,
        solve_budget: usize,
        loiter: f64,
        backup: Option<BackupSpec<'a>>,
    ) -> Self {
        Search {
            deadline,
            solve_budget,
            backup,
            loiter,
            best: None,
            reports: Vec::new(),
            stats: ScpStats::default(),
            deadline_reached: false,
            budget_spent: false,
        }
    }

    /// No more starts will be tried: the deadline passed or the solve
    /// budget is spent.
    pub fn out_of_work(&self) -> bool {
        self.deadline_reached || self.budget_spent
    }

    /// A plan that ranks as safe is in hand.
    pub fn settled(&self) -> bool {
        self.best.as_ref().is_some_and(|b| b.safe)
    }

    /// Solves `problem` from each start in turn, keeping the best feasible
    /// plan; `stop_at_first` ends at the first one that ranks as safe.
    pub fn solve(
        &mut self,
        problem: &WindowProblem,
        starts: Vec<(StartKind, Vec<f64>)>,
        stop_at_first: bool,
        prefer_hold: bool,
    ) {
        for (kind, z0) in starts {
            if self.deadline.is_some_and(|d| Instant::now() >= d) {
                self.deadline_reached = true;
                return;
            }
            if self.stats.solves >= self.solve_budget {
                self.budget_spent = true;
                return;
            }
            let (outcome, backup) = match self.taken_as_is(problem, kind, &z0) {
                Some(taken) => taken,
                None => self.run(problem, z0),
            };
            self.stats.absorb(&outcome.stats);
            // A receding plan without a verified backup is not one to fly.
            let feasible = outcome.verdict.is_feasible()
                && (problem.terminal || self.backup.is_none() || backup.is_some());
            let holds = feasible
                && (problem.terminal
                    || ends_with_room_to_hold(
                        problem.scored(&outcome.curves),
                        problem.obstacles,
                        self.loiter,
                    ));
            // Without the preference every feasible plan ranks as if it held.
            let safe = holds || (feasible && !prefer_hold);
            // Compare across arrival choices on the exact objective; the time
            // objective of an arriving window is its segment count.
            self.reports.push(StartReport {
                kind,
                segments: problem.segments,
                feasible,
                objective: outcome.objective,
                stats: outcome.stats,
            });
            let better = |b: &Best| {
                (safe && !b.safe) || (safe == b.safe && outcome.objective < b.objective - 1e-12)
            };
            if feasible && self.best.as_ref().is_none_or(better) {
                self.best = Some(Best {
                    curves: outcome.curves,
                    safe,
                    holds,
                    objective: outcome.objective,
                    kind,
                    planned: problem.segments,
                    terminal: problem.terminal,
                    short_last: problem.short_last,
                    min_clearance: outcome.verdict.min_clearance,
                    backup,
                });
                if stop_at_first && safe {
                    return;
                }
            }
        }
    }

    /// The warm start itself, without a solve, when it already passes the
    /// exact check and has a verified backup: the previous window's plan,
    /// shifted, with one segment appended (`ScpSettings::keep_feasible_warm_start`).
    /// Only where plans carry backups, so the paper's method (backups off)
    /// still optimises every window.
    fn taken_as_is(
        &self,
        problem: &WindowProblem,
        kind: StartKind,
        z0: &[f64],
    ) -> Option<(ScpOutcome, Option<Backup>)> {
        if !problem.settings.keep_feasible_warm_start
            || kind != StartKind::Previous
            || problem.terminal
            || self.backup.is_none()
        {
            return None;
        }
        let curves = problem.curves(z0);
        let verdict = problem.verify(&curves);
        if !verdict.is_feasible() {
            return None;
        }
        let backup = self.backup_after(problem, &curves)?;
        let outcome = ScpOutcome {
            objective: problem.exact_objective(&curves),
            z: z0.to_vec(),
            curves,
            verdict,
            stats: ScpStats::default(),
        };
        Some((outcome, Some(backup)))
    }

    /// One SCP run from `z0`, and the verified backup of its plan. With
    /// backups on, the run's early stop settles only on an iterate that has
    /// one, which is kept rather than searched for again.
    fn run(&self, problem: &WindowProblem, z0: Vec<f64>) -> (ScpOutcome, Option<Backup>) {
        let solver = Solver::new(problem)
            .receding()
            .within_solves(self.solve_budget - self.stats.solves);
        if self.backup.is_none() || problem.terminal {
            return (solver.run(z0, self.deadline), None);
        }
        let found: RefCell<Option<(Vec<QuadBezier>, Backup)>> = RefCell::new(None);
        let backed = |curves: &[QuadBezier]| {
            let backup = self.backup_after(problem, curves);
            let ok = backup.is_some();
            *found.borrow_mut() = backup.map(|b| (curves.to_vec(), b));
            ok
        };
        let outcome = solver.settling_only_when(&backed).run(z0, self.deadline);
        let backup = match found.into_inner() {
            Some((curves, backup)) if curves == outcome.curves => Some(backup),
            _ if outcome.verdict.is_feasible() => self.backup_after(problem, &outcome.curves),
            _ => None,
        };
        (outcome, backup)
    }

    /// The verified backup of a receding chain that passed the exact check,
    /// branching off as late as one verifies: after its last segment, else
    /// after an earlier one. Only the first segment is flown before the
    /// next window, so a backup after any of them keeps the aircraft safe;
    /// a later branch leaves more of the plan to fall back on. The plan up
    /// to the branch is part of what the aircraft commits to, so it must lie
    /// inside the sensed space as the backup does: with a field of view
    /// shorter than the window's reach, a plan can run past what was seen.
    /// `None` for arrivals, without backups, or when none verifies.
    fn backup_after(&self, problem: &WindowProblem, curves: &[QuadBezier]) -> Option<Backup> {
        let spec = self.backup.as_ref().filter(|_| !problem.terminal)?;
        let dt = problem.limits.segment_time;
        let sensed = curves
            .iter()
            .take_while(|c| spec.check.sensed.contains(c, 4))
            .count();
        (1..=sensed).rev().find_map(|k| {
            let end_time = problem.start_time + k as f64 * dt;
            find_backup(
                &curves[k - 1],
                end_time,
                &spec.patterns,
                &spec.check,
                problem.guide,
            )
            .map(|b| Backup { follows: k, ..b })
        })
    }
}
