//! Raster pictures of a coverage run: the decomposition's cells, the single-robot tour, the
//! fleet's planned and driven paths, and the area swept more than once. Plain RGB rasters
//! through the workspace's one PNG encoder, one or more pixels per map cell.

use std::path::Path;

use anyhow::Context;
use cairn_core::{Cell, Grid, GridGeometry};
use cairn_coverage::{Axis, CoveragePlan};

/// Distinct colours for robots and cells, in order.
const PALETTE: [[u8; 3]; 10] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [23, 190, 207],
];

/// An RGB canvas over a map, `scale` pixels per cell, row 0 at the top.
pub struct Canvas {
    geometry: GridGeometry,
    scale: usize,
    w: usize,
    h: usize,
    px: Vec<u8>,
}

impl std::fmt::Debug for Canvas {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Canvas")
            .field("w", &self.w)
            .field("h", &self.h)
            .finish()
    }
}

impl Canvas {
    /// The map drawn in greys: free white, occupied black, unknown grey.
    pub fn new(map: &Grid<Cell>) -> Self {
        let g = *map.geometry();
        let side = g.width.max(g.height).max(1) as usize;
        let scale = (1200 / side).clamp(1, 6);
        let (w, h) = (g.width as usize * scale, g.height as usize * scale);
        let mut c = Self {
            geometry: g,
            scale,
            w,
            h,
            px: vec![0; w * h * 3],
        };
        for (i, cell) in map.data().iter().enumerate() {
            let (x, y) = g.coords(i);
            let col = match cell {
                Cell::Free => [255, 255, 255],
                Cell::Occupied => [40, 40, 40],
                Cell::Unknown => [170, 170, 170],
            };
            c.fill_cell(i64::from(x), i64::from(y), col);
        }
        c
    }

    /// Paints one map cell.
    pub fn fill_cell(&mut self, x: i64, y: i64, col: [u8; 3]) {
        let g = self.geometry;
        if !g.contains(x, y) {
            return;
        }
        let s = self.scale;
        let top = (g.height as usize - 1 - y as usize) * s;
        for r in top..top + s {
            for k in x as usize * s..(x as usize + 1) * s {
                let o = (r * self.w + k) * 3;
                self.px[o..o + 3].copy_from_slice(&col);
            }
        }
    }

    fn dot(&mut self, px: i64, py: i64, col: [u8; 3]) {
        if px >= 0 && py >= 0 && (px as usize) < self.w && (py as usize) < self.h {
            let o = (py as usize * self.w + px as usize) * 3;
            self.px[o..o + 3].copy_from_slice(&col);
        }
    }

    fn to_px(&self, p: [f64; 2]) -> [f64; 2] {
        let [gx, gy] = self.geometry.world_to_grid(p[0], p[1]);
        let s = self.scale as f64;
        [gx * s, (self.geometry.height as f64 - gy) * s]
    }

    /// A polyline in world metres.
    pub fn polyline(&mut self, pts: &[[f64; 2]], col: [u8; 3]) {
        for w in pts.windows(2) {
            let (a, b) = (self.to_px(w[0]), self.to_px(w[1]));
            let n = (b[0] - a[0]).abs().max((b[1] - a[1]).abs()).ceil().max(1.0) as usize;
            for k in 0..=n {
                let t = k as f64 / n as f64;
                self.dot(
                    (a[0] + t * (b[0] - a[0])).floor() as i64,
                    (a[1] + t * (b[1] - a[1])).floor() as i64,
                    col,
                );
            }
        }
    }

    /// Writes the PNG.
    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        let png = cairn_core::mapio::encode_png(&self.px, self.w as u32, self.h as u32, 3)
            .context("encoding PNG")?;
        std::fs::write(path, png).with_context(|| format!("writing {}", path.display()))
    }
}

fn tint(col: [u8; 3], f: f64) -> [u8; 3] {
    col.map(|c| (255.0 - (255.0 - c as f64) * f) as u8)
}

/// The decomposition's cells, each in its own colour, with the critical points between them.
pub fn cells(map: &Grid<Cell>, plan: &CoveragePlan, path: &Path) -> anyhow::Result<()> {
    let mut c = Canvas::new(map);
    for (k, cell) in plan.cells.iter().enumerate() {
        let col = tint(PALETTE[k % PALETTE.len()], 0.55);
        for &[line, a, b] in &cell.runs {
            for v in a..=b {
                match plan.axis {
                    Axis::X => c.fill_cell(line, v, col),
                    Axis::Y => c.fill_cell(v, line, col),
                }
            }
        }
    }
    c.save(path)
}

/// The single-robot plan over the map, its colour going from blue (start) to red (end).
pub fn tour(map: &Grid<Cell>, plan: &CoveragePlan, path: &Path) -> anyhow::Result<()> {
    let mut c = Canvas::new(map);
    let pts = &plan.single.points;
    let n = pts.len().max(2) - 1;
    for (k, w) in pts.windows(2).enumerate() {
        let t = k as f64 / n as f64;
        let col = [(255.0 * t) as u8, 40, (255.0 * (1.0 - t)) as u8];
        let col = if plan.single.sweep.get(k) == Some(&true) {
            col
        } else {
            [150, 150, 150]
        };
        c.polyline(w, col);
    }
    c.save(path)
}

/// Each robot's planned path (light) and driven path (dark).
pub fn paths(
    map: &Grid<Cell>,
    planned: &[&[[f64; 2]]],
    driven: &[&[[f64; 2]]],
    path: &Path,
) -> anyhow::Result<()> {
    let mut c = Canvas::new(map);
    for (i, p) in planned.iter().enumerate() {
        c.polyline(p, tint(PALETTE[i % PALETTE.len()], 0.4));
    }
    for (i, p) in driven.iter().enumerate() {
        c.polyline(p, PALETTE[i % PALETTE.len()]);
    }
    c.save(path)
}

/// The tool-reachable area by passes: missed red, once green, twice or more blue.
pub fn passes(
    map: &Grid<Cell>,
    area: &Grid<bool>,
    counts: &[u16],
    path: &Path,
) -> anyhow::Result<()> {
    let mut c = Canvas::new(map);
    let g = *area.geometry();
    for (i, (&a, &n)) in area.data().iter().zip(counts).enumerate() {
        if !a {
            continue;
        }
        let (x, y) = g.coords(i);
        let col = match n {
            0 => [230, 30, 30],
            1 => [150, 220, 150],
            _ => [70, 90, 230],
        };
        c.fill_cell(i64::from(x), i64::from(y), col);
    }
    c.save(path)
}
