//! What an aircraft is committed to once a window's plan is taken: the
//! plan to where its backup branches off, then the backup, laps repeating.
//! A later window that fails flies on along it; a fleet plans the other
//! aircraft around it.

use crate::backup::{lap_after, Backup};
use crate::horizon::{Segment, WindowPlan};
use crate::keepout::Flight;

/// What the aircraft is committed to: the segment flown last, then the
/// rest of its plan, its backup's transition and laps. The last `lap_len`
/// segments form the closed holding pattern, repeated as it is flown; a
/// plan that arrives has none.
#[derive(Debug, Clone)]
pub struct Committed {
    pub(crate) chain: Vec<Segment>,
    /// Segments in one lap; 0 when the chain ends at the goal.
    pub(crate) lap_len: usize,
    /// Index into `chain` of the first lap segment.
    pub(crate) lap_from: usize,
    /// Index into `chain` of the backup's first segment: before it, the
    /// plan, which is what the next window starts from.
    pub(crate) backup_from: usize,
    /// The chain's last segment may be short (an arrival's fallback).
    pub(crate) short_last: bool,
    /// The whole plan (and its viability tail) after the segment flown
    /// last, also past where the backup branches off: the next window's
    /// warm start. The plan's later
    /// segments passed the exact check, so shifted on they are a guess the
    /// SCP settles from in a step or two; the backup alone would only curl
    /// up.
    pub(crate) look_ahead: Vec<Segment>,
}

impl Committed {
    /// A window's plan, its first segment about to be flown.
    pub fn from_plan(plan: &WindowPlan) -> Self {
        Committed::from_parts(
            &plan.segments,
            &plan.tail,
            plan.backup.as_ref(),
            plan.short_last,
        )
    }

    /// A plan given as its parts (its segments, their viability tail and
    /// its backup, as an answer lists them), its first segment about to be
    /// flown.
    pub fn from_parts(
        segments: &[Segment],
        tail: &[Segment],
        backup: Option<&Backup>,
        short_last: bool,
    ) -> Self {
        let mut chain = [segments, tail].concat();
        let look_ahead = chain.get(1..).unwrap_or_default().to_vec();
        if let Some(b) = backup {
            chain.truncate(b.follows);
        }
        let backup_from = chain.len();
        let (lap_from, lap_len) = match backup {
            Some(b) => (backup_from + b.lap_start, b.lap_len),
            None => (backup_from, 0),
        };
        if let Some(b) = backup {
            chain.extend_from_slice(&b.segments);
        }
        Committed {
            chain,
            lap_len,
            lap_from,
            backup_from,
            short_last,
            look_ahead,
        }
    }

    /// The rest of the plan after the segment flown last: the next
    /// window's warm start.
    pub fn plan_rest(&self) -> &[Segment] {
        &self.look_ahead
    }

    /// The commitment one segment later: `None` when nothing is left to fly.
    pub fn advanced(&self) -> Option<Committed> {
        let mut next = Committed {
            chain: self.chain[1..].to_vec(),
            lap_len: self.lap_len,
            lap_from: self.lap_from.saturating_sub(1),
            backup_from: self.backup_from.saturating_sub(1),
            short_last: self.short_last,
            look_ahead: self.look_ahead.get(1..).unwrap_or_default().to_vec(),
        };
        // The pattern repeats: keep at least one whole lap ahead.
        if self.lap_len > 0 && next.chain.len() < 1 + self.lap_len {
            let lap = lap_after(&next.chain, self.lap_len);
            next.chain.extend(lap);
        }
        (!next.chain.is_empty()).then_some(next)
    }

    /// The segment about to be flown is part of the holding pattern.
    pub fn holding(&self) -> bool {
        self.lap_len > 0 && self.lap_from == 0
    }
}

impl Committed {
    /// The chain as a flight from its first segment on, its lap repeating.
    pub fn flight(&self) -> Flight {
        Flight {
            start_time: self.chain[0].start_time,
            segment_time: self.chain[0].duration,
            curves: self.chain.iter().map(|s| s.curve).collect(),
            lap_len: self.lap_len,
        }
    }

    /// The chain, its first segment the one flown last.
    pub fn chain(&self) -> &[Segment] {
        &self.chain
    }

    /// Segments in its closed lap; 0 when it ends at the goal.
    pub fn lap_len(&self) -> usize {
        self.lap_len
    }

    /// Its last segment may be shorter than ℓ_min (an arrival's fallback).
    pub fn short_last(&self) -> bool {
        self.short_last
    }

    /// Segments of the chain before the backup begins.
    pub fn backup_from(&self) -> usize {
        self.backup_from
    }
}
