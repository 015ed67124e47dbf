//! The stuck detector: it watches the distance to go after every flown
//! segment, gives up the corridor ahead when progress stalls (so that the
//! guide takes the next-best way round), and ends the mission when that
//! does not help.

use crate::bezier::Vec2;
use crate::horizon::PlannerConfig;

/// What the stuck detector judges progress along and re-routes: a single
/// mission's map memory, or a fleet aircraft's guide.
pub(crate) trait Route {
    /// Distance to go from `x`: along the guide when there is one, else
    /// straight.
    fn distance_to_go(&self, x: Vec2) -> f64;
    /// Gives up the corridor the guide leads into from `x`, `reach` ahead
    /// at most; false when there is nothing to give up.
    fn exclude_corridor(&mut self, x: Vec2, reach: f64) -> bool;
}

/// The stuck detector's thresholds, for a mission planned with m segments
/// per window.
///
/// What the code and its history say of each value: `stall_limit` and
/// `min_progress` date from the planner's first working draft (commit
/// 344ab67, which calls itself untuned) and have not been tuned since;
/// `reroute_after`, `reroute_reach` and `max_reroutes` came with the
/// corridor re-routing (commit 27ce326), whose message and tests record no
/// measurement of them. Every benchmark and the behaviour fingerprint were
/// run with these values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StuckSettings {
    /// Windows without progress before the corridor ahead is given up:
    /// 2m + 2, as many segments flown as two whole window plans and two
    /// more, without getting closer along the guide. It must stay below
    /// `stall_limit`, or a stall would end the mission before any re-route.
    pub reroute_after: usize,
    /// How far along the guide's first leg the corridor given up reaches,
    /// m: half the field of view. The blocker is a circle this far ahead (or
    /// at the leg's end, if nearer) with half this radius, so it spans a
    /// quarter to three quarters of the view: it blocks what the aircraft
    /// has seen and could not fly through, never what lies beyond its view,
    /// and never reaches back over the aircraft.
    pub reroute_reach: f64,
    /// Corridors a mission may give up: 3. Each re-route starts the count
    /// of windows without progress afresh, so this bounds how long a
    /// mission can search for another way before `stall_limit` ends it.
    pub max_reroutes: usize,
    /// Windows without progress that end the mission as `Stuck`: 12 + 4m.
    /// It exceeds `reroute_after` for every m (12 + 4m > 2m + 2), so a
    /// stall is first given a re-route where there is a guide; with the
    /// paper's guidance (no guide, nothing to re-route) it alone decides.
    pub stall_limit: usize,
    /// Getting less than this much closer, m, is not progress: rounding in
    /// the distance to go must not reset the count.
    pub min_progress: f64,
}

/// Re-routes a mission may make before a stall ends it.
const MAX_REROUTES: usize = 3;

impl StuckSettings {
    /// The thresholds for missions planned with `config`.
    pub fn for_config(config: &PlannerConfig) -> Self {
        let m = config.segments_per_window;
        StuckSettings {
            reroute_after: 2 * m + 2,
            reroute_reach: 0.5 * config.field_of_view(),
            max_reroutes: MAX_REROUTES,
            stall_limit: 12 + 4 * m,
            min_progress: 1e-6,
        }
    }
}

/// Progress toward the goal, window by window.
pub(crate) struct StuckDetector {
    settings: StuckSettings,
    /// The least distance to go so far, judged against the map as it is.
    best_distance: f64,
    /// Windows (one segment flown each) since the distance to go last shrank.
    since_progress: usize,
    /// Corridors given up so far.
    pub reroutes: usize,
}

impl StuckDetector {
    pub fn new(settings: StuckSettings) -> Self {
        StuckDetector {
            settings,
            best_distance: f64::INFINITY,
            since_progress: 0,
            reroutes: 0,
        }
    }

    /// The map grew and the distance to go is now `distance`: the guide's
    /// distances jump up, which is not a lack of progress, so progress is
    /// judged against the map as it is now.
    pub fn map_grew(&mut self, distance: f64) {
        self.best_distance = self.best_distance.max(distance);
    }

    /// A waypoint was passed and the distance to the next point is
    /// `distance`: progress is judged afresh on the new leg.
    pub fn new_leg(&mut self, distance: f64) {
        self.best_distance = distance;
        self.since_progress = 0;
    }

    /// After a segment flown to `position`: re-routes when progress has
    /// stalled, and gives the reason to stop when it has stalled for good.
    pub fn after_segment(&mut self, memory: &mut impl Route, position: Vec2) -> Option<String> {
        let s = self.settings;
        let d = memory.distance_to_go(position);
        if d < self.best_distance - s.min_progress {
            self.best_distance = d;
            self.since_progress = 0;
            return None;
        }
        self.since_progress += 1;
        // Stuck in front of a corridor the aircraft cannot fly: give it
        // up and follow the next-best way round, a few times at most.
        if self.since_progress >= s.reroute_after
            && self.reroutes < s.max_reroutes
            && memory.exclude_corridor(position, s.reroute_reach)
        {
            self.reroutes += 1;
            self.best_distance = memory.distance_to_go(position);
            self.since_progress = 0;
            None
        } else if self.since_progress >= s.stall_limit {
            Some(format!(
                "no progress toward the goal in {} windows; closest approach {:.2} m to go",
                s.stall_limit, self.best_distance
            ))
        } else {
            None
        }
    }
}
