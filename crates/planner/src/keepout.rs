//! Keep-out discs that follow a known track and may grow: another
//! aircraft's planned flight (a chain of quadratic Béziers, then its backup's
//! closed lap, flown again and again), or a mover at constant velocity whose
//! position is only a prediction.
//!
//! **Why a flight is handled exactly.** Over a time interval on which both
//! the aircraft and the track are single quadratic Béziers in the same
//! parameter s = (t − t0)/Δt, the separation is
//! B(s) − Q(s) = Σ_k b_k(s) P_k − Σ_k b_k(s) Q_k = Σ_k b_k(s) (P_k − Q_k):
//! the Bernstein basis is the same for both, so the difference is again a
//! quadratic Bézier, with control points P_k − Q_k. Everything used for a
//! static circle then holds in the track's frame: the curve lies in the
//! hull of its control points (and each de Casteljau sub-curve in its own),
//! and its exact closest approach to the origin is the root of a cubic. For
//! a constant-velocity centre the same holds with Q_k = c(t0 + kΔt/2)
//! (`Obstacle::relative_curve`). The intervals are aligned to both chains'
//! joints: a flight must share the window's segment grid (same Δt, joints
//! at the same times), which `Keepout::validate_grid` enforces, so each of
//! the window's segments meets exactly one segment of the track.
//!
//! **Why a growing radius is handled exactly.** The keep-out radius is
//! r(t) = r + g·max(0, t − t_ref) with g ≥ 0, non-decreasing in t. On a
//! sub-interval [t_a, t_b] it is at most r(t_b), so a sub-curve kept at least
//! r(t_b) from the centre is clear for the whole sub-interval. The SCP keeps
//! each sub-curve's hull outside r(t_b), and the exact check certifies
//! |B − Q| ≥ r(t_b) on each of `GROWTH_PIECES` pieces: never less than the
//! true r(t), so a plan that passes is clear at every instant.
//!
//! **Why a flight's lap is checked for all time.** Two flights that both
//! end in closed laps of L_a and L_b segments of the same Δt are, once both
//! are in their laps, periodic with period lcm(L_a, L_b)·Δt in their
//! relative position. A check from the start until both laps have begun
//! plus one common period is therefore a check for every later instant.

use crate::bezier::{QuadBezier, Vec2};
use crate::error::{invalid, require_finite, require_finite_point};
use crate::obstacles::ObstacleId;
use crate::PlanError;
use std::sync::Arc;

/// Pieces per segment on which the exact check bounds a growing radius by
/// its value at the piece's end: more pieces, less conservative.
const GROWTH_PIECES: usize = 16;

/// A chain of segments flown one after another: segment k over
/// [start_time + kΔt, start_time + (k+1)Δt]. Its last `lap_len` segments are
/// a closed lap, flown again and again after the chain; with `lap_len` 0 the
/// flight ends with its last segment (the aircraft has arrived and left the
/// airspace).
#[derive(Debug, Clone, PartialEq)]
pub struct Flight {
    /// Mission time at the first segment's P0, s.
    pub start_time: f64,
    /// Δt, s.
    pub segment_time: f64,
    /// The segments, in order.
    pub curves: Vec<QuadBezier>,
    /// Segments of `curves`, at its end, that form the closed lap; 0 for
    /// none.
    pub lap_len: usize,
}

impl Flight {
    /// The curve flown in slot k (over [start + kΔt, start + (k+1)Δt]);
    /// `None` once a flight without a lap has ended.
    pub fn curve(&self, k: usize) -> Option<QuadBezier> {
        let n = self.curves.len();
        if k < n {
            return Some(self.curves[k]);
        }
        (self.lap_len > 0).then(|| self.curves[n - self.lap_len + (k - n) % self.lap_len])
    }

    /// Mission time at which slot k begins, s.
    pub fn slot_time(&self, k: usize) -> f64 {
        self.start_time + k as f64 * self.segment_time
    }

