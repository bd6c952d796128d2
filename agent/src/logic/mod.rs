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
pub mod targets;

mod agent;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod testsim;

pub use agent::{ActiveMode, Agent, AgentError, Outputs, PeerDelta, Phase, Status};
pub use config::{AgentConfig, AvoidConfig, ConfigError, DecisionMode, MotionConfig, SensorConfig};

/// A planar pose: position in metres, heading (yaw, counter-clockwise from +x) in radians.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose2 {
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// Heading, radians.
    pub yaw: f64,
}

impl Pose2 {
    /// A pose from its parts.
    pub const fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { x, y, yaw }
    }

    /// The position.
    pub fn xy(&self) -> [f64; 2] {
        [self.x, self.y]
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.yaw.is_finite()
    }
}

/// A differential-drive command: forward speed (m/s) and turn rate (rad/s, counter-clockwise).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VelocityCommand {
    /// Forward speed, m/s (negative backs up).
    pub v: f64,
    /// Turn rate, rad/s.
    pub w: f64,
}

/// A planar laser scan in the robot frame (sensor at the robot centre).
///
/// Beam `i` points at `angle_min + i·angle_increment` radians. A non-finite range (NaN or
/// infinity) is "no return": the beam clears up to the sensor model's max range and marks
/// nothing occupied; a range at or beyond `range_max` is treated the same way.
#[derive(Debug, Clone, PartialEq)]
pub struct LaserScan {
    /// Angle of the first beam, radians.
    pub angle_min: f64,
    /// Angle between beams, radians.
    pub angle_increment: f64,
    /// Readings at or beyond this are "no return", metres.
    pub range_max: f64,
    /// Ranges, metres.
    pub ranges: Vec<f32>,
}
