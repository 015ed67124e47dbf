//! Backups: the verified way to hold that every receding plan ends in.
//!
//! A fixed-wing aircraft cannot stop, so a plan is only safe to commit to if
//! the aircraft can keep flying safely after it, whatever later windows find.
//! The backup is the terminal safe set of safe receding-horizon planning
//! (Schouwenaars, Feron and How): after the plan's last segment comes a short
//! transition and then a closed holding pattern, all of it checked exactly.
//!
//! **Legs.** With equal durations, C1 makes each joint share a leg of the
//! control polygon: a chain is a sequence of legs u₀, u₁, … and segment k
//! has legs (u_k, u_{k+1}). Its hodograph B'(t) = 2((1−t)u_k + t u_{k+1}) is
//! the straight segment between 2u_k and 2u_{k+1}, so its speed is largest
//! at an end, its curvature is |u_k × u_{k+1}| / (2|w|³) at the point w of
//! that segment nearest the origin, and every limit of a segment depends on
//! the pair of legs alone, not on where the segment is.
//!
//! **The holding pattern.** N legs of equal length L, each turned by 2π/N
//! from the last, give N symmetric segments whose ends lie on one circle.
//! Their displacements u_k + u_{k+1} sum to 2Σu_k = 0, so the pattern is
//! closed: after N segments the aircraft is back where the lap began, with
//! the same velocity, and flying it again repeats it exactly. Against static
//! obstacles one lap checked is therefore every lap checked.
//!
//! **The transition.** From the plan's last leg the backup may first fly on
//! for a few segments (straight, bending on as the plan bent, or toward
//! where the guide heads), so that a plan in a gap too narrow to turn in
//! can hold beyond it. It then turns and changes speed step by step until
//! its leg admits a closed pattern, and closes it there. Each step is chosen so that its segment meets every limit; the
//! whole chain, joined to the plan, is then checked again by `check_chain`,
//! which shares no code with the construction.

use crate::bezier::{QuadBezier, Vec2};
use crate::check::{check_chain, check_keepouts, check_zones, Tolerance, Verdict};
use crate::guidance::GuideMap;
use crate::horizon::{PlannerConfig, Segment, State};
use crate::keepout::{Flight, Keepout};
use crate::limits::Limits;
use crate::obstacles::{Obstacle, ObstacleField};
use crate::zone::NoFlyZone;
use std::cell::RefCell;
use std::f64::consts::PI;
use std::time::Instant;

/// The most sides a holding pattern may have: more would be a circle so
/// large it is rarely clear.
const MAX_SIDES: usize = 24;

/// Segments the transition may take before the pattern closes.
const MAX_TRANSITION: usize = 6;

/// How much inside each limit the construction stays, relative, so that the
/// exact check passes with room to spare; below the SCP's own margins, so
/// that a plan's last leg can always be flown on unchanged.
const MARGIN: f64 = 1e-8;

/// The sensed space: a disk around where the window was planned, inside
/// which every obstacle is known (the field of view). Outside it, an unseen
/// obstacle may lie anywhere, so a backup must not leave it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensed {
    /// Where the aircraft was when it looked, m.
    pub centre: Vec2,
    /// How far it sees, m.
    pub radius: f64,
}

impl Sensed {
    /// Whether `c` lies inside the disk: its control points do (the curve
    /// lies in their convex hull), or each half of it does.
    pub(crate) fn contains(&self, c: &QuadBezier, depth: usize) -> bool {
        let inside = |p: &Vec2| (p - self.centre).norm() <= self.radius;
        if c.p.iter().all(inside) {
            return true;
        }
        if depth == 0 || !inside(&c.p[0]) || !inside(&c.p[2]) {
            return false;
        }
        self.contains(&c.sub_curve(0.0, 0.5), depth - 1)
            && self.contains(&c.sub_curve(0.5, 1.0), depth - 1)
    }
}

