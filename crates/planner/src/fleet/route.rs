//! How a fleet aircraft is guided and re-routed: along the shortest-path
//! guide around every shared static obstacle (one per goal, kept in the
//! fleet's cache and shared with its windows), until it gives up a corridor
//! it cannot get through; from then on along that guide extended by the
//! corridors given up, its own. A single mission guides itself around what
//! it has seen instead (`mission::memory`); a fleet would then extend one
//! guide per aircraft at nearly every step, which costs more than the
//! windows themselves.

use crate::bezier::Vec2;
use crate::guidance::{Guidance, GuideCache, GuideMap};
use crate::horizon::guide_circles;
use crate::mission::{corridor_blocker, distance_along, Route};
use crate::obstacles::ObstacleField;
use std::sync::Arc;
use std::time::Instant;

pub(super) struct FleetRoute {
    goal: Vec2,
    /// The guide around every shared static obstacle; `None` with the
    /// paper's guidance, or when it could not be built in time.
    shared: Option<Arc<GuideMap>>,
    /// The shared guide with the corridors given up, once there are any.
    own: Option<GuideMap>,
    deadline: Option<Instant>,
}

impl FleetRoute {
    pub(super) fn new(
        goal: Vec2,
        guidance: Guidance,
        field: &ObstacleField,
        margin: f64,
        cache: &GuideCache,
        deadline: Option<Instant>,
    ) -> Self {
        let shared = (guidance == Guidance::ShortestPath)
            .then(|| guide_circles(field, margin))
            .flatten()
            .and_then(|circles| cache.get_or_build(goal, circles, deadline));
        FleetRoute {
            goal,
            shared,
            own: None,
            deadline,
        }
    }

    /// The guide its windows must use instead of the shared one, once it
    /// has given up a corridor.
    pub(super) fn own(&self) -> Option<&GuideMap> {
        self.own.as_ref()
    }

    fn guide(&self) -> Option<&GuideMap> {
        self.own.as_ref().or(self.shared.as_deref())
    }
}

impl Route for FleetRoute {
    fn distance_to_go(&self, x: Vec2) -> f64 {
        distance_along(self.guide(), self.goal, x)
    }

    fn exclude_corridor(&mut self, x: Vec2, reach: f64) -> bool {
        let Some(guide) = self.guide() else {
            return false;
        };
        let Some(blocker) = corridor_blocker(Some(guide), self.goal, x, reach) else {
            return false;
        };
        match guide.extended(vec![blocker], self.deadline) {
            Some(extended) => {
                self.own = Some(extended);
                true
            }
            None => false,
        }
    }
}
