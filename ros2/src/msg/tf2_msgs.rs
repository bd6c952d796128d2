//! `tf2_msgs`: what `/tf` and `/tf_static` carry.

use serde::{Deserialize, Serialize};

use super::geometry_msgs::TransformStamped;
use super::{each, ros_message};

/// A batch of transforms (`/tf`: dynamic, e.g. `map → odom`, `odom → base_link`;
/// `/tf_static`: fixed mountings, e.g. `base_link → laser`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[allow(clippy::upper_case_acronyms)]
pub struct TFMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

ros_message!(
    TFMessage,
    "tf2_msgs",
    "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
    |self, path, limits| { each(&path.field("transforms"), &self.transforms, limits) }
);
