//! ROS map_server maps: the YAML description, its image, and saving in the same form.

use std::path::{Path, PathBuf};

use serde::Serialize;
use serde_yaml::Value;

use super::raster::{Raster, Thresholds};
use super::{LoadedMap, MapError, MapFormat, check_resolution, geometry, pgm, png, read};
use crate::grid::{Cell, Grid};

/// The map_server keys Cairn uses, validated.
#[derive(Debug)]
struct RosYaml {
    image: String,
    resolution: f64,
    origin: [f64; 3],
    thresholds: Thresholds,
}

/// Loads a map_server YAML and the image it names.
pub(crate) fn load_yaml(path: &Path, resolution: Option<f64>) -> Result<LoadedMap, MapError> {
    let text = std::fs::read_to_string(path).map_err(|source| MapError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let yaml = parse_yaml(&text, path)?;
    if let Some(given) = resolution {
        // Same number up to the decimal text it was written as.
        if (given - yaml.resolution).abs() > 1e-9 * yaml.resolution {
            return Err(MapError::ResolutionConflict {
                path: path.to_path_buf(),
                file: yaml.resolution,
                given,
            });
        }
    }
    let image = find_image(path, &yaml.image)?;
    let raster = decode_image(&image)?;
    let geometry = geometry(
        u64::from(raster.width),
        u64::from(raster.height),
        yaml.resolution,
        [yaml.origin[0], yaml.origin[1]],
    );
    Ok(LoadedMap {
        grid: raster.classify(&yaml.thresholds, geometry),
        yaw: yaml.origin[2],
        source: path.to_path_buf(),
        image,
        format: MapFormat::RosYaml,
        thresholds: yaml.thresholds,
    })
}

/// Loads an image with no YAML, with map_server's defaults and the given cell size.
pub(crate) fn load_bare_image(path: &Path, resolution: f64) -> Result<LoadedMap, MapError> {
    let raster = decode_image(path)?;
    let thresholds = Thresholds::default();
    let geometry = geometry(
        u64::from(raster.width),
        u64::from(raster.height),
        resolution,
        [0.0, 0.0],
    );
    Ok(LoadedMap {
        grid: raster.classify(&thresholds, geometry),
        yaw: 0.0,
        source: path.to_path_buf(),
        image: path.to_path_buf(),
        format: MapFormat::BareImage,
        thresholds,
    })
}

/// Decodes a PGM or PNG, recognised by content rather than by name.
fn decode_image(path: &Path) -> Result<Raster, MapError> {
    let bytes = read(path)?;
    if png::is_png(&bytes) {
        png::decode(&bytes, path)
    } else if bytes.starts_with(b"P") {
        pgm::decode(&bytes, path)
    } else {
        Err(MapError::format(path, "not a PGM (P2/P5) or PNG image"))
    }
}

/// The image a YAML names: as written (relative to the YAML's folder), else its basename next
/// to the YAML, since published maps often carry the author's absolute path.
fn find_image(yaml: &Path, image: &str) -> Result<PathBuf, MapError> {
    let dir = yaml.parent().unwrap_or(Path::new(""));
    let written = Path::new(image);
    let mut tried = vec![dir.join(written)];
    if let Some(name) = written.file_name() {
        let beside = dir.join(name);
        if beside != tried[0] {
            tried.push(beside);
        }
    }
    match tried.iter().find(|p| p.is_file()) {
        Some(found) => Ok(found.clone()),
        None => Err(MapError::ImageNotFound {
            yaml: yaml.to_path_buf(),
            image: image.to_owned(),
            tried,
        }),
    }
}

fn parse_yaml(text: &str, path: &Path) -> Result<RosYaml, MapError> {
    let doc: Value = serde_yaml::from_str(text).map_err(|source| MapError::Yaml {
        path: path.to_path_buf(),
        source,
    })?;
    let Value::Mapping(map) = doc else {
        return Err(MapError::format(
            path,
            "expected a mapping of map_server keys (image, resolution, origin, ...)",
        ));
    };
    let field = |field: &'static str, what: String| MapError::Field {
        path: path.to_path_buf(),
        field,
        what,
    };
    let get = |key: &'static str| {
        map.get(key)
            .ok_or_else(|| field(key, "is missing".to_owned()))
    };
    let number = |key: &'static str, v: &Value| -> Result<f64, MapError> {
        match v.as_f64() {
            Some(x) if x.is_finite() => Ok(x),
            Some(x) => Err(field(key, format!("must be finite, found {x}"))),
            None => Err(field(
                key,
                format!("must be a number, found {}", describe(v)),
            )),
        }
    };

    let image = match get("image")? {
        Value::String(s) if !s.trim().is_empty() => s.clone(),
        v => {
            return Err(field(
                "image",
                format!("must be a file name, found {}", describe(v)),
            ));
        }
    };

    let resolution = number("resolution", get("resolution")?)?;
    check_resolution(path, resolution)?;

    let origin = match get("origin")? {
        Value::Sequence(items) if items.len() == 3 => [
            number("origin", &items[0])?,
            number("origin", &items[1])?,
            number("origin", &items[2])?,
        ],
        v => {
            return Err(field(
                "origin",
                format!("must be [x, y, yaw], found {}", describe(v)),
            ));
        }
    };

    let negate = match get("negate")? {
        Value::Bool(b) => *b,
        v => match v.as_i64() {
            Some(0) => false,
            Some(1) => true,
            _ => {
                return Err(field(
                    "negate",
                    format!("must be 0 or 1, found {}", describe(v)),
                ));
            }
        },
    };

    let occupied = number("occupied_thresh", get("occupied_thresh")?)?;
    let free = number("free_thresh", get("free_thresh")?)?;
    for (key, t) in [("occupied_thresh", occupied), ("free_thresh", free)] {
        if !(0.0..=1.0).contains(&t) {
            return Err(field(key, format!("must lie in [0, 1], found {t}")));
        }
    }
    if free > occupied {
        return Err(field(
            "free_thresh",
            format!("({free}) must not exceed occupied_thresh ({occupied})"),
        ));
    }

    match map.get("mode") {
        None => {}
        Some(Value::String(m)) if m == "trinary" => {}
        Some(Value::String(m)) if m == "scale" || m == "raw" => {
            return Err(MapError::UnsupportedMode {
                path: path.to_path_buf(),
                mode: m.clone(),
            });
        }
        Some(v) => {
            return Err(field(
                "mode",
                format!("must be trinary, scale or raw, found {}", describe(v)),
            ));
        }
    }

    Ok(RosYaml {
        image,
        resolution,
        origin,
        thresholds: Thresholds {
            occupied,
            free,
            negate,
        },
    })
}

