//! `nav_msgs`: odometry and occupancy grids.

use serde::{Deserialize, Serialize};

use super::builtin_interfaces::Time;
use super::geometry_msgs::{Pose, PoseWithCovariance, TwistWithCovariance};
use super::ros_message;
use super::std_msgs::Header;
use crate::cdr::{elements, finite32, string};
use crate::error::Problem;

/// A robot's pose in `header.frame_id` (usually `odom`) and its velocity in `child_frame_id`
/// (usually `base_link`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    /// The pose's frame and stamp.
    pub header: Header,
    /// The frame the twist is expressed in.
    pub child_frame_id: String,
    /// Pose with covariance.
    pub pose: PoseWithCovariance,
    /// Velocity with covariance.
    pub twist: TwistWithCovariance,
}

/// Placement and size of an occupancy grid.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct MapMetaData {
    /// When the map was loaded (or last rebuilt).
    pub map_load_time: Time,
    /// Cell edge (m per cell), > 0.
    pub resolution: f32,
    /// Cells per row.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// The pose of cell (0, 0)'s lower-left corner in the map frame.
    pub origin: Pose,
}

/// A 2D occupancy grid, row-major from the origin: cell values -1 (unknown) or 0..=100
/// (occupancy probability in percent).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct OccupancyGrid {
    /// Frame (usually `map`) and stamp.
    pub header: Header,
    /// Placement and size.
    pub info: MapMetaData,
    /// `width × height` cells, row 0 first.
    pub data: Vec<i8>,
}

ros_message!(
    Odometry,
    "nav_msgs",
    "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
    |self, path, limits| {
        self.header.validate_at(&path.field("header"), limits)?;
        string(&path.field("child_frame_id"), &self.child_frame_id, limits)?;
        self.pose.validate_at(&path.field("pose"), limits)?;
        self.twist.validate_at(&path.field("twist"), limits)
    }
);

ros_message!(
    MapMetaData,
    "nav_msgs",
    "RIHS01_2772d4b2000ef2b35dbaeb80fd3946c1369f817fb4f75677d916d27c17d763c8",
    |self, path, limits| {
        self.map_load_time
            .validate_at(&path.field("map_load_time"), limits)?;
        let resolution = path.field("resolution");
        finite32(&resolution, self.resolution)?;
        if self.resolution <= 0.0 {
            return Err(resolution.invalid(Problem::OutOfRange(format!(
                "{} is not positive",
                self.resolution
            ))));
        }
        self.origin.validate_at(&path.field("origin"), limits)
    }
);

ros_message!(
    OccupancyGrid,
    "nav_msgs",
    "RIHS01_8d348150c12913a31ee0ec170fbf25089e4745d17035792a1ba94d6f0bc0cfc7",
    |self, path, limits| {
        self.header.validate_at(&path.field("header"), limits)?;
        self.info.validate_at(&path.field("info"), limits)?;
        let data = path.field("data");
        elements(&data, self.data.len(), limits)?;
        let cells = u64::from(self.info.width) * u64::from(self.info.height);
        if cells != self.data.len() as u64 {
            return Err(data.invalid(Problem::Inconsistent(format!(
                "{} cells for a {} x {} grid",
                self.data.len(),
                self.info.width,
                self.info.height
            ))));
        }
        if let Some(i) = self.data.iter().position(|&v| !(-1..=100).contains(&v)) {
            return Err(data.invalid(Problem::OutOfRange(format!(
                "cell {i} is {}, not -1 or 0..=100",
                self.data[i]
            ))));
        }
        Ok(())
    }
);
