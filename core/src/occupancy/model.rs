//! The inverse sensor model and the scan it is applied to.

use super::OccupancyError;

/// Fixed-point units per nat of log-odds in stored cells (`i16`): the stored range is about
/// ±32 nats (p within 1e-14 of 0 or 1), the step 0.001 nat.
pub const LOGODDS_SCALE: f32 = 1024.0;

/// Longest beam accepted, in cells (`max_range / resolution`): bounds the per-scan window.
pub(crate) const MAX_RANGE_CELLS: f64 = 8192.0;
/// Most beams accepted in one scan.
pub(crate) const MAX_BEAMS: usize = 1 << 16;

/// `ln(p / (1 - p))`.
pub(crate) fn logit(p: f64) -> f64 {
    (p / (1.0 - p)).ln()
}

/// The inverse sensor model of a laser beam, in log-odds (nats). The clamps are OctoMap's
/// (Hornung et al., "OctoMap: an efficient probabilistic 3D mapping framework based on
/// octrees", Autonomous Robots 34(3), 2013).
///
/// | field | default | unit | meaning |
/// |---|---|---|---|
/// | `l_occ` | `logit(0.7)` = 0.847 | nat | added in the cell of a beam's end point |
/// | `l_free` | `logit(0.4)` = −0.405 | nat | added in every cell a beam crosses before it |
/// | `l_min` | `logit(0.12)` = −1.992 | nat | lower clamp (OctoMap's 0.12) |
/// | `l_max` | `logit(0.97)` = 3.476 | nat | upper clamp (OctoMap's 0.97) |
/// | `max_range` | 12.0 | m | beams are used up to here; longer readings clear up to here |
/// | `clear_on_dropout` | true | – | whether NaN / +inf / max-range readings clear free space |
/// | `sensor_offset` | `[0, 0, 0]` | m, m, rad | laser pose in the robot frame (x, y, yaw) |
/// | `angular_sigma` | 0.0 | rad | heading uncertainty of the scan pose; shortens the free part of grazing beams |
///
/// # Grazing beams and heading error
/// A beam that meets a surface at a shallow angle α runs close along it before it ends. With the
/// scan pose's heading off by ε, the inserted beam is rotated by ε: its end is displaced by about
/// `r·ε` sideways, and its last `r·ε / tan α` run *inside* the surface, clearing cells of the
/// wall it hit. Summed over many scans this eats corridor walls from the side, leaving free
/// pockets inside walls that look like frontiers no robot can observe (what that did to a maze:
/// `docs/tuning.md#heading-sigma`). With `angular_sigma` > 0 the free part of
/// each beam that hit something stops `2·σ·r / tan α` before its end (α from the neighbouring
/// beams' end points), so a heading error within two sigma never clears the surface; the hit
/// itself is still marked. Beams meeting a surface head-on lose nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorModel {
    /// Log-odds added at a hit, nats (> 0).
    pub l_occ: f64,
    /// Log-odds added along the beam, nats (< 0).
    pub l_free: f64,
    /// Lower clamp, nats (< 0).
    pub l_min: f64,
    /// Upper clamp, nats (> 0).
    pub l_max: f64,
    /// Longest beam used, metres.
    pub max_range: f64,
    /// Whether readings without a return (NaN, +inf, at or beyond `range_max`) clear the beam.
    pub clear_on_dropout: bool,
    /// Pose of the laser in the robot frame: x, y (m), yaw (rad).
    pub sensor_offset: [f64; 3],
    /// Standard deviation of the scan pose's heading, radians (≥ 0; 0 trusts the heading
    /// exactly). See the type docs.
    pub angular_sigma: f64,
}

impl Default for SensorModel {
    fn default() -> Self {
        SensorModel::from_probabilities(0.7, 0.4, 0.12, 0.97)
    }
}

