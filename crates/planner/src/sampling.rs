//! Time-parameterised samples of a chain of segments: what an autopilot or a
//! plot consumes, (t, x, y, vx, vy, heading) rows at a fixed rate.
//!
//! Each segment contributes `ceil(duration · rate)` evenly spaced samples
//! from its start (at least one), and the last segment adds its end point,
//! so a chain of n segments at rate r gives Σ ceil(Δt_i · r) + 1 rows and
//! both ends of the path are always present.

use crate::error::invalid;
use crate::horizon::Segment;
use crate::PlanError;

/// One sample: time (s), position (m), velocity (m/s), heading (rad).
pub type SampleRow = [f64; 6];

/// Checks that `rate_hz` is a usable sampling rate.
pub fn validate_rate(rate_hz: f64) -> Result<f64, PlanError> {
    if rate_hz.is_finite() && rate_hz > 0.0 {
        Ok(rate_hz)
    } else {
        Err(invalid("samples_hz", "must be a positive finite number"))
    }
}

/// Samples of one segment before its end point: `ceil(duration · rate)`,
/// at least one.
fn steps(segment: &Segment, rate_hz: f64) -> usize {
    let duration = segment.end_time() - segment.start_time;
    ((duration * rate_hz).ceil() as usize).max(1)
}

/// How many rows [`sample`] returns (0 for no segments).
pub fn sample_count(segments: &[Segment], rate_hz: f64) -> usize {
    if segments.is_empty() {
        return 0;
    }
    segments.iter().map(|s| steps(s, rate_hz)).sum::<usize>() + 1
}

/// The rows of the whole chain, in time order.
pub fn sample(segments: &[Segment], rate_hz: f64) -> Vec<SampleRow> {
    let mut rows = Vec::with_capacity(sample_count(segments, rate_hz));
    for (i, segment) in segments.iter().enumerate() {
        let n = steps(segment, rate_hz);
        let last = i + 1 == segments.len();
        let (t0, t1) = (segment.start_time, segment.end_time());
        for k in 0..n + last as usize {
            let s = (k as f64 / n as f64).min(1.0);
            let position = segment.curve.point(s);
            let velocity = segment.curve.derivative(s) / (t1 - t0);
            rows.push([
                t0 + s * (t1 - t0),
                position.x,
                position.y,
                velocity.x,
                velocity.y,
                velocity.y.atan2(velocity.x),
            ]);
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{QuadBezier, Vec2};

    fn segment(start_time: f64, p: [[f64; 2]; 3]) -> Segment {
        let v = |q: [f64; 2]| Vec2::new(q[0], q[1]);
        Segment {
            curve: QuadBezier::new(v(p[0]), v(p[1]), v(p[2])),
            start_time,
            duration: 1.0,
        }
    }

    #[test]
    fn samples_cover_both_ends_at_the_rate_with_the_curve_velocity() {
        let chain = [
            segment(0.0, [[0.0, 0.0], [5.0, 0.0], [10.0, 0.0]]),
            segment(1.0, [[10.0, 0.0], [15.0, 0.0], [20.0, 5.0]]),
        ];
        let rows = sample(&chain, 4.0);
        assert_eq!(rows.len(), sample_count(&chain, 4.0));
        assert_eq!(rows.len(), 9);
        assert_eq!(rows[0], [0.0, 0.0, 0.0, 10.0, 0.0, 0.0]);
        let end = rows[8];
        assert_eq!(&end[..3], &[2.0, 20.0, 5.0]);
        // B'(1) = 2 (P2 − P1) = (10, 10) over a 1 s segment: heading 45°.
        assert!((end[3] - 10.0).abs() < 1e-12 && (end[4] - 10.0).abs() < 1e-12);
        assert!((end[5] - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
        assert!(rows.windows(2).all(|w| w[1][0] > w[0][0]));
    }

    #[test]
    fn no_segments_give_no_samples_and_bad_rates_are_refused() {
        assert_eq!(sample_count(&[], 10.0), 0);
        assert!(sample(&[], 10.0).is_empty());
        for rate in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                validate_rate(rate),
                Err(PlanError::InvalidInput { field, .. }) if field == "samples_hz"
            ));
        }
    }
}
