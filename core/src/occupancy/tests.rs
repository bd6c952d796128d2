//! Tests of scan insertion, the merge laws, sync and exports.

use std::collections::BTreeSet;

use proptest::prelude::*;

use super::*;
use crate::Cell;
use crate::raycast::traverse;

const A: RobotId = RobotId(1);
const B: RobotId = RobotId(2);

fn model() -> SensorModel {
    SensorModel {
        max_range: 4.0,
        ..SensorModel::default()
    }
}

fn map() -> OccupancyMap {
    OccupancyMap::with_model(0.1, [0.0, 0.0], model(), MapLimits::default()).unwrap()
}

fn q(map: &OccupancyMap) -> model::Quantized {
    map.model().quantize().unwrap()
}

fn scan(ranges: Vec<f32>) -> Scan {
    let n = ranges.len().max(1) as f64;
    Scan {
        angle_min: -std::f64::consts::PI,
        angle_increment: 2.0 * std::f64::consts::PI / n,
        range_min: 0.1,
        range_max: 5.0,
        ranges,
    }
}

fn one_beam(range: f32) -> Scan {
    Scan {
        angle_min: 0.0,
        angle_increment: 0.0,
        range_min: 0.1,
        range_max: 5.0,
        ranges: vec![range],
    }
}

/// Fixed-point fused value.
fn fx(m: &OccupancyMap, x: i64, y: i64) -> i32 {
    m.fused_fixed(x, y)
}

/// Everything observable about a map's content, for bit-for-bit comparisons.
fn snapshot(m: &OccupancyMap) -> (Vec<DigestEntry>, Vec<TileDelta>, Option<Vec<u32>>) {
    let digest = m.digest();
    let tiles = digest
        .iter()
        .map(|e| m.tile_delta(e.robot, e.tile).unwrap())
        .collect();
    let fused = m.tile_bounds().map(|r| {
        m.to_logodds(r)
            .unwrap()
            .data()
            .iter()
            .map(|v| v.to_bits())
            .collect()
    });
    (digest, tiles, fused)
}

#[test]
fn a_beam_frees_its_path_marks_its_end_and_nothing_beyond() {
    let mut m = map();
    let q = q(&m);
    // Robot at the centre of cell (0, 0) looking along +x, return at 1.0 m = cell 10.
    let up = m.insert_scan(A, [0.05, 0.05, 0.0], &one_beam(1.0)).unwrap();
    for x in 0..10 {
        assert_eq!(fx(&m, x, 0), i32::from(q.free), "cell {x}");
    }
    assert_eq!(fx(&m, 10, 0), i32::from(q.occ));
    for x in 11..60 {
        assert_eq!(fx(&m, x, 0), 0, "beyond the hit, cell {x}");
    }
    assert_eq!(fx(&m, 5, 1), 0);
    assert_eq!(
        up.dirty,
        CellRect {
            x0: 0,
            y0: 0,
            x1: 11,
            y1: 1
        }
    );
    assert_eq!(up.tiles, vec![TileKey { x: 0, y: 0 }]);
    assert_eq!(up.version, 1);
    assert_eq!(
        m.layer_logodds_at(A, 10, 0),
        f32::from(q.occ) / LOGODDS_SCALE
    );
    assert_eq!(m.layer_logodds_at(B, 10, 0), 0.0);
}

/// Three beams `angles` (radians) from the sensor at `from`, each ending on the line `y = wall`.
fn beams_to_wall(from: [f64; 2], angles: [f64; 3], wall: f64) -> Scan {
    let inc = angles[1] - angles[0];
    Scan {
        angle_min: angles[0],
        angle_increment: inc,
        range_min: 0.1,
        range_max: 5.0,
        ranges: angles
            .iter()
            .map(|a| ((wall - from[1]) / a.sin()) as f32)
            .collect(),
    }
}

/// Cells the middle beam of [`beams_to_wall`] crosses, in order, with the fused values after
/// inserting the scan into a map with `sigma`.
fn middle_beam(sigma: f64, from: [f64; 2], angles: [f64; 3], wall: f64) -> Vec<((i64, i64), i32)> {
    let mut m = OccupancyMap::with_model(
        0.1,
        [0.0, 0.0],
        SensorModel {
            angular_sigma: sigma,
            ..model()
        },
        MapLimits::default(),
    )
    .unwrap();
    m.insert_scan(
        A,
        [from[0], from[1], 0.0],
        &beams_to_wall(from, angles, wall),
    )
    .unwrap();
    let r = (wall - from[1]) / angles[1].sin();
    let end = [
        (from[0] + r * angles[1].cos()) / 0.1,
        (from[1] + r * angles[1].sin()) / 0.1,
    ];
    let mut cells = Vec::new();
    traverse([from[0] / 0.1, from[1] / 0.1], end, |x, y| {
        cells.push(((x, y), fx(&m, x, y)));
        true
    });
    cells
}

