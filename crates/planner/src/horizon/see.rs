//! The see phase of a window: the obstacles in its field of view, and the
//! guide its cost-to-go follows (the caller's remembered map, or one built
//! from the request's static obstacles, kept in the caller's cache, if any).

use super::WindowRequest;
use crate::backup::Sensed;
use crate::bezier::Vec2;
use crate::guidance::{Circle, Guidance, GuideMap};
use crate::obstacles::ObstacleField;
use crate::zone_cover::zone_cover;
use std::sync::Arc;
use std::time::Instant;

/// What a window sees.
pub(super) struct Sight<'a> {
    /// The obstacles in view, grown by the safety margin.
    pub view: ObstacleField,
    /// What a backup must be checked against: the static obstacles in view
    /// and every moving one that comes into view before the backup's
    /// horizon ends, grown by the safety margin; empty without backups.
    pub backup_view: ObstacleField,
    /// The disk inside which every obstacle is known.
    pub sensed: Sensed,
    /// The caller's guide (the remembered map).
    given: Option<&'a GuideMap>,
    /// The guide built for this window when the caller gave none.
    built: Option<Arc<GuideMap>>,
    /// Why the window scores by the straight line although asked to follow
    /// a guide.
    pub warning: Option<String>,
}

impl Sight<'_> {
    /// The guide the window's cost-to-go follows; `None` for the straight line.
    pub fn guide(&self) -> Option<&GuideMap> {
        self.given.or(self.built.as_deref())
    }
}

/// Seconds past the horizon within which a backup's transition and its
/// first lap end, for the moving obstacles it is checked against: generous,
/// since a mover seen early costs only a check.
const BACKUP_TRANSITION_ALLOWANCE: f64 = 40.0;

/// Looks from the request's state: the obstacles that come within the field
/// of view over the window and its tail, and the guide.
pub(super) fn see<'a>(req: &WindowRequest<'a>) -> Sight<'a> {
    let config = req.config;
    let view = req.field.in_view(
        req.state.position,
        req.state.time,
        (config.segments_per_window + config.viability_tail) as f64 * config.limits.segment_time,
        config.field_of_view(),
        config.safety_margin,
    );
    let range = config.field_of_view();
    let backup_view = if config.backup {
        let horizon = config.segments_per_window as f64 * config.limits.segment_time
            + config.hold_horizon
            + BACKUP_TRANSITION_ALLOWANCE;
        req.field.in_view(
            req.state.position,
            req.state.time,
            horizon,
            range,
            config.safety_margin,
        )
    } else {
        ObstacleField::default()
    };
    let mut sight = Sight {
        view,
        backup_view,
        sensed: Sensed {
            centre: req.state.position,
            radius: range,
        },
        given: None,
        built: None,
        warning: None,
    };
    match (config.guidance, req.guide) {
        (Guidance::Paper, _) => {}
        (Guidance::ShortestPath, Some(g)) => sight.given = Some(g),
        (Guidance::ShortestPath, None) => {
            sight.built = own_guide(req);
            if sight.built.is_none() {
                sight.warning = Some(format!(
                    "guidance: the shortest-path guide over {} static obstacles could not be built within half the time budget; this window scores the way to the goal by the straight line (guidance \"paper\")",
                    req.field.obstacles.iter().filter(|o| o.is_static()).count()
                ));
            }
        }
    }
    sight
}

/// The guide around the request's static obstacles, from the cache or built;
/// `None` when it could not be built in time.
fn own_guide(req: &WindowRequest) -> Option<Arc<GuideMap>> {
    // At most half of what is left of the budget, so that a map too
    // large to route in time still leaves time for the window.
    let half = req.deadline.map(|d| {
        let now = Instant::now();
        now + d.saturating_duration_since(now) / 2
    });
    let circles = guide_circles(req.field, req.config.safety_margin)?;
    match req.guide_cache {
        Some(cache) => cache.get_or_build(req.goal, circles, half),
        None => GuideMap::build(req.goal, circles, half).map(Arc::new),
    }
}

/// The guide around every static obstacle and no-fly zone of `field`
/// (grown by `margin`); `None` when its zones are too large to cover.
pub fn guide_for(goal: Vec2, field: &ObstacleField, margin: f64) -> Option<GuideMap> {
    guide_circles(field, margin).map(|circles| GuideMap::new(goal, circles))
}

/// No-fly zones are charted, not sensed: the guide routes around every one
/// of them from the first window (by the discs of `zone_cover`). `None` when
/// the zones take more discs than a guide could route (`MAX_COVER_DISCS`):
/// then there is no guide, rather than one that leads into the zones.
pub(crate) fn guide_circles(field: &ObstacleField, margin: f64) -> Option<Vec<Circle>> {
    let zones = zone_cover(&field.zones, margin)?;
    let obstacles = field
        .obstacles
        .iter()
        .filter(|o| o.is_static())
        .map(|o| Circle {
            center: o.center,
            radius: o.radius + margin,
        });
    Some(obstacles.chain(zones).collect())
}
