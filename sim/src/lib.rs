//! Cairn's live simulation harness: the `cairn-sim` binary, the world served over zenoh
//! (`cairn-sim world`), the demo launcher, the fault runner and the process supervision they
//! share with the multi-process tests. The deterministic parts (world, lockstep runner, bench,
//! reports) are the `cairn-lockstep` crate, re-exported here.

pub mod cover;
pub mod demo;
pub mod faults;
pub mod live;
pub mod mapcmd;
pub mod slamcmd;
pub mod supervise;

pub use cairn_lockstep::{bench, drivers, net, plot, report, rng, runner, world};