#[test]
fn a_grazing_beam_stops_clearing_where_a_heading_error_could_put_it_inside_the_wall() {
    let q = q(&map());
    // Beams at about 0.15 rad to a wall on the line y = 0.55 m (cell row 5): they end 3.3 m
    // away, meeting it at α ≈ 0.15 rad. A heading error of 2σ = 0.02 rad moves such an end
    // 0.07 m sideways, and the last 2σ·r / tan α ≈ 0.44 m of the beam could then lie inside
    // the wall.
    let (from, angles, wall) = ([0.05, 0.05], [0.14, 0.15, 0.16], 0.55);
    let wall_row = 5;
    let exact = middle_beam(0.0, from, angles, wall);
    let (&(hit, h), before) = exact.split_last().unwrap();
    assert_eq!(hit.1, wall_row);
    assert_eq!(h, i32::from(q.occ), "the hit cell {hit:?}");
    // Trusting the heading, the beam clears wall cells it runs through before its end cell
    // (the neighbours' hits are the only ones it leaves alone).
    assert!(
        before
            .iter()
            .any(|&((_, y), v)| y == wall_row && v == i32::from(q.free)),
        "{before:?}"
    );

    let r = (wall - from[1]) / angles[1].sin();
    let cut = 2.0 * 0.01 * r / angles[1].tan();
    assert!((0.4..0.5).contains(&cut), "{cut}");
    let careful = middle_beam(0.01, from, angles, wall);
    let (&(_, h), before) = careful.split_last().unwrap();
    assert_eq!(h, i32::from(q.occ), "the hit is still marked");
    for &((x, y), v) in before {
        assert!(
            !(y == wall_row && v == i32::from(q.free)),
            "wall cell {x},{y} cleared"
        );
        let centre = [(x as f64 + 0.5) * 0.1, (y as f64 + 0.5) * 0.1];
        let along = (centre[0] - from[0]).hypot(centre[1] - from[1]);
        if along < r - cut - 0.15 {
            assert_eq!(
                v,
                i32::from(q.free),
                "cell {x},{y} at {along:.2} m is cleared"
            );
        }
    }
}

#[test]
fn a_beam_meeting_a_wall_head_on_clears_its_whole_length() {
    let q = q(&map());
    // Beams at about 90° to a wall 2 m ahead (along +y): α ≈ 90°, nothing is cut.
    let (from, angles, wall) = ([0.05, 0.05], [1.56, 1.57, 1.58], 2.05);
    for sigma in [0.0, 0.01, 0.05] {
        let cells = middle_beam(sigma, from, angles, wall);
        let (&(_, h), before) = cells.split_last().unwrap();
        assert_eq!(h, i32::from(q.occ), "sigma {sigma}");
        assert!(
            before.iter().all(|&(_, v)| v == i32::from(q.free)),
            "sigma {sigma}: {before:?}"
        );
    }
}

#[test]
fn max_range_and_dropouts_clear_but_never_mark() {
    let q = q(&map());
    for r in [5.0f32, 7.0, f32::NAN, f32::INFINITY] {
        let mut m = map();
        m.insert_scan(A, [0.05, 0.05, 0.0], &one_beam(r)).unwrap();
        // Cleared to min(max_range 4 m, range_max 5 m) = 40 cells, nothing occupied.
        for x in 0..=40 {
            assert_eq!(fx(&m, x, 0), i32::from(q.free), "range {r}, cell {x}");
        }
        assert_eq!(fx(&m, 41, 0), 0, "range {r}");
    }
    // A return beyond max_range (4 m) but within range_max clears to max_range, no hit.
    let mut m = map();
    m.insert_scan(A, [0.05, 0.05, 0.0], &one_beam(4.5)).unwrap();
    assert!((0..=40).all(|x| fx(&m, x, 0) == i32::from(q.free)));
    assert_eq!(fx(&m, 45, 0), 0);
    // Dropouts leave the map alone when the model says so.
    let mut m = OccupancyMap::with_model(
        0.1,
        [0.0, 0.0],
        SensorModel {
            clear_on_dropout: false,
            ..model()
        },
        MapLimits::default(),
    )
    .unwrap();
    let up = m
        .insert_scan(A, [0.05, 0.05, 0.0], &one_beam(f32::NAN))
        .unwrap();
    assert!(up.dirty.is_empty() && up.tiles.is_empty());
    assert_eq!(m.bounds(), None);
}

#[test]
fn too_short_readings_are_ignored() {
    let mut m = map();
    for r in [0.05f32, -1.0, f32::NEG_INFINITY] {
        let up = m.insert_scan(A, [0.05, 0.05, 0.0], &one_beam(r)).unwrap();
        assert!(up.tiles.is_empty());
    }
    assert_eq!(m.bounds(), None);
    assert!(m.digest().is_empty());
}

#[test]
fn a_hit_beats_a_pass_through_in_the_same_scan_and_cells_update_once() {
    let mut m = map();
    let q = q(&m);
    // Beam 0 ends in cell (10, 0); beam 1 passes through it to cell (20, 0); beam 2 repeats 1.
    let s = Scan {
        angle_min: 0.0,
        angle_increment: 0.0,
        range_min: 0.1,
        range_max: 5.0,
        ranges: vec![1.0, 2.0, 2.0],
    };
    m.insert_scan(A, [0.05, 0.05, 0.0], &s).unwrap();
    assert_eq!(fx(&m, 10, 0), i32::from(q.occ));
    assert_eq!(fx(&m, 20, 0), i32::from(q.occ));
    assert_eq!(fx(&m, 15, 0), i32::from(q.free));
    assert_eq!(fx(&m, 3, 0), i32::from(q.free));
}

