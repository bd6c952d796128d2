//! The space to cover: the map inflated by the robot's footprint, the connected region the
//! robots can drive their centres in, and the area the tool can reach from there.
//!
//! Planning happens in a *frame* in which lanes run along grid columns (along `y`) and the
//! decomposition's sweep line moves along `x`. The map's own frame is [`Axis::X`]-sweep; the
//! other orientation is the map transposed, which turns "lanes along x" into "lanes along y"
//! exactly (no resampling), and every cell found there is transposed back on the way out.

use std::collections::VecDeque;

use cairn_core::planning::{Passage, Traversability, UnknownPolicy, inflate};
use cairn_core::{Cell, Grid, GridGeometry};

use crate::CoverError;

/// Which way the decomposition's sweep line moves; lanes are perpendicular to it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// The sweep line moves along x: lanes run along y (grid columns).
    X,
    /// The sweep line moves along y: lanes run along x (grid rows).
    Y,
}

/// A planning frame: the inflated map and the reachable centres, possibly transposed.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Which orientation this frame plans.
    pub axis: Axis,
    /// Inflated map in this frame.
    pub trav: Traversability,
    /// Cells of this frame whose centre a robot can drive to from the start, row-major.
    pub legal: Vec<bool>,
    /// The tool-reachable area in this frame, row-major.
    pub tool: Vec<bool>,
    /// Columns.
    pub width: i64,
    /// Rows.
    pub height: i64,
}

impl Frame {
    /// Builds the frame for `axis` from the map's inflated traversability and reachable mask
    /// (both in the map's own frame).
    pub fn new(
        axis: Axis,
        trav: &Traversability,
        legal: &Grid<bool>,
        tool: &Grid<bool>,
    ) -> Result<Self, CoverError> {
        let g = *legal.geometry();
        let (w, h) = (i64::from(g.width), i64::from(g.height));
        match axis {
            Axis::X => Ok(Self {
                axis,
                trav: trav.clone(),
                legal: legal.data().to_vec(),
                tool: tool.data().to_vec(),
                width: w,
                height: h,
            }),
            Axis::Y => {
                let tg = GridGeometry::new(g.height, g.width, g.resolution, [0.0, 0.0]);
                let mut passages = Vec::with_capacity(g.len());
                let mut mask = Vec::with_capacity(g.len());
                let mut tmask = Vec::with_capacity(g.len());
                for ty in 0..w {
                    for tx in 0..h {
                        passages.push(trav.passage(ty, tx));
                        mask.push(legal.data()[(tx * w + ty) as usize]);
                        tmask.push(tool.data()[(tx * w + ty) as usize]);
                    }
                }
                let grid = Grid::from_vec(tg, passages).ok_or(CoverError::Internal("transpose"))?;
                Ok(Self {
                    axis,
                    trav: Traversability::from_passages(&grid, 1.0)?,
                    legal: mask,
                    tool: tmask,
                    width: h,
                    height: w,
                })
            }
        }
    }

    /// Whether `(x, y)` is a reachable centre.
    #[inline]
    pub fn is_legal(&self, x: i64, y: i64) -> bool {
        x >= 0
            && y >= 0
            && x < self.width
            && y < self.height
            && self.legal[(y * self.width + x) as usize]
    }

    /// Whether `(x, y)` is in the tool-reachable area.
    #[inline]
    pub fn is_tool(&self, x: i64, y: i64) -> bool {
        x >= 0
            && y >= 0
            && x < self.width
            && y < self.height
            && self.tool[(y * self.width + x) as usize]
    }

    /// A cell of this frame in the map's frame.
    #[inline]
    pub fn to_map(&self, c: (i64, i64)) -> (i64, i64) {
        match self.axis {
            Axis::X => c,
            Axis::Y => (c.1, c.0),
        }
    }

    /// A cell of the map's frame in this frame.
    #[inline]
    pub fn from_map(&self, c: (i64, i64)) -> (i64, i64) {
        self.to_map(c)
    }
}