/// What a backup must be verified against.
#[derive(Debug, Clone, Copy)]
pub struct BackupCheck<'a> {
    /// The obstacles known when it is built (those in view), grown by the
    /// safety margin.
    pub obstacles: &'a [Obstacle],
    /// The keep-out discs known then (other aircraft's flights, growing
    /// movers), grown by the safety margin: a flight is kept clear of for
    /// all time (see `keepout`), any other over the backup as built.
    pub keepouts: &'a [Keepout],
    /// The no-fly zones known then, their margins grown by the safety
    /// margin; static, so checked on the transition and the first lap.
    pub zones: &'a [NoFlyZone],
    /// The space known to be clear or known to be blocked.
    pub sensed: Sensed,
    /// How long past the plan's end the backup must stay clear of every
    /// known moving obstacle, s; at least one lap is always checked.
    pub horizon: f64,
    /// When to stop looking: a backup not verified by then counts as none.
    /// Each check is exact over every obstacle for the whole horizon, so on
    /// a large map many of them can outlast a window's budget.
    pub deadline: Option<Instant>,
}

/// A backup: the transition after a plan, then the closed holding pattern
/// flown for at least the check's horizon.
#[derive(Debug, Clone, PartialEq)]
pub struct Backup {
    /// How many of the plan's segments it follows: it branches off at the
    /// end of that one (the last of the plan, or an earlier joint when none
    /// verifies after the last).
    pub follows: usize,
    /// The transition and the laps, timed from where it branches off.
    pub segments: Vec<Segment>,
    /// Index into `segments` where the first lap begins.
    pub lap_start: usize,
    /// Segments in one lap (the pattern's N).
    pub lap_len: usize,
}

impl Backup {
    /// The lap after the last, timed on from the end of `segments`: flying
    /// it repeats the pattern exactly.
    pub fn next_lap(&self) -> Vec<Segment> {
        lap_after(&self.segments, self.lap_len)
    }
}

/// The `lap_len` segments of `chain`'s last lap again, one lap later.
pub fn lap_after(chain: &[Segment], lap_len: usize) -> Vec<Segment> {
    let lap = &chain[chain.len() - lap_len..];
    let shift = lap_len as f64 * lap[0].duration;
    lap.iter()
        .map(|s| Segment {
            start_time: s.start_time + shift,
            ..*s
        })
        .collect()
}

/// The length of the closed lap that ends `chain`, if it ends in one: the
/// fewest last N segments (3 ≤ N ≤ 24) that end where they began, with the
/// velocity they began with. Flying them again repeats them.
pub fn closed_lap(chain: &[Segment]) -> Option<usize> {
    let last = chain.last()?;
    (3..=MAX_SIDES.min(chain.len())).find(|&n| {
        let first = &chain[chain.len() - n];
        let scale = 1.0 + first.curve.p[0].norm();
        (last.curve.p[2] - first.curve.p[0]).norm() <= 1e-9 * scale
            && (last.end_velocity() - first.curve.derivative(0.0) / first.duration).norm()
                <= 1e-9 * scale
    })
}

/// Whether `chain`, flown from `state` (its first segment starting where
/// and when the aircraft is, with its velocity), still meets every limit
/// and clears every obstacle of `field` that comes into view before it
/// ends, grown by the margin. In a static world a verified commitment
/// always does, since its backup lies in space already sensed; a moving
/// obstacle seen since may cross it.
pub fn still_clear(
    chain: &[Segment],
    state: &State,
    field: &ObstacleField,
    config: &PlannerConfig,
    short_last: bool,
) -> bool {
    let (Some(first), Some(last)) = (chain.first(), chain.last()) else {
        return false;
    };
    let scale = 1e-9 * (1.0 + state.position.norm());
    let joined = (first.curve.p[0] - state.position).norm() <= scale
        && (first.start_time - state.time).abs() <= 1e-9 * (1.0 + state.time.abs())
        && state
            .velocity
            .is_none_or(|v| (first.curve.derivative(0.0) / first.duration - v).norm() <= scale);
    if !joined {
        return false;
    }
    let view = field.in_view(
        state.position,
        state.time,
        last.end_time() - state.time,
        config.field_of_view(),
        config.safety_margin,
    );
    let curves: Vec<QuadBezier> = chain.iter().map(|s| s.curve).collect();
    let tol = Tolerance::default();
    let mut verdict = check_chain(
        &curves,
        state.time,
        &config.limits,
        &view.obstacles,
        short_last,
        &tol,
    );
    let dt = config.limits.segment_time;
    check_keepouts(&curves, state.time, dt, &view.keepouts, &tol, &mut verdict);
    check_zones(&curves, &view.zones, &tol, &mut verdict);
    verdict.is_feasible()
}