#[test]
fn repeated_scans_clamp() {
    let mut m = map();
    let q = q(&m);
    for i in 1..=20 {
        let up = m.insert_scan(A, [0.05, 0.05, 0.0], &one_beam(1.0)).unwrap();
        // Once both the free and the hit cells are clamped, nothing changes any more.
        if up.tiles.is_empty() {
            assert!(i > 4);
        }
    }
    assert_eq!(fx(&m, 10, 0), i32::from(q.max));
    assert_eq!(fx(&m, 5, 0), i32::from(q.min));
    assert!(m.layer_clock(A) < 20);
}

#[test]
fn the_map_grows_in_every_direction() {
    let mut m = map();
    for (i, pose) in [[-30.0, -30.0, 0.5], [40.0, -7.0, 2.0], [-3.0, 55.0, -1.0]]
        .into_iter()
        .enumerate()
    {
        let up = m.insert_scan(A, pose, &scan(vec![1.5; 90])).unwrap();
        assert!(!up.tiles.is_empty());
        assert_eq!(up.version, i as u64 + 1);
        let (cx, cy) = m.world_to_cell(pose[0], pose[1]);
        assert!(fx(&m, cx, cy) < 0, "robot cell free at {pose:?}");
        assert!(up.dirty.contains(cx, cy));
    }
    let b = m.bounds().unwrap();
    assert!(b.x0 < -300 && b.y0 < -300 && b.x1 > 400 && b.y1 > 550);
    let tb = m.tile_bounds().unwrap();
    assert!(tb.contains_rect(&b));
}

#[test]
fn sensor_offset_moves_the_beam_origin() {
    let mut m = OccupancyMap::with_model(
        0.1,
        [0.0, 0.0],
        SensorModel {
            sensor_offset: [0.0, 1.0, 0.0],
            ..model()
        },
        MapLimits::default(),
    )
    .unwrap();
    // Robot at (0.05, 0.05) facing +y: the laser sits 1 m to its left, at x = -0.95.
    m.insert_scan(A, [0.05, 0.05, std::f64::consts::FRAC_PI_2], &one_beam(1.0))
        .unwrap();
    let (lx, ly) = m.world_to_cell(-0.95, 0.05);
    assert!(fx(&m, lx, ly) < 0);
    assert!(fx(&m, lx, ly + 10) > 0);
    assert_eq!(fx(&m, 0, 0), 0);
}

#[test]
fn bad_input_is_refused_and_changes_nothing() {
    let mut m = map();
    m.insert_scan(A, [0.0, 0.0, 0.0], &scan(vec![2.0; 36]))
        .unwrap();
    let before = snapshot(&m);
    assert!(matches!(
        m.insert_scan(A, [f64::NAN, 0.0, 0.0], &scan(vec![1.0])),
        Err(OccupancyError::InvalidPose(_))
    ));
    let mut s = scan(vec![1.0]);
    s.angle_increment = f64::INFINITY;
    assert!(matches!(
        m.insert_scan(A, [0.0; 3], &s),
        Err(OccupancyError::InvalidScan(_))
    ));
    s.angle_increment = 1e308;
    s.ranges = vec![1.0; 4];
    assert!(matches!(
        m.insert_scan(A, [0.0; 3], &s),
        Err(OccupancyError::InvalidScan(_))
    ));
    assert!(matches!(
        m.insert_scan(A, [1e308, 0.0, 0.0], &scan(vec![1.0])),
        Err(OccupancyError::InvalidPose(_))
    ));
    assert!(matches!(
        m.insert_scan(A, [1e12, 0.0, 0.0], &scan(vec![1.0])),
        Err(OccupancyError::TileOutOfRange { .. })
    ));
    let good = m.tile_delta(A, TileKey { x: 0, y: 0 }).unwrap();
    let mut short = good.clone();
    short.cells = vec![0; 10].into_boxed_slice();
    short.version += 1;
    assert_eq!(
        m.apply_delta(&short),
        Err(OccupancyError::CellCount {
            expected: TILE_CELLS,
            got: 10
        })
    );
    let mut far = good.clone();
    far.tile = TileKey {
        x: MAX_TILE_COORD + 1,
        y: 0,
    };
    assert!(matches!(
        m.apply_delta(&far),
        Err(OccupancyError::TileOutOfRange { .. })
    ));
    // A map with an extent of ±2 tiles refuses what lies beyond before anything grows.
    let mut small = OccupancyMap::with_model(
        0.1,
        [0.0, 0.0],
        model(),
        MapLimits::default().with_extent(12.8, 0.1),
    )
    .unwrap();
    assert_eq!(small.limits().max_tile, 2);
    let mut near = good.clone();
    near.tile = TileKey { x: -2, y: 2 };
    assert!(small.apply_delta(&near).is_ok());
    let mut outside = good.clone();
    outside.tile = TileKey { x: 0, y: -3 };
    assert_eq!(
        small.apply_delta(&outside),
        Err(OccupancyError::TileOutOfRange {
            x: 0,
            y: -3,
            limit: 2
        })
    );
    assert!(matches!(
        small.insert_scan(A, [20.0, 0.0, 0.0], &scan(vec![1.0])),
        Err(OccupancyError::TileOutOfRange { limit: 2, .. })
    ));
    assert_eq!(small.digest().len(), 1);
    let mut zero = good.clone();
    zero.robot = B;
    zero.version = 0;
    assert_eq!(m.apply_delta(&zero), Err(OccupancyError::ZeroVersion));
    let mut hot = good.clone();
    hot.version += 1;
    hot.cells[7] = i16::MAX;
    assert!(matches!(
        m.apply_delta(&hot),
        Err(OccupancyError::ValueOutOfRange {
            index: 7,
            value: i16::MAX,
            ..
        })
    ));
    assert_eq!(snapshot(&m), before);
}

