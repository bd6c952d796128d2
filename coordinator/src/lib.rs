//! Cairn coordinator: collects bids, assigns targets exactly, broadcasts assignments.
//!
//! - [`logic`]: the pure coordinator state machine, shared with the lockstep simulator.
//! - [`daemon`]: `cairn-coordinator run`, the only module that talks to zenoh.
//! - [`config`]: the daemon's config file.
//! - [`solve`]: the LAPMAT1 solver command for the solver comparison harness.

pub mod config;
pub mod daemon;
pub mod logic;
pub mod solve;
