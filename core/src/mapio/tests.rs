//! File-level tests: dispatch, YAML image lookup, saving and loading back.

use std::path::{Path, PathBuf};

use ::png::{BitDepth, ColorType};
use proptest::prelude::*;

use super::*;

/// A scratch folder removed on drop; named per process and test so parallel tests never meet.
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("cairn-mapio-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }

    fn file(&self, name: &str, bytes: &[u8]) -> PathBuf {
        let path = self.0.join(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).unwrap();
        }
        std::fs::write(&path, bytes).unwrap();
        path
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn yaml(image: &str) -> String {
    format!(
        "image: {image}\nresolution: 0.1\norigin: [1.0, -2.0, 0.5]\nnegate: 0\n\
         occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
}

/// A PNG of `pixels`, 8-bit unless `color` is 16-bit gray (samples big-endian, as PNG stores
/// them).
fn png_bytes(pixels: &[u8], width: u32, height: u32, color: (ColorType, BitDepth)) -> Vec<u8> {
    let mut out = Vec::new();
    let mut e = ::png::Encoder::new(&mut out, width, height);
    e.set_color(color.0);
    e.set_depth(color.1);
    let mut w = e.write_header().unwrap();
    w.write_image_data(pixels).unwrap();
    w.finish().unwrap();
    out
}

const L8: (ColorType, BitDepth) = (ColorType::Grayscale, BitDepth::Eight);
const L16: (ColorType, BitDepth) = (ColorType::Grayscale, BitDepth::Sixteen);

use crate::grid::Cell::{Free as F, Occupied as O, Unknown as U};

#[test]
fn yaml_with_pgm_places_and_flips() {
    let s = Scratch::new("place");
    // Top row: black, white; bottom row: 205, white.
    s.file("m.pgm", b"P5 2 2 255\n\x00\xfe\xcd\xfe");
    let path = s.file("m.yaml", yaml("m.pgm").as_bytes());
    let m = load_map(&path, None).unwrap();
    assert_eq!(m.grid.data(), &[U, F, O, F]);
    assert_eq!(
        *m.grid.geometry(),
        GridGeometry {
            width: 2,
            height: 2,
            resolution: 0.1,
            origin: [1.0, -2.0]
        }
    );
    assert_eq!(m.yaw, 0.5);
    assert_eq!(m.format, MapFormat::RosYaml);
    assert_eq!(m.image, s.0.join("m.pgm"));
    // The same resolution again is no conflict; a different one is.
    assert!(load_map(&path, Some(0.1)).is_ok());
    assert!(matches!(
        load_map(&path, Some(0.05)),
        Err(MapError::ResolutionConflict { .. })
    ));
}

#[test]
fn image_paths_relative_absolute_and_foreign() {
    let s = Scratch::new("paths");
    s.file("sub/m.pgm", b"P2 1 1 255\n254\n");
    s.file("b.pgm", b"P2 1 1 255\n0\n");
    let rel = s.file("rel.yaml", yaml("sub/m.pgm").as_bytes());
    assert_eq!(load_map(&rel, None).unwrap().grid.data(), &[F]);
    let abs = s.0.join("sub/m.pgm");
    let abs_yaml = s.file("abs.yaml", yaml(&abs.display().to_string()).as_bytes());
    assert_eq!(load_map(&abs_yaml, None).unwrap().image, abs);
    // An absolute path from someone else's machine falls back to the basename beside the yaml.
    let foreign = s.file("foreign.yaml", yaml("/home/nobody/maps/b.pgm").as_bytes());
    let m = load_map(&foreign, None).unwrap();
    assert_eq!(m.image, s.0.join("b.pgm"));
    assert_eq!(m.grid.data(), &[O]);
    let missing = s.file(
        "missing.yaml",
        yaml("/home/nobody/maps/none.pgm").as_bytes(),
    );
    let e = load_map(&missing, None).unwrap_err();
    assert!(
        matches!(&e, MapError::ImageNotFound { tried, .. } if tried.len() == 2),
        "{e:?}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("missing.yaml") && msg.contains("none.pgm"),
        "{msg}"
    );
}

#[test]
fn yaml_image_that_is_not_an_image() {
    let s = Scratch::new("notimage");
    s.file("m.pgm", b"hello");
    let path = s.file("m.yaml", yaml("m.pgm").as_bytes());
    let e = load_map(&path, None).unwrap_err();
    assert!(
        e.to_string().contains("m.pgm: not a PGM (P2/P5) or PNG"),
        "{e}"
    );
}

#[test]
fn negate_and_16_bit_pgm_through_yaml() {
    let s = Scratch::new("negate16");
    // 16-bit: 0 (black), 65535 (white), 40000 (occ 0.39, unknown).
    s.file("m.pgm", b"P5 3 1 65535\n\x00\x00\xff\xff\x9c\x40");
    let plain = s.file("plain.yaml", yaml("m.pgm").as_bytes());
    assert_eq!(load_map(&plain, None).unwrap().grid.data(), &[O, F, U]);
    let neg = s.file(
        "neg.yaml",
        yaml("m.pgm").replace("negate: 0", "negate: 1").as_bytes(),
    );
    let m = load_map(&neg, None).unwrap();
    assert_eq!(m.grid.data(), &[F, O, U]);
    assert!(m.thresholds.negate);
}

#[test]
fn thresholds_from_yaml_apply() {
    let s = Scratch::new("thresh");
    s.file("m.pgm", b"P2 3 1 255\n205 100 60\n");
    let default = s.file("d.yaml", yaml("m.pgm").as_bytes());
    assert_eq!(load_map(&default, None).unwrap().grid.data(), &[U, U, O]);
    let wide = yaml("m.pgm")
        .replace("free_thresh: 0.196", "free_thresh: 0.25")
        .replace("occupied_thresh: 0.65", "occupied_thresh: 0.55");
    let custom = s.file("c.yaml", wide.as_bytes());
    // occ: 0.196 (now free), 0.569 (now occupied), 0.765.
    assert_eq!(load_map(&custom, None).unwrap().grid.data(), &[F, O, O]);
}

#[test]
fn png_colour_types_classify() {
    let s = Scratch::new("pngs");
    // Gray+alpha: alpha is ignored, even fully transparent.
    let la = s.file(
        "la.png",
        &png_bytes(
            &[0, 0, 255, 0, 205, 255],
            3,
            1,
            (ColorType::GrayscaleAlpha, BitDepth::Eight),
        ),
    );
    assert_eq!(load_map(&la, Some(1.0)).unwrap().grid.data(), &[O, F, U]);
    // RGB averaged: white, black, (255, 255, 0) -> 170 unknown.
    let rgb = s.file(
        "rgb.png",
        &png_bytes(
            &[255, 255, 255, 0, 0, 0, 255, 255, 0],
            3,
            1,
            (ColorType::Rgb, BitDepth::Eight),
        ),
    );
    assert_eq!(load_map(&rgb, Some(1.0)).unwrap().grid.data(), &[F, O, U]);
    let rgba = s.file(
        "rgba.png",
        &png_bytes(
            &[255, 255, 255, 0, 0, 0, 0, 255, 255, 255, 0, 128],
            3,
            1,
            (ColorType::Rgba, BitDepth::Eight),
        ),
    );
    assert_eq!(load_map(&rgba, Some(1.0)).unwrap().grid.data(), &[F, O, U]);
    let mut px16 = Vec::new();
    for v in [65535u16, 0, 40000] {
        px16.extend(v.to_be_bytes());
    }
    let l16 = s.file("l16.png", &png_bytes(&px16, 3, 1, L16));
    assert_eq!(load_map(&l16, Some(1.0)).unwrap().grid.data(), &[F, O, U]);
    // A PNG named .pgm is still read as a PNG: content decides.
    let named = s.file("named.pgm", &png_bytes(&[0], 1, 1, L8));
    assert_eq!(load_map(&named, Some(1.0)).unwrap().grid.data(), &[O]);
}

#[test]
fn bare_images_need_a_resolution() {
    let s = Scratch::new("bare");
    let p = s.file("b.pgm", b"P2 1 1 255\n254\n");
    let e = load_map(&p, None).unwrap_err();
    assert!(matches!(e, MapError::MissingResolution { .. }), "{e:?}");
    assert!(e.to_string().contains("b.pgm") && e.to_string().contains("--resolution"));
    let m = load_map(&p, Some(0.05)).unwrap();
    assert_eq!(m.format, MapFormat::BareImage);
    assert_eq!(m.grid.geometry().origin, [0.0, 0.0]);
    assert_eq!(m.thresholds, Thresholds::default());
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            load_map(&p, Some(bad)),
            Err(MapError::BadResolution { .. })
        ));
    }
}

