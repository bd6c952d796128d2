//! The golden samples, field for field the same as `samples()` in `tests/golden/gen.py`.
//! Floats that rosbags stores as float32 are written as f64 literals converted with `as f32`,
//! the rounding Python's float → numpy.float32 conversion does.

use cairn_ros2::msg::builtin_interfaces::{Duration, Time};
use cairn_ros2::msg::geometry_msgs::{
    Point, Pose, PoseStamped, PoseWithCovariance, Quaternion, Transform, TransformStamped, Twist,
    TwistStamped, TwistWithCovariance, Vector3,
};
use cairn_ros2::msg::nav_msgs::{MapMetaData, OccupancyGrid, Odometry};
use cairn_ros2::msg::sensor_msgs::{CompressedImage, LaserScan};
use cairn_ros2::msg::std_msgs::{ColorRGBA, Header};
use cairn_ros2::msg::tf2_msgs::TFMessage;
use cairn_ros2::msg::visualization_msgs::{Marker, MarkerArray, MeshFile, UVCoordinate};
use cairn_ros2::{Error, Limits, Message};

type Encode = Box<dyn Fn() -> Result<Vec<u8>, Error>>;
type Validate = Box<dyn Fn(&Limits) -> Result<(), Error>>;
type DecodeDebug = Box<dyn Fn(&[u8], &Limits) -> Result<String, Error>>;

/// One sample, type-erased: its name and type, and what the tests do with it.
pub struct Sample {
    pub name: &'static str,
    pub type_name: &'static str,
    pub encode: Encode,
    pub validate: Validate,
    /// Decodes bytes and renders the message with `{:?}` (NaN-safe comparison).
    pub decode_debug: DecodeDebug,
    pub debug: String,
}

fn sample<M: Message + std::fmt::Debug + Clone + 'static>(name: &'static str, m: M) -> Sample {
    let (a, b) = (m.clone(), m.clone());
    Sample {
        name,
        type_name: M::TYPE_NAME,
        debug: format!("{m:?}"),
        encode: Box::new(move || cairn_ros2::encode(&a)),
        validate: Box::new(move |l| b.validate(l)),
        decode_debug: Box::new(|bytes, l| {
            cairn_ros2::decode::<M>(bytes, l).map(|m| format!("{m:?}"))
        }),
    }
}

fn f(x: f64) -> f32 {
    x as f32
}

fn time(sec: i32, nanosec: u32) -> Time {
    Time { sec, nanosec }
}

fn header(sec: i32, nanosec: u32, frame_id: &str) -> Header {
    Header {
        stamp: time(sec, nanosec),
        frame_id: frame_id.into(),
    }
}

fn point(x: f64, y: f64, z: f64) -> Point {
    Point { x, y, z }
}

fn vector3(x: f64, y: f64, z: f64) -> Vector3 {
    Vector3 { x, y, z }
}

fn pose(px: f64, py: f64, pz: f64, qz: f64, qw: f64) -> Pose {
    Pose {
        position: point(px, py, pz),
        orientation: Quaternion {
            x: 0.0,
            y: 0.0,
            z: qz,
            w: qw,
        },
    }
}

fn twist(vx: f64, wz: f64) -> Twist {
    Twist {
        linear: vector3(vx, 0.0, 0.0),
        angular: vector3(0.0, 0.0, wz),
    }
}

fn color(r: f64, g: f64, b: f64, a: f64) -> ColorRGBA {
    ColorRGBA {
        r: f(r),
        g: f(g),
        b: f(b),
        a: f(a),
    }
}

fn covariance(scale: f64) -> [f64; 36] {
    std::array::from_fn(|i| i as f64 * scale)
}

fn transform_stamped(
    sec: i32,
    parent: &str,
    child: &str,
    x: f64,
    y: f64,
    qz: f64,
    qw: f64,
) -> TransformStamped {
    TransformStamped {
        header: header(sec, 0, parent),
        child_frame_id: child.into(),
        transform: Transform {
            translation: vector3(x, y, 0.0),
            rotation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: qz,
                w: qw,
            },
        },
    }
}

fn compressed_image(format: &str, data: &[u8]) -> CompressedImage {
    CompressedImage {
        header: header(0, 0, ""),
        format: format.into(),
        data: data.to_vec(),
    }
}

fn mesh_file(filename: &str, data: &[u8]) -> MeshFile {
    MeshFile {
        filename: filename.into(),
        data: data.to_vec(),
    }
}

fn marker(
    ns: &str,
    id: i32,
    type_: i32,
    action: i32,
    points: Vec<Point>,
    colors: Vec<ColorRGBA>,
    text: &str,
) -> Marker {
    Marker {
        header: header(1_700_000_000, 5, "map"),
        ns: ns.into(),
        id,
        type_,
        action,
        pose: pose(1.5, -2.25, 0.0, 0.0, 1.0),
        scale: vector3(0.05, 0.05, 0.05),
        color: color(0.0, 1.0, 0.5, 0.75),
        lifetime: Duration {
            sec: 2,
            nanosec: 500_000_000,
        },
        frame_locked: false,
        points,
        colors,
        texture_resource: String::new(),
        texture: compressed_image("", &[]),
        uv_coordinates: Vec::new(),
        text: text.into(),
        mesh_resource: String::new(),
        mesh_file: mesh_file("", &[]),
        mesh_use_embedded_materials: true,
    }
}

