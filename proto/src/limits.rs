//! Documented bounds that validation enforces. They are part of the protocol: changing one
//! changes what receivers accept, so it bumps [`crate::PROTOCOL_VERSION`].

/// Largest robot, coordinator, simulator or tool id. Ids are `0..=MAX_ID`.
pub const MAX_ID: u32 = 65_535;
/// Largest |x| or |y| of any position, metres.
pub const MAX_COORD: f64 = 1.0e6;
/// Largest stamp, seconds (UNIX time in the year 2286; simulation time is far smaller).
pub const MAX_STAMP: f64 = 1.0e10;
/// Slack on `yaw ∈ [-π, π]` so that a π rounded through float32 still passes, radians.
pub const YAW_SLACK: f64 = 1.0e-6;
/// Largest |v|, m/s.
pub const MAX_SPEED: f64 = 50.0;
/// Largest |ω|, rad/s.
pub const MAX_TURN_RATE: f64 = 50.0;
/// Longest `VelocityCommand.timeout`, seconds.
pub const MAX_CMD_TIMEOUT: f64 = 60.0;
/// Most beams in one scan.
pub const MAX_BEAMS: usize = 10_000;
/// Largest `LaserScan.range_max`, metres.
pub const MAX_RANGE: f64 = 1_000.0;
/// Relative slack when comparing float32 ranges with the float64 limits `range_min`/`range_max`.
pub const RANGE_SLACK: f64 = 1.0e-6;
/// Largest tile edge, cells.
pub const MAX_TILE_SIZE: u32 = 256;
/// Largest |tile_x| or |tile_y|.
pub const MAX_TILE_COORD: i32 = 1 << 20;
/// Smallest cell resolution, metres.
pub const MIN_RESOLUTION: f64 = 0.001;
/// Largest cell resolution, metres.
pub const MAX_RESOLUTION: f64 = 100.0;
/// Largest `TileGeometry.logodds_scale` (log-odds per quantum).
pub const MAX_LOGODDS_SCALE: f32 = 10.0;
/// Most entries in a `MapDigest`.
pub const MAX_DIGEST_ENTRIES: usize = 262_144;
/// Most entries in a `TileRequest`.
pub const MAX_REQUEST_ENTRIES: usize = 65_536;
/// Most targets in a `BidReport`.
pub const MAX_TARGETS: usize = 100_000;
/// Most robots in one `Assignment` list or in a `GroundTruth` (every id once).
pub const MAX_ROBOTS: usize = MAX_ID as usize + 1;
/// Longest `Intent.valid_for`, seconds.
pub const MAX_INTENT_VALIDITY: f64 = 3_600.0;
/// Most `RobotStatus.rejected` entries.
pub const MAX_REJECT_ENTRIES: usize = 64;
/// Longest reject reason name, bytes.
pub const MAX_REASON_LEN: usize = 32;
