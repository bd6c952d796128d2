//! `cairn-sim map …`: inspect and convert map files.
//!
//! `map info` prints one JSON object, so scripts and tests can compare maps against the
//! manifest; `map convert` saves any readable map as ROS YAML + PGM or as PNG.

use std::path::Path;

use anyhow::{Context, bail};
use cairn_core::mapio::{self, load_map};
use serde::Serialize;

/// What `map info` prints, in this key order.
#[derive(Debug, Serialize)]
struct Info {
    width: u32,
    height: u32,
    resolution: f64,
    free: usize,
    occupied: usize,
    unknown: usize,
    /// With `--robot-radius`: what a robot of that radius can reach.
    #[serde(skip_serializing_if = "Option::is_none")]
    robot: Option<cairn_lockstep::world::Passability>,
}

/// `cairn-sim map info PATH [--resolution M]`: the map's size, cell size (metres) and cell
/// counts as one line of JSON, e.g.
/// `{"width":80,"height":60,"resolution":0.05,"free":4455,"occupied":345,"unknown":0}`.
///
/// The resolution is the YAML's; for a Moving AI map the given one or
/// [`mapio::MOVINGAI_DEFAULT_RESOLUTION`]; a bare image needs one given (an error otherwise).
///
/// With `robot`, a `"robot"` object too: how much of the free space a robot of that footprint
/// (radius and the clearance it keeps) can cover from the largest region it can drive in, the
/// narrowest passage on the way and the widest passage into the space it cannot reach (the
/// footprint model the simulated world and the agents share:
/// [`cairn_lockstep::world::passability`]).
pub fn info(
    path: &Path,
    resolution: Option<f64>,
    robot: Option<cairn_core::Footprint>,
) -> anyhow::Result<String> {
    let map = load_map(path, resolution)?;
    let robot = robot
        .map(|f| cairn_lockstep::world::passability(&map.grid, f))
        .transpose()
        .context("--robot-radius/--clearance")?;
    let counts = mapio::counts(&map.grid);
    let info = Info {
        width: map.grid.width(),
        height: map.grid.height(),
        resolution: map.grid.resolution(),
        free: counts.free,
        occupied: counts.occupied,
        unknown: counts.unknown,
        robot,
    };
    serde_json::to_string(&info).context("encoding map info as JSON")
}

/// `cairn-sim map convert IN OUT [--resolution M]`: loads `input` like [`info`] and saves it as
/// ROS YAML + PGM (`OUT` ending in `.yaml`/`.yml`; the PGM goes beside it with the same stem)
/// or as an 8-bit PNG (`OUT` ending in `.png`; cells only, no resolution or origin).
pub fn convert(input: &Path, output: &Path, resolution: Option<f64>) -> anyhow::Result<()> {
    let ext = output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    // Check the output name before loading, so a typo fails fast on a large map.
    match ext.as_deref() {
        Some("yaml" | "yml" | "png") => {}
        _ => bail!(
            "{}: output must end in .yaml/.yml (ROS map_server YAML + PGM) or .png",
            output.display()
        ),
    }
    let map = load_map(input, resolution)?;
    match ext.as_deref() {
        Some("png") => mapio::save_png(&map.grid, output)?,
        _ => mapio::save_ros_with_yaw(&map.grid, map.yaw, output)?,
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use super::*;

    /// A robot of radius `r` keeping the agents' default 0.035 m from walls.
    fn robot(r: f64) -> Option<cairn_core::Footprint> {
        Some(cairn_core::Footprint {
            radius: r,
            clearance: 0.035,
        })
    }

    fn maps() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../maps")
    }

    #[test]
    fn info_prints_the_manifest_line() {
        let room =
            r#"{"width":64,"height":64,"resolution":0.2,"free":3232,"occupied":864,"unknown":0}"#;
        for (map, resolution, want) in [
            (
                "navigation_tutorials/roomba_stage/maps/lse_arena.yaml",
                None,
                r#"{"width":80,"height":60,"resolution":0.05,"free":4455,"occupied":345,"unknown":0}"#,
            ),
            ("pibt2_movingai/map/room-64-64-8.map", None, room),
            (
                "pibt2_movingai/map/room-64-64-8.map",
                Some(0.5),
                &room.replace("0.2", "0.5"),
            ),
        ] {
            assert_eq!(info(&maps().join(map), resolution, None).unwrap(), want);
        }
    }

    #[test]
    fn info_with_a_robot_radius_shows_what_it_can_reach() {
        // Moving AI room map at its default 0.2 m per cell: one-cell doors (0.2 m) are closed
        // to a 0.2 m-radius robot, which reaches only its own room.
        let room = maps().join("pibt2_movingai/map/room-64-64-8.map");
        let v: serde_json::Value =
            serde_json::from_str(&info(&room, None, robot(0.2)).unwrap()).unwrap();
        let r = &v["robot"];
        assert!(r["reachable_fraction"].as_f64().unwrap() < 0.1, "{v}");
        let closed = r["widest_closed_passage_m"].as_f64().unwrap();
        assert!(closed < 0.4, "{v}");
        // At 0.8 m per cell the same doors are 0.8 m wide: open.
        let v: serde_json::Value =
            serde_json::from_str(&info(&room, Some(0.8), robot(0.2)).unwrap()).unwrap();
        assert!(
            v["robot"]["reachable_fraction"].as_f64().unwrap() > 0.9,
            "{v}"
        );
        assert!(info(&room, None, robot(-1.0)).is_err());
        // Without the flag the line stays the manifest's.
        assert!(!info(&room, None, None).unwrap().contains("robot"));
    }

    #[test]
    fn info_errors_name_the_file() {
        let e = info(Path::new("/nonexistent/cairn/none.yaml"), None, None).unwrap_err();
        assert!(
            format!("{e:#}").contains("/nonexistent/cairn/none.yaml"),
            "{e:#}"
        );
    }

    #[test]
    fn convert_round_trips_through_both_formats() {
        let dir = std::env::temp_dir().join(format!("cairn-mapcmd-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let source = maps().join("navigation_tutorials/roomba_stage/maps/lse_arena.yaml");
        let before = info(&source, None, None).unwrap();
        let yaml = dir.join("arena.yaml");
        convert(&source, &yaml, None).unwrap();
        assert!(dir.join("arena.pgm").is_file());
        assert_eq!(info(&yaml, None, None).unwrap(), before);
        let png = dir.join("arena.png");
        convert(&yaml, &png, None).unwrap();
        assert_eq!(info(&png, Some(0.05), None).unwrap(), before);
        let e = convert(&source, &dir.join("arena.bmp"), None).unwrap_err();
        assert!(e.to_string().contains("arena.bmp"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
