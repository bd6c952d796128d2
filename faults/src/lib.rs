//! Fault plans and the network fault model, shared by the live processes' transport and the
//! lockstep simulator so one plan file means the same thing in both.
//!
//! - [`plan`]: the plan file (`deploy/faults/*.toml`): link faults, partitions, radio range,
//!   process kills and restarts, hostile publishers, expectations.
//! - [`net`]: the pure, seeded network model that applies a plan's `[network]` section.
//! - [`rng`]: seed splitting (one root seed, one stream per purpose and id).

pub mod net;
pub mod plan;
pub mod rng;

pub use plan::{Attack, Expectations, FaultPlan, Hostile, Kill, PlanError, RunSection};
