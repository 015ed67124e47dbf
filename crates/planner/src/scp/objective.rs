//! The objective: the length, time or energy model over the planned
//! segments and the cost-to-go beyond the window's end, scaled to merit
//! units. It is the SCP loop's own, not a constraint kind.

use super::chain::{derivative_weights, dot_coeffs, point_rows};
use super::kind::{Context, Iterate};
use super::subproblem::Subproblem;
use super::WindowProblem;
use crate::bezier::{QuadBezier, Vec2};
use crate::guidance::ToGo;
use crate::objectives::{energy_density_derivatives, Objective};

/// The energy model at one quadrature node: (ū, s̄, h(s̄), h'(s̄), H ≥ 0).
type EnergyNode = (Vec2, f64, f64, f64, f64);

impl WindowProblem<'_> {
    /// The objective's unit in the merit: one segment's worth.
    pub(super) fn objective_scale(&self) -> f64 {
        match self.cost.objective {
            Objective::Length => self.limits.max_length,
            Objective::Time => self.limits.segment_time,
            Objective::Energy => self.limits.max_length * self.cost.optimal_energy_per_metre,
        }
    }

    /// Weight of the tie-breaking length term of the time objective, whose
    /// planned part m·Δt is constant.
    pub(super) fn time_length_weight(&self) -> f64 {
        1e-3 / self.limits.max_speed()
    }

    /// The exact objective as the true merit prices it, with the time
    /// objective's tie-breaking length term.
    pub(super) fn exact_merit_objective(&self, curves: &[QuadBezier]) -> f64 {
        let mut f = self.exact_objective(curves);
        if self.cost.objective == Objective::Time {
            f += self.time_length_weight()
                * self
                    .scored(curves)
                    .iter()
                    .map(|c| c.arc_length())
                    .sum::<f64>();
        }
        f
    }
}

/// The objective's model at an iterate.
pub(super) struct ObjectiveModel {
    /// Energy model per segment and node: (ū, s̄, h, h', H); empty unless
    /// the objective is energy.
    energy: Vec<Vec<EnergyNode>>,
    /// The cost-to-go model: distance to the waypoint seen from the current
    /// end point, plus the guide's rest from there.
    to_go: ToGo,
}

impl ObjectiveModel {
    pub(super) fn at(cx: &Context, curves: &[QuadBezier]) -> Self {
        let p = cx.problem;
        let energy = if p.cost.objective == Objective::Energy {
            curves.iter().map(|c| energy_nodes(cx, c)).collect()
        } else {
            Vec::new()
        };
        ObjectiveModel {
            energy,
            to_go: p.to_go(p.scored_end(curves)),
        }
    }

    /// The model's objective at a trial point (objective units, unscaled).
    pub(super) fn model_value(&self, cx: &Context, at: &Iterate, curves: &[QuadBezier]) -> f64 {
        let p = cx.problem;
        let mut f = 0.0;
        let end = p.scored_end(curves);
        let to_go = if p.terminal {
            0.0
        } else {
            self.to_go.distance_from(end)
        };
        let scored_len = p
            .scored(curves)
            .iter()
            .enumerate()
            .map(|(i, c)| cx.model_length(c, at.length_correction[i]))
            .sum::<f64>();
        match p.cost.objective {
            Objective::Length => f += scored_len + to_go,
            Objective::Time => {
                f += to_go / p.limits.max_speed() + p.time_length_weight() * scored_len
            }
            Objective::Energy => {
                self.add_model_energy(cx, curves, &mut f);
                f += to_go * p.cost.optimal_energy_per_metre;
            }
        }
        f
    }

    fn add_model_energy(&self, cx: &Context, curves: &[QuadBezier], f: &mut f64) {
        for (i, c) in cx.problem.scored(curves).iter().enumerate() {
            for ((&t, &w), &(u, s, h, h1, h2)) in cx
                .rule
                .nodes
                .iter()
                .zip(&cx.rule.weights)
                .zip(&self.energy[i])
            {
                let d = u.dot(&c.derivative(t)) - s;
                *f += w * (h + h1 * d + 0.5 * h2 * d * d);
            }
        }
    }