#[test]
fn limits_are_enforced() {
    let limits = MapLimits {
        max_robots: 1,
        max_layer_tiles: 200,
        ..MapLimits::default()
    };
    let mut m = OccupancyMap::with_model(0.1, [0.0, 0.0], model(), limits).unwrap();
    m.insert_scan(A, [0.0; 3], &scan(vec![2.0; 8])).unwrap();
    assert_eq!(
        m.insert_scan(B, [0.0; 3], &scan(vec![2.0; 8])),
        Err(OccupancyError::TooManyRobots { limit: 1 })
    );
    let mut d = m.tile_delta(A, TileKey { x: 0, y: 0 }).unwrap();
    d.robot = B;
    assert_eq!(
        m.apply_delta(&d),
        Err(OccupancyError::TooManyRobots { limit: 1 })
    );
    let mut far = 0;
    let err = loop {
        far += 10;
        match m.insert_scan(A, [far as f64, 0.0, 0.0], &scan(vec![2.0; 8])) {
            Ok(_) => continue,
            Err(e) => break e,
        }
    };
    assert_eq!(err, OccupancyError::TooManyTiles { limit: 200 });
}

#[test]
fn invalid_models_are_refused() {
    let bad = [
        SensorModel {
            l_occ: -0.1,
            ..model()
        },
        SensorModel {
            l_free: 0.2,
            ..model()
        },
        SensorModel {
            l_max: 100.0,
            ..model()
        },
        SensorModel {
            l_min: f64::NAN,
            ..model()
        },
        SensorModel {
            max_range: 0.0,
            ..model()
        },
        SensorModel {
            max_range: 1e6,
            ..model()
        },
        SensorModel {
            angular_sigma: -0.01,
            ..model()
        },
        SensorModel {
            angular_sigma: f64::NAN,
            ..model()
        },
    ];
    for m in bad {
        assert!(
            matches!(
                OccupancyMap::with_model(0.1, [0.0, 0.0], m, MapLimits::default()),
                Err(OccupancyError::InvalidParameter { .. })
            ),
            "{m:?}"
        );
    }
    assert!(matches!(
        OccupancyMap::new(0.0, [0.0, 0.0]),
        Err(OccupancyError::InvalidGeometry { .. })
    ));
}

#[test]
fn two_robots_are_summed_and_clamped() {
    let mut m = map();
    let q = q(&m);
    m.insert_scan(A, [0.05, 0.05, 0.0], &one_beam(1.0)).unwrap();
    m.insert_scan(B, [0.05, 0.05, 0.0], &one_beam(1.0)).unwrap();
    assert_eq!(fx(&m, 10, 0), 2 * i32::from(q.occ));
    assert_eq!(fx(&m, 4, 0), 2 * i32::from(q.free));
    for _ in 0..10 {
        m.insert_scan(A, [0.05, 0.05, 0.0], &one_beam(1.0)).unwrap();
        m.insert_scan(B, [0.05, 0.05, 0.0], &one_beam(1.0)).unwrap();
    }
    assert_eq!(fx(&m, 10, 0), i32::from(q.max));
    assert_eq!(fx(&m, 4, 0), i32::from(q.min));
}

#[test]
fn deltas_rebuild_a_robots_map_exactly_and_duplicates_are_stale() {
    let mut a = map();
    let mut b = map();
    let mut sent = 0;
    for i in 0..6 {
        let pose = [i as f64 * 0.7, (i as f64 * 0.3).sin(), i as f64];
        let up = a.insert_scan(A, pose, &scan(vec![2.5; 180])).unwrap();
        for d in a.deltas_since(A, sent) {
            assert!(up.tiles.contains(&d.tile));
            assert!(matches!(
                b.apply_delta(&d),
                Ok(ApplyOutcome::Applied { .. })
            ));
            assert_eq!(
                b.apply_delta(&d),
                Ok(ApplyOutcome::Stale { held: d.version })
            );
        }
        sent = up.version;
    }
    assert_eq!(snapshot(&a), snapshot(&b));
    assert_eq!(a.bounds(), b.bounds());
    assert_eq!(b.layer_clock(A), a.layer_clock(A));
}

#[test]
fn digests_sync_two_maps_to_the_same_state() {
    let mut a = map();
    let mut b = map();
    a.insert_scan(A, [0.0, 0.0, 0.0], &scan(vec![3.0; 120]))
        .unwrap();
    a.insert_scan(A, [2.0, 0.0, 0.0], &scan(vec![3.0; 120]))
        .unwrap();
    b.insert_scan(B, [1.0, 1.0, 0.0], &scan(vec![2.0; 120]))
        .unwrap();
    // a asks b for what it misses, and pushes what b lacks.
    let want = a.missing_from(&b.digest());
    assert!(!want.is_empty() && want.iter().all(|e| e.robot == B));
    for e in &want {
        a.apply_delta(&b.tile_delta(e.robot, e.tile).unwrap())
            .unwrap();
    }
    for d in a.newer_than(&b.digest()) {
        assert_eq!(d.robot, A);
        b.apply_delta(&d).unwrap();
    }
    assert!(a.missing_from(&b.digest()).is_empty());
    assert!(b.missing_from(&a.digest()).is_empty());
    assert!(a.newer_than(&b.digest()).is_empty());
    assert_eq!(snapshot(&a), snapshot(&b));
}

