//! Cairn robot agent: mapping, map sharing, frontiers, bids, path following.
//!
//! - [`logic`]: the pure decision state machine, shared with the lockstep simulator.
//! - [`node`]: the pure driver between wire messages and the logic (sensor-clocked ticks).
//! - [`transport`]: the only module that talks to zenoh.
//! - [`config`]: the process's config file.

pub mod config;
pub mod logic;
pub mod node;
pub mod transport;
