//! The map memory of a mission: the static obstacles seen so far, and the
//! guide built around them and the corridors given up.

use super::stuck::Route;
use super::Mission;
use crate::bezier::Vec2;
use crate::guidance::{Circle, Guidance, GuideMap};
use crate::horizon::State;
use crate::zone_cover::zone_cover;
use std::time::Instant;

/// What the aircraft has seen so far: every static obstacle that has come
/// into view, and the guide built around them (with shortest-path guidance).
/// The guide is rebuilt only when something new appears.
pub(super) struct MapMemory<'m> {
    mission: &'m Mission,
    seen: Vec<bool>,
    /// Corridors given up by re-routing: circles in the guide only, never
    /// constraints on the path.
    excluded: Vec<Circle>,
    pub guide: Option<GuideMap>,
    /// What `guide` leads to: the next waypoint, or the goal.
    goal: Vec2,
    /// The point after `goal` on a waypoint route, and the guide to it,
    /// which windows passing the waypoint score their way on by.
    ahead: Option<Vec2>,
    pub ahead_guide: Option<GuideMap>,
    /// The mission's deadline, which also bounds rebuilding the guide.
    deadline: Option<Instant>,
}

impl<'m> MapMemory<'m> {
    pub fn new(mission: &'m Mission, deadline: Option<Instant>) -> Self {
        let mut route = mission.route();
        MapMemory {
            mission,
            seen: vec![false; mission.field.len()],
            excluded: Vec::new(),
            guide: None,
            goal: route.next().unwrap_or(mission.goal),
            ahead: route.next(),
            ahead_guide: None,
            deadline,
        }
    }

    /// The aircraft passed its waypoint: the guide now leads to `goal`, and
    /// `ahead` is the point after it, if any.
    pub fn next_leg(&mut self, goal: Vec2, ahead: Option<Vec2>) {
        self.guide = self.ahead_guide.take().filter(|g| g.goal() == goal);
        self.goal = goal;
        self.ahead = ahead;
        self.rebuild();
    }

    /// Distance to go: along the guide when there is one, else straight.
    pub fn distance_to_go(&self, x: Vec2) -> f64 {
        distance_along(self.guide.as_ref(), self.goal, x)
    }

    /// Gives up the corridor the guide leads into from `x` (see
    /// `corridor_blocker`), so the guide takes the next-best way round.
    pub fn exclude_corridor(&mut self, x: Vec2, reach: f64) -> bool {
        let Some(blocker) = corridor_blocker(self.guide.as_ref(), self.goal, x, reach) else {
            return false;
        };
        self.excluded.push(blocker);
        self.rebuild();
        true
    }

    fn rebuild(&mut self) {
        let margin = self.mission.config.safety_margin;
        // Zones too large to cover leave the mission without a guide, as
        // they leave a window without one (`guide_circles`).
        let Some(zone_discs) = zone_cover(&self.mission.field.zones, margin) else {
            (self.guide, self.ahead_guide) = (None, None);
            return;
        };
        let remembered: Vec<Circle> = self
            .mission
            .field
            .obstacles
            .iter()
            .zip(&self.seen)
            .filter(|(_, seen)| **seen)
            .map(|(o, _)| Circle {
                center: o.center,
                radius: o.radius + margin,
            })
            .chain(self.excluded.iter().copied())
            // Charted, not sensed: every zone is known from the start.
            .chain(zone_discs)
            .collect();
        self.guide = grown(self.guide.take(), self.goal, &remembered, self.deadline);
        if let Some(ahead) = self.ahead {
            self.ahead_guide = grown(self.ahead_guide.take(), ahead, &remembered, self.deadline);
        }
    }