/// `v` turned by `angle`, rad, counter-clockwise.
fn turned(v: Vec2, angle: f64) -> Vec2 {
    let (s, c) = angle.sin_cos();
    Vec2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// Whether the segment with legs `a` and `b` meets every limit, with the
/// construction's margin.
fn legs_fit(a: Vec2, b: Vec2, limits: &Limits) -> bool {
    let c = QuadBezier::new(Vec2::zeros(), a, a + b);
    let tight = Tolerance {
        length: -MARGIN * limits.min_length,
        curvature_relative: -MARGIN,
        ..Tolerance::default()
    };
    check_chain(&[c], 0.0, limits, &[], false, &tight).is_feasible()
}

/// How far from its centre a pattern of N legs of length `leg` reaches.
fn extent(leg: f64, sides: usize) -> f64 {
    let h = PI / sides as f64;
    leg / h.tan() * 0.5 * (h.cos() + 1.0 / h.cos())
}

/// A pattern may close at the leg the transition has reached when it is at
/// most this much larger than the smallest; else the transition goes on
/// toward the smallest's legs, as a large circle is rarely clear.
const CLOSE_WITHIN: f64 = 1.25;

/// The closed holding patterns the limits admit: for each number of sides
/// N, the leg lengths whose pattern meets every limit. For a symmetric
/// segment with legs L turned by θ = 2π/N (h = θ/2), the closest point of its
/// hodograph to the origin is at its middle, L cos h, so its tightest radius
/// is 2(L cos h)³ / (L² sin θ) = L cos²h / sin h, and its arc length is L
/// times that of unit legs. Each limit is then one bound on L, and the legs
/// that fit form an interval, narrowed by the construction's margin; a
/// pattern is still only used after `legs_fit` has checked it exactly.
#[derive(Debug, Clone)]
pub struct Patterns {
    limits: Limits,
    /// (N, shortest leg, longest leg), for each N whose interval is not empty.
    rows: Vec<(usize, f64, f64)>,
    /// The pattern on the smallest circle, found once here because every
    /// backup built aims for it: (leg, reach, sides of the pattern at that leg).
    smallest: Option<(f64, f64, usize)>,
}

impl Patterns {
    /// The patterns of `limits`. They depend on the limits alone, and every
    /// window asks for them several times (for its field of view, its
    /// settings' check and its backups), as does every aircraft of a fleet
    /// with the same limits; so each thread remembers the last ones built.
    pub fn new(limits: &Limits) -> Patterns {
        thread_local! {
            static LAST: RefCell<Option<Patterns>> = const { RefCell::new(None) };
        }
        LAST.with(|last| {
            let mut last = last.borrow_mut();
            match last.as_ref().filter(|p| p.limits == *limits) {
                Some(p) => p.clone(),
                None => last.insert(Patterns::build(limits)).clone(),
            }
        })
    }

    fn build(limits: &Limits) -> Patterns {
        let rows = (3..=MAX_SIDES)
            .filter_map(|n| {
                let h = PI / n as f64;
                let unit = Vec2::new(1.0, 0.0);
                let arc =
                    QuadBezier::new(Vec2::zeros(), unit, unit + turned(unit, 2.0 * h)).arc_length();
                let half_speed = 0.5 * limits.segment_time;
                let mut lo = (limits.min_length / arc)
                    .max(limits.min_turn_radius * h.sin() / (h.cos() * h.cos()));
                let mut hi = limits.max_length / arc;
                if limits.instantaneous_speed_limits {
                    lo = lo.max(limits.min_speed() * half_speed / h.cos());
                    hi = hi.min(limits.max_speed() * half_speed);
                }
                let (lo, hi) = (lo * (1.0 + 1e-6), hi * (1.0 - 1e-6));
                (lo <= hi).then_some((n, lo, hi))
            })
            .collect();
        let mut patterns = Patterns {
            limits: *limits,
            rows,
            smallest: None,
        };
        patterns.smallest = patterns
            .rows
            .iter()
            .filter_map(|&(n, lo, _)| {
                patterns
                    .sides_for(lo)
                    .map(|sides| (lo, extent(lo, n), sides))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1));
        patterns
    }

    /// The fewest sides of a closed pattern with legs of length `leg`, if
    /// one fits exactly.
    fn sides_for(&self, leg: f64) -> Option<usize> {
        let u = Vec2::new(leg, 0.0);
        self.rows
            .iter()
            .filter(|(_, lo, hi)| (*lo..=*hi).contains(&leg))
            .map(|(n, _, _)| *n)
            .find(|&n| legs_fit(u, turned(u, 2.0 * PI / n as f64), &self.limits))
    }

    /// The pattern on the smallest circle: its leg length and how far from
    /// its centre it reaches, m (the joints lie on a circle of radius
    /// ρ = L / tan(π/N), and each segment bulges out to
    /// ρ (cos(π/N) + 1/cos(π/N)) / 2 at its middle). `None` when no closed
    /// pattern is flyable.
    pub fn smallest(&self) -> Option<(f64, f64)> {
        self.smallest.map(|(leg, reach, _)| (leg, reach))
    }

    /// The next leg of the transition from leg `u`, turning to `side` (+1
    /// left, −1 right) by up to `full` toward legs of length `target`: the
    /// sharpest turn that fits, at the target length if possible.
    fn next_leg(&self, u: Vec2, side: f64, target: f64, full: f64) -> Option<Vec2> {
        let a = u.norm();
        let lengths = [target, 0.5 * (a + target), a];
        [1.0, 0.75, 0.5, 0.25, 0.0].iter().find_map(|f| {
            lengths.iter().find_map(|&b| {
                let next = turned(u, side * f * full) * (b / a);
                legs_fit(u, next, &self.limits).then_some(next)
            })
        })
    }

    /// Where the closed pattern of the backup that turns to `side` after a
    /// plan ending on leg `leg` lies: its centre relative to the plan's end, in
    /// the frame of the end heading (forward, left), and how far from that centre
    /// it reaches. The SCP steers by it; the backup is still verified exactly.
    pub fn loop_offset(&self, leg: Vec2, side: f64) -> Option<(Vec2, f64)> {
        let (legs, lap_start) = self.backup_legs(&[leg], side)?;
        let lap_len = legs.len() - 1 - lap_start;
        let segments = chain_from_legs(Vec2::zeros(), &legs, 0.0, 1.0);
        let lap = &segments[lap_start..];
        let centre = lap.iter().map(|s| s.curve.p[0]).sum::<Vec2>() / lap_len as f64;
        let reach = extent(legs[lap_start].norm(), lap_len);
        let u = leg / leg.norm();
        Some((
            Vec2::new(centre.dot(&u), crate::bezier::cross(&u, &centre)),
            reach,
        ))
    }

    /// The legs after `prefix` (the plan's last leg, then any legs the
    /// backup flies before it turns): a transition toward the smallest
    /// pattern's legs until a closed pattern fits, then one lap of it, and
    /// the index of the lap's first leg pair. `None` when the transition
    /// finds no flyable step or does not close in time.
    pub(crate) fn backup_legs(&self, prefix: &[Vec2], side: f64) -> Option<(Vec<Vec2>, usize)> {
        let (target, smallest, sides) = self.smallest?;
        let full = 2.0 * PI / sides as f64;
        let mut legs = prefix.to_vec();
        for _ in 0..=MAX_TRANSITION {
            let u = *legs.last()?;
            let small = |&n: &usize| extent(u.norm(), n) <= CLOSE_WITHIN * smallest;
            if let Some(n) = self.sides_for(u.norm()).filter(small) {
                let transition = legs.len() - 1;
                for _ in 0..n {
                    let next = turned(*legs.last()?, side * 2.0 * PI / n as f64);
                    legs.push(next);
                }
                return Some((legs, transition));
            }
            let next = self.next_leg(u, side, target, full)?;
            legs.push(next);
        }
        None
    }
}

/// The chain of segments that `legs` make from `start`, timed from `t0`.
fn chain_from_legs(start: Vec2, legs: &[Vec2], t0: f64, dt: f64) -> Vec<Segment> {
    let mut p0 = start;
    legs.windows(2)
        .enumerate()
        .map(|(i, w)| {
            let curve = QuadBezier::new(p0, p0 + w[0], p0 + w[0] + w[1]);
            p0 = curve.p[2];
            Segment {
                curve,
                start_time: t0 + i as f64 * dt,
                duration: dt,
            }
        })
        .collect()
}

/// The most segments a backup flies on before it turns into its pattern.
const MAX_PREFIX: usize = 4;

/// How a backup flies on before it turns: the more ways tried, the more
/// often a plan through clutter finds a backup beyond a gap rather than
/// none in front of it.
#[derive(Debug, Clone, Copy)]
enum Prefix {
    /// Unturned legs, at the plan's last speed.
    Straight,
    /// Legs turned as the plan's last segment turned, bending on with it.
    Follow,
    /// Legs turned toward where the guide heads from the leg's start, as
    /// sharply as the limits allow: through a gap the shortest path takes,
    /// to room beyond it.
    Pursue,
}

impl Prefix {
    /// The leg after `u`, starting at `at`, for a plan whose last segment
    /// turned by `bend`; `None` when no such leg fits the limits.
    fn next(
        self,
        u: Vec2,
        at: Vec2,
        bend: f64,
        guide: Option<&GuideMap>,
        limits: &Limits,
    ) -> Option<Vec2> {
        let fits = |v: Vec2| legs_fit(u, v, limits).then_some(v);
        match self {
            Prefix::Straight => fits(u),
            Prefix::Follow => fits(turned(u, bend)),
            Prefix::Pursue => {
                let aim = guide?.aim(at, 2.0 * u.norm(), 1.5 * limits.min_turn_radius)?;
                let d = aim - at;
                let angle = crate::bezier::cross(&u, &d).atan2(u.dot(&d));
                [1.0, 0.75, 0.5, 0.25]
                    .iter()
                    .find_map(|f| fits(turned(u, f * angle)))
            }
        }
    }
}

/// The first backup after `last` (the plan's last segment, ending at
/// `end_time`) that `check` verifies; `None` when none does. Tried in
/// order: turning at once, toward the side the plan was turning and then
/// the other, then after flying on 1 to `MAX_PREFIX` segments straight or
/// bending on, each way tried only while its legs stay flyable, clear of the
/// static obstacles and inside the sensed space.
pub fn find_backup(
    last: &QuadBezier,
    end_time: f64,
    patterns: &Patterns,
    check: &BackupCheck,
    guide: Option<&GuideMap>,
) -> Option<Backup> {
    let (first, leg) = last.legs();
    if leg.norm() < 1e-9 || first.norm() < 1e-9 {
        return None;
    }
    let bend = crate::bezier::cross(&first, &leg).atan2(first.dot(&leg));
    let turning = if bend < 0.0 { -1.0 } else { 1.0 };
    let closes = |prefix: &[Vec2]| {
        [turning, -turning]
            .into_iter()
            .find_map(|side| closed_backup(last, end_time, prefix, side, patterns, check))
    };
    let kinds = [Prefix::Straight, Prefix::Follow, Prefix::Pursue];
    let mut prefixes = kinds.map(|p| {
        (
            p,
            vec![leg],
            guide.is_some() || !matches!(p, Prefix::Pursue),
        )
    });
    closes(&[leg]).or_else(|| {
        (1..=MAX_PREFIX).find_map(|_| {
            prefixes.iter_mut().find_map(|(kind, legs, open)| {
                *open = *open && extend_prefix(last, legs, *kind, bend, patterns, check, guide);
                open.then(|| closes(legs)).flatten()
            })
        })
    })
}

/// The first backup that flies on along `path` (segments joined to `last`
/// with C1, at the same duration) for as few of them as possible, then
/// closes, that `check` verifies. An oracle for measurement: whether a
/// known path could have been flown under the backup rule, with the way on
/// that it took itself as the backup's prefix.
pub fn backup_along(
    last: &QuadBezier,
    path: &[QuadBezier],
    end_time: f64,
    patterns: &Patterns,
    check: &BackupCheck,
) -> Option<Backup> {
    let mut legs = vec![last.legs().1];
    (0..=path.len()).find_map(|j| {
        if j > 0 {
            legs.push(path[j - 1].legs().1);
        }
        [1.0, -1.0]
            .into_iter()
            .find_map(|side| closed_backup(last, end_time, &legs, side, patterns, check))
    })
}

/// Extends `legs` by one leg of `kind`; false when that segment breaks a
/// limit, meets a static obstacle or leaves the sensed space, so that no
/// longer prefix of this kind is worth trying.
fn extend_prefix(
    last: &QuadBezier,
    legs: &mut Vec<Vec2>,
    kind: Prefix,
    bend: f64,
    patterns: &Patterns,
    check: &BackupCheck,
    guide: Option<&GuideMap>,
) -> bool {
    let Some(&u) = legs.last() else {
        return false;
    };
    let at = chain_from_legs(last.p[2], legs, 0.0, 1.0)
        .last()
        .map_or(last.p[2], |s| s.curve.p[2]);
    let Some(next) = kind.next(u, at, bend, guide, &patterns.limits) else {
        return false;
    };
    legs.push(next);
    let Some(curve) = chain_from_legs(last.p[2], legs, 0.0, 1.0)
        .pop()
        .map(|s| s.curve)
    else {
        return false;
    };
    check.sensed.contains(&curve, 4)
        && check
            .obstacles
            .iter()
            .filter(|o| o.is_static())
            .all(|o| o.clearance(&curve, 0.0, 1.0) >= 0.0)
}

/// The backup that flies `prefix` after `last`, then turns to `side` into
/// its pattern, if it is flyable and `check` verifies it.
fn closed_backup(
    last: &QuadBezier,
    end_time: f64,
    prefix: &[Vec2],
    side: f64,
    patterns: &Patterns,
    check: &BackupCheck,
) -> Option<Backup> {
    if check.deadline.is_some_and(|d| Instant::now() >= d) {
        return None;
    }
    let (legs, lap_start) = patterns.backup_legs(prefix, side)?;
    let dt = patterns.limits.segment_time;
    let mut backup = Backup {
        follows: 0,
        segments: chain_from_legs(last.p[2], &legs, end_time, dt),
        lap_start,
        lap_len: legs.len() - 1 - lap_start,
    };
    while backup.segments.last()?.end_time() - end_time < check.horizon {
        let lap = backup.next_lap();
        backup.segments.extend(lap);
    }
    verified(last, &backup, &patterns.limits, check).then_some(backup)
}

/// The exact check of a backup: joined to `last` with C1, every segment
/// within the limits, clear of every obstacle over the time it is flown,
/// and all of it inside the sensed space. Laps repeat, so static obstacles
/// are checked on the transition and the first lap, and only those whose
/// circle meets the disk around that part's control points (the curves lie
/// in it); moving obstacles are checked on all of it.
pub fn verified(last: &QuadBezier, backup: &Backup, limits: &Limits, check: &BackupCheck) -> bool {
    let mut curves = vec![*last];
    curves.extend(backup.segments.iter().map(|s| s.curve));
    let t0 = backup.segments[0].start_time - limits.segment_time;
    let once = &curves[..=(backup.lap_start + backup.lap_len).min(backup.segments.len())];
    let (centre, reach) = bounding_disk(once);
    let (statics, movers): (Vec<Obstacle>, Vec<Obstacle>) =
        check.obstacles.iter().partition(|o| o.is_static());
    let near: Vec<Obstacle> = statics
        .into_iter()
        .filter(|o| (o.center - centre).norm() - o.radius <= reach)
        .collect();
    let tol = Tolerance::default();
    let flown = Flight {
        start_time: t0,
        segment_time: limits.segment_time,
        curves: curves.clone(),
        lap_len: backup.lap_len,
    };
    backup
        .segments
        .iter()
        .all(|s| check.sensed.contains(&s.curve, 4))
        && check_chain(once, t0, limits, &near, false, &tol).is_feasible()
        && check_chain(&curves, t0, limits, &movers, false, &tol).is_feasible()
        && check.keepouts.iter().all(|k| k.clear_of_flight(&flown))
        && zones_clear(once, check.zones)
}

/// Every curve keeps every zone's margin.
fn zones_clear(curves: &[QuadBezier], zones: &[NoFlyZone]) -> bool {
    let mut verdict = Verdict {
        violations: Vec::new(),
        min_clearance: f64::INFINITY,
    };
    check_zones(curves, zones, &Tolerance::default(), &mut verdict);
    verdict.is_feasible()
}

/// A disk holding every control point of `curves`, hence the curves.
fn bounding_disk(curves: &[QuadBezier]) -> (Vec2, f64) {
    let points = curves.iter().flat_map(|c| c.p.iter());
    let n = 3.0 * curves.len() as f64;
    let centre = points.clone().fold(Vec2::zeros(), |a, p| a + p) / n;
    let reach = points.map(|p| (p - centre).norm()).fold(0.0, f64::max);
    (centre, reach)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits(instantaneous: bool) -> Limits {
        Limits {
            instantaneous_speed_limits: instantaneous,
            ..Limits::default()
        }
    }

    fn open(sensed: f64) -> BackupCheck<'static> {
        BackupCheck {
            obstacles: &[],
            keepouts: &[],
            zones: &[],
            sensed: Sensed {
                centre: Vec2::zeros(),
                radius: sensed,
            },
            horizon: 10.0,
            deadline: None,
        }
    }

    #[test]
    fn the_holding_pattern_closes_on_itself() {
        for inst in [false, true] {
            let l = limits(inst);
            let patterns = Patterns::new(&l);
            let (leg, _) = patterns
                .smallest()
                .expect("the paper's limits admit a pattern");
            let n = patterns.sides_for(leg).unwrap();
            let legs: Vec<Vec2> = (0..=n)
                .map(|k| turned(Vec2::new(leg, 0.0), 2.0 * PI * k as f64 / n as f64))
                .collect();
            let lap = chain_from_legs(Vec2::new(3.0, 4.0), &legs, 0.0, 1.0);
            let (first, last) = (lap[0].curve, lap[n - 1].curve);
            assert!((last.p[2] - first.p[0]).norm() < 1e-9);
            assert!((last.derivative(1.0) - first.derivative(0.0)).norm() < 1e-9);
            let curves: Vec<QuadBezier> = lap.iter().map(|s| s.curve).collect();
            assert!(check_chain(&curves, 0.0, &l, &[], false, &Tolerance::default()).is_feasible());
        }
    }

    #[test]
    fn a_backup_follows_any_flyable_last_segment_in_open_space() {
        for inst in [false, true] {
            let l = limits(inst);
            let patterns = Patterns::new(&l);
            for (speed, bend) in [
                (10.001, 0.0),
                (14.999, 0.0),
                (12.0, 0.6),
                (12.5, -0.6),
                (14.0, 0.9),
            ] {
                let a = Vec2::new(speed / 2.0, 0.0);
                let b = turned(a, bend);
                assert!(
                    legs_fit(a, b, &l),
                    "the test's last segment must be flyable"
                );
                let last = QuadBezier::new(Vec2::zeros(), a, a + b);
                let found = find_backup(&last, 3.0, &patterns, &open(1e6), None);
                let backup =
                    found.unwrap_or_else(|| panic!("no backup at {speed} m/s, bend {bend}"));
                assert!(backup.segments.last().unwrap().end_time() >= 13.0);
                assert!(backup.lap_len >= 3);
            }
        }
    }

    #[test]
    fn a_backup_never_leaves_the_sensed_space_or_meets_an_obstacle() {
        let l = limits(true);
        let patterns = Patterns::new(&l);
        let last = QuadBezier::new(Vec2::zeros(), Vec2::new(5.5, 0.0), Vec2::new(11.0, 0.0));
        // Ending near the edge of what was seen, heading out: no room.
        assert!(find_backup(&last, 0.0, &patterns, &open(14.0), None).is_none());
        assert!(find_backup(&last, 0.0, &patterns, &open(60.0), None).is_some());
        // A wall of circles across the way, too close to turn before it.
        let wall = |x: f64| -> Vec<Obstacle> {
            (-12..=12)
                .map(|k| Obstacle::fixed(Vec2::new(x, 3.0 * k as f64), 2.0))
                .collect()
        };
        let near = wall(14.0);
        let check = BackupCheck {
            obstacles: &near,
            ..open(1e6)
        };
        assert!(find_backup(&last, 0.0, &patterns, &check, None).is_none());
        // Farther off, a backup turns in front of it and clears every circle.
        let far = wall(45.0);
        let check = BackupCheck {
            obstacles: &far,
            ..open(1e6)
        };
        let b = find_backup(&last, 0.0, &patterns, &check, None).expect("room to turn");
        for s in &b.segments {
            for o in &far {
                assert!(o.clearance(&s.curve, s.start_time, s.duration) >= 0.0);
            }
        }
    }

    #[test]
    fn a_backup_flies_on_through_a_corridor_too_narrow_to_turn_in() {
        let l = limits(true);
        let patterns = Patterns::new(&l);
        let last = QuadBezier::new(Vec2::zeros(), Vec2::new(5.5, 0.0), Vec2::new(11.0, 0.0));
        // Walls 14 m apart between their edges, 47 m long: the smallest
        // pattern is wider, so the only way to hold is beyond the far end,
        // more than two segments on.
        let walls: Vec<Obstacle> = (0..=15)
            .flat_map(|k| {
                let x = 3.0 * k as f64;
                [9.0, -9.0].map(|y| Obstacle::fixed(Vec2::new(x, y), 2.0))
            })
            .collect();
        let check = BackupCheck {
            obstacles: &walls,
            ..open(1e6)
        };
        let b = find_backup(&last, 0.0, &patterns, &check, None).expect("room beyond the walls");
        assert!(b.lap_start >= 3, "it flies on before it turns");
        for s in &b.segments {
            for o in &walls {
                assert!(o.clearance(&s.curve, s.start_time, s.duration) >= 0.0);
            }
        }
        // Seen only to 40 m, the space beyond the walls is unknown.
        let short = BackupCheck {
            obstacles: &walls,
            ..open(40.0)
        };
        assert!(find_backup(&last, 0.0, &patterns, &short, None).is_none());
    }

    #[test]
    fn a_mover_that_crosses_the_pattern_later_is_seen_by_the_check() {
        let l = limits(true);
        let patterns = Patterns::new(&l);
        let last = QuadBezier::new(Vec2::zeros(), Vec2::new(5.5, 0.0), Vec2::new(11.0, 0.0));
        let clear = find_backup(&last, 0.0, &patterns, &open(1e6), None).unwrap();
        // A mover that reaches the first lap's centre 8 s after the plan ends.
        let (centre, _) = bounding_disk(&[clear.segments[0].curve]);
        let mover = [Obstacle::moving(
            centre - Vec2::new(0.0, 40.0),
            6.0,
            Vec2::new(0.0, 5.0),
        )];
        let check = BackupCheck {
            obstacles: &mover,
            ..open(1e6)
        };
        assert!(!verified(&last, &clear, &l, &check));
        assert!(verified(&last, &clear, &l, &open(1e6)));
    }
}