    /// The slot that begins at `time`, if `time` is on the flight's grid and
    /// not before its start.
    pub fn slot_at(&self, time: f64) -> Option<usize> {
        let k = ((time - self.start_time) / self.segment_time).round();
        let on_grid =
            (self.slot_time(k.max(0.0) as usize) - time).abs() <= 1e-9 * (1.0 + time.abs());
        (k >= 0.0 && on_grid).then_some(k as usize)
    }

    /// The slot at which the lap has begun, for good.
    fn lap_from(&self) -> usize {
        self.curves.len() - self.lap_len
    }

    /// A disk holding every control point the flight will ever fly from
    /// slot `from` on (its laps repeat the same points), hence its path.
    fn bounding_disk(&self, from: usize) -> (Vec2, f64) {
        let from = from.min(self.lap_from().min(self.curves.len().saturating_sub(1)));
        // Walked twice rather than collected: every window asks this of
        // every other aircraft in a fleet.
        let points = || self.curves[from..].iter().flat_map(|c| c.p.iter());
        let count = 3 * self.curves[from..].len();
        if count == 0 {
            return (Vec2::zeros(), f64::NEG_INFINITY);
        }
        let centre = points().sum::<Vec2>() / count as f64;
        let reach = points().map(|p| (p - centre).norm()).fold(0.0, f64::max);
        (centre, reach)
    }
}

impl Flight {
    /// The least distance between this flight and `other` while both fly,
    /// and when: exact on each slot both fly (the difference curve's closest
    /// approach), over every later instant when both end in laps (their
    /// common period) or one ends. `None` when they never fly together or
    /// do not share a grid.
    pub fn closest_approach(&self, other: &Flight) -> Option<(f64, f64)> {
        let theirs = Keepout::aircraft(other.clone(), 1.0);
        let dt = self.segment_time;
        (0..theirs.slots_to_check(self).max(self.curves.len()))
            .filter_map(|k| {
                let ours = self.curve(k)?;
                let t0 = self.slot_time(k);
                let centre = theirs.centre_over(t0, dt)?;
                let rel = QuadBezier::new(
                    ours.p[0] - centre.p[0],
                    ours.p[1] - centre.p[1],
                    ours.p[2] - centre.p[2],
                );
                let (d, s) = rel.closest_to_origin();
                Some((d, t0 + s * dt))
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
    }
}

/// Where a keep-out disc's centre goes.
#[derive(Debug, Clone, PartialEq)]
pub enum Track {
    /// `center + velocity · t` in mission time t.
    Linear {
        /// Centre at mission time 0, m.
        center: Vec2,
        /// Constant velocity, m/s.
        velocity: Vec2,
    },
    /// Another aircraft's planned flight, its backup included.
    Flight(Arc<Flight>),
}

/// A disc the aircraft must stay out of: its centre follows `track`, its
/// radius is `radius + radius_growth · max(0, t − growth_from)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Keepout {
    /// Where the centre goes.
    pub track: Track,
    /// Radius at `growth_from` and before, m (for an aircraft, the
    /// separation to keep).
    pub radius: f64,
    /// How fast the radius grows, m/s (≥ 0): the uncertainty of a
    /// prediction.
    pub radius_growth: f64,
    /// Mission time from which the radius grows, s.
    pub growth_from: f64,
}

impl Keepout {
    /// Another aircraft's flight, to be kept `separation` metres from.
    pub fn aircraft(flight: Flight, separation: f64) -> Self {
        Keepout {
            track: Track::Flight(Arc::new(flight)),
            radius: separation,
            radius_growth: 0.0,
            growth_from: 0.0,
        }
    }

    /// The keep-out radius at mission time `t`, m.
    pub fn radius_at(&self, t: f64) -> f64 {
        self.radius + self.radius_growth * (t - self.growth_from).max(0.0)
    }

    /// The same disc grown by `margin` metres.
    pub fn inflated(&self, margin: f64) -> Self {
        Keepout {
            radius: self.radius + margin,
            ..self.clone()
        }
    }

