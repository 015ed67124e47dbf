//! The exact check every plan passes before it leaves the planner. It shares
//! no code with the convexified constraints: arc length by accurate
//! quadrature, curvature by its closed-form maximum, clearance by the exact
//! closest approach in each obstacle's moving frame.

use crate::bezier::{triangle_closest_to_origin, QuadBezier};
use crate::keepout::Keepout;
use crate::limits::Limits;
use crate::obstacles::Obstacle;
use crate::zone::NoFlyZone;

/// Tolerances of the exact check. The planner plans with small margins
/// inside these, so a converged plan passes with room to spare.
#[derive(Debug, Clone, Copy)]
pub struct Tolerance {
    /// Slack past ℓ_min and ℓ_max, m.
    pub length: f64,
    /// Relative slack on the turn radius (κ·r_turn ≤ 1 + this), also on the
    /// instantaneous speed bounds when those are checked.
    pub curvature_relative: f64,
    /// Least clearance that passes, m: at 0 touching an obstacle passes and
    /// entering it does not.
    pub clearance: f64,
    /// Relative slack on each joint: the position and tangent jumps may sum
    /// to this × (1 + |P0|), so the bound scales with the coordinates.
    pub continuity: f64,
}

impl Default for Tolerance {
    fn default() -> Self {
        Tolerance {
            length: 1e-9,
            curvature_relative: 1e-9,
            clearance: 0.0,
            continuity: 1e-9,
        }
    }
}

/// One limit a checked chain breaks. Segment indices count from the
/// chain's first segment, 0.
#[derive(Debug, Clone, PartialEq)]
pub enum Violation {
    /// Arc length below ℓ_min (not raised for an exempt short last segment).
    TooShort {
        /// Index of the offending segment.
        segment: usize,
        /// Its exact arc length, m.
        length: f64,
    },
    /// Arc length above ℓ_max.
    TooLong {
        /// Index of the offending segment.
        segment: usize,
        /// Its exact arc length, m.
        length: f64,
    },
    /// Peak curvature above 1/r_turn.
    TooTight {
        /// Index of the offending segment.
        segment: usize,
        /// Its tightest radius, 1/κ_max, m.
        radius: f64,
    },
    /// Instantaneous speed below V_min somewhere on the segment; checked
    /// only with `Limits::instantaneous_speed_limits`.
    TooSlow {
        /// Index of the offending segment.
        segment: usize,
        /// Its slowest speed, |B'|/Δt, m/s.
        speed: f64,
    },
    /// Instantaneous speed above V_max at an end of the segment (|B'| is
    /// largest there); checked only with `Limits::instantaneous_speed_limits`.
    TooFast {
        /// Index of the offending segment.
        segment: usize,
        /// Its fastest speed, |B'|/Δt, m/s.
        speed: f64,
    },
    /// The segment comes closer to an obstacle than `Tolerance::clearance`
    /// during the time it is flown.
    Collision {
        /// Index of the offending segment.
        segment: usize,
        /// Index into the obstacles the chain was checked against.
        obstacle: usize,
        /// Exact least distance to the obstacle's boundary, m; negative
        /// inside.
        clearance: f64,
    },
    /// The segment comes closer to a keep-out disc (another aircraft's
    /// flight, or a growing mover) than `Tolerance::clearance` while it is
    /// flown.
    Intrusion {
        /// Index of the offending segment.
        segment: usize,
        /// Index into the keep-out discs the chain was checked against.
        keepout: usize,
        /// Least distance to the disc's boundary (its largest radius on
        /// each piece, see `Keepout::clearance`), m; negative inside.
        clearance: f64,
    },
    /// The segment comes closer to a no-fly zone than its margin.
    NoFlyZone {
        /// Index of the offending segment.
        segment: usize,
        /// Index into the zones the chain was checked against.
        zone: usize,
        /// Exact least distance to the polygon less its margin, m;
        /// negative within the margin, below −margin inside.
        clearance: f64,
    },
    /// The planned segments pass farther from the window's waypoint than
    /// its acceptance radius.
    MissedWaypoint {
        /// By how much, m.
        distance: f64,
    },
    /// Segments `joint − 1` and `joint` do not meet with a common point and
    /// tangent (C1).
    Discontinuous {
        /// Index of the later segment of the pair.
        joint: usize,
        /// The position jump plus the tangent jump (dB/dt per unit
        /// parameter) at the joint, m.
        mismatch: f64,
    },
}

/// What the exact check found on a chain.
#[derive(Debug, Clone)]
pub struct Verdict {
    /// Every limit broken, segment by segment; empty for a flyable chain.
    pub violations: Vec<Violation>,
    /// Least clearance to any checked obstacle, m (infinite if none).
    pub min_clearance: f64,
}

impl Violation {
    /// How far past its limit, in the limit's own unit (m, or m/s for the
    /// instantaneous speeds; the turn radius as the radius missing).
    pub fn extent(&self, limits: &Limits) -> f64 {
        match self {
            Violation::TooShort { length, .. } => limits.min_length - length,
            Violation::TooLong { length, .. } => length - limits.max_length,
            Violation::TooTight { radius, .. } => limits.min_turn_radius - radius,
            Violation::Collision { clearance, .. }
            | Violation::Intrusion { clearance, .. }
            | Violation::NoFlyZone { clearance, .. } => -clearance,
            Violation::TooSlow { speed, .. } => limits.min_speed() - speed,
            Violation::TooFast { speed, .. } => speed - limits.max_speed(),
            Violation::Discontinuous { mismatch, .. } => *mismatch,
            Violation::MissedWaypoint { distance } => *distance,
        }
    }
}