/// The map prepared for coverage: inflated, the reachable region and the tool-reachable area.
#[derive(Debug, Clone)]
pub struct Region {
    /// The planning grid: the map, or the map refined (see `CoverConfig::refine_max`).
    pub map: Grid<Cell>,
    /// The map inflated by the robot radius plus clearance (unknown cells are obstacles).
    pub trav: Traversability,
    /// Cells whose centre the robots can drive to: the 4-connected traversable component
    /// holding the first robot's start (or the largest one without starts).
    pub reachable: Grid<bool>,
    /// Free cells whose centre lies within half a tool width of a reachable centre: what the
    /// tool can sweep at all, the denominator of the coverage metric.
    pub tool_area: Grid<bool>,
    /// The robots' start cells (after snapping onto a free cell), map frame. A robot whose
    /// start is not in the first robot's region gets an empty plan (nothing it can reach is
    /// to be covered).
    pub starts: Vec<(i64, i64)>,
}

impl Region {
    /// Inflates `grid` by `inflation_m`, finds the region reachable from `starts` (world
    /// metres; a start on a blocked cell moves to the nearest reachable cell within
    /// `snap_m`), and the tool-reachable area for a tool `tool_width` metres wide.
    pub fn new(
        grid: &Grid<Cell>,
        inflation_m: f64,
        tool_width: f64,
        starts: &[[f64; 2]],
        snap_m: f64,
    ) -> Result<Self, CoverError> {
        let trav = inflate(grid, inflation_m, UnknownPolicy::Obstacle)?;
        let g = *grid.geometry();
        let (w, h) = (i64::from(g.width), i64::from(g.height));
        let free = |x: i64, y: i64| trav.passage(x, y) == Passage::Free;
        let mut label = vec![u32::MAX; g.len()];
        let mut seed = None;
        let mut start_cells = Vec::with_capacity(starts.len());
        for (robot, s) in starts.iter().enumerate() {
            if !(s[0].is_finite() && s[1].is_finite()) {
                return Err(CoverError::StartOutside { robot });
            }
            let (cx, cy) = g.world_to_cell(s[0], s[1]);
            if !g.contains(cx, cy) {
                return Err(CoverError::StartOutside { robot });
            }
            let c = nearest(&free, (cx, cy), (snap_m / g.resolution).ceil() as i64)
                .ok_or(CoverError::StartBlocked { robot })?;
            start_cells.push(c);
        }
        if let Some(&c) = start_cells.first() {
            seed = Some(c);
        }
        let seed = match seed {
            Some(c) => c,
            None => largest_component(&free, w, h, &mut label).ok_or(CoverError::NothingToCover)?,
        };
        label.fill(u32::MAX);
        flood(&free, seed, w, h, &mut label, 0);
        let reachable: Vec<bool> = label.iter().map(|&l| l == 0).collect();
        let tool_area = dilate(grid, &reachable, tool_width / 2.0);
        let reachable = Grid::from_vec(g, reachable).ok_or(CoverError::Internal("mask size"))?;
        Ok(Self {
            map: grid.clone(),
            trav,
            reachable,
            tool_area,
            starts: start_cells,
        })
    }
}

/// The nearest cell (by squared distance, ties row-major) within `radius` cells of `c` for
/// which `ok` holds.
fn nearest(ok: &impl Fn(i64, i64) -> bool, c: (i64, i64), radius: i64) -> Option<(i64, i64)> {
    if ok(c.0, c.1) {
        return Some(c);
    }
    let mut best: Option<(i64, (i64, i64))> = None;
    for dy in -radius..=radius {
        for dx in -radius..=radius {
            let d = dx * dx + dy * dy;
            if d > radius * radius || !ok(c.0 + dx, c.1 + dy) {
                continue;
            }
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, (c.0 + dx, c.1 + dy)));
            }
        }
    }
    best.map(|b| b.1)
}

