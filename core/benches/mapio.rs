//! Map loading and saving on the repository's real maps. Run with
//! `cargo bench -p cairn-core --bench mapio`.
#![allow(clippy::unwrap_used)]

use std::hint::black_box;
use std::path::{Path, PathBuf};

use cairn_core::mapio::{load_map, save_ros};
use criterion::{Criterion, criterion_group, criterion_main};

fn maps() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../maps")
}

fn bench_load(c: &mut Criterion) {
    let cases: [(&str, &str, Option<f64>); 5] = [
        (
            "A5 warehouse 1536x1504 P5",
            "aws-robomaker-small-warehouse-world/maps/002/map.yaml",
            None,
        ),
        (
            "A8 stata 1730x1300 PNG",
            "f1tenth_gym/gym/f110_gym/envs/maps/stata_basement.yaml",
            None,
        ),
        (
            "A9 levine 692x836 P2",
            "f1tenth_simulator/maps/levinelobby.yaml",
            None,
        ),
        (
            "A6 willow 1165x945 bare P5",
            "navigation_tutorials/navigation_stage/stage_config/maps/willow-full-0.05.pgm",
            Some(0.05),
        ),
        (
            "A14 AR0603SR 512x512 .map",
            "pibt2_movingai/map/AR0603SR.map",
            None,
        ),
    ];
    let mut group = c.benchmark_group("load_map");
    group.sample_size(10);
    for (name, rel, resolution) in cases {
        let path = maps().join(rel);
        group.bench_function(name, |b| {
            b.iter(|| load_map(black_box(&path), resolution).unwrap())
        });
    }
    group.finish();
}

fn bench_save(c: &mut Criterion) {
    let map = load_map(
        &maps().join("aws-robomaker-small-warehouse-world/maps/002/map.yaml"),
        None,
    )
    .unwrap();
    let dir = std::env::temp_dir().join(format!("cairn-mapio-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("warehouse.yaml");
    let mut group = c.benchmark_group("save_ros");
    group.sample_size(10);
    group.bench_function("A5 warehouse 1536x1504", |b| {
        b.iter(|| save_ros(black_box(&map.grid), &out).unwrap())
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench_load, bench_save);
criterion_main!(benches);