    /// The centre's path over [t0, t0 + dt] as a quadratic Bézier in the
    /// fraction of dt flown; `None` where the track does not exist (before
    /// a flight starts, after one without a lap ends, or off its grid,
    /// which `validate_grid` rules out for the windows that plan against it).
    pub fn centre_over(&self, t0: f64, dt: f64) -> Option<QuadBezier> {
        match &self.track {
            Track::Linear { center, velocity } => {
                let c = |s: f64| center + velocity * (t0 + s * dt);
                Some(QuadBezier::new(c(0.0), c(0.5), c(1.0)))
            }
            Track::Flight(f) => f.curve(f.slot_at(t0)?),
        }
    }

    /// The centre at mission time `t`, if the track exists then.
    pub fn centre_at(&self, t: f64) -> Option<Vec2> {
        match &self.track {
            Track::Linear { center, velocity } => Some(center + velocity * t),
            Track::Flight(f) => {
                let k = ((t - f.start_time) / f.segment_time).floor();
                if k < 0.0 {
                    return None;
                }
                // A flight that ends is still at its last point at its end.
                let mut k = k as usize;
                if f.lap_len == 0 {
                    k = k.min(f.curves.len() - 1);
                }
                let s = (t - f.slot_time(k)) / f.segment_time;
                if s > 1.0 + 1e-12 {
                    return None;
                }
                f.curve(k).map(|c| c.point(s.clamp(0.0, 1.0)))
            }
        }
    }

