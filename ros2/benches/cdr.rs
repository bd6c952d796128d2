//! CDR encode and decode-with-validation costs of the ROS 2 messages on Cairn's hot paths: a
//! 720-beam scan and an odometry message in, a 1000 × 1000 map and a 100-marker array out.
#![allow(clippy::unwrap_used)]

use std::hint::black_box;

use cairn_ros2::msg::geometry_msgs::Point;
use cairn_ros2::msg::nav_msgs::{MapMetaData, OccupancyGrid, Odometry};
use cairn_ros2::msg::sensor_msgs::LaserScan;
use cairn_ros2::msg::std_msgs::Header;
use cairn_ros2::msg::visualization_msgs::{Marker, MarkerArray};
use cairn_ros2::{Limits, Message, decode, encode};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};

fn header(frame: &str) -> Header {
    Header {
        frame_id: frame.into(),
        ..Header::default()
    }
}

fn scan() -> LaserScan {
    LaserScan {
        header: header("base_scan"),
        angle_min: -std::f32::consts::PI,
        angle_max: std::f32::consts::PI,
        angle_increment: std::f32::consts::TAU / 720.0,
        range_min: 0.1,
        range_max: 12.0,
        ranges: (0..720)
            .map(|i| {
                if i % 7 == 0 {
                    f32::INFINITY
                } else {
                    1.0 + (i % 50) as f32 * 0.2
                }
            })
            .collect(),
        ..LaserScan::default()
    }
}

fn map() -> OccupancyGrid {
    OccupancyGrid {
        header: header("map"),
        info: MapMetaData {
            resolution: 0.05,
            width: 1000,
            height: 1000,
            ..MapMetaData::default()
        },
        data: (0..1_000_000).map(|i| [-1, 0, 100][i % 3]).collect(),
    }
}

fn markers() -> MarkerArray {
    MarkerArray {
        markers: (0..100)
            .map(|i| Marker {
                header: header("map"),
                ns: "frontiers".into(),
                id: i,
                type_: Marker::POINTS,
                points: (0..20)
                    .map(|j| Point {
                        x: f64::from(j),
                        y: f64::from(i),
                        z: 0.0,
                    })
                    .collect(),
                ..Marker::default()
            })
            .collect(),
    }
}

fn bench_one<M: Message>(c: &mut Criterion, name: &str, msg: &M) {
    let limits = Limits::default();
    let bytes = encode(msg).unwrap();
    let mut g = c.benchmark_group(name);
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_function("encode", |b| b.iter(|| encode(black_box(msg)).unwrap()));
    g.bench_function("decode", |b| {
        b.iter(|| decode::<M>(black_box(&bytes), &limits).unwrap())
    });
    g.finish();
}

fn benches(c: &mut Criterion) {
    bench_one(c, "laser_scan_720", &scan());
    bench_one(
        c,
        "odometry",
        &Odometry {
            header: header("odom"),
            ..Odometry::default()
        },
    );
    bench_one(c, "occupancy_grid_1000x1000", &map());
    bench_one(c, "marker_array_100x20", &markers());
}

criterion_group!(cdr, benches);
criterion_main!(cdr);
