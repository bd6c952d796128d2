//! Why a map could not be read or written.

use std::path::{Path, PathBuf};

use super::{MAX_CELLS, MAX_SIDE};

/// A failure to read or write a map file. Every message starts with the file concerned.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// The file could not be read or written.
    #[error("{}: {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// The YAML file is not valid YAML.
    #[error("{}: not valid YAML: {source}", .path.display())]
    Yaml {
        /// The YAML file.
        path: PathBuf,
        /// What the YAML parser said.
        #[source]
        source: serde_yaml::Error,
    },
    /// A map_server YAML key is missing or has an unusable value.
    #[error("{}: `{field}` {what}", .path.display())]
    Field {
        /// The YAML file.
        path: PathBuf,
        /// The key.
        field: &'static str,
        /// What is wrong with it.
        what: String,
    },
    /// The YAML asks for a map_server mode other than `trinary`.
    #[error(
        "{}: mode `{mode}` is not supported: a Cairn grid is three-valued, use `mode: trinary`",
        .path.display()
    )]
    UnsupportedMode {
        /// The YAML file.
        path: PathBuf,
        /// The mode it names.
        mode: String,
    },
    /// The YAML's image exists neither as written nor next to the YAML.
    #[error("{}: image `{image}` not found (looked for {})", .yaml.display(), list(.tried))]
    ImageNotFound {
        /// The YAML file.
        yaml: PathBuf,
        /// The `image:` value as written.
        image: String,
        /// The paths tried, in order.
        tried: Vec<PathBuf>,
    },
    /// The file's content is malformed (bad header, truncated data, bad value).
    #[error("{}: {what}", .path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong, and where.
        what: String,
    },
    /// A Moving AI map holds a character that is no known terrain.
    #[error(
        "{}: line {line}, column {column}: unknown terrain {found:?} (free: . G S; occupied: @ O T W)",
        .path.display()
    )]
    BadTerrain {
        /// The `.map` file.
        path: PathBuf,
        /// 1-based line in the file.
        line: usize,
        /// 1-based column (in characters).
        column: usize,
        /// The character found.
        found: char,
    },
    /// The declared size exceeds [`MAX_SIDE`] per side or [`MAX_CELLS`] cells.
    #[error(
        "{}: {width}×{height} cells is too large (at most {MAX_SIDE} per side and {MAX_CELLS} cells)",
        .path.display()
    )]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Declared width, cells.
        width: u64,
        /// Declared height, cells.
        height: u64,
    },
    /// A bare image was given without a resolution.
    #[error(
        "{}: a bare image carries no cell size; give a resolution in metres (e.g. --resolution 0.05), \
         as map_server's `map_server IMAGE RESOLUTION` form requires",
        .path.display()
    )]
    MissingResolution {
        /// The image.
        path: PathBuf,
    },
    /// A resolution that is not a positive, finite number of metres.
    #[error("{}: resolution {value} is not a positive finite number of metres", .path.display())]
    BadResolution {
        /// The file it was given for.
        path: PathBuf,
        /// The value.
        value: f64,
    },
    /// A resolution was given for a YAML map that sets a different one.
    #[error(
        "{}: the file sets resolution {file} m but {given} m was asked for; drop the override",
        .path.display()
    )]
    ResolutionConflict {
        /// The YAML file.
        path: PathBuf,
        /// The file's resolution, metres.
        file: f64,
        /// The caller's, metres.
        given: f64,
    },
    /// The extension names no map format this module reads or writes.
    #[error(
        "{}: unsupported file type (expected .yaml, .yml, .pgm, .png or .map)",
        .path.display()
    )]
    UnsupportedExtension {
        /// The file.
        path: PathBuf,
    },
    /// The PNG codec failed (corrupt or truncated PNG, or a write error).
    #[error("{}: PNG: {source}", .path.display())]
    Png {
        /// The image.
        path: PathBuf,
        /// What the codec said.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

impl MapError {
    /// A [`MapError::Format`] for `path`.
    pub(crate) fn format(path: &Path, what: impl Into<String>) -> Self {
        MapError::Format {
            path: path.to_path_buf(),
            what: what.into(),
        }
    }
}

fn list(paths: &[PathBuf]) -> String {
    paths
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}
