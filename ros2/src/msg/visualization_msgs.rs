//! `visualization_msgs`: RViz markers, with the texture and mesh fields (Humble's `Marker` has
//! the same fields, so the same CDR, but not the `ARROW_STRIP` shape, and no type hashes).

use serde::{Deserialize, Serialize};

use super::builtin_interfaces::Duration;
use super::geometry_msgs::{Point, Pose, Vector3};
use super::sensor_msgs::CompressedImage;
use super::std_msgs::{ColorRGBA, Header};
use super::{each, ros_message};
use crate::cdr::{elements, finite32, string};
use crate::error::Problem;

/// A texture coordinate of a mesh vertex.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[allow(clippy::upper_case_acronyms)]
pub struct UVCoordinate {
    /// u.
    pub u: f32,
    /// v.
    pub v: f32,
}

/// A mesh file carried inline.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MeshFile {
    /// Its name, whose extension gives the format.
    pub filename: String,
    /// Its bytes.
    pub data: Vec<u8>,
}

/// One shape for RViz. `type_` and `action` take the associated constants.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    /// Frame and stamp.
    pub header: Header,
    /// Namespace; (`ns`, `id`) identifies a marker for modification and deletion.
    pub ns: String,
    /// Id within the namespace.
    pub id: i32,
    /// Shape, one of [`Marker::ARROW`] ..= [`Marker::ARROW_STRIP`].
    #[serde(rename = "type")]
    pub type_: i32,
    /// [`Marker::ADD`] (= MODIFY), [`Marker::DELETE`] or [`Marker::DELETEALL`].
    pub action: i32,
    /// Pose of the shape.
    pub pose: Pose,
    /// Size (m) along each axis.
    pub scale: Vector3,
    /// Colour of the whole shape.
    pub color: ColorRGBA,
    /// How long the marker lasts; zero is forever.
    pub lifetime: Duration,
    /// Whether RViz re-transforms it every frame.
    pub frame_locked: bool,
    /// Points of line, list and point shapes (m).
    pub points: Vec<Point>,
    /// Empty, or one colour per point.
    pub colors: Vec<ColorRGBA>,
    /// Texture resource URI.
    pub texture_resource: String,
    /// Inline texture.
    pub texture: CompressedImage,
    /// Texture coordinates, one per point when a texture is used.
    pub uv_coordinates: Vec<UVCoordinate>,
    /// Text of [`Marker::TEXT_VIEW_FACING`].
    pub text: String,
    /// Mesh resource URI of [`Marker::MESH_RESOURCE`].
    pub mesh_resource: String,
    /// Inline mesh.
    pub mesh_file: MeshFile,
    /// Whether the mesh's own materials are used.
    pub mesh_use_embedded_materials: bool,
}

impl Marker {
    /// Shape: arrow.
    pub const ARROW: i32 = 0;
    /// Shape: cube.
    pub const CUBE: i32 = 1;
    /// Shape: sphere.
    pub const SPHERE: i32 = 2;
    /// Shape: cylinder.
    pub const CYLINDER: i32 = 3;
    /// Shape: line strip through `points`.
    pub const LINE_STRIP: i32 = 4;
    /// Shape: line segments between pairs of `points`.
    pub const LINE_LIST: i32 = 5;
    /// Shape: a cube at each point.
    pub const CUBE_LIST: i32 = 6;
    /// Shape: a sphere at each point.
    pub const SPHERE_LIST: i32 = 7;
    /// Shape: points.
    pub const POINTS: i32 = 8;
    /// Shape: text facing the camera.
    pub const TEXT_VIEW_FACING: i32 = 9;
    /// Shape: a mesh.
    pub const MESH_RESOURCE: i32 = 10;
    /// Shape: triangles from `points`.
    pub const TRIANGLE_LIST: i32 = 11;
    /// Shape: arrows along `points`.
    pub const ARROW_STRIP: i32 = 12;
    /// Action: add or modify.
    pub const ADD: i32 = 0;
    /// Action: modify (the same as add).
    pub const MODIFY: i32 = 0;
    /// Action: delete this marker.
    pub const DELETE: i32 = 2;
    /// Action: delete every marker of the display (or the namespace).
    pub const DELETEALL: i32 = 3;
}

/// A batch of markers.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MarkerArray {
    /// The markers.
    pub markers: Vec<Marker>,
}

ros_message!(
    UVCoordinate,
    "visualization_msgs",
    "RIHS01_f27f7ed21fe360c6066944f856b801a0c0d1e94e815b6886444b42d90b196a26",
    |self, path, _limits| {
        finite32(&path.field("u"), self.u)?;
        finite32(&path.field("v"), self.v)
    }
);

ros_message!(
    MeshFile,
    "visualization_msgs",
    "RIHS01_7710ece15a148fb7c9b546364cfb215bb06098087bd6394fe5b73a493508f8c4",
    |self, path, limits| {
        string(&path.field("filename"), &self.filename, limits)?;
        elements(&path.field("data"), self.data.len(), limits)
    }
);

ros_message!(
    Marker,
    "visualization_msgs",
    "RIHS01_45b13ccf791f225962bf74e746f9644518855d783a6f42ba0cc14fde2b4f3ce0",
    |self, path, limits| {
        self.header.validate_at(&path.field("header"), limits)?;
        string(&path.field("ns"), &self.ns, limits)?;
        if !(Marker::ARROW..=Marker::ARROW_STRIP).contains(&self.type_) {
            return Err(path
                .field("type")
                .invalid(Problem::OutOfRange(format!("unknown shape {}", self.type_))));
        }
        if ![Marker::ADD, Marker::DELETE, Marker::DELETEALL].contains(&self.action) {
            return Err(path.field("action").invalid(Problem::OutOfRange(format!(
                "unknown action {}",
                self.action
            ))));
        }
        self.pose.validate_at(&path.field("pose"), limits)?;
        self.scale.validate_at(&path.field("scale"), limits)?;
        self.color.validate_at(&path.field("color"), limits)?;
        self.lifetime.validate_at(&path.field("lifetime"), limits)?;
        each(&path.field("points"), &self.points, limits)?;
        each(&path.field("colors"), &self.colors, limits)?;
        string(
            &path.field("texture_resource"),
            &self.texture_resource,
            limits,
        )?;
        self.texture.validate_at(&path.field("texture"), limits)?;
        each(&path.field("uv_coordinates"), &self.uv_coordinates, limits)?;
        string(&path.field("text"), &self.text, limits)?;
        string(&path.field("mesh_resource"), &self.mesh_resource, limits)?;
        self.mesh_file.validate_at(&path.field("mesh_file"), limits)
    }
);

ros_message!(
    MarkerArray,
    "visualization_msgs",
    "RIHS01_86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf",
    |self, path, limits| { each(&path.field("markers"), &self.markers, limits) }
);
