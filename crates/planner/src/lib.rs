//! uavplan's planning core: a receding-horizon planner whose path is a C1
//! chain of quadratic Bézier segments, each window solved by sequential
//! convex programming on Clarabel, every returned plan checked exactly.

#![warn(missing_docs)]

pub mod aircraft;
pub mod api;
pub mod backup;
pub mod bezier;
pub mod bounds;
pub mod check;
pub mod error;
pub mod fleet;
pub mod guidance;
pub mod horizon;
pub mod keepout;
pub mod limits;
pub mod mission;
pub mod objectives;
pub mod obstacles;
pub mod quadrature;
pub mod sampling;
pub mod scenario;
pub mod scp;
pub mod waypoint;
pub mod zone;
pub mod zone_cover;

pub use aircraft::Aircraft;
pub use bezier::{QuadBezier, Vec2};
pub use error::PlanError;
pub use guidance::{Guidance, GuideMap};
pub use keepout::{Flight, Keepout, Track};
pub use limits::Limits;
pub use objectives::Objective;
pub use obstacles::{Obstacle, ObstacleField, ObstacleId, ObstacleKind};
