//! The convex subproblem: its variables, its rows in the order Clarabel
//! receives them, and the call to Clarabel.

use super::kind::{Context, Iterate};
use super::rows::Rows;
use super::{Linearization, Solver};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use std::time::Instant;

/// A subproblem being assembled. Variable layout: z | s (speed epigraphs of
/// the length model) | ℓ_f (cost-to-go, unless the window is terminal) |
/// slacks, numbered in the order they are taken.
pub(super) struct Subproblem {
    pub(super) rows: Rows,
    /// Linear objective terms, summed per variable in this order.
    q: Vec<(usize, f64)>,
    /// Upper-triangle quadratic objective terms.
    pm: Vec<(usize, usize, f64)>,
    next_var: usize,
    /// The slacks the exact penalty prices.
    slacks: Vec<usize>,
    /// Number of z entries.
    pub(super) nz: usize,
    nodes: usize,
    /// The cost-to-go variable ℓ_f.
    pub(super) to_go: Option<usize>,
}

impl Subproblem {
    fn new(cx: &Context, segments: usize) -> Self {
        let nz = 2 * cx.chain.nv;
        let nodes = cx.rule.nodes.len();
        let s_end = nz + segments * nodes;
        let to_go = (!cx.problem.terminal).then_some(s_end);
        Subproblem {
            rows: Rows::default(),
            q: Vec::new(),
            pm: Vec::new(),
            next_var: s_end + to_go.is_some() as usize,
            slacks: Vec::new(),
            nz,
            nodes,
            to_go,
        }
    }

    /// The epigraph variable s_ik ≥ |B'_i(t_k)| of segment i at node k.
    pub(super) fn speed_var(&self, i: usize, k: usize) -> usize {
        self.nz + i * self.nodes + k
    }

    /// A new slack that the exact penalty prices.
    pub(super) fn slack(&mut self) -> usize {
        self.next_var += 1;
        self.slacks.push(self.next_var - 1);
        self.next_var - 1
    }

    /// A penalised slack only for a row the iterate violates.
    pub(super) fn slack_if(&mut self, violated: bool) -> Option<usize> {
        violated.then(|| self.slack())
    }

    /// A new nonnegative slack priced at `price` in the objective, not by
    /// the penalty (a soft preference's).
    pub(super) fn priced_slack(&mut self, price: f64) -> usize {
        self.next_var += 1;
        let sl = self.next_var - 1;
        self.rows.leq([(sl, -1.0)], 0.0);
        self.q.push((sl, price));
        sl
    }

    /// Adds `v`·x_j to the objective.
    pub(super) fn linear_cost(&mut self, j: usize, v: f64) {
        self.q.push((j, v));
    }

    /// Adds the upper-triangle entry (j, m ≥ j) of the quadratic term.
    pub(super) fn quadratic_cost(&mut self, j: usize, m: usize, v: f64) {
        self.pm.push((j, m, v));
    }

    /// The slacks' nonnegativity rows and the penalty `mu` on each.
    fn price_slacks(&mut self, mu: f64) {
        for &sl in &self.slacks {
            self.rows.leq([(sl, -1.0)], 0.0);
            self.q.push((sl, mu));
        }
    }
}

/// The subproblem at `lin` inside the trust region `trust`: trust-region
/// rows; per segment each kind's rows; each hard kind's window rows; the
/// cost-to-go; the soft preferences' rows; the slacks; the objective.
fn assemble(cx: &Context, lin: &Linearization, trust: f64) -> Subproblem {
    let at = &lin.at;
    let mut sub = Subproblem::new(cx, at.curves.len());
    trust_region_rows(cx, at, trust, &mut sub);
    for i in 0..at.curves.len() {
        for kind in &lin.kinds {
            kind.segment_rows(cx, at, i, &mut sub);
        }
    }
    for kind in lin.kinds.iter().filter(|k| !k.is_soft()) {
        kind.window_rows(cx, at, &mut sub);
    }
    lin.objective.cost_to_go_rows(cx, at, &mut sub);
    for kind in lin.kinds.iter().filter(|k| k.is_soft()) {
        kind.window_rows(cx, at, &mut sub);
    }
    sub.price_slacks(cx.problem.settings.penalty);
    lin.objective.add_terms(cx, at, &mut sub);
    sub
}

/// Trust region on every control point that moves (∞-norm), so that each
/// hull vertex, a convex combination of them, moves at most √2·Δ and
/// screening by distance is exact.
fn trust_region_rows(cx: &Context, at: &Iterate, trust: f64, sub: &mut Subproblem) {
    for (i, c) in at.curves.iter().enumerate() {
        for l in 1..3 {
            let pt = &cx.chain.points[i][l];
            if pt.alpha.iter().all(|a| *a == 0.0) {
                continue;
            }
            for (axis, now) in [(0usize, c.p[l].x), (1, c.p[l].y)] {
                let coeffs: Vec<(usize, f64)> = pt
                    .alpha
                    .iter()
                    .enumerate()
                    .map(|(k, a)| (2 * k + axis, *a))
                    .collect();
                let off = if axis == 0 { pt.offset.x } else { pt.offset.y };
                sub.rows.leq(coeffs.iter().copied(), now - off + trust);
                sub.rows
                    .leq(coeffs.iter().map(|(j, a)| (*j, -a)), -(now - off) + trust);
            }
        }
    }
}