#[test]
fn exports_agree_with_cell_values() {
    let mut m = map();
    m.insert_scan(A, [0.05, 0.05, 0.0], &scan(vec![1.0, 2.0, f32::NAN, 3.0]))
        .unwrap();
    let rect = m.bounds().unwrap().expanded(3);
    let lo = m.to_logodds(rect).unwrap();
    let cells = m.to_cells(rect, &CellThresholds::default()).unwrap();
    let ros = m.to_ros(rect).unwrap();
    assert_eq!(
        lo.geometry().origin,
        [rect.x0 as f64 * 0.1, rect.y0 as f64 * 0.1]
    );
    let mut seen = BTreeSet::new();
    for y in rect.y0..rect.y1 {
        for x in rect.x0..rect.x1 {
            let (gx, gy) = (x - rect.x0, y - rect.y0);
            let l = *lo.get(gx, gy).unwrap();
            assert_eq!(l, m.logodds_at(x, y));
            let c = *cells.get(gx, gy).unwrap();
            let r = *ros.get(gx, gy).unwrap();
            match c {
                Cell::Unknown => assert_eq!(r, -1),
                Cell::Free => assert!((0..45).contains(&r), "{r}"),
                Cell::Occupied => assert!(r > 55, "{r}"),
            }
            seen.insert(c);
        }
    }
    assert_eq!(seen.len(), 3);
    // The PNG decodes to the same picture, north up.
    let png = m.to_png(rect, &CellThresholds::default()).unwrap();
    let mut reader = png::Decoder::new(std::io::Cursor::new(&png))
        .read_info()
        .unwrap();
    let mut img = vec![0; reader.output_buffer_size().unwrap()];
    let frame = reader.next_frame(&mut img).unwrap();
    assert_eq!(frame.color_type, png::ColorType::Grayscale);
    let (w, h) = (frame.width as i64, frame.height as i64);
    assert_eq!((w, h), (rect.width(), rect.height()));
    for (i, &p) in img.iter().enumerate() {
        let (px, py) = (i as i64 % w, i as i64 / w);
        let c = *cells.get(px, rect.height() - 1 - py).unwrap();
        let want = match c {
            Cell::Occupied => 0,
            Cell::Free => 254,
            Cell::Unknown => 205,
        };
        assert_eq!(p, want);
    }
    assert!(matches!(
        m.to_logodds(CellRect {
            x0: 0,
            y0: 0,
            x1: 1 << 20,
            y1: 1 << 20
        }),
        Err(OccupancyError::WindowTooLarge { .. })
    ));
    assert!(matches!(
        m.to_cells(
            rect,
            &CellThresholds {
                free_below: 0.6,
                occupied_above: 0.4
            }
        ),
        Err(OccupancyError::InvalidParameter { .. })
    ));
}

#[test]
fn mirrors_refreshed_incrementally_equal_a_full_export() {
    let mut m = map();
    let mut cells = Mirror::new(32);
    let mut lo = Mirror::new(0);
    let th = CellThresholds::default();
    let t = th.fixed().unwrap();
    // A third mirror refreshed only at the cells each update reports as changed, once it
    // holds the update's region (as the agent does).
    let mut masked = Mirror::new(32);
    let refresh_masked = |m: &OccupancyMap,
                          masked: &mut Mirror<Cell>,
                          dirty: CellRect,
                          cells: &[(TileKey, TileMask)]| {
        if masked.rect().contains_rect(&dirty) {
            let mut changed = Vec::new();
            for (key, mask) in cells {
                let r = m.refresh_mirror_cells(masked, *key, mask, |v| t.classify(v), &mut changed);
                assert!(matches!(r, Ok(MirrorRefresh::Updated(_))), "{r:?}");
            }
            let expected: Vec<TileKey> = cells
                .iter()
                .filter(|(_, mask)| !mask.is_empty())
                .map(|(k, _)| *k)
                .collect();
            assert!(changed.iter().all(|k| expected.contains(k)));
        } else {
            m.refresh_cells(masked, dirty, &th).unwrap();
        }
    };
    let mut reallocated = 0;
    for i in 0..12 {
        let pose = [i as f64 * 0.9 - 3.0, (i as f64).cos() * 2.0, i as f64 * 0.4];
        let up = m.insert_scan(A, pose, &scan(vec![2.2; 240])).unwrap();
        if let MirrorRefresh::Reallocated(_) = m.refresh_cells(&mut cells, up.dirty, &th).unwrap() {
            reallocated += 1;
        }
        m.refresh_logodds(&mut lo, up.dirty).unwrap();
        let pairs: Vec<_> = up
            .tiles
            .iter()
            .copied()
            .zip(up.cells.iter().copied())
            .collect();
        refresh_masked(&m, &mut masked, up.dirty, &pairs);
    }
    // A delta from another robot refreshes its tile.
    let mut other = map();
    other
        .insert_scan(B, [-2.0, 0.0, 0.0], &scan(vec![1.0; 60]))
        .unwrap();
    for d in other.deltas_since(B, 0) {
        if let ApplyOutcome::Applied {
            dirty, cells: c, ..
        } = m.apply_delta(&d).unwrap()
        {
            m.refresh_cells(&mut cells, dirty, &th).unwrap();
            m.refresh_logodds(&mut lo, dirty).unwrap();
            refresh_masked(&m, &mut masked, dirty, &[(d.tile, *c)]);
        }
    }
    // A newer version of a tile of B's reports just the cells of B's layer that differ.
    let before = m.clone();
    let up = other
        .insert_scan(B, [-2.0, 0.2, 0.3], &scan(vec![1.5; 60]))
        .unwrap();
    let newer = other.deltas_since(B, up.version - 1);
    assert!(!newer.is_empty());
    for d in newer {
        let ApplyOutcome::Applied {
            dirty, cells: c, ..
        } = m.apply_delta(&d).unwrap()
        else {
            panic!("a newer tile is applied");
        };
        let r = d.tile.rect();
        for i in 0..TILE_CELLS {
            let (x, y) = (r.x0 + (i % 64) as i64, r.y0 + (i / 64) as i64);
            assert_eq!(
                c.contains(i),
                m.layer_logodds_at(B, x, y) != before.layer_logodds_at(B, x, y),
                "cell ({x}, {y})"
            );
        }
        m.refresh_cells(&mut cells, dirty, &th).unwrap();
        m.refresh_logodds(&mut lo, dirty).unwrap();
        refresh_masked(&m, &mut masked, dirty, &[(d.tile, *c)]);
    }
    assert!(
        reallocated < 12,
        "the margin should spare some re-allocations"
    );
    assert_eq!(
        cells.grid().unwrap(),
        &m.to_cells(cells.rect(), &th).unwrap()
    );
    assert_eq!(lo.grid().unwrap(), &m.to_logodds(lo.rect()).unwrap());
    assert_eq!(
        masked.grid().unwrap(),
        &m.to_cells(masked.rect(), &th).unwrap()
    );
    assert!(cells.rect().contains_rect(&m.bounds().unwrap()));
    assert_eq!(
        m.refresh_cells(&mut cells, CellRect::default(), &th)
            .unwrap(),
        MirrorRefresh::Unchanged
    );
}

