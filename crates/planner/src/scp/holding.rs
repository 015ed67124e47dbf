//! The soft holding-circle ("loiter") preference: windows that end with
//! room to hold. The circle of the holding radius on one side of the end
//! heading should not cut into a static obstacle, and, when the window must
//! carry a backup, should lie inside the sensed disk; the intrusion is
//! priced by `ScpSettings::loiter_weight`, never required. It steers the
//! SCP toward plans whose backup (`crate::backup`) will verify; whether one
//! does is decided by that exact check, not here.

use super::chain::dot;
use super::kind::{ConstraintKind, Context, Iterate, Tally, Trial};
use super::subproblem::Subproblem;
use crate::backup::Sensed;
use crate::bezier::{QuadBezier, Vec2};
use crate::obstacles::Obstacle;

/// The preference at an iterate; none when the window asks for none.
pub(super) struct Holding(Option<LoiterModel>);

/// The holding circle at the window's end, linearised: its centre
/// c = P2 + R(v̂) o, with o the circle's offset in the frame of the end
/// heading (forward v̂, left J v̂; v = P2 − P1 of the last segment, J the
/// quarter turn), as c̄ + G (z − z̄), and the static obstacles it may come
/// near.
struct LoiterModel {
    /// The circle's offset from the end, in the end heading's frame.
    offset: Vec2,
    radius: f64,
    centre: Vec2,
    /// ∂c/∂z: rows for c_x and c_y.
    gradient: [Vec<f64>; 2],
    /// (obstacle centre, obstacle radius, unit normal from it to c̄).
    near: Vec<(Vec2, f64, Vec2)>,
    /// The circle must stay inside this disk: (its centre, the farthest the
    /// holding centre may be from it, the unit normal from it to c̄).
    within: Option<(Vec2, f64, Vec2)>,
}

impl LoiterModel {
    fn centre_at(&self, dz: &[f64]) -> Vec2 {
        self.centre + Vec2::new(dot(&self.gradient[0], dz), dot(&self.gradient[1], dz))
    }

    /// The model's intrusion: the largest half-plane violation at `dz`.
    fn model_violation(&self, dz: &[f64]) -> f64 {
        let c = self.centre_at(dz);
        let outside = self
            .within
            .map_or(0.0, |(s, reach, n)| (n.dot(&(c - s)) - reach).max(0.0));
        self.near
            .iter()
            .map(|(o, r, n)| (self.radius + r - n.dot(&(c - o))).max(0.0))
            .fold(outside, f64::max)
    }
}

/// The holding circle's centre at `offset` from the chain's end, in the
/// frame of its end heading.
fn loiter_centre(last: &QuadBezier, offset: Vec2) -> Option<Vec2> {
    let v = last.p[2] - last.p[1];
    let n = v.norm();
    (n > 1e-9).then(|| {
        let u = v / n;
        last.p[2] + u * offset.x + Vec2::new(-u.y, u.x) * offset.y
    })
}

/// How far the holding circle at `centre` cuts into the static obstacles,
/// or pokes out of the sensed disk.
fn loiter_intrusion(
    obstacles: &[Obstacle],
    within: Option<&Sensed>,
    centre: Vec2,
    radius: f64,
) -> f64 {
    let outside = within.map_or(0.0, |s| {
        ((centre - s.centre).norm() + radius - s.radius).max(0.0)
    });
    obstacles
        .iter()
        .filter(|o| o.is_static())
        .map(|o| (o.radius + radius - (o.center - centre).norm()).max(0.0))
        .fold(outside, f64::max)
}

/// ∂c/∂z of the centre at `offset` after segment `seg`: with û = v/|v|,
/// ∂(R(û) o)/∂v = (o_f I + o_s J)(I − û ûᵀ) / |v|, J = [[0, −1], [1, 0]].
fn centre_gradient(cx: &Context, last: &QuadBezier, seg: usize, offset: Vec2) -> [Vec<f64>; 2] {
    let v = last.p[2] - last.p[1];
    let n = v.norm();
    let u = v / n;
    let j = nalgebra::Matrix2::new(0.0, -1.0, 1.0, 0.0);
    let m = (nalgebra::Matrix2::identity() * offset.x + j * offset.y)
        * (nalgebra::Matrix2::identity() - u * u.transpose())
        / n;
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

/// The circles the window may steer for at the end of `last`, on either
/// side: (offset, radius). With a backup to carry, those of the backup's
/// own patterns; else the loiter circle tangent to the end heading.
fn candidate_circles(p: &super::WindowProblem, last: &QuadBezier) -> Vec<(Vec2, f64)> {
    match &p.backup {
        Some(steer) => [1.0, -1.0]
            .into_iter()
            .filter_map(|side| steer.patterns.loop_offset(last.legs().1, side))
            .collect(),
        None => p
            .loiter_radius
            .map(|r| vec![(Vec2::new(0.0, r), r), (Vec2::new(0.0, -r), r)])
            .unwrap_or_default(),
    }
}

impl LoiterModel {
    fn at(cx: &Context, curves: &[QuadBezier], trust: f64) -> Option<LoiterModel> {
        let p = cx.problem;
        if p.settings.loiter_weight <= 0.0 {
            return None;
        }
        let within = p.backup.as_ref().map(|b| b.sensed);
        // A backup follows the whole chain; room to hold, the scored part.
        let chain = if within.is_some() { curves } else { p.scored(curves) };
        let last = chain.last()?;
        let seg = chain.len() - 1;
        // The side with less intrusion now is the one to keep clear.
        let (offset, radius, centre) = candidate_circles(p, last)
            .into_iter()
            .filter_map(|(o, r)| loiter_centre(last, o).map(|c| (o, r, c)))
            .min_by(|a, b| {
                loiter_intrusion(p.obstacles, within.as_ref(), a.2, a.1)
                    .total_cmp(&loiter_intrusion(p.obstacles, within.as_ref(), b.2, b.1))
            })?;
        let gradient = centre_gradient(cx, last, seg, offset);
        let n = (last.p[2] - last.p[1]).norm();
        // Each free point moves at most √2·Δ, the leg v by twice that.
        let reach = std::f64::consts::SQRT_2 * trust * (1.0 + 2.0 * offset.norm() / n) + 1.0;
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
        let within = within.map(|s| {
            let d = centre - s.centre;
            let n = if d.norm() > 1e-9 { d / d.norm() } else { Vec2::x() };
            (s.centre, s.radius - radius, n)
        });
        Some(LoiterModel {
            offset,
            radius,
            centre,
            gradient,
            near,
            within,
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
        let Some(l) = self
            .0
            .as_ref()
            .filter(|l| !l.near.is_empty() || l.within.is_some())
        else {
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
        if let Some((s, reach, n)) = l.within {
            // n·(base + G z − s) ≤ reach + s_l: the supporting half-plane of
            // the disk the centre must stay in, at the iterate.
            let mut c: Vec<(usize, f64)> = (0..sub.nz)
                .map(|j| (j, n.x * l.gradient[0][j] + n.y * l.gradient[1][j]))
                .collect();
            c.push((sl, -1.0));
            sub.rows.leq(c, reach - n.dot(&(base - s)));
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
        let within = p.backup.as_ref().map(|b| b.sensed);
        let chain = if within.is_some() { curves } else { p.scored(curves) };
        tally.soft += chain
            .last()
            .and_then(|last| loiter_centre(last, l.offset))
            .map_or(0.0, |c| loiter_intrusion(p.obstacles, within.as_ref(), c, l.radius))
            * p.settings.loiter_weight;
    }
}
