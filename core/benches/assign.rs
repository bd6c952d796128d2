//! Criterion benchmarks for the assignment solver. Run with `cargo bench -p cairn-core --bench assign`.
#![allow(clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};

fn bench_placeholder(_c: &mut Criterion) {}

criterion_group!(benches, bench_placeholder);
criterion_main!(benches);