/// A short description of a YAML value for error messages.
fn describe(v: &Value) -> String {
    match v {
        Value::Null => "nothing".to_owned(),
        Value::Bool(b) => format!("{b}"),
        Value::Number(n) => format!("{n}"),
        Value::String(s) => format!("the string {s:?}"),
        Value::Sequence(s) => format!("a list of {}", s.len()),
        Value::Mapping(_) => "a mapping".to_owned(),
        Value::Tagged(t) => format!("a value tagged {}", t.tag),
    }
}

/// What [`save_ros`] writes: the keys map_server reads, trinary with default thresholds.
#[derive(Serialize)]
struct RosYamlOut<'a> {
    image: &'a str,
    mode: &'static str,
    resolution: f64,
    origin: [f64; 3],
    negate: u8,
    occupied_thresh: f64,
    free_thresh: f64,
}

/// Saves a grid as a ROS map_server map: `yaml_path` and, beside it, a P5 PGM of the same stem
/// (0 occupied, 254 free, 205 unknown; default thresholds). The origin's yaw is 0.
pub fn save_ros(grid: &Grid<Cell>, yaml_path: &Path) -> Result<(), MapError> {
    save_ros_with_yaw(grid, 0.0, yaml_path)
}

/// [`save_ros`] with the origin's yaw (radians), to keep a loaded map's [`LoadedMap::yaw`].
pub fn save_ros_with_yaw(grid: &Grid<Cell>, yaw: f64, yaml_path: &Path) -> Result<(), MapError> {
    let g = grid.geometry();
    let values = [g.resolution, g.origin[0], g.origin[1], yaw];
    if !values.iter().all(|v| v.is_finite()) || g.resolution <= 0.0 {
        return Err(MapError::format(
            yaml_path,
            format!(
                "cannot save a map with resolution {} and origin [{}, {}, {yaw}]",
                g.resolution, g.origin[0], g.origin[1]
            ),
        ));
    }
    let image_path = yaml_path.with_extension("pgm");
    let image_name = image_path
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| MapError::format(yaml_path, "the image name is not valid UTF-8"))?;
    let defaults = Thresholds::default();
    let yaml = serde_yaml::to_string(&RosYamlOut {
        image: image_name,
        mode: "trinary",
        resolution: g.resolution,
        origin: [g.origin[0], g.origin[1], yaw],
        negate: 0,
        occupied_thresh: defaults.occupied,
        free_thresh: defaults.free,
    })
    .map_err(|source| MapError::Yaml {
        path: yaml_path.to_path_buf(),
        source,
    })?;
    write(&image_path, &pgm::encode(grid))?;
    write(yaml_path, yaml.as_bytes())
}