impl Verdict {
    /// No limit is broken: the chain may leave the planner.
    pub fn is_feasible(&self) -> bool {
        self.violations.is_empty()
    }

    /// The summed extent of every violation: 0 for a feasible chain.
    pub fn extent(&self, limits: &Limits) -> f64 {
        self.violations.iter().map(|v| v.extent(limits)).sum()
    }
}

/// Checks a chain of segments; segment i is flown over
/// [start_time + i·Δt, start_time + (i+1)·Δt]. `short_last` allows the final
/// segment below ℓ_min (the documented fallback for an unreachable goal).
pub fn check_chain(
    curves: &[QuadBezier],
    start_time: f64,
    limits: &Limits,
    obstacles: &[Obstacle],
    short_last: bool,
    tol: &Tolerance,
) -> Verdict {
    let mut violations = Vec::new();
    let mut min_clearance = f64::INFINITY;
    let dt = limits.segment_time;
    for (i, c) in curves.iter().enumerate() {
        let exempt = short_last && i + 1 == curves.len();
        check_shape(i, c, limits, exempt, tol, &mut violations);
        let t0 = start_time + i as f64 * dt;
        for (j, o) in obstacles.iter().enumerate() {
            let rel = o.relative_curve(c, t0, dt);
            // The curve lies in its control points' triangle. A triangle
            // that clears the circle by more than the tolerance and the
            // least clearance so far can change neither the verdict nor
            // the minimum, so the exact closest approach (a cubic's roots)
            // is skipped; the 1e-9 m covers the bound's rounding.
            let bound = triangle_closest_to_origin(&rel.p).norm() - o.radius;
            if bound > min_clearance.max(tol.clearance) + 1e-9 {
                continue;
            }
            let clearance = rel.closest_to_origin().0 - o.radius;
            min_clearance = min_clearance.min(clearance);
            if clearance < tol.clearance {
                violations.push(Violation::Collision {
                    segment: i,
                    obstacle: j,
                    clearance,
                });
            }
        }
        if i > 0 {
            let prev = &curves[i - 1];
            let mismatch =
                (prev.p[2] - c.p[0]).norm() + (prev.derivative(1.0) - c.derivative(0.0)).norm();
            if mismatch > tol.continuity * (1.0 + c.p[0].norm()) {
                violations.push(Violation::Discontinuous { joint: i, mismatch });
            }
        }
    }
    Verdict {
        violations,
        min_clearance,
    }
}

/// Adds to `verdict` every keep-out disc the chain (segment i flown over
/// [start_time + i·Δt, start_time + (i+1)·Δt]) comes too close to.
pub fn check_keepouts(
    curves: &[QuadBezier],
    start_time: f64,
    dt: f64,
    keepouts: &[Keepout],
    tol: &Tolerance,
    verdict: &mut Verdict,
) {
    for (i, c) in curves.iter().enumerate() {
        let t0 = start_time + i as f64 * dt;
        for (j, k) in keepouts.iter().enumerate() {
            let clearance = k.clearance(c, t0, dt);
            verdict.min_clearance = verdict.min_clearance.min(clearance);
            if clearance < tol.clearance {
                verdict.violations.push(Violation::Intrusion {
                    segment: i,
                    keepout: j,
                    clearance,
                });
            }
        }
    }
}

/// Adds to `verdict` every no-fly zone the chain comes within the margin of.
pub fn check_zones(
    curves: &[QuadBezier],
    zones: &[NoFlyZone],
    tol: &Tolerance,
    verdict: &mut Verdict,
) {
    for (i, c) in curves.iter().enumerate() {
        for (j, z) in zones.iter().enumerate() {
            let clearance = z.clearance(c);
            verdict.min_clearance = verdict.min_clearance.min(clearance);
            if clearance < tol.clearance {
                verdict.violations.push(Violation::NoFlyZone {
                    segment: i,
                    zone: j,
                    clearance,
                });
            }
        }
    }
}

/// The limits on segment `i` alone: its length, turn radius and, when
/// asked, its instantaneous speeds. `exempt` is the short last segment,
/// allowed below ℓ_min and the least speed.
fn check_shape(
    i: usize,
    c: &QuadBezier,
    limits: &Limits,
    exempt: bool,
    tol: &Tolerance,
    violations: &mut Vec<Violation>,
) {
    let length = c.arc_length();
    if length < limits.min_length - tol.length && !exempt {
        violations.push(Violation::TooShort { segment: i, length });
    }
    if length > limits.max_length + tol.length {
        violations.push(Violation::TooLong { segment: i, length });
    }
    let kappa = c.max_curvature();
    if limits.min_turn_radius > 0.0 && kappa * limits.min_turn_radius > 1.0 + tol.curvature_relative
    {
        violations.push(Violation::TooTight {
            segment: i,
            radius: 1.0 / kappa,
        });
    }
    if limits.instantaneous_speed_limits {
        // |B'| is the norm of an affine function: its maximum is at an end
        // and its minimum at the slowest parameter.
        let dt = limits.segment_time;
        let fastest = c.derivative(0.0).norm().max(c.derivative(1.0).norm()) / dt;
        let slowest = c.derivative(c.slowest_parameter()).norm() / dt;
        if fastest > limits.max_speed() * (1.0 + tol.curvature_relative) {
            violations.push(Violation::TooFast {
                segment: i,
                speed: fastest,
            });
        }
        if slowest < limits.min_speed() * (1.0 - tol.curvature_relative) && !exempt {
            violations.push(Violation::TooSlow {
                segment: i,
                speed: slowest,
            });
        }
    }
}
