//! `sensor_msgs`: laser scans, and the compressed image that markers embed.

use serde::{Deserialize, Serialize};

use super::ros_message;
use super::std_msgs::Header;
use crate::cdr::{all_finite32, elements, finite32, string};
use crate::error::Problem;

/// One sweep of a planar laser range finder. Angles in rad (counter-clockwise, 0 forward),
/// times in s, ranges in m. Ranges follow REP 117: finite values within `[range_min,
/// range_max]` are returns, `+inf` no return, `-inf` too close, NaN invalid; all are accepted
/// here, and interpreting them is the consumer's job.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LaserScan {
    /// The laser's frame and the time of the first beam.
    pub header: Header,
    /// Angle of the first beam (rad).
    pub angle_min: f32,
    /// Angle of the last beam (rad).
    pub angle_max: f32,
    /// Angle between beams (rad).
    pub angle_increment: f32,
    /// Time between beams (s).
    pub time_increment: f32,
    /// Time between scans (s).
    pub scan_time: f32,
    /// Shortest valid range (m), ≥ 0.
    pub range_min: f32,
    /// Longest valid range (m), ≥ `range_min`.
    pub range_max: f32,
    /// One range per beam (m).
    pub ranges: Vec<f32>,
    /// Empty, or one intensity per beam (device units), finite.
    pub intensities: Vec<f32>,
}

/// An image in a compressed format (`png`, `jpeg`, …).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CompressedImage {
    /// Frame and stamp.
    pub header: Header,
    /// The format (`png`, `jpeg`, …).
    pub format: String,
    /// The compressed bytes.
    pub data: Vec<u8>,
}

ros_message!(
    LaserScan,
    "sensor_msgs",
    "RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828",
    |self, path, limits| {
        self.header.validate_at(&path.field("header"), limits)?;
        finite32(&path.field("angle_min"), self.angle_min)?;
        finite32(&path.field("angle_max"), self.angle_max)?;
        finite32(&path.field("angle_increment"), self.angle_increment)?;
        finite32(&path.field("time_increment"), self.time_increment)?;
        finite32(&path.field("scan_time"), self.scan_time)?;
        let range_min = path.field("range_min");
        finite32(&range_min, self.range_min)?;
        if self.range_min < 0.0 {
            return Err(range_min.invalid(Problem::OutOfRange("negative".into())));
        }
        let range_max = path.field("range_max");
        finite32(&range_max, self.range_max)?;
        if self.range_max < self.range_min {
            return Err(range_max.invalid(Problem::OutOfRange(format!(
                "{} is below range_min {}",
                self.range_max, self.range_min
            ))));
        }
        elements(&path.field("ranges"), self.ranges.len(), limits)?;
        let intensities = path.field("intensities");
        elements(&intensities, self.intensities.len(), limits)?;
        if !self.intensities.is_empty() && self.intensities.len() != self.ranges.len() {
            return Err(intensities.invalid(Problem::Inconsistent(format!(
                "{} intensities for {} ranges",
                self.intensities.len(),
                self.ranges.len()
            ))));
        }
        all_finite32(&intensities, &self.intensities)
    }
);

ros_message!(
    CompressedImage,
    "sensor_msgs",
    "RIHS01_15640771531571185e2efc8a100baf923961a4d15d5569652e6cb6691e8e371a",
    |self, path, limits| {
        self.header.validate_at(&path.field("header"), limits)?;
        string(&path.field("format"), &self.format, limits)?;
        elements(&path.field("data"), self.data.len(), limits)
    }
);