/// Saves a grid as an 8-bit gray PNG with the PGM's values (0 occupied, 254 free, 205 unknown),
/// top row first. A PNG holds no resolution or origin: load it back with a resolution.
pub fn save_png(grid: &Grid<Cell>, path: &Path) -> Result<(), MapError> {
    let bytes = png::encode(
        &pgm::pixels_top_first(grid),
        grid.width(),
        grid.height(),
        path,
    )?;
    write(path, &bytes)
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), MapError> {
    crate::fsio::write_atomic(path, bytes).map_err(|source| MapError::Io {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("dir/m.yaml")
    }

    const GOOD: &str = "image: m.pgm\nresolution: 0.05\norigin: [-1.5, 2, 0.25]\nnegate: 0\n\
                        occupied_thresh: 0.65\nfree_thresh: 0.25\n";

    #[test]
    fn parses_the_keys() {
        let y = parse_yaml(GOOD, p()).unwrap();
        assert_eq!(y.image, "m.pgm");
        assert_eq!(y.resolution, 0.05);
        assert_eq!(y.origin, [-1.5, 2.0, 0.25]);
        assert_eq!(
            y.thresholds,
            Thresholds {
                occupied: 0.65,
                free: 0.25,
                negate: false
            }
        );
        let y = parse_yaml(&format!("{GOOD}mode: trinary\nextra: ignored\n"), p()).unwrap();
        assert!(!y.thresholds.negate);
        let y = parse_yaml(&GOOD.replace("negate: 0", "negate: 1"), p()).unwrap();
        assert!(y.thresholds.negate);
        let y = parse_yaml(&GOOD.replace("negate: 0", "negate: true"), p()).unwrap();
        assert!(y.thresholds.negate);
    }

    fn err(text: &str) -> MapError {
        let e = parse_yaml(text, p()).unwrap_err();
        assert!(e.to_string().starts_with("dir/m.yaml: "), "{e}");
        e
    }

    fn field_err(text: &str, key: &str, says: &str) {
        let e = err(text);
        match &e {
            MapError::Field { field, what, .. } => {
                assert_eq!(*field, key, "{e}");
                assert!(what.contains(says), "{e}");
            }
            other => panic!("expected a Field error for {key}, got {other:?}"),
        }
    }

    #[test]
    fn every_missing_key_is_named() {
        for key in [
            "image",
            "resolution",
            "origin",
            "negate",
            "occupied_thresh",
            "free_thresh",
        ] {
            let text: String = GOOD
                .lines()
                .filter(|l| !l.starts_with(&format!("{key}:")))
                .map(|l| format!("{l}\n"))
                .collect();
            field_err(&text, key, "is missing");
        }
    }

    #[test]
    fn bad_values_are_named() {
        let r = |from: &str, to: &str| GOOD.replace(from, to);
        field_err(&r("0.05", "fine"), "resolution", "the string \"fine\"");
        field_err(&r("0.05", "\"0.05\""), "resolution", "must be a number");
        field_err(&r("0.05", ".nan"), "resolution", "finite");
        assert!(matches!(
            err(&r("0.05", "-0.05")),
            MapError::BadResolution { .. }
        ));
        assert!(matches!(
            err(&r("0.05", "0")),
            MapError::BadResolution { .. }
        ));
        field_err(&r("[-1.5, 2, 0.25]", "[1, 2]"), "origin", "a list of 2");
        field_err(
            &r("[-1.5, 2, 0.25]", "[1, x, 0]"),
            "origin",
            "must be a number",
        );
        field_err(&r("[-1.5, 2, 0.25]", "7"), "origin", "[x, y, yaw]");
        field_err(&r("negate: 0", "negate: 2"), "negate", "0 or 1");
        field_err(&r("negate: 0", "negate: yes please"), "negate", "0 or 1");
        field_err(&r("image: m.pgm", "image: 3"), "image", "file name");
        field_err(&r("image: m.pgm", "image:"), "image", "nothing");
        field_err(&r("0.65", "1.5"), "occupied_thresh", "[0, 1]");
        field_err(&r("0.25", "-0.1"), "free_thresh", "[0, 1]");
        field_err(&r("0.25", "0.9"), "free_thresh", "must not exceed");
        field_err(&r("0.65", "high"), "occupied_thresh", "must be a number");
        field_err(&format!("{GOOD}mode: 3\n"), "mode", "trinary, scale or raw");
        let e = err(&format!("{GOOD}mode: scale\n"));
        assert!(
            matches!(&e, MapError::UnsupportedMode { mode, .. } if mode == "scale"),
            "{e}"
        );
        assert!(matches!(err("image: [unclosed\n"), MapError::Yaml { .. }));
        assert!(matches!(err("- a\n- b\n"), MapError::Format { .. }));
        assert!(matches!(err(""), MapError::Format { .. }));
    }
}
