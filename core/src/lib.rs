//! Cairn's pure exploration core.
//!
//! Everything here is synchronous code on plain data: no async runtime, no network, no clock and
//! no hidden randomness. Time and seeds, where needed, are arguments. The agent, the coordinator
//! and the lockstep simulator all build on these modules, so the same code runs live and in
//! benchmarks.
//!
//! Conventions: SI units (metres, seconds, radians); the world frame is right-handed with yaw
//! counter-clockwise; grid cell `(x, y)` covers `[origin + x·res, origin + (x+1)·res)` on each
//! axis, with `y` growing upwards (row 0 is the bottom row, as in ROS `nav_msgs/OccupancyGrid`).

pub mod assign;
pub mod fleet;
pub mod frontier;
pub mod fsio;
pub mod geom;
pub mod grid;
pub mod ig;
pub mod mapio;
pub mod occupancy;
pub mod planning;
pub mod raycast;

pub use fleet::RobotId;
pub use geom::{Footprint, LaserScan, Pose2, VelocityCommand, wrap_angle};
pub use grid::{Cell, CellRect, Grid, GridGeometry};
