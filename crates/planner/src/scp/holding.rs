//! The soft holding-circle ("loiter") preference: windows that end with
//! room to hold. The circle of the holding radius on one side of the end
//! heading should not cut into a static obstacle; the intrusion is priced
//! by `ScpSettings::loiter_weight`, never required.

use super::chain::dot;
use super::kind::{ConstraintKind, Context, Iterate, Tally, Trial};
use super::subproblem::Subproblem;
use crate::bezier::{QuadBezier, Vec2};
use crate::obstacles::Obstacle;

/// The preference at an iterate; none when the window asks for none.
pub(super) struct Holding(Option<LoiterModel>);

/// The holding circle at the window's end, linearised: its centre
/// c = P2 + side·R·J·v̂ (v = P2 − P1 of the last segment, J the quarter turn)
/// as c̄ + G (z − z̄), and the static obstacles it may come near.
struct LoiterModel {
    side: f64,
    radius: f64,
    centre: Vec2,
    /// ∂c/∂z: rows for c_x and c_y.
    gradient: [Vec<f64>; 2],
    /// (obstacle centre, obstacle radius, unit normal from it to c̄).
    near: Vec<(Vec2, f64, Vec2)>,
}

impl LoiterModel {
    fn centre_at(&self, dz: &[f64]) -> Vec2 {
        self.centre + Vec2::new(dot(&self.gradient[0], dz), dot(&self.gradient[1], dz))
    }

    /// The model's intrusion: the largest half-plane violation at `dz`.
    fn model_violation(&self, dz: &[f64]) -> f64 {
        let c = self.centre_at(dz);
        self.near
            .iter()
            .map(|(o, r, n)| (self.radius + r - n.dot(&(c - o))).max(0.0))
            .fold(0.0, f64::max)
    }
}

/// The holding circle's centre on `side` of the chain's end heading.
fn loiter_centre(last: &QuadBezier, side: f64, radius: f64) -> Option<Vec2> {
    let v = last.p[2] - last.p[1];
    let n = v.norm();
    (n > 1e-9).then(|| last.p[2] + Vec2::new(-v.y, v.x) * (side * radius / n))
}

/// How far the holding circle at `centre` cuts into the static obstacles.
fn loiter_intrusion(obstacles: &[Obstacle], centre: Vec2, radius: f64) -> f64 {
    obstacles
        .iter()
        .filter(|o| o.is_static())
        .map(|o| (o.radius + radius - (o.center - centre).norm()).max(0.0))
        .fold(0.0, f64::max)
}

/// ∂c/∂z of the centre on `side` of the last scored segment `seg`.
fn centre_gradient(cx: &Context, last: &QuadBezier, seg: usize, side: f64, radius: f64) -> [Vec<f64>; 2] {
    let v = last.p[2] - last.p[1];
    let n = v.norm();
    let u = v / n;
    // d(J v̂)/dv = J (I − v̂ v̂ᵀ) / |v|, J = [[0, −1], [1, 0]].
    let m = nalgebra::Matrix2::new(0.0, -1.0, 1.0, 0.0)
        * (nalgebra::Matrix2::identity() - u * u.transpose())
        * (side * radius / n);
    let a2 = nalgebra::Matrix2::identity() + m;
    let a1 = -m;
    let (p1, p2) = (&cx.chain.points[seg][1], &cx.chain.points[seg][2]);
    let nz = 2 * cx.chain.nv;
    let mut gradient = [vec![0.0; nz], vec![0.0; nz]];
    for k in 0..cx.chain.nv {
        let block = a2 * p2.alpha[k] + a1 * p1.alpha[k];
        for (row, g) in gradient.iter_mut().enumerate() {
            g[2 * k] = block[(row, 0)];
            g[2 * k + 1] = block[(row, 1)];
        }
    }
    gradient
}

impl LoiterModel {
    fn at(cx: &Context, curves: &[QuadBezier], trust: f64) -> Option<LoiterModel> {
        let p = cx.problem;
        let radius = p.loiter_radius.filter(|_| p.settings.loiter_weight > 0.0)?;
        let last = p.scored(curves).last()?;
        // The side with less intrusion now is the one to keep clear.
        let (side, centre) = [1.0, -1.0]
            .into_iter()
            .filter_map(|side| loiter_centre(last, side, radius).map(|c| (side, c)))
            .min_by(|a, b| {
                loiter_intrusion(p.obstacles, a.1, radius).total_cmp(&loiter_intrusion(
                    p.obstacles,
                    b.1,
                    radius,
                ))
            })?;
        let seg = p.scored(curves).len() - 1;
        let gradient = centre_gradient(cx, last, seg, side, radius);
        let n = (last.p[2] - last.p[1]).norm();
        // Each free point moves at most √2·Δ, the leg v by twice that.
        let reach = std::f64::consts::SQRT_2 * trust * (1.0 + 2.0 * radius / n) + 1.0;
        let near = p
            .obstacles
            .iter()
            .filter(|o| o.is_static())
            .filter_map(|o| {
                let d = centre - o.center;
                let dist = d.norm();
                (dist - o.radius - radius <= reach && dist > 1e-9)
                    .then(|| (o.center, o.radius, d / dist))
            })
            .collect();
        Some(LoiterModel {
            side,
            radius,
            centre,
            gradient,
            near,
        })
    }
}

impl ConstraintKind for Holding {
    fn linearize(cx: &Context, at: &Iterate, trust: f64) -> Self {
        Holding(LoiterModel::at(cx, &at.curves, trust))
    }

    fn is_soft(&self) -> bool {
        true
    }

    /// The holding circle's centre clear of nearby static obstacles, soft:
    /// one slack for the deepest intrusion, priced by the loiter weight.
    fn window_rows(&self, cx: &Context, at: &Iterate, sub: &mut Subproblem) {
        let Some(l) = self.0.as_ref().filter(|l| !l.near.is_empty()) else {
            return;
        };
        let sl = sub.priced_slack(cx.problem.settings.loiter_weight);
        let base = l.centre - Vec2::new(dot(&l.gradient[0], &at.z), dot(&l.gradient[1], &at.z));
        for (o, r, n) in &l.near {
            // n·(base + G z − o) ≥ R + r − s
            let mut c: Vec<(usize, f64)> = (0..sub.nz)
                .map(|j| (j, -(n.x * l.gradient[0][j] + n.y * l.gradient[1][j])))
                .collect();
            c.push((sl, -1.0));
            sub.rows.leq(c, n.dot(&(base - o)) - l.radius - r);
        }
    }

    fn window_model_violation(&self, cx: &Context, trial: &Trial, tally: &mut Tally) {
        if let Some(l) = &self.0 {
            tally.soft += l.model_violation(&trial.dz) * cx.problem.settings.loiter_weight;
        }
    }

    fn window_violation(&self, cx: &Context, _at: &Iterate, curves: &[QuadBezier], tally: &mut Tally) {
        let Some(l) = &self.0 else { return };
        let p = cx.problem;
        tally.soft += p
            .scored(curves)
            .last()
            .and_then(|last| loiter_centre(last, l.side, l.radius))
            .map_or(0.0, |c| loiter_intrusion(p.obstacles, c, l.radius))
            * p.settings.loiter_weight;
    }
}