/// 4-connected flood fill of `ok` cells from `seed`, writing `id` into `label`; returns the
/// component's size.
fn flood(
    ok: &impl Fn(i64, i64) -> bool,
    seed: (i64, i64),
    w: i64,
    h: i64,
    label: &mut [u32],
    id: u32,
) -> usize {
    let mut queue = VecDeque::from([seed]);
    label[(seed.1 * w + seed.0) as usize] = id;
    let mut n = 0;
    while let Some((x, y)) = queue.pop_front() {
        n += 1;
        for (nx, ny) in [(x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)] {
            if nx < 0 || ny < 0 || nx >= w || ny >= h {
                continue;
            }
            let i = (ny * w + nx) as usize;
            if label[i] == u32::MAX && ok(nx, ny) {
                label[i] = id;
                queue.push_back((nx, ny));
            }
        }
    }
    n
}

/// A cell of the largest 4-connected component of `ok` cells (the first in row-major order on
/// ties), or `None` when there is none.
fn largest_component(
    ok: &impl Fn(i64, i64) -> bool,
    w: i64,
    h: i64,
    label: &mut [u32],
) -> Option<(i64, i64)> {
    let mut best: Option<(usize, (i64, i64))> = None;
    let mut id = 0;
    for y in 0..h {
        for x in 0..w {
            if label[(y * w + x) as usize] != u32::MAX || !ok(x, y) {
                continue;
            }
            let n = flood(ok, (x, y), w, h, label, id);
            id += 1;
            if best.is_none_or(|(bn, _)| n > bn) {
                best = Some((n, (x, y)));
            }
        }
    }
    best.map(|b| b.1)
}

/// Free cells of `grid` whose centre lies within `radius_m` of a cell set in `mask`.
pub(crate) fn dilate(grid: &Grid<Cell>, mask: &[bool], radius_m: f64) -> Grid<bool> {
    let g = *grid.geometry();
    let (w, h) = (i64::from(g.width), i64::from(g.height));
    // Row spans of the disc of cells whose sample point (see `metrics`) lies within the
    // radius of a centre: the tool-reachable area and the swept area judge cells alike.
    let r = radius_m / g.resolution;
    let ri = r.ceil() as i64 + 1;
    let [sx, sy] = crate::metrics::SAMPLE_OFFSET;
    let mut spans: Vec<(i64, i64, i64)> = Vec::new();
    for dy in -ri..=ri {
        let xs: Vec<i64> = (-ri..=ri)
            .filter(|&dx| (dx as f64 + sx).powi(2) + (dy as f64 + sy).powi(2) <= r * r)
            .collect();
        if let (Some(&a), Some(&b)) = (xs.first(), xs.last()) {
            spans.push((dy, a, b));
        }
    }
    let mut out = vec![false; g.len()];
    for y in 0..h {
        for x in 0..w {
            if !mask[(y * w + x) as usize] {
                continue;
            }
            for &(dy, x0, x1) in &spans {
                let yy = y + dy;
                if yy < 0 || yy >= h {
                    continue;
                }
                let a = (x + x0).max(0);
                let b = (x + x1).min(w - 1);
                let base = (yy * w) as usize;
                out[base + a as usize..=base + b as usize].fill(true);
            }
        }
    }
    for (o, c) in out.iter_mut().zip(grid.data()) {
        *o &= *c == Cell::Free;
    }
    Grid::from_vec(g, out).unwrap_or_else(|| Grid::filled(g, false))
}

/// A cell centre (world metres) in the largest region a robot inflated by `inflation_m` can
/// drive in, for callers without robot poses (the first such cell in row-major order).
pub fn largest_region_start(grid: &Grid<Cell>, inflation_m: f64) -> Result<[f64; 2], CoverError> {
    let trav = inflate(grid, inflation_m, UnknownPolicy::Obstacle)?;
    let g = *grid.geometry();
    let free = |x: i64, y: i64| trav.passage(x, y) == Passage::Free;
    let mut label = vec![u32::MAX; g.len()];
    let c = largest_component(&free, i64::from(g.width), i64::from(g.height), &mut label)
        .ok_or(CoverError::NothingToCover)?;
    Ok(g.cell_center(c.0, c.1))
}
