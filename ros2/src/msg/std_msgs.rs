//! `std_msgs`: headers and colours.

use serde::{Deserialize, Serialize};

use super::builtin_interfaces::Time;
use super::ros_message;
use crate::cdr::{finite32, string};

/// Stamp and coordinate frame of the data that follows it.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Header {
    /// When the data was taken.
    pub stamp: Time,
    /// The frame the data is expressed in (`map`, `odom`, `base_link`, `laser`, …).
    pub frame_id: String,
}

/// A colour with alpha, each component in `[0, 1]` by convention (not enforced).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[allow(clippy::upper_case_acronyms)]
pub struct ColorRGBA {
    /// Red.
    pub r: f32,
    /// Green.
    pub g: f32,
    /// Blue.
    pub b: f32,
    /// Alpha (0 transparent, 1 opaque).
    pub a: f32,
}

ros_message!(
    Header,
    "std_msgs",
    "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01",
    |self, path, limits| {
        self.stamp.validate_at(&path.field("stamp"), limits)?;
        string(&path.field("frame_id"), &self.frame_id, limits)
    }
);

ros_message!(
    ColorRGBA,
    "std_msgs",
    "RIHS01_77a7a5b9ae477306097665106e0413ba74440245b1f3d0c6d6405fe5c7813fe8",
    |self, path, _limits| {
        finite32(&path.field("r"), self.r)?;
        finite32(&path.field("g"), self.g)?;
        finite32(&path.field("b"), self.b)?;
        finite32(&path.field("a"), self.a)
    }
);