fn meta() -> MapMetaData {
    MapMetaData {
        map_load_time: time(5, 6),
        resolution: f(0.05),
        width: 3,
        height: 2,
        origin: pose(-10.0, -10.0, 0.0, 0.0, 1.0),
    }
}

/// Every golden sample, in `gen.py`'s order.
pub fn all() -> Vec<Sample> {
    use std::f64::consts::PI;
    let (qz, qw) = (0.14943813247359922, 0.9887710779360422);
    let q = Quaternion {
        x: 0.0,
        y: 0.0,
        z: qz,
        w: qw,
    };
    vec![
        sample("time", time(1_735_689_600, 123_456_789)),
        sample(
            "duration",
            Duration {
                sec: -3,
                nanosec: 500_000_000,
            },
        ),
        sample("header", header(1_735_689_600, 5, "laser")),
        sample("header_empty_frame", header(0, 0, "")),
        sample("color", color(0.1, 0.2, 0.3, 1.0)),
        sample("point", point(1.0, -2.5, 1e-9)),
        sample("vector3", vector3(0.25, 0.0, -7.0)),
        sample("quaternion", q),
        sample("pose", pose(3.0, 4.0, 0.0, qz, qw)),
        sample(
            "pose_stamped",
            PoseStamped {
                header: header(12, 34, "map"),
                pose: pose(3.0, 4.0, 0.0, qz, qw),
            },
        ),
        sample("twist", twist(0.26, -1.82)),
        sample(
            "twist_stamped",
            TwistStamped {
                header: header(7, 8, "base_link"),
                twist: twist(0.1, 0.2),
            },
        ),
        sample(
            "transform",
            Transform {
                translation: vector3(0.1, 0.0, 0.2),
                rotation: q,
            },
        ),
        sample(
            "transform_stamped",
            transform_stamped(99, "odom", "base_link", 1.0, 2.0, qz, qw),
        ),
        sample(
            "pose_with_covariance",
            PoseWithCovariance {
                pose: pose(1.0, 2.0, 3.0, 0.0, 1.0),
                covariance: covariance(0.01),
            },
        ),
        sample(
            "twist_with_covariance",
            TwistWithCovariance {
                twist: twist(0.5, 0.1),
                covariance: covariance(-0.5),
            },
        ),
        sample(
            "odometry",
            Odometry {
                header: header(1_735_689_600, 999_999_999, "odom"),
                child_frame_id: "base_footprint".into(),
                pose: PoseWithCovariance {
                    pose: pose(-1.25, 0.5, 0.0, qz, qw),
                    covariance: covariance(0.001),
                },
                twist: TwistWithCovariance {
                    twist: twist(0.22, 0.0),
                    covariance: covariance(0.002),
                },
            },
        ),
        sample("map_meta_data", meta()),
        sample(
            "occupancy_grid",
            OccupancyGrid {
                header: header(20, 0, "map"),
                info: meta(),
                data: vec![-1, 0, 100, 50, -1, 0],
            },
        ),
        sample(
            "laser_scan",
            LaserScan {
                header: header(1_735_689_600, 1000, "base_scan"),
                angle_min: f(-PI),
                angle_max: f(PI),
                angle_increment: f(PI / 2.0),
                time_increment: f(0.0005),
                scan_time: f(0.2),
                range_min: f(0.12),
                range_max: f(3.5),
                ranges: vec![1.0, f32::INFINITY, f32::NAN, f32::NEG_INFINITY, 0.5],
                intensities: vec![],
            },
        ),
        sample(
            "laser_scan_intensities",
            LaserScan {
                header: header(3, 4, "laser"),
                angle_min: f(-0.5),
                angle_max: f(0.5),
                angle_increment: f(0.5),
                time_increment: 0.0,
                scan_time: f(0.1),
                range_min: 0.0,
                range_max: f(30.0),
                ranges: vec![2.0, 2.5, 3.0],
                intensities: vec![100.0, 0.0, 47.5],
            },
        ),
        sample(
            "compressed_image",
            compressed_image("png", &[137, 80, 78, 71, 13]),
        ),
        sample(
            "tf_message",
            TFMessage {
                transforms: vec![
                    transform_stamped(100, "map", "odom", 0.5, -0.5, 0.0, 1.0),
                    transform_stamped(100, "odom", "base_link", 1.0, 2.0, qz, qw),
                ],
            },
        ),
        sample("tf_message_empty", TFMessage { transforms: vec![] }),
        sample(
            "uv_coordinate",
            UVCoordinate {
                u: f(0.25),
                v: f(0.75),
            },
        ),
        sample("mesh_file", mesh_file("a.stl", &[1, 2, 3])),
        sample(
            "marker",
            marker(
                "frontiers",
                7,
                Marker::LINE_STRIP,
                Marker::ADD,
                vec![point(0.0, 0.0, 0.0), point(1.0, 1.0, 0.0)],
                vec![color(1.0, 0.0, 0.0, 1.0), color(0.0, 0.0, 1.0, 1.0)],
                "",
            ),
        ),
        sample(
            "marker_array",
            MarkerArray {
                markers: vec![
                    marker(
                        "goal",
                        0,
                        Marker::CYLINDER,
                        Marker::DELETEALL,
                        vec![],
                        vec![],
                        "",
                    ),
                    marker(
                        "goal",
                        1,
                        Marker::TEXT_VIEW_FACING,
                        Marker::ADD,
                        vec![],
                        vec![],
                        "robot 1",
                    ),
                ],
            },
        ),
    ]
}
