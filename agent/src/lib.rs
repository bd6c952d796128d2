//! Cairn robot agent: mapping, map sharing, frontiers, bids, path following.
//!
//! - [`logic`]: the pure decision state machine.
//! - [`node`]: its pure, sensor-clocked driver between wire messages and the logic (ticks,
//!   digest and pull repair of lost tiles, own-layer recovery after a restart, status). The
//!   live shell and the lockstep simulator both drive the agent through it.
//! - [`transport`] (feature `live`): the only module that talks to zenoh.
//! - [`ros2`] (feature `live`): the robot's own streams as ROS 2 topics (`--ros2`).
//! - [`config`] (feature `live`): the process's config file.

#[cfg(feature = "live")]
pub mod config;
pub mod logic;
pub mod node;
#[cfg(feature = "live")]
pub mod ros2;
#[cfg(feature = "live")]
pub mod transport;
