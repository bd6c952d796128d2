//! Every map under the repository's `maps/` folder loads, and matches `maps/MANIFEST.md`.
//!
//! Maps are found by walking the folder, so a new map without a manifest row fails here, and so
//! does a manifest row whose file is gone.
#![allow(clippy::unwrap_used)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use cairn_core::mapio::{self, MOVINGAI_DEFAULT_RESOLUTION, MapFormat, load_map};

/// One row of the manifest's table.
#[derive(Debug)]
struct Row {
    id: String,
    width: u32,
    height: u32,
    /// `None` for Moving AI maps, which carry no cell size.
    resolution: Option<f64>,
    free: usize,
    occupied: usize,
    unknown: usize,
}

fn maps_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../maps")
}

fn first_number<T: std::str::FromStr>(text: &str) -> Option<T> {
    text.split_whitespace().next()?.parse().ok()
}

/// The manifest rows keyed by the map file to load (the `.yaml` where there is one), relative to
/// `maps/`. Rows name files as `dir/name.{pgm,yaml}`, or `…/name.map` for "the previous row's
/// folder".
fn manifest() -> BTreeMap<PathBuf, Row> {
    let text = std::fs::read_to_string(maps_dir().join("MANIFEST.md")).unwrap();
    let mut rows = BTreeMap::new();
    let mut last_dir = PathBuf::new();
    for line in text
        .lines()
        .filter(|l| l.starts_with("| A") || l.starts_with("| D"))
    {
        let cols: Vec<&str> = line.split('|').map(str::trim).collect();
        assert!(
            cols.len() >= 10,
            "manifest row with too few columns: {line}"
        );
        let id = cols[1].to_owned();
        let mut file = cols[3].split_whitespace().next().unwrap().to_owned();
        if let Some(rest) = file.strip_prefix("…/") {
            file = last_dir.join(rest).display().to_string();
        }
        if let (Some(open), Some(close)) = (file.find('{'), file.find('}')) {
            let alts: Vec<&str> = file[open + 1..close].split(',').collect();
            let pick = if alts.contains(&"yaml") {
                "yaml"
            } else {
                alts[0]
            };
            file = format!("{}{}{}", &file[..open], pick, &file[close + 1..]);
        }
        let file = PathBuf::from(file);
        last_dir = file.parent().unwrap().to_path_buf();
        let (w, h) = cols[6].split_once('×').unwrap();
        let counts: Vec<usize> = cols[8]
            .split('/')
            .take(3)
            .map(|c| first_number(c).unwrap_or_else(|| panic!("{id}: counts {:?}", cols[8])))
            .collect();
        let row = Row {
            width: w.trim().parse().unwrap(),
            height: h.trim().parse().unwrap(),
            resolution: first_number(cols[7]),
            free: counts[0],
            occupied: counts[1],
            unknown: counts[2],
            id,
        };
        assert!(rows.insert(file, row).is_none(), "duplicate file in {line}");
    }
    assert_eq!(
        rows.len(),
        22,
        "the manifest lists 22 maps (A1..A20 as shipped, D1 derived, D2 drawn)"
    );
    rows
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            walk(&path, out);
        } else {
            out.push(path);
        }
    }
}

fn ext(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

#[test]
fn every_map_matches_the_manifest() {
    let root = maps_dir().canonicalize().unwrap();
    let mut rows = manifest();
    let mut files = Vec::new();
    walk(&root, &mut files);

    // YAML maps first: the images they name are not bare maps of their own.
    let mut loaded = Vec::new();
    let mut used_images = Vec::new();
    for path in files
        .iter()
        .filter(|p| matches!(ext(p).as_str(), "yaml" | "yml"))
    {
        let map = load_map(path, None).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(map.format, MapFormat::RosYaml);
        used_images.push(map.image.canonicalize().unwrap());
        loaded.push((path.clone(), map));
    }
    for path in &files {
        let kind = ext(path);
        let bare = matches!(kind.as_str(), "pgm" | "png") && !used_images.contains(path);
        if !(bare || kind == "map") {
            continue;
        }
        let rel = path.strip_prefix(&root).unwrap();
        let row = rows
            .get(rel)
            .unwrap_or_else(|| panic!("{} has no row in maps/MANIFEST.md", rel.display()));
        let resolution = if bare { row.resolution } else { None };
        let map = load_map(path, resolution).unwrap_or_else(|e| panic!("{e}"));
        loaded.push((path.clone(), map));
    }

    let mut checked = Vec::new();
    for (path, map) in &loaded {
        let rel = path.strip_prefix(&root).unwrap();
        let row = rows
            .remove(rel)
            .unwrap_or_else(|| panic!("{} has no row in maps/MANIFEST.md", rel.display()));
        let id = &row.id;
        let c = mapio::counts(&map.grid);
        assert_eq!(
            (map.grid.width(), map.grid.height()),
            (row.width, row.height),
            "{id} {} size",
            rel.display()
        );
        assert_eq!(
            (c.free, c.occupied, c.unknown),
            (row.free, row.occupied, row.unknown),
            "{id} {} free/occupied/unknown",
            rel.display()
        );
        let expected = row.resolution.unwrap_or(MOVINGAI_DEFAULT_RESOLUTION);
        assert_eq!(map.grid.resolution(), expected, "{id} resolution");
        checked.push(row.id);
    }
    assert!(
        rows.is_empty(),
        "manifest rows with no map file under maps/: {:?}",
        rows.values().map(|r| &r.id).collect::<Vec<_>>()
    );
    assert_eq!(checked.len(), 22);
}

#[test]
fn origins_and_foreign_image_paths_of_real_maps() {
    let dir = maps_dir();
    // A10's yaml names /home/logbot/...; the image beside it is used.
    let m = load_map(&dir.join("turtlebot3/maps/map_office_raw.yaml"), None).unwrap();
    assert_eq!(m.image.file_name().unwrap(), "map_office_raw.pgm");
    assert_eq!(m.grid.geometry().origin, [-10.0, -10.0]);
    let m = load_map(
        &dir.join("navigation2/nav2_bringup/maps/warehouse.yaml"),
        None,
    )
    .unwrap();
    assert_eq!(m.grid.geometry().origin, [-15.1, -25.0]);
    assert_eq!(m.thresholds.free, 0.1);
    assert_eq!(m.yaw, 0.0);
}
