//! Cairn's 2D laser SLAM, pure: wheel odometry and laser scans in, the robot's pose and map
//! out; time is what the caller passes, nothing spawns, nothing reads a clock.
//!
//! - [`matcher`]: correlative scan matching by branch and bound over max-pooled grids, refined
//!   by Gauss-Newton on the interpolated map;
//! - [`grid`]: the submaps' log-odds grids;
//! - [`graph`]: the pose graph and its sparse optimiser;
//! - [`mapper`]: the state machine that ties them together ([`Slam`]);
//! - [`eval`]: TUM trajectories, ATE and RPE; [`carmen`]: CARMEN laser logs.
//!
//! Start reading at [`Slam::add_scan`].

pub mod carmen;
pub mod config;
pub mod eval;
pub mod graph;
pub mod grid;
pub mod mapper;
pub mod matcher;
pub mod offline;
pub mod se2;

pub use config::SlamConfig;
pub use mapper::{Outcome, Slam, Source};
