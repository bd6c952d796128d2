//! Encode and decode-with-validation costs of the messages on the hot paths: a 720-beam scan, a
//! 64×64 map tile (raw and RLE), a 50-target bid and a 10 000-tile digest.
#![allow(clippy::unwrap_used)]

use std::hint::black_box;

use cairn_proto::v1::*;
use cairn_proto::{decode, encode};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};

fn header() -> Option<Header> {
    Some(Header::new(SenderKind::Robot, 3, 1, 100.0))
}

fn scan() -> LaserScan {
    LaserScan {
        header: header(),
        robot: 3,
        angle_min: -std::f64::consts::PI,
        angle_increment: std::f64::consts::TAU / 720.0,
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
        sensor_offset: None,
    }
}

fn tile(cells: &[i8]) -> TileDelta {
    let mut t = TileDelta {
        header: header(),
        layer: 3,
        tile_x: 4,
        tile_y: -2,
        version: 17,
        geometry: Some(TileGeometry {
            resolution: 0.05,
            tile_size: 64,
            origin_x: 0.0,
            origin_y: 0.0,
            logodds_scale: 0.05,
        }),
        ..Default::default()
    };
    t.set_cells(cells);
    t
}

fn bid() -> BidReport {
    BidReport {
        header: header(),
        objective: 1,
        robot: 3,
        epoch: 1,
        round: 10,
        map_stamp: 99.0,
        position: Some(Point2D { x: 1.0, y: 2.0 }),
        targets: (0..50)
            .map(|i| BidTarget {
                id: i,
                centroid: Some(Point2D {
                    x: f64::from(i),
                    y: 3.0,
                }),
                viewpoint: Some(Point2D {
                    x: f64::from(i),
                    y: 2.5,
                }),
                size: 20 + i,
                information_gain: 150.0,
                path_cost: 10.0 + f64::from(i),
                utility: 140.0 - f64::from(i),
            })
            .collect(),
    }
}

fn digest() -> MapDigest {
    MapDigest {
        header: header(),
        holder: 3,
        tiles: (0..10_000)
            .map(|i| TileVersion {
                layer: i / 1000,
                tile_x: (i % 1000) as i32 - 500,
                tile_y: 7,
                version: 1 + u64::from(i),
            })
            .collect(),
    }
}

fn bench<M: cairn_proto::WireMessage>(c: &mut Criterion, name: &str, msg: &M) {
    let bytes = encode(msg);
    let mut g = c.benchmark_group(name);
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_function("encode", |b| b.iter(|| encode(black_box(msg))));
    g.bench_function("decode_validate", |b| {
        b.iter(|| decode::<M>(black_box(&bytes)).unwrap())
    });
    g.finish();
}

fn messages(c: &mut Criterion) {
    bench(c, "scan_720", &scan());
    // A mapped tile: free space with a wall and unknown corners (the RLE-friendly common case).
    let mapped: Vec<i8> = (0..4096)
        .map(|i| {
            if i % 64 == 40 {
                80
            } else if i < 600 {
                0
            } else {
                -40
            }
        })
        .collect();
    let t = tile(&mapped);
    assert_eq!(t.encoding, CellEncoding::I8Rle as i32);
    bench(c, "tile_64_rle", &t);
    c.bench_function("tile_64_rle/cells_i8", |b| {
        b.iter(|| black_box(&t).cells_i8().unwrap())
    });
    // Noisy cells defeat RLE: the raw encoding.
    let noisy: Vec<i8> = (0..4096)
        .map(|i: i32| ((i * 37) % 255 - 127) as i8)
        .collect();
    let t = tile(&noisy);
    assert_eq!(t.encoding, CellEncoding::I8 as i32);
    bench(c, "tile_64_raw", &t);
    bench(c, "bid_50", &bid());
    bench(c, "digest_10k", &digest());
}

criterion_group!(benches, messages);
criterion_main!(benches);