#[test]
fn entropy_counts_unknown_cells_as_one_bit() {
    let mut m = map();
    let area = CellRect {
        x0: -100,
        y0: -100,
        x1: 100,
        y1: 100,
    };
    let empty = m.entropy(area);
    assert_eq!(empty.bits, 40_000.0);
    assert_eq!((empty.known_cells, empty.unknown_cells), (0, 40_000));
    m.insert_scan(A, [0.0, 0.0, 0.0], &scan(vec![2.0; 360]))
        .unwrap();
    let after = m.entropy(area);
    assert!(after.bits < empty.bits);
    assert_eq!(after.known_cells + after.unknown_cells, 40_000);
    // Free cells (p = 0.4) carry H = 0.971 bits, hit cells (p = 0.7) 0.881 bits.
    let h_free = export::binary_entropy(model::logit(0.4));
    assert!((h_free - 0.970_95).abs() < 1e-4);
    assert!(after.known_bits() < after.known_cells as f64 * h_free + 1e-9);
    assert!(after.known_bits() > after.known_cells as f64 * 0.88);
    // Deterministic: the same map gives the same bits.
    assert_eq!(m.entropy(area).bits.to_bits(), after.bits.to_bits());
}

// ---------------------------------------------------------------------------------------------
// Property tests.

/// A layer tile's content as a pure function of `(robot, tile, version)`: a sender never reuses
/// a version for different content, and the laws are only claimed under that rule.
fn content(robot: u32, tile: TileKey, version: u64, q: &model::Quantized) -> Box<[i16]> {
    let mut s = u64::from(robot).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (tile.x as u64) << 32
        ^ tile.y as u64
        ^ version.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    let span = i64::from(q.max) - i64::from(q.min) + 1;
    (0..TILE_CELLS)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            // Mostly unknown, like real tiles.
            if s.is_multiple_of(4) {
                (i64::from(q.min) + ((s >> 8) as i64).rem_euclid(span)) as i16
            } else {
                0
            }
        })
        .collect()
}

fn delta_strategy() -> impl Strategy<Value = (u32, i32, i32, u64)> {
    (0u32..3, -1i32..2, -1i32..1, 1u64..5)
}

fn build(keys: &[(u32, i32, i32, u64)]) -> OccupancyMap {
    let mut m = map();
    let qm = q(&m);
    for &(r, x, y, v) in keys {
        let tile = TileKey { x, y };
        let d = TileDelta {
            robot: RobotId(r),
            tile,
            version: v,
            cells: content(r, tile, v, &qm),
        };
        m.apply_delta(&d).unwrap();
    }
    m
}

