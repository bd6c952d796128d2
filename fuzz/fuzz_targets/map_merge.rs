//! Structured operations on two occupancy maps: core tile deltas (valid or not), scans, digest
//! sync between the maps (`missing_from` / `newer_than`) and re-sent old deltas. Both maps are
//! compared with their reference models after every operation (`src/map.rs`), and at the end
//! replaying everything each map took into an empty map gives the same map.
#![no_main]

use arbitrary::Arbitrary;
use cairn_core::fleet::RobotId;
use cairn_core::occupancy::{MapLimits, Scan, TILE_CELLS, TileDelta, TileKey};
use cairn_fuzz::map::CheckedMap;
use libfuzzer_sys::fuzz_target;

#[derive(Debug, Arbitrary)]
enum TileSel {
    /// One of the 3×3 tiles around the origin.
    Near(u8),
    /// Any coordinates (mostly out of range).
    Any(i32, i32),
}

#[derive(Debug, Arbitrary)]
enum VersionSel {
    Small(u8),
    /// `u64::MAX - n`: the end of a layer clock.
    Top(u8),
    Any(u64),
}

#[derive(Debug, Arbitrary)]
enum Cells {
    Uniform(i16),
    /// A few cells set on a blank tile.
    Sparse(Vec<(u16, i16)>),
    /// `a + i·b` (wrapping).
    Ramp(i16, i16),
    /// The wrong number of cells.
    WrongLen(u16),
}

#[derive(Debug, Arbitrary)]
enum Op {
    Delta {
        to_b: bool,
        robot: u8,
        tile: TileSel,
        version: VersionSel,
        cells: Cells,
        /// Fold the values into the clamp range (else raw, often rejected).
        fit: bool,
    },
    Scan {
        to_b: bool,
        robot: u8,
        x: i8,
        y: i8,
        yaw: u8,
        range_max: u8,
        ranges: Vec<u8>,
    },
    /// Brings one map up to date with the other by digest.
    Sync { b_from_a: bool },
    /// Sends a delta one map already took to either map again.
    Resend {
        to_b: bool,
        from_b: bool,
        index: u16,
    },
}

#[derive(Debug, Arbitrary)]
struct Input {
    small_limits: Option<(u8, u8)>,
    ops: Vec<Op>,
}

fn fit(v: i16, (min, max): (i16, i16), fit: bool) -> i16 {
    if fit {
        let span = i32::from(max) - i32::from(min) + 1;
        (i32::from(min) + (i32::from(v) - i32::from(min)).rem_euclid(span)) as i16
    } else {
        v
    }
}

fn cells(c: &Cells, range: (i16, i16), f: bool) -> Box<[i16]> {
    let v = match c {
        Cells::Uniform(v) => vec![fit(*v, range, f); TILE_CELLS],
        Cells::Sparse(set) => {
            let mut out = vec![0i16; TILE_CELLS];
            for &(i, v) in set.iter().take(64) {
                out[usize::from(i) % TILE_CELLS] = fit(v, range, f);
            }
            out
        }
        Cells::Ramp(a, b) => (0..TILE_CELLS as i16)
            .map(|i| fit(a.wrapping_add(i.wrapping_mul(*b)), range, f))
            .collect(),
        Cells::WrongLen(n) => vec![0; usize::from(*n) % (2 * TILE_CELLS)],
    };
    v.into_boxed_slice()
}

fn scan(range_max: u8, ranges: &[u8]) -> Scan {
    let n = ranges.len().clamp(1, 720);
    let ranges: Vec<f32> = (0..n)
        .map(|i| match ranges.get(i).copied().unwrap_or(0) {
            0 => f32::NAN,
            1 => f32::INFINITY,
            2 => f32::NEG_INFINITY,
            b => f32::from(b) * 0.05,
        })
        .collect();
    Scan {
        angle_min: -std::f64::consts::PI,
        angle_increment: std::f64::consts::TAU / n as f64,
        range_min: 0.0,
        range_max: 0.5 + f64::from(range_max) * 0.05,
        ranges,
    }
}

fuzz_target!(|input: Input| {
    let limits = match input.small_limits {
        Some((r, t)) => MapLimits {
            max_robots: 1 + usize::from(r % 4),
            max_layer_tiles: 1 + usize::from(t % 12),
            // A small extent too, so refusals at its edge are exercised.
            max_tile: if t & 0x80 != 0 {
                2
            } else {
                cairn_core::occupancy::MAX_TILE_COORD
            },
        },
        None => MapLimits::default(),
    };
    let mut maps = [CheckedMap::new(limits), CheckedMap::new(limits)];
    for op in input.ops.iter().take(48) {
        match op {
            Op::Delta {
                to_b,
                robot,
                tile,
                version,
                cells: c,
                fit: f,
            } => {
                let m = &mut maps[usize::from(*to_b)];
                let tile = match *tile {
                    TileSel::Near(i) => TileKey {
                        x: i32::from(i % 3) - 1,
                        y: i32::from(i / 3 % 3) - 1,
                    },
                    TileSel::Any(x, y) => TileKey { x, y },
                };
                let version = match *version {
                    VersionSel::Small(v) => u64::from(v),
                    VersionSel::Top(n) => u64::MAX - u64::from(n),
                    VersionSel::Any(v) => v,
                };
                let d = TileDelta {
                    robot: RobotId(u32::from(robot % 5)),
                    tile,
                    version,
                    cells: cells(c, m.range(), *f),
                };
                let _ = m.apply(&d);
            }
            Op::Scan {
                to_b,
                robot,
                x,
                y,
                yaw,
                range_max,
                ranges,
            } => {
                let pose = [
                    f64::from(*x) * 0.25,
                    f64::from(*y) * 0.25,
                    f64::from(*yaw) / 255.0 * std::f64::consts::TAU - std::f64::consts::PI,
                ];
                let _ = maps[usize::from(*to_b)].scan(
                    RobotId(u32::from(robot % 5)),
                    pose,
                    &scan(*range_max, ranges),
                );
            }
            Op::Sync { b_from_a } => {
                let (dst, src) = if *b_from_a { (1, 0) } else { (0, 1) };
                let src_digest = maps[src].map.digest();
                let want = maps[dst].map.missing_from(&src_digest);
                let send = maps[src].map.newer_than(&maps[dst].map.digest());
                let sent: Vec<_> = send.iter().map(|d| (d.robot, d.tile, d.version)).collect();
                let wanted: Vec<_> = want.iter().map(|e| (e.robot, e.tile, e.version)).collect();
                assert_eq!(sent, wanted, "newer_than and missing_from disagree");
                let mut all_ok = true;
                for d in &send {
                    all_ok &= maps[dst].apply(d).is_ok();
                }
                if all_ok {
                    assert!(
                        maps[dst].map.missing_from(&src_digest).is_empty(),
                        "still missing tiles after a sync"
                    );
                }
            }
            Op::Resend {
                to_b,
                from_b,
                index,
            } => {
                let src = &maps[usize::from(*from_b)].taken;
                if !src.is_empty() {
                    let d = src[usize::from(*index) % src.len()].clone();
                    let _ = maps[usize::from(*to_b)].apply(&d);
                }
            }
        }
    }
    for m in &maps {
        m.check_all();
    }
});
