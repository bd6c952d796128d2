//! Decoded images and their classification into cells.

use crate::grid::{Cell, Grid, GridGeometry};

/// How pixel values become cells: map_server's trinary rule (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thresholds {
    /// Occupancy above which a cell is occupied, in `[0, 1]`.
    pub occupied: f64,
    /// Occupancy below which a cell is free, in `[0, 1]`, at most `occupied`.
    pub free: f64,
    /// When set, dark pixels are free and light ones occupied.
    pub negate: bool,
}

impl Default for Thresholds {
    /// map_server's defaults: 0.65, 0.196, no negation.
    fn default() -> Self {
        Self {
            occupied: 0.65,
            free: 0.196,
            negate: false,
        }
    }
}

impl Thresholds {
    /// The cell for an occupancy in `[0, 1]`.
    pub fn classify(&self, occ: f64) -> Cell {
        if occ > self.occupied {
            Cell::Occupied
        } else if occ < self.free {
            Cell::Free
        } else {
            Cell::Unknown
        }
    }

    /// The cell for the mean of `channels` samples summing to `sum`, each at most `maxval`.
    ///
    /// Computed as map_server does, `(maxval - mean) / maxval` in `f64`, so values on a
    /// threshold land on the same side (depot's 205 against `free_thresh: 0.25` and 0.196).
    pub fn classify_level(&self, sum: u32, channels: u32, maxval: u32) -> Cell {
        let max = f64::from(maxval);
        let mean = if channels == 1 {
            f64::from(sum)
        } else {
            f64::from(sum) / f64::from(channels)
        };
        let occ = if self.negate {
            mean / max
        } else {
            (max - mean) / max
        };
        self.classify(occ)
    }
}

/// Pixel samples of one decoded image.
#[derive(Debug)]
pub(crate) enum Samples {
    U8(Vec<u8>),
    U16(Vec<u16>),
}

/// A decoded image, rows top first as stored in the file.
#[derive(Debug)]
pub(crate) struct Raster {
    pub width: u32,
    pub height: u32,
    /// Largest possible sample value (PGM maxval, or 255 / 65535).
    pub maxval: u32,
    /// Colour channels averaged per pixel: 1 (gray) or 3 (RGB).
    pub colors: u32,
    /// Samples per pixel: `colors`, plus one for alpha.
    pub stride: usize,
    pub samples: Samples,
}

impl Raster {
    /// The grid of this image: row order flipped so grid row 0 is the image's bottom row.
    pub fn classify(&self, thresholds: &Thresholds, geometry: GridGeometry) -> Grid<Cell> {
        match &self.samples {
            Samples::U8(s) => self.classify_samples(s, thresholds, geometry),
            Samples::U16(s) => self.classify_samples(s, thresholds, geometry),
        }
    }

    fn classify_samples<T: Copy + Into<u32>>(
        &self,
        samples: &[T],
        thresholds: &Thresholds,
        geometry: GridGeometry,
    ) -> Grid<Cell> {
        // One table entry per possible channel sum keeps the per-pixel work to a lookup.
        let levels = self.colors * self.maxval + 1;
        let table: Vec<Cell> = (0..levels)
            .map(|sum| thresholds.classify_level(sum, self.colors, self.maxval))
            .collect();
        let width = self.width as usize;
        let row_len = width * self.stride;
        let colors = self.colors as usize;
        let mut cells = Vec::with_capacity(width * self.height as usize);
        for row in samples.chunks_exact(row_len).rev() {
            for pixel in row.chunks_exact(self.stride) {
                let sum: u32 = pixel[..colors].iter().map(|&v| v.into()).sum();
                // Decoders guarantee samples <= maxval, so the sum indexes the table; an
                // out-of-range sum would be a decoder bug, and Unknown is the safe reading.
                cells.push(table.get(sum as usize).copied().unwrap_or(Cell::Unknown));
            }
        }
        Grid::from_vec(geometry, cells).expect("one cell per pixel of a width×height image")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_thresholds_match_map_server() {
        let t = Thresholds::default();
        assert_eq!(t.classify_level(0, 1, 255), Cell::Occupied);
        assert_eq!(t.classify_level(254, 1, 255), Cell::Free);
        // 205 is map_saver's unknown: occ = 50/255 = 0.19608 > 0.196.
        assert_eq!(t.classify_level(205, 1, 255), Cell::Unknown);
        // The values either side of occupied_thresh: 89 -> occ 0.6510, 90 -> occ 0.6471.
        assert_eq!(t.classify_level(89, 1, 255), Cell::Occupied);
        assert_eq!(t.classify_level(90, 1, 255), Cell::Unknown);
    }

    #[test]
    fn custom_free_threshold_moves_205_to_free() {
        let t = Thresholds {
            free: 0.25,
            ..Thresholds::default()
        };
        assert_eq!(t.classify_level(205, 1, 255), Cell::Free);
    }

    #[test]
    fn negate_swaps_dark_and_light() {
        let t = Thresholds {
            negate: true,
            ..Thresholds::default()
        };
        assert_eq!(t.classify_level(0, 1, 255), Cell::Free);
        assert_eq!(t.classify_level(255, 1, 255), Cell::Occupied);
        assert_eq!(t.classify_level(100, 1, 255), Cell::Unknown);
    }

    #[test]
    fn other_maxvals_scale() {
        let t = Thresholds::default();
        assert_eq!(t.classify_level(15, 1, 15), Cell::Free);
        assert_eq!(t.classify_level(0, 1, 15), Cell::Occupied);
        assert_eq!(t.classify_level(10, 1, 15), Cell::Unknown);
        assert_eq!(t.classify_level(65535, 1, 65535), Cell::Free);
        assert_eq!(t.classify_level(1, 1, 1), Cell::Free);
        assert_eq!(t.classify_level(0, 1, 1), Cell::Occupied);
    }

    #[test]
    fn rgb_is_averaged() {
        let t = Thresholds::default();
        // (255 + 255 + 0) / 3 = 170: occ 0.333, unknown.
        assert_eq!(t.classify_level(510, 3, 255), Cell::Unknown);
        assert_eq!(t.classify_level(765, 3, 255), Cell::Free);
        assert_eq!(t.classify_level(255, 3, 255), Cell::Occupied);
    }

    #[test]
    fn rows_are_flipped_and_alpha_ignored() {
        // 2×2 gray+alpha, top row: black (opaque), white (transparent); bottom: white, 205.
        let raster = Raster {
            width: 2,
            height: 2,
            maxval: 255,
            colors: 1,
            stride: 2,
            samples: Samples::U8(vec![0, 255, 255, 0, 255, 255, 205, 255]),
        };
        let geometry = GridGeometry::new(2, 2, 1.0, [0.0, 0.0]);
        let grid = raster.classify(&Thresholds::default(), geometry);
        assert_eq!(
            grid.data(),
            &[Cell::Free, Cell::Unknown, Cell::Occupied, Cell::Free]
        );
    }
}