/// The state-based join: everything `other` holds that `m` lacks.
fn join(mut m: OccupancyMap, other: &OccupancyMap) -> OccupancyMap {
    for d in other.newer_than(&m.digest()) {
        m.apply_delta(&d).unwrap();
    }
    m
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn merge_ignores_order_and_duplicates(
        keys in prop::collection::vec(delta_strategy(), 1..14),
        perm in any::<prop::sample::Index>(),
        dups in prop::collection::vec(any::<prop::sample::Index>(), 0..6),
    ) {
        let base = build(&keys);
        let mut shuffled = keys.clone();
        // A rotation plus reversal, driven by the sampled index, and some re-sent deltas.
        let k = perm.index(shuffled.len());
        shuffled.rotate_left(k);
        shuffled.reverse();
        for d in &dups {
            shuffled.push(keys[d.index(keys.len())]);
        }
        prop_assert_eq!(snapshot(&base), snapshot(&build(&shuffled)));
    }

    #[test]
    fn join_is_commutative_associative_idempotent(
        x in prop::collection::vec(delta_strategy(), 0..8),
        y in prop::collection::vec(delta_strategy(), 0..8),
        z in prop::collection::vec(delta_strategy(), 0..8),
    ) {
        let (a, b, c) = (build(&x), build(&y), build(&z));
        prop_assert_eq!(snapshot(&join(a.clone(), &b)), snapshot(&join(b.clone(), &a)));
        prop_assert_eq!(
            snapshot(&join(join(a.clone(), &b), &c)),
            snapshot(&join(a.clone(), &join(b.clone(), &c)))
        );
        prop_assert_eq!(snapshot(&join(a.clone(), &a)), snapshot(&a));
        // And the join holds exactly the union of the inputs, highest version per key.
        let all: Vec<_> = x.iter().chain(&y).chain(&z).copied().collect();
        prop_assert_eq!(snapshot(&join(join(a, &b), &c)), snapshot(&build(&all)));
    }

    #[test]
    fn scan_insertion_invariants(
        first in prop::collection::vec(prop_oneof![0.0f32..6.0, Just(f32::NAN)], 1..40),
        second in prop::collection::vec(prop_oneof![0.0f32..6.0, Just(f32::NAN)], 1..40),
        x in -2.0f64..2.0, y in -2.0f64..2.0, yaw in -4.0f64..4.0,
    ) {
        let mut m = map();
        let qm = q(&m);
        m.insert_scan(A, [0.3, -0.2, 0.1], &scan(first)).unwrap();
        let before = m.clone();
        let s = scan(second);
        let up = m.insert_scan(A, [x, y, yaw], &s).unwrap();

        // Recompute, beam by beam, which cells this scan hits and crosses.
        let mut hits = BTreeSet::new();
        let mut crossed = BTreeSet::new();
        let start = [x / 0.1, y / 0.1];
        for (i, &r) in s.ranges.iter().enumerate() {
            let r = f64::from(r);
            let (len, hit) = if r.is_nan() || r >= 5.0 {
                (4.0, false)
            } else if r < 0.1 {
                continue;
            } else if r > 4.0 {
                (4.0, false)
            } else {
                (r, true)
            };
            let a = yaw + s.angle_min + i as f64 * s.angle_increment;
            let end = [start[0] + len / 0.1 * a.cos(), start[1] + len / 0.1 * a.sin()];
            if hit {
                hits.insert((end[0].floor() as i64, end[1].floor() as i64));
            }
            traverse(start, end, |cx, cy| {
                crossed.insert((cx, cy));
                true
            });
        }
        let window = up.dirty.expanded(70).union(&before.tile_bounds().unwrap_or_default());
        let mut changed_tiles = BTreeSet::new();
        let mut changed_cells = BTreeSet::new();
        for cy in window.y0..window.y1 {
            for cx in window.x0..window.x1 {
                let old = i32::from((before.layer_logodds_at(A, cx, cy) * LOGODDS_SCALE) as i16);
                let new = i32::from((m.layer_logodds_at(A, cx, cy) * LOGODDS_SCALE) as i16);
                let clamp = |v: i32| v.clamp(i32::from(qm.min), i32::from(qm.max));
                let want = if hits.contains(&(cx, cy)) {
                    clamp(old + i32::from(qm.occ))
                } else if crossed.contains(&(cx, cy)) {
                    clamp(old + i32::from(qm.free))
                } else {
                    old
                };
                prop_assert_eq!(new, want, "cell ({}, {})", cx, cy);
                if new != old {
                    prop_assert!(up.dirty.contains(cx, cy));
                    changed_tiles.insert(TileKey::of_cell(cx, cy));
                    changed_cells.insert((cx, cy));
                }
                // One layer: the fused value is the layer value.
                prop_assert_eq!(m.fused_fixed(cx, cy), new);
            }
        }
        // The changed cells the scan reports, tile by tile, are exactly those.
        prop_assert_eq!(up.cells.len(), up.tiles.len());
        let mut reported = BTreeSet::new();
        for (key, mask) in up.tiles.iter().zip(&up.cells) {
            let r = key.rect();
            for c in mask.cells() {
                prop_assert!(mask.contains(c));
                reported.insert((r.x0 + (c % 64) as i64, r.y0 + (c / 64) as i64));
            }
        }
        prop_assert_eq!(reported, changed_cells);
        prop_assert_eq!(up.tiles, changed_tiles.into_iter().collect::<Vec<_>>());
    }
}

/// One robot's scans: `(pose, ranges)`.
fn scan_strategy() -> impl Strategy<Value = ([f64; 3], Vec<f32>)> {
    (
        (-3.0f64..3.0, -3.0f64..3.0, -4.0f64..4.0),
        prop::collection::vec(prop_oneof![0.0f32..6.0, Just(f32::NAN)], 1..24),
    )
        .prop_map(|((x, y, yaw), r)| ([x, y, yaw], r))
}

fn tracked() -> OccupancyMap {
    let mut m = map();
    m.track_restarts(A).unwrap();
    m
}