    /// ℓ_f ≥ |w − P2_m|, w the cost-to-go waypoint (the goal itself
    /// without a guide); the guide's rest beyond w is a constant here.
    pub(super) fn cost_to_go_rows(&self, cx: &Context, at: &Iterate, sub: &mut Subproblem) {
        let Some(lfv) = sub.to_go else { return };
        let nscored = cx.problem.scored(&at.curves).len();
        let end = &cx.chain.points[nscored - 1][2];
        let [(rx, bx), (ry, by)] = point_rows(end, -1.0);
        let w = self.to_go.waypoint;
        sub.rows.soc(vec![
            (vec![(lfv, -1.0)], 0.0),
            (rx, w.x + bx),
            (ry, w.y + by),
        ]);
    }

    /// The objective's terms: the length model over the speed epigraphs,
    /// the cost-to-go, and the energy model's quadratics.
    pub(super) fn add_terms(&self, cx: &Context, at: &Iterate, sub: &mut Subproblem) {
        let p = cx.problem;
        let scale = p.objective_scale();
        let nscored = p.scored(&at.curves).len();
        let length_weight = match p.cost.objective {
            Objective::Length => 1.0,
            Objective::Time => p.time_length_weight(),
            Objective::Energy => 0.0,
        };
        let to_go_weight = match p.cost.objective {
            Objective::Length => 1.0,
            Objective::Time => 1.0 / p.limits.max_speed(),
            Objective::Energy => p.cost.optimal_energy_per_metre,
        };
        if length_weight > 0.0 {
            for i in 0..nscored {
                for k in 0..cx.rule.nodes.len() {
                    let v = length_weight * cx.rule.weights[k] / scale;
                    sub.linear_cost(sub.speed_var(i, k), v);
                }
            }
        }
        if let Some(lfv) = sub.to_go {
            sub.linear_cost(lfv, to_go_weight / scale);
        }
        if p.cost.objective == Objective::Energy {
            self.add_energy_terms(cx, nscored, scale, sub);
        }
    }

    fn add_energy_terms(&self, cx: &Context, nscored: usize, scale: f64, sub: &mut Subproblem) {
        for i in 0..nscored {
            for (k, &t) in cx.rule.nodes.iter().enumerate() {
                let (u, s, _h, h1, h2) = self.energy[i][k];
                let w = cx.rule.weights[k] / scale;
                let d = cx.chain.combo(i, derivative_weights(t));
                // δ = u·B'(z) − s̄ = a·z + β
                let a: Vec<(usize, f64)> = dot_coeffs(&d, &u).filter(|(_, v)| *v != 0.0).collect();
                let beta = u.dot(&d.offset) - s;
                for &(j, aj) in &a {
                    sub.linear_cost(j, w * (h1 + h2 * beta) * aj);
                    for &(m, am) in &a {
                        if m >= j {
                            sub.quadratic_cost(j, m, w * h2 * aj * am);
                        }
                    }
                }
            }
        }
    }
}

/// The energy model of one segment at each quadrature node.
fn energy_nodes(cx: &Context, c: &QuadBezier) -> Vec<EnergyNode> {
    let p = cx.problem;
    let dt = p.limits.segment_time;
    cx.rule
        .nodes
        .iter()
        .map(|&t| {
            let d = c.derivative(t);
            let s = d.norm().max(1e-9);
            let (h, h1, h2) = energy_density_derivatives(&p.cost.aircraft, s, dt);
            // Convexify: keep curvature positive, at least a small
            // fraction of the secant scale so steps stay bounded.
            let hmin = 1e-3 * h / (s * s);
            (d / s, s, h, h1, h2.max(hmin))
        })
        .collect()
}
