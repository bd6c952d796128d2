//! Map files in and out: ROS map_server (`.yaml` + `.pgm`/`.png`), bare images and Moving AI
//! `.map` files, loaded into a [`Grid<Cell>`]; grids saved as ROS YAML + PGM or as PNG.
//!
//! # Classification (ROS map_server "trinary" mode)
//! A pixel of value `v` in an image whose largest value is `maxval` (255 for 8-bit images, the
//! PGM header's maxval, 65535 for 16-bit PNGs) has occupancy `occ = (maxval - v) / maxval`, or
//! `v / maxval` when the YAML says `negate: 1`. Then `occ > occupied_thresh` is
//! [`Cell::Occupied`], `occ < free_thresh` is [`Cell::Free`], anything else [`Cell::Unknown`].
//! RGB(A) pixels use the mean of R, G and B; the alpha channel is ignored, as the project's map
//! manifest prescribes (ROS implementations disagree on alpha: ROS 1 averages it in, Nav2 averages
//! opacity in only in trinary mode, so no single rule would match "map_server").
//!
//! Image row 0 is the *top* of the map; [`Grid`] row 0 is the bottom, so rows are flipped.
//! The YAML origin `[x, y, yaw]` places the lower-left corner of cell `(0, 0)`; the grid keeps
//! `x, y` and the yaw is returned beside it in [`LoadedMap::yaw`] (a nonzero yaw is rare, and
//! [`Grid`] has no rotation).
//!
//! # Resolution
//! A YAML file carries its own cell size. A bare image has none: like `map_server IMAGE RES`,
//! the caller must pass one ([`MapError::MissingResolution`] otherwise) and the map_server
//! defaults apply (thresholds 0.65 / 0.196, no negation, origin `[0, 0, 0]`). A Moving AI map
//! has none either and defaults to [`MOVINGAI_DEFAULT_RESOLUTION`]. A resolution passed for a
//! YAML map must agree with the file's ([`MapError::ResolutionConflict`]): silently rescaling
//! a surveyed map would put every wall in the wrong place.
//!
//! # Limits
//! Input is untrusted: every malformed file gives a [`MapError`] naming the file and the fault,
//! never a panic, and sizes are capped at [`MAX_SIDE`] cells per side and [`MAX_CELLS`] cells
//! before anything large is allocated.

mod error;
mod movingai;
mod pgm;
mod png;
mod raster;
mod ros;

use std::path::{Path, PathBuf};

use crate::grid::{Cell, Grid, GridGeometry};

pub use error::MapError;
/// An 8-bit gray (1 channel), gray+alpha (2), RGB (3) or RGBA (4) PNG of `pixels`, rows top first:
/// the one PNG encoder of the workspace (maps, exports and plots).
pub use png::encode_8bit as encode_png;
pub use raster::Thresholds;
pub use ros::{save_png, save_ros, save_ros_with_yaw};

/// Largest accepted width or height, cells.
pub const MAX_SIDE: u32 = 1 << 15;

/// Largest accepted number of cells (a 256 MiB grid).
pub const MAX_CELLS: u64 = 1 << 28;

/// Cell size given to Moving AI maps when the caller names none, metres.
///
/// Moving AI game and MAPF maps are drawn on an agent-sized lattice: the MAPF maps' corridors are
/// one or two cells wide, the rooms of `room-64-64-8` seven. At 0.2 m a two-cell corridor is
/// 0.4 m, which a small ground robot (TurtleBot3-sized, ~0.2–0.3 m across) can drive, and the
/// maps come out 13–100 m across, the size of a real floor or yard. Coarser cells would make
/// the worlds needlessly large for a laser; finer ones would make corridors impassable.
pub const MOVINGAI_DEFAULT_RESOLUTION: f64 = 0.2;

/// Which kind of file a map came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapFormat {
    /// ROS map_server YAML with its image.
    RosYaml,
    /// A PGM or PNG image with no YAML, read with map_server defaults.
    BareImage,
    /// A Moving AI `.map` file.
    MovingAi,
}

