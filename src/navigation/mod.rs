//! Navigation in the lumen: the skeleton as a tree ([`Skeleton`]), routes along it
//! ([`Route`]), the autopilot ([`Autopilot`]), collision by the field ([`collision`]) and the
//! navigator that turns the user's intents into camera motion ([`Navigator`]). Nothing here
//! knows about windows or GPUs, so all of it is tested directly.

pub mod autopilot;
pub mod collision;
pub mod navigator;
pub mod pose;
pub mod route;
pub mod skeleton;

pub use autopilot::{Autopilot, Phase};
pub use collision::{Sweep, move_camera, sweep};
pub use navigator::{Intents, MARGIN, Mode, Navigator, RouteKind, SPEED_RANGE};
pub use pose::Pose;
pub use route::{Route, RoutePoint};
pub use skeleton::{Place, Skeleton, SkeletonBranch};