    /// Takes in what is in view from `state`; true when the map grew (the
    /// guide's distances then jump up, which is not a lack of progress).
    pub fn observe(&mut self, state: &State) -> bool {
        let config = &self.mission.config;
        if config.guidance != Guidance::ShortestPath {
            return false;
        }
        let field = &self.mission.field;
        let view = field.in_view(
            state.position,
            state.time,
            config.segments_per_window as f64 * config.limits.segment_time,
            config.field_of_view(),
            0.0,
        );
        let mut grew = self.guide.is_none();
        for id in &view.ids {
            if let Some(k) = field.ids.iter().position(|x| x == id) {
                if field.obstacles[k].is_static() && !self.seen[k] {
                    self.seen[k] = true;
                    grew = true;
                }
            }
        }
        if grew {
            self.rebuild();
        }
        grew
    }
}

impl Route for MapMemory<'_> {
    fn distance_to_go(&self, x: Vec2) -> f64 {
        MapMemory::distance_to_go(self, x)
    }

    fn exclude_corridor(&mut self, x: Vec2, reach: f64) -> bool {
        MapMemory::exclude_corridor(self, x, reach)
    }
}

/// The guide to `goal` around `remembered`: `guide` extended by what is new
/// (the map only grows, so it is not built again), or built. Out of time,
/// the old guide stays: the mission loop stops at its next deadline check.
fn grown(
    guide: Option<GuideMap>,
    goal: Vec2,
    remembered: &[Circle],
    deadline: Option<Instant>,
) -> Option<GuideMap> {
    let Some(guide) = guide else {
        return GuideMap::build(goal, remembered.to_vec(), deadline);
    };
    let key = |c: &Circle| {
        [
            c.center.x.to_bits(),
            c.center.y.to_bits(),
            c.radius.to_bits(),
        ]
    };
    let known: std::collections::HashSet<[u64; 3]> = guide.circles().iter().map(key).collect();
    let added: Vec<Circle> = remembered
        .iter()
        .filter(|c| !known.contains(&key(c)))
        .copied()
        .collect();
    match guide.extended(added, deadline) {
        Some(extended) => Some(extended),
        None => Some(guide),
    }
}

/// Distance from `x` to `goal` along `guide`, or straight without one (or
/// from where the guide has no way).
pub(crate) fn distance_along(guide: Option<&GuideMap>, goal: Vec2, x: Vec2) -> f64 {
    guide
        .and_then(|g| g.cost_to_go(x))
        .map_or((goal - x).norm(), |t| t.distance_from(x))
}

/// The corridor the guide leads into from `x`, as a circle to add to the
/// guide: on its first leg, `reach` ahead at most, half as wide. `None`
/// when there is nothing to give up (no guide, or the goal itself lies
/// ahead).
pub(crate) fn corridor_blocker(
    guide: Option<&GuideMap>,
    goal: Vec2,
    x: Vec2,
    reach: f64,
) -> Option<Circle> {
    let to_go = guide?.cost_to_go(x)?;
    let leg = to_go.waypoint - x;
    let ahead = leg.norm().min(reach);
    if ahead < 1.0 {
        return None;
    }
    let blocker = Circle {
        center: x + leg * (ahead / leg.norm()),
        radius: 0.5 * ahead,
    };
    ((goal - blocker.center).norm() > blocker.radius + 1.0).then_some(blocker)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    #[test]
    fn giving_up_a_corridor_sends_the_guide_the_next_best_way() {
        let mut s = Scenario::wall_with_gap(8.0);
        s.guidance = Guidance::ShortestPath;
        let mission = s.mission();
        let mut memory = MapMemory::new(&mission, None);
        let x = Vec2::new(35.0, 35.0);
        memory.observe(&State {
            position: x,
            velocity: None,
            time: 0.0,
        });
        let before = memory.distance_to_go(x);
        let first_leg = memory.guide.as_ref().and_then(|g| g.cost_to_go(x));
        assert!(memory.exclude_corridor(x, 20.0));
        let after = memory.distance_to_go(x);
        let new_leg = memory.guide.as_ref().and_then(|g| g.cost_to_go(x));
        assert!(after > before + 1.0, "{after} vs {before}");
        assert_ne!(first_leg.map(|t| t.waypoint), new_leg.map(|t| t.waypoint));
        // The blocker is for the guide only: the mission's obstacles are as sent.
        assert_eq!(mission.field.len(), s.static_obstacles.len());
    }
}