#[test]
fn moving_ai_default_and_given_resolution() {
    let s = Scratch::new("movingai");
    let p = s.file("m.map", b"type octile\nheight 1\nwidth 2\nmap\n.@\n");
    let m = load_map(&p, None).unwrap();
    assert_eq!(m.grid.resolution(), MOVINGAI_DEFAULT_RESOLUTION);
    assert_eq!(m.grid.data(), &[F, O]);
    assert_eq!(load_map(&p, Some(0.5)).unwrap().grid.resolution(), 0.5);
}

#[test]
fn io_and_extension_errors_name_the_file() {
    let e = load_map(Path::new("/nonexistent/cairn/x.yaml"), None).unwrap_err();
    assert!(matches!(e, MapError::Io { .. }));
    assert!(
        e.to_string().starts_with("/nonexistent/cairn/x.yaml: "),
        "{e}"
    );
    let e = load_map(Path::new("/nonexistent/cairn/x.map"), None).unwrap_err();
    assert!(matches!(e, MapError::Io { .. }));
    let e = load_map(Path::new("x.jpg"), Some(1.0)).unwrap_err();
    assert!(matches!(e, MapError::UnsupportedExtension { .. }));
    assert!(e.to_string().contains("x.jpg"));
    let e = load_map(Path::new("noext"), None).unwrap_err();
    assert!(matches!(e, MapError::UnsupportedExtension { .. }));
}

