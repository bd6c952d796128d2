//! Cairn coordinator: collects bids, assigns targets exactly, broadcasts assignments.
//!
//! - [`logic`]: the pure coordinator state machine.
//! - [`driver`]: its sans-IO driver between wire messages and the logic, used by the daemon
//!   and by the lockstep simulator.
//! - [`daemon`] (feature `live`): `cairn-coordinator run`, the only module that talks to zenoh.
//! - [`config`] (feature `live`): the daemon's config file.
//! - [`fleet_init`] (feature `live`): `cairn-coordinator fleet-init`, a secured fleet's
//!   identities, access control and config files.
//! - [`solve`]: the LAPMAT1 solver command for the solver comparison harness.

#[cfg(feature = "live")]
pub mod config;
#[cfg(feature = "live")]
pub mod daemon;
pub mod driver;
#[cfg(feature = "live")]
pub mod fleet_init;
pub mod logic;
pub mod solve;
