//! Cairn's deterministic simulation: everything that runs on a virtual clock from one root seed.
//!
//! - [`world`]: the simulated world (ground-truth map, vehicles, odometry, lasers, coverage
//!   bookkeeping and the coverage lower bound).
//! - [`runner`]: the lockstep runner, the real agent and coordinator drivers over the simulated
//!   network of [`net`].
//! - [`drivers`]: the simulated robots' drivers: the sensor messages they publish, the
//!   velocity commands they obey.
//! - [`bench`]: strategies × seeds, in parallel, with a report; [`judge`]: how long robots
//!   stalled and the coverage curve stayed flat.
//! - [`cover`]: a fleet driven along coverage plans by the agents' follower and envelope.
//! - [`report`] and [`plot`]: `report.json`, `report.md` and the PNGs.
//!
//! No async runtime, no network, no wall clock in any result: the compiler keeps it so (this
//! crate depends on neither tokio nor zenoh). The live harness (`cairn-sim world`, the demo, the
//! fault runner) lives in the `cairn-sim` crate and steps the same [`world::World`].

pub mod bench;
pub mod cover;
pub mod drivers;
pub mod judge;
pub mod localization;
pub mod plot;
pub mod report;
pub mod runner;
pub mod world;

pub use cairn_faults::{net, rng};