/// A map read from disk.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedMap {
    /// The cells, row 0 at the bottom, placed by the file's origin and resolution.
    pub grid: Grid<Cell>,
    /// Rotation of the map about its origin, radians (the YAML origin's third value; 0 otherwise).
    pub yaw: f64,
    /// The file that was asked for.
    pub source: PathBuf,
    /// The file whose cells were read: the YAML's image, or `source` itself.
    pub image: PathBuf,
    /// What kind of file `source` is.
    pub format: MapFormat,
    /// The classification used (map_server defaults for bare images; unused for Moving AI).
    pub thresholds: Thresholds,
}

/// How many cells of each kind a grid holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CellCounts {
    /// Observed free cells.
    pub free: usize,
    /// Observed occupied cells.
    pub occupied: usize,
    /// Unknown cells.
    pub unknown: usize,
}

impl CellCounts {
    /// All cells.
    pub fn total(&self) -> usize {
        self.free + self.occupied + self.unknown
    }
}

/// Counts the free, occupied and unknown cells of a grid.
pub fn counts(grid: &Grid<Cell>) -> CellCounts {
    let mut tally = [0usize; 3];
    for &cell in grid.data() {
        tally[cell as usize] += 1;
    }
    CellCounts {
        unknown: tally[Cell::Unknown as usize],
        free: tally[Cell::Free as usize],
        occupied: tally[Cell::Occupied as usize],
    }
}

/// Loads a map, choosing the reader by extension: `.yaml`/`.yml` (ROS map_server), `.pgm` or
/// `.png` (a bare image; `resolution` required), `.map` (Moving AI; `resolution` defaults to
/// [`MOVINGAI_DEFAULT_RESOLUTION`]).
///
/// `resolution` is in metres per cell. See the module docs for the classification rules.
pub fn load_map(path: &Path, resolution: Option<f64>) -> Result<LoadedMap, MapError> {
    if let Some(value) = resolution {
        check_resolution(path, value)?;
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("yaml" | "yml") => ros::load_yaml(path, resolution),
        Some("pgm" | "png") => {
            let resolution = resolution.ok_or_else(|| MapError::MissingResolution {
                path: path.to_path_buf(),
            })?;
            ros::load_bare_image(path, resolution)
        }
        Some("map") => {
            let resolution = resolution.unwrap_or(MOVINGAI_DEFAULT_RESOLUTION);
            let bytes = read(path)?;
            let grid = movingai::parse(&bytes, path, resolution)?;
            Ok(LoadedMap {
                grid,
                yaw: 0.0,
                source: path.to_path_buf(),
                image: path.to_path_buf(),
                format: MapFormat::MovingAi,
                thresholds: Thresholds::default(),
            })
        }
        _ => Err(MapError::UnsupportedExtension {
            path: path.to_path_buf(),
        }),
    }
}

fn read(path: &Path) -> Result<Vec<u8>, MapError> {
    std::fs::read(path).map_err(|source| MapError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn check_resolution(path: &Path, value: f64) -> Result<(), MapError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(MapError::BadResolution {
            path: path.to_path_buf(),
            value,
        })
    }
}

/// Rejects sizes past the caps before anything of that size is allocated.
fn check_size(path: &Path, width: u64, height: u64) -> Result<(), MapError> {
    if width == 0 || height == 0 {
        return Err(MapError::Format {
            path: path.to_path_buf(),
            what: format!("the map has no cells ({width}×{height})"),
        });
    }
    if width > u64::from(MAX_SIDE) || height > u64::from(MAX_SIDE) || width * height > MAX_CELLS {
        return Err(MapError::TooLarge {
            path: path.to_path_buf(),
            width,
            height,
        });
    }
    Ok(())
}

/// A geometry for a checked size (`check_size` guarantees both fit in `u32`).
fn geometry(width: u64, height: u64, resolution: f64, origin: [f64; 2]) -> GridGeometry {
    GridGeometry {
        width: u32::try_from(width).expect("check_size caps width at MAX_SIDE"),
        height: u32::try_from(height).expect("check_size caps height at MAX_SIDE"),
        resolution,
        origin,
    }
}

#[cfg(test)]
mod tests;
