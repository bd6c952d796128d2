//! The agent's decision logic as a pure, deterministic state machine.
//!
//! Inputs are method calls carrying their own time (`now`, seconds on the caller's clock: the
//! simulator's virtual clock or the robot's); outputs are collected and returned by
//! [`Agent::tick`], which the caller runs at a fixed control rate (e.g. 10 Hz). Nothing here
//! touches the network, a runtime, the wall clock or randomness, so the lockstep simulator and
//! the live `cairn-agent` drive the same code and a run replays exactly.
//!
//! ```text
//! on_pose / on_odometry ─► pose ─┐
//! on_scan ─► own layer ─► dense mirrors ─► FrontierMap ─┐
//! on_peer_delta ─► merged layers ─┘                     ├─► planning cycle: cost field, targets,
//! on_assignment / on_intent / on_peer_pose ─────────────┘    scores ─► goal ─► path ─► pursuit
//! tick(now) ─► Outputs { cmd (after the safety envelope), deltas, bid, intent, status }
//! ```
//!
//! Submodules: [`config`] (all tunables), [`mapping`] (layers, mirrors, delta rate limit),
//! [`targets`] (planning cycle and target choice), [`follow`] (pure pursuit), [`avoid`] (safety
//! envelope), [`coord`] (assignment ordering, fallback timer, intents), [`pose`] (dead
//! reckoning).

pub mod avoid;
pub mod config;
pub mod coord;
pub mod follow;
pub mod mapping;
pub mod pose;
pub mod slam;
pub mod targets;

mod agent;
mod bid;
mod decline;
mod goal;
mod motion;
mod report;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod testsim;
mod watchdog;
mod yield_rule;

pub use agent::{ActiveMode, Agent, AgentError, Outputs, PeerDelta, Phase, Status};
pub use config::{
    AgentConfig, AvoidConfig, ConfigError, DecisionMode, Localization, MotionConfig, SensorConfig,
};

pub use cairn_core::geom::{LaserScan, Pose2, VelocityCommand};