#[test]
fn truncated_png_is_an_error() {
    let s = Scratch::new("truncpng");
    let good = png_bytes(&[7; 100], 10, 10, L8);
    let p = s.file("t.png", &good[..good.len() / 2]);
    let e = load_map(&p, Some(1.0)).unwrap_err();
    assert!(matches!(e, MapError::Png { .. }), "{e:?}");
    assert!(e.to_string().contains("t.png"));
}

#[test]
fn counts_tally_each_kind() {
    let geometry = GridGeometry::new(3, 2, 1.0, [0.0, 0.0]);
    let grid = Grid::from_vec(geometry, vec![F, F, O, U, U, U]).unwrap();
    let c = counts(&grid);
    assert_eq!(
        c,
        CellCounts {
            free: 2,
            occupied: 1,
            unknown: 3
        }
    );
    assert_eq!(c.total(), 6);
}

#[test]
fn save_errors_name_the_file() {
    let geometry = GridGeometry::new(1, 1, 1.0, [f64::NAN, 0.0]);
    let grid = Grid::filled(geometry, F);
    let e = save_ros(&grid, Path::new("x.yaml")).unwrap_err();
    assert!(e.to_string().starts_with("x.yaml: cannot save"), "{e}");
    let ok = Grid::filled(
        GridGeometry {
            origin: [0.0, 0.0],
            ..geometry
        },
        F,
    );
    let e = save_ros(&ok, Path::new("/nonexistent/cairn/x.yaml")).unwrap_err();
    assert!(matches!(e, MapError::Io { .. }), "{e:?}");
    let e = save_png(&ok, Path::new("/nonexistent/cairn/x.png")).unwrap_err();
    assert!(matches!(e, MapError::Io { .. }), "{e:?}");
}

fn arb_grid() -> impl Strategy<Value = (Grid<Cell>, f64)> {
    (
        1u32..24,
        1u32..24,
        0.001f64..2.0,
        -1.0e4f64..1.0e4,
        -1.0e4f64..1.0e4,
        -3.2f64..3.2,
    )
        .prop_flat_map(|(w, h, res, ox, oy, yaw)| {
            proptest::collection::vec(prop_oneof![Just(F), Just(O), Just(U)], (w * h) as usize)
                .prop_map(move |cells| {
                    let geometry = GridGeometry::new(w, h, res, [ox, oy]);
                    (Grid::from_vec(geometry, cells).unwrap(), yaw)
                })
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// A map saved as ROS YAML + PGM loads back to the identical grid, placement and yaw.
    #[test]
    fn ros_save_load_round_trip((grid, yaw) in arb_grid()) {
        let s = Scratch::new("prop-ros");
        let path = s.0.join("saved.yaml");
        save_ros_with_yaw(&grid, yaw, &path).unwrap();
        let back = load_map(&path, None).unwrap();
        prop_assert_eq!(&back.grid, &grid);
        prop_assert_eq!(back.yaw, yaw);
    }

    /// A map saved as PNG loads back (with its resolution) to the identical cells.
    #[test]
    fn png_save_load_round_trip((grid, _yaw) in arb_grid()) {
        let s = Scratch::new("prop-png");
        let path = s.0.join("saved.png");
        save_png(&grid, &path).unwrap();
        let back = load_map(&path, Some(grid.resolution())).unwrap();
        prop_assert_eq!(back.grid.data(), grid.data());
        prop_assert_eq!(back.grid.width(), grid.width());
        prop_assert_eq!(back.grid.height(), grid.height());
    }
}