    /// Least distance, over [t0, t0 + dt], from `segment` (flown over that
    /// interval) to the disc's boundary: exact without growth, and with it
    /// a lower bound (each piece against its largest radius). Negative
    /// inside; infinite where the track does not exist.
    pub fn clearance(&self, segment: &QuadBezier, t0: f64, dt: f64) -> f64 {
        let Some(centre) = self.centre_over(t0, dt) else {
            return f64::INFINITY;
        };
        let rel = QuadBezier::new(
            segment.p[0] - centre.p[0],
            segment.p[1] - centre.p[1],
            segment.p[2] - centre.p[2],
        );
        if self.radius_growth == 0.0 {
            return rel.closest_to_origin().0 - self.radius;
        }
        (0..GROWTH_PIECES)
            .map(|i| {
                let (a, b) = (
                    i as f64 / GROWTH_PIECES as f64,
                    (i + 1) as f64 / GROWTH_PIECES as f64,
                );
                rel.sub_curve(a, b).closest_to_origin().0 - self.radius_at(t0 + b * dt)
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether the disc comes within `range` of `position` at some moment
    /// of [from, to] (for a flight, of its whole future from `from`, since
    /// its laps go on): a conservative test, by the hull of the path.
    pub fn comes_within(&self, position: Vec2, from: f64, to: f64, range: f64) -> bool {
        match &self.track {
            Track::Linear { center, velocity } => {
                let rel = center + velocity * from - position;
                let vv = velocity.norm_squared();
                let s = if vv > 0.0 {
                    (-rel.dot(velocity) / vv).clamp(0.0, to - from)
                } else {
                    0.0
                };
                (rel + velocity * s).norm() - self.radius_at(to) <= range
            }
            Track::Flight(f) => {
                let k = ((from - f.start_time) / f.segment_time).floor().max(0.0) as usize;
                if f.lap_len == 0 && k >= f.curves.len() {
                    return false;
                }
                let (centre, reach) = f.bounding_disk(k);
                (centre - position).norm() - reach - self.radius_at(to) <= range
            }
        }
    }

    /// Refuses a disc that is not a disc: non-finite numbers, a radius not
    /// above 0, a radius that shrinks, or a flight without segments.
    pub(crate) fn validate(&self, id: ObstacleId) -> Result<(), PlanError> {
        let at = |leaf: &str| format!("{}.{leaf}", id.field());
        require_finite(|| at("radius"), self.radius)?;
        require_finite(|| at("radius_growth"), self.radius_growth)?;
        require_finite(|| at("growth_from"), self.growth_from)?;
        if self.radius <= 0.0 {
            return Err(invalid(
                at("radius"),
                format!("must be > 0, got {}", self.radius),
            ));
        }
        if self.radius_growth < 0.0 {
            return Err(invalid(
                at("radius_growth"),
                format!(
                    "must be ≥ 0 (a keep-out radius never shrinks), got {}",
                    self.radius_growth
                ),
            ));
        }
        match &self.track {
            Track::Linear { center, velocity } => {
                require_finite_point(|| at("center"), center)?;
                require_finite_point(|| at("velocity"), velocity)
            }
            Track::Flight(f) => validate_flight(id, f),
        }
    }

    /// Refuses a flight that does not share the grid of a window planned
    /// from `time` with segments of `dt`: without it, a segment of the
    /// window would meet two of the flight's, and the exact difference of
    /// `clearance` would not apply.
    pub(crate) fn validate_grid(
        &self,
        id: ObstacleId,
        time: f64,
        dt: f64,
    ) -> Result<(), PlanError> {
        let Track::Flight(f) = &self.track else {
            return Ok(());
        };
        let same_dt = (f.segment_time - dt).abs() <= 1e-9 * dt;
        let steps = (time - f.start_time) / dt;
        if !same_dt || (steps - steps.round()).abs() > 1e-6 {
            return Err(invalid(
                format!("{}.start_time", id.field()),
                format!(
                    "the flight (start {} s, segments of {} s) must share the window's segment grid (from {time} s, segments of {dt} s)",
                    f.start_time, f.segment_time
                ),
            ));
        }
        Ok(())
    }

    /// Whether `ours`, a flight from its first slot on, stays clear of the
    /// disc: for all time when both are flights ending in laps (or this one
    /// ends) and the radius does not grow (see the module comment), else
    /// over `ours`' segments as listed.
    pub fn clear_of_flight(&self, ours: &Flight) -> bool {
        let dt = ours.segment_time;
        let slots = self.slots_to_check(ours);
        if let Track::Flight(theirs) = &self.track {
            // Apart for good: every point either will ever fly is farther
            // from every point of the other than the largest radius checked.
            let (ca, ra) = ours.bounding_disk(0);
            let (cb, rb) = theirs.bounding_disk(theirs.slot_at(ours.start_time).unwrap_or(0));
            if (ca - cb).norm() - ra - rb > self.radius_at(ours.slot_time(slots)) {
                return true;
            }
        }
        (0..slots).all(|k| match ours.curve(k) {
            Some(c) => {
                let t0 = ours.slot_time(k);
                self.surely_clear(&c, t0, dt) || self.clearance(&c, t0, dt) >= 0.0
            }
            None => true,
        })
    }

    /// A cheap sufficient test of `clearance ≥ 0`: the relative curve lies
    /// in the disk around its control points' mean that holds them, and
    /// that disk is clear of the largest radius over the slot.
    fn surely_clear(&self, segment: &QuadBezier, t0: f64, dt: f64) -> bool {
        let Some(centre) = self.centre_over(t0, dt) else {
            return true;
        };
        let rel = [0, 1, 2].map(|k| segment.p[k] - centre.p[k]);
        let mean = (rel[0] + rel[1] + rel[2]) / 3.0;
        let reach = rel.iter().map(|p| (p - mean).norm()).fold(0.0, f64::max);
        mean.norm() - reach >= self.radius_at(t0 + dt)
    }

    /// How many of `ours`' slots settle every later instant.
    pub(crate) fn slots_to_check(&self, ours: &Flight) -> usize {
        let listed = ours.curves.len();
        let Track::Flight(theirs) = &self.track else {
            return listed;
        };
        if self.radius_growth > 0.0 || ours.lap_len == 0 {
            return listed;
        }
        let Some(offset) = theirs
            .slot_at(ours.start_time)
            .map(|s| s as i64)
            .or_else(|| {
                // Theirs starts later, on the same grid: a negative offset.
                ours.slot_at(theirs.start_time).map(|s| -(s as i64))
            })
        else {
            return listed;
        };
        // Slots of ours (from ours' start) at which each is in its lap for good.
        let ours_lap = ours.lap_from() as i64;
        let theirs_end = theirs.curves.len() as i64 - offset;
        if theirs.lap_len == 0 {
            return theirs_end.max(0) as usize;
        }
        let theirs_lap = theirs.lap_from() as i64 - offset;
        let period = lcm(ours.lap_len, theirs.lap_len) as i64;
        (ours_lap.max(theirs_lap).max(0) + period) as usize
    }
}

fn validate_flight(id: ObstacleId, f: &Flight) -> Result<(), PlanError> {
    let at = |leaf: &str| format!("{}.{leaf}", id.field());
    require_finite(|| at("start_time"), f.start_time)?;
    require_finite(|| at("segment_time"), f.segment_time)?;
    if f.segment_time <= 0.0 || f.curves.is_empty() || f.lap_len > f.curves.len() {
        return Err(invalid(
            id.field(),
            "a flight needs Δt > 0, at least one segment and a lap no longer than its segments",
        ));
    }
    for (i, c) in f.curves.iter().enumerate() {
        for p in &c.p {
            require_finite_point(|| at(&format!("segments[{i}].control_points")), p)?;
        }
    }
    Ok(())
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

fn lcm(a: usize, b: usize) -> usize {
    a / gcd(a, b) * b
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn curve(p: &[f64]) -> QuadBezier {
        QuadBezier::new(
            Vec2::new(p[0], p[1]),
            Vec2::new(p[2], p[3]),
            Vec2::new(p[4], p[5]),
        )
    }

    /// Least of |B(s) − Q(s)| − r(t0 + s dt) by nested sampling: the brute
    /// force the exact forms are held to.
    fn brute(seg: &QuadBezier, k: &Keepout, t0: f64, dt: f64) -> f64 {
        let f = |s: f64| {
            (seg.point(s) - k.centre_at(t0 + s * dt).unwrap()).norm() - k.radius_at(t0 + s * dt)
        };
        let n = 20_000;
        (0..=n)
            .map(|i| f(i as f64 / n as f64))
            .fold(f64::INFINITY, f64::min)
    }

    proptest! {
        /// Against another aircraft's segment over the same interval, the
        /// difference curve's exact clearance is the true least separation.
        #[test]
        fn a_flight_segment_is_handled_exactly(
            a in proptest::collection::vec(-30.0..30.0f64, 6),
            b in proptest::collection::vec(-30.0..30.0f64, 6),
            t0 in 0.0..20.0f64,
        ) {
            let flight = Flight { start_time: t0, segment_time: 1.0, curves: vec![curve(&b)], lap_len: 0 };
            let k = Keepout::aircraft(flight, 5.0);
            let exact = k.clearance(&curve(&a), t0, 1.0);
            let sampled = brute(&curve(&a), &k, t0, 1.0);
            prop_assert!(exact <= sampled + 1e-9);
            prop_assert!(sampled - exact < 1e-3);
        }

        /// With a growing radius the check never claims more clearance than
        /// there is, and is close to the truth.
        #[test]
        fn a_growing_radius_is_never_underestimated(
            a in proptest::collection::vec(-30.0..30.0f64, 6),
            cx in -30.0..30.0f64, cy in -30.0..30.0f64,
            vx in -8.0..8.0f64, vy in -8.0..8.0f64,
            g in 0.0..3.0f64, t0 in 0.0..20.0f64,
        ) {
            let k = Keepout {
                track: Track::Linear { center: Vec2::new(cx, cy), velocity: Vec2::new(vx, vy) },
                radius: 3.0, radius_growth: g, growth_from: 2.0,
            };
            let bound = k.clearance(&curve(&a), t0, 1.0);
            let sampled = brute(&curve(&a), &k, t0, 1.0);
            prop_assert!(bound <= sampled + 1e-9);
            prop_assert!(sampled - bound <= g / GROWTH_PIECES as f64 + 1e-3);
        }
    }

    /// A square lap of four segments around the origin, side 2h, flown from
    /// `t0`, anticlockwise from (h, −h).
    fn square_lap(h: f64, t0: f64) -> Flight {
        let corners = [
            Vec2::new(h, -h),
            Vec2::new(h, h),
            Vec2::new(-h, h),
            Vec2::new(-h, -h),
        ];
        let curves = (0..4)
            .map(|i| {
                let (a, b) = (corners[i], corners[(i + 1) % 4]);
                QuadBezier::new(a, (a + b) / 2.0, b)
            })
            .collect();
        Flight {
            start_time: t0,
            segment_time: 1.0,
            curves,
            lap_len: 4,
        }
    }

    #[test]
    fn two_laps_are_checked_over_their_common_period() {
        // Theirs laps with 4 segments, ours with 3: the relative position
        // repeats every 12 slots, so 12 slots are checked, not only ours.
        let theirs = Keepout::aircraft(square_lap(50.0, 0.0), 5.0);
        let tri = Flight {
            start_time: 0.0,
            segment_time: 1.0,
            curves: (0..3)
                .map(|i| {
                    let a = Vec2::new(200.0, 0.0) + Vec2::new(0.0, 10.0 * i as f64);
                    QuadBezier::new(a, a, a)
                })
                .collect(),
            lap_len: 3,
        };
        assert_eq!(theirs.slots_to_check(&tri), 12);
        assert!(theirs.clear_of_flight(&tri));
    }

    #[test]
    fn laps_are_compared_beyond_the_listed_slots() {
        // Both on one square: half a lap apart they stay 100 m apart, in
        // phase they coincide.
        let theirs = Keepout::aircraft(square_lap(50.0, 0.0), 5.0);
        let mut ours = square_lap(50.0, 0.0);
        ours.curves.rotate_left(2);
        assert!(
            theirs.clear_of_flight(&ours),
            "opposite corners, 100 m apart"
        );
        // The same square at the same phase: they coincide.
        let same = square_lap(50.0, 0.0);
        assert!(!theirs.clear_of_flight(&same));
        // Ours parked on a one-segment lap at a point that theirs, starting
        // a slot later and flying one segment before its lap, passes only in
        // our slot 4: ours lists one slot, so only the common-period check
        // finds the conflict.
        let mut theirs_later = square_lap(50.0, 2.0);
        let prefix = QuadBezier::new(
            Vec2::new(300.0, -50.0),
            Vec2::new(200.0, -50.0),
            Vec2::new(50.0, -50.0),
        );
        theirs_later.curves.insert(0, prefix);
        theirs_later.start_time = 1.0;
        let k = Keepout::aircraft(theirs_later, 5.0);
        let parked = Flight {
            start_time: 0.0,
            segment_time: 1.0,
            curves: vec![QuadBezier::new(
                Vec2::new(-50.0, 0.0),
                Vec2::new(-50.0, 0.0),
                Vec2::new(-50.0, 0.0),
            )],
            lap_len: 1,
        };
        assert!(!k.clear_of_flight(&parked));
    }

    #[test]
    fn a_flight_that_has_ended_is_no_longer_in_the_way() {
        let f = Flight {
            start_time: 0.0,
            segment_time: 1.0,
            curves: vec![curve(&[0.0, 0.0, 5.0, 0.0, 10.0, 0.0])],
            lap_len: 0,
        };
        let k = Keepout::aircraft(f, 5.0);
        let there = curve(&[10.0, 0.0, 10.0, 0.0, 10.0, 0.0]);
        assert!(k.clearance(&there, 0.0, 1.0) < 0.0);
        assert_eq!(k.clearance(&there, 1.0, 1.0), f64::INFINITY);
        assert!(!k.comes_within(Vec2::zeros(), 1.0, 5.0, 100.0));
    }
}