impl SensorModel {
    /// A model from probabilities: `p_hit` of occupied given a hit, `p_miss` given a pass-through,
    /// and the clamps; other fields at their defaults.
    pub fn from_probabilities(p_hit: f64, p_miss: f64, p_min: f64, p_max: f64) -> SensorModel {
        SensorModel {
            l_occ: logit(p_hit),
            l_free: logit(p_miss),
            l_min: logit(p_min),
            l_max: logit(p_max),
            max_range: 12.0,
            clear_on_dropout: true,
            sensor_offset: [0.0; 3],
            angular_sigma: 0.0,
        }
    }

    /// Checks the model and returns its fixed-point form.
    pub(crate) fn quantize(&self) -> Result<Quantized, OccupancyError> {
        let bad = |name: &'static str, reason: &str| OccupancyError::InvalidParameter {
            name,
            reason: reason.to_string(),
        };
        let q = |name: &'static str, v: f64| -> Result<i16, OccupancyError> {
            let s = (v * LOGODDS_SCALE as f64).round();
            if !s.is_finite() || s.abs() > i16::MAX as f64 {
                return Err(bad(name, "not finite or beyond ±32 nats"));
            }
            Ok(s as i16)
        };
        let model = Quantized {
            occ: q("l_occ", self.l_occ)?,
            free: q("l_free", self.l_free)?,
            min: q("l_min", self.l_min)?,
            max: q("l_max", self.l_max)?,
        };
        if model.occ <= 0 {
            return Err(bad("l_occ", "must be positive (at least 1/1024 nat)"));
        }
        if model.free >= 0 {
            return Err(bad("l_free", "must be negative (at most -1/1024 nat)"));
        }
        if model.min >= 0 || model.max <= 0 {
            return Err(bad("l_min/l_max", "need l_min < 0 < l_max"));
        }
        if !(self.max_range.is_finite() && self.max_range > 0.0) {
            return Err(bad("max_range", "must be finite and positive"));
        }
        if !self.sensor_offset.iter().all(|v| v.is_finite()) {
            return Err(bad("sensor_offset", "must be finite"));
        }
        if !(self.angular_sigma.is_finite() && (0.0..=0.5).contains(&self.angular_sigma)) {
            return Err(bad("angular_sigma", "must be finite and in [0, 0.5] rad"));
        }
        Ok(model)
    }
}

/// The fixed-point form of a [`SensorModel`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Quantized {
    pub occ: i16,
    pub free: i16,
    pub min: i16,
    pub max: i16,
}

/// One planar laser scan (as ROS `sensor_msgs/LaserScan`): beam `i` points at
/// `angle_min + i · angle_increment` in the laser frame and measured `ranges[i]`.
///
/// Readings are interpreted as: NaN or +inf = no return (dropout); `>= range_max` = max-range
/// (no return within range); `< range_min` or -inf = unusable (ignored); otherwise a return.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Scan {
    /// Angle of the first beam, radians, counter-clockwise from the laser's x axis.
    pub angle_min: f64,
    /// Angle between consecutive beams, radians.
    pub angle_increment: f64,
    /// Shortest valid reading, metres.
    pub range_min: f64,
    /// Readings at or beyond this are max-range readings, metres.
    pub range_max: f64,
    /// Measured ranges, metres.
    pub ranges: Vec<f32>,
}

impl Scan {
    /// Checks the header fields (the ranges themselves may be anything).
    pub fn validate(&self) -> Result<(), OccupancyError> {
        let bad = |s: &str| Err(OccupancyError::InvalidScan(s.to_string()));
        let last = self.angle_min + self.angle_increment * self.ranges.len() as f64;
        if !(self.angle_min.is_finite() && self.angle_increment.is_finite() && last.is_finite()) {
            return bad("angles must be finite");
        }
        if !(self.range_min.is_finite() && self.range_min >= 0.0) {
            return bad("range_min must be finite and >= 0");
        }
        if !(self.range_max.is_finite() && self.range_max > self.range_min) {
            return bad("range_max must be finite and > range_min");
        }
        if self.ranges.len() > MAX_BEAMS {
            return Err(OccupancyError::InvalidScan(format!(
                "{} beams, at most {MAX_BEAMS}",
                self.ranges.len()
            )));
        }
        Ok(())
    }
}