/// `robot`'s layer: tile → cells.
fn layer_cells(m: &OccupancyMap, robot: RobotId) -> Vec<(TileKey, Box<[i16]>)> {
    m.digest()
        .into_iter()
        .filter(|e| e.robot == robot)
        .map(|e| (e.tile, m.tile_delta(robot, e.tile).unwrap().cells))
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// A robot's process dies after `first` scans and a new one makes `second`; at any point of
    /// the second life the copies of the first life's layer (as a peer holds them, possibly an
    /// older version of some tiles first, and repeated) merge back into exactly the layer of a
    /// process that never died. Every merged or new version is above the first life's, and a
    /// peer that kept the first life's layer ends up with the second life's by the plain join.
    #[test]
    fn a_restart_merges_back_into_the_layer_of_a_process_that_never_died(
        first in prop::collection::vec(scan_strategy(), 1..5),
        second in prop::collection::vec(scan_strategy(), 0..5),
        at in any::<prop::sample::Index>(),
        early in any::<prop::sample::Index>(),
    ) {
        let mut never_died = tracked();
        let mut dead = tracked();
        let mut peer = map();
        // The older copies some peer may still hold: the layer after `early` scans.
        let early = early.index(first.len());
        let mut old_copies = Vec::new();
        for (k, (pose, r)) in first.iter().enumerate() {
            never_died.insert_scan(A, *pose, &scan(r.clone())).unwrap();
            dead.insert_scan(A, *pose, &scan(r.clone())).unwrap();
            if k == early {
                old_copies = dead.deltas_since(A, 0);
            }
        }
        for d in dead.deltas_since(A, 0) {
            peer.apply_delta(&d).unwrap();
        }
        let first_clock = dead.layer_clock(A);

        let mut restarted = tracked();
        let at = at.index(second.len() + 1);
        // The documented limit: a version the restarted process gave a tile before the merge,
        // in the range of versions it gave it, can equal the first life's version of that tile;
        // it is taken for its own. Such runs are left out here (see `rejoin`'s docs).
        let mut made: std::collections::BTreeMap<TileKey, (u64, u64)> = Default::default();
        {
            let mut probe = tracked();
            for (pose, r) in second.iter().take(at) {
                let up = probe.insert_scan(A, *pose, &scan(r.clone())).unwrap();
                for t in up.tiles {
                    let e = made.entry(t).or_insert((up.version, up.version));
                    e.1 = up.version;
                }
            }
        }
        let collides = |d: &TileDelta| {
            made.get(&d.tile)
                .is_some_and(|&(lo, hi)| (lo..=hi).contains(&d.version))
        };
        prop_assume!(!peer.deltas_since(A, 0).iter().any(collides));
        let merge = |m: &mut OccupancyMap, peer: &OccupancyMap| {
            for d in &old_copies {
                m.merge_own(d).unwrap();
            }
            for e in m.missing_from(&peer.digest()) {
                m.merge_own(&peer.tile_delta(e.robot, e.tile).unwrap()).unwrap();
            }
            // Everything taken: the peer's digest asks for nothing more, repeats change nothing.
            assert!(m.missing_from(&peer.digest()).is_empty());
            for d in peer.deltas_since(A, 0) {
                assert!(matches!(m.merge_own(&d).unwrap(), OwnMerge::NotNewer { .. }));
            }
        };
        for (k, (pose, r)) in second.iter().enumerate() {
            if k == at {
                merge(&mut restarted, &peer);
            }
            never_died.insert_scan(A, *pose, &scan(r.clone())).unwrap();
            restarted.insert_scan(A, *pose, &scan(r.clone())).unwrap();
        }
        if at == second.len() {
            merge(&mut restarted, &peer);
        }
        prop_assert_eq!(layer_cells(&restarted, A), layer_cells(&never_died, A));
        prop_assert!(restarted.layer_clock(A) > first_clock);

        // The peer takes the restarted layer by the plain join and then holds the same.
        for d in restarted.newer_than(&peer.digest()) {
            prop_assert!(d.version > first_clock || peer.tile_delta(A, d.tile).is_none());
            peer.apply_delta(&d).unwrap();
        }
        prop_assert_eq!(layer_cells(&peer, A), layer_cells(&restarted, A));
        prop_assert!(restarted.newer_than(&peer.digest()).is_empty());
        prop_assert!(restarted.missing_from(&peer.digest()).is_empty());
    }
}

/// Found while fuzzing (`fuzz/`, map_merge): a delta of a robot's own layer at version
/// `u64::MAX` (its peers relay any layer on `map/pull`) left the clock at `u64::MAX`, and the
/// robot's next scan overflowed `clock + 1`: a panic with debug assertions, and tiles stored at
/// version 0 ("nothing", which no peer accepts) without them. The scan is refused instead.
#[test]
fn a_scan_never_wraps_the_layer_clock() {
    let mut m = map();
    m.insert_scan(A, [0.0; 3], &scan(vec![2.0; 8])).unwrap();
    let mut top = m.tile_delta(A, TileKey { x: 0, y: 0 }).unwrap();
    top.version = u64::MAX;
    assert!(matches!(
        m.apply_delta(&top),
        Ok(ApplyOutcome::Applied { .. })
    ));
    assert_eq!(m.layer_clock(A), u64::MAX);
    let before = snapshot(&m);
    assert_eq!(
        m.insert_scan(A, [0.5, 0.5, 0.0], &scan(vec![3.0; 16])),
        Err(OccupancyError::ClockExhausted { robot: A })
    );
    assert_eq!(snapshot(&m), before);
    assert!(m.digest().iter().all(|e| e.version >= 1));
    // Other layers still take scans.
    assert!(m.insert_scan(B, [0.0; 3], &scan(vec![2.0; 8])).is_ok());
}