/// Clarabel's settings; `time_limit` (s) stops one solve at the caller's
/// deadline, since a single subproblem over thousands of obstacles can take
/// longer than a whole budget.
fn settings(time_limit: f64) -> Option<DefaultSettings<f64>> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .time_limit(time_limit)
        .max_iter(60)
        .presolve_enable(false)
        // The exact check, not the subproblem, certifies the plan, and the
        // SCP only needs steps good to well under the planning margins.
        .tol_gap_abs(1e-6)
        .tol_gap_rel(1e-6)
        .tol_feas(1e-7)
        // The data is already in metres and unit weights, and the KKT
        // systems are tiny: equilibration and iterative refinement cost a
        // large share of each solve and changed neither the IPM iteration
        // count nor any arrival in measurement.
        .equilibrate_enable(false)
        .iterative_refinement_enable(false)
        .build()
        .ok()
}

/// The Clarabel solver of a run's last subproblem, kept for the next one.
/// Consecutive SCP iterations of one start often give subproblems with the
/// same rows and nonzeros and only new values; writing those values into
/// the kept solver (Clarabel's data updates) skips its setup: the AMD
/// ordering, the symbolic factorisation and the KKT assembly. The interior
/// point method then starts from its default point as a new solver would,
/// so the answer does not depend on which path built the solver.
pub(super) struct KeptSolver {
    solver: DefaultSolver<f64>,
    cones: Vec<SupportedConeT<f64>>,
}

impl KeptSolver {
    /// The kept solver with `sub`'s data written in, when `sub` has its
    /// cones and the same sparsity pattern (Clarabel checks the pattern).
    fn reuse(
        kept: Option<KeptSolver>,
        data: &SubproblemData,
        settings: DefaultSettings<f64>,
    ) -> Option<KeptSolver> {
        let mut kept = kept.filter(|k| k.cones == data.cones)?;
        let s = &mut kept.solver;
        s.update_data(&data.p, &data.q, &data.a, &data.b).ok()?;
        s.update_settings(settings).ok()?;
        Some(kept)
    }

    /// A new solver for `data`; `None` when Clarabel refuses to set it up.
    fn new(data: SubproblemData, settings: DefaultSettings<f64>) -> Option<KeptSolver> {
        let solver = DefaultSolver::new(&data.p, &data.q, &data.a, &data.b, &data.cones, settings);
        Some(KeptSolver {
            solver: solver.ok()?,
            cones: data.cones,
        })
    }
}

/// A subproblem in Clarabel's arrays: min ½xᵀPx + qᵀx, Ax + s = b, s ∈ K.
struct SubproblemData {
    p: CscMatrix<f64>,
    q: Vec<f64>,
    a: CscMatrix<f64>,
    b: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
}

impl SubproblemData {
    fn of(sub: Subproblem) -> SubproblemData {
        let nx = sub.next_var;
        let mut q = vec![0.0; nx];
        for &(j, v) in &sub.q {
            q[j] += v;
        }
        let pi = sub.pm.iter().map(|t| t.0).collect();
        let pj = sub.pm.iter().map(|t| t.1).collect();
        let pv = sub.pm.iter().map(|t| t.2).collect();
        let rows = sub.rows;
        SubproblemData {
            p: CscMatrix::new_from_triplets(nx, nx, pi, pj, pv),
            q,
            a: CscMatrix::new_from_triplets(rows.n, nx, rows.i, rows.j, rows.v),
            b: rows.b,
            cones: rows.cones,
        }
    }
}

impl Solver<'_, '_> {
    /// Assembles and solves the convex subproblem; returns the new z.
    pub(super) fn solve_subproblem(&mut self, lin: &Linearization, trust: f64) -> Option<Vec<f64>> {
        let sub = assemble(&self.cx, lin, trust);
        let nz = sub.nz;
        self.stats.max_rows = self.stats.max_rows.max(sub.rows.n);
        let data = SubproblemData::of(sub);
        let left = self.deadline.map_or(f64::INFINITY, |d| {
            d.saturating_duration_since(Instant::now()).as_secs_f64()
        });
        let settings = settings(left)?;
        self.stats.solves += 1;
        let kept = match KeptSolver::reuse(self.kept.take(), &data, settings.clone()) {
            Some(kept) => {
                self.stats.reused_solvers += 1;
                Some(kept)
            }
            None => KeptSolver::new(data, settings),
        };
        let Some(mut kept) = kept else {
            self.stats.solver_failures += 1;
            return None;
        };
        let solver = &mut kept.solver;
        solver.solve();
        self.stats.solver_ms += solver.solution.solve_time * 1e3;
        self.stats.ipm_iterations += solver.solution.iterations as usize;
        let z = match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                Some(solver.solution.x[..nz].to_vec())
            }
            _ => {
                self.stats.solver_failures += 1;
                None
            }
        };
        self.kept = Some(kept);
        z
    }
}
