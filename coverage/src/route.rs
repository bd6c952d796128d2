//! Paths as the planners build them: cell polylines with each segment marked as sweeping or
//! transit, transits planned with the core's A* on the inflated map and shortened by its
//! line-of-sight smoothing, staircases simplified within a tolerance.

use cairn_core::planning::{Traversability, astar, segment_clear, smooth_path};
use cairn_core::{Grid, GridGeometry};

use crate::CoverError;

/// A polyline of cell centres; `sweep[i]` says whether the segment from `cells[i]` to
/// `cells[i + 1]` is coverage work (`true`) or transit.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CellPath {
    /// Vertices, cell coordinates.
    pub cells: Vec<(i64, i64)>,
    /// One flag per segment.
    pub sweep: Vec<bool>,
}

impl CellPath {
    /// The last vertex.
    pub fn end(&self) -> Option<(i64, i64)> {
        self.cells.last().copied()
    }

    /// Appends a vertex reached by a segment of the given kind (the first vertex just starts
    /// the path; repeated vertices are dropped).
    pub fn push(&mut self, c: (i64, i64), sweep: bool) {
        match self.cells.last() {
            None => self.cells.push(c),
            Some(&last) if last == c => {}
            Some(_) => {
                self.cells.push(c);
                self.sweep.push(sweep);
            }
        }
    }

    /// Length in cells.
    pub fn length(&self) -> f64 {
        self.cells
            .windows(2)
            .map(|w| ((w[1].0 - w[0].0) as f64).hypot((w[1].1 - w[0].1) as f64))
            .sum()
    }

    /// Drops transit at the end: nothing is covered there.
    pub fn trim_trailing_transit(&mut self) {
        while self.sweep.last() == Some(&false) {
            self.sweep.pop();
            self.cells.pop();
        }
    }

    /// Removes vertices in the middle of straight runs of one kind.
    pub fn merge_collinear(&mut self) {
        if self.cells.len() < 3 {
            return;
        }
        let mut cells = vec![self.cells[0]];
        let mut sweep = Vec::with_capacity(self.sweep.len());
        for i in 1..self.cells.len() {
            let c = self.cells[i];
            let s = self.sweep[i - 1];
            if cells.len() >= 2 && sweep.last() == Some(&s) {
                let a = cells[cells.len() - 2];
                let b = cells[cells.len() - 1];
                let cross = (b.0 - a.0) * (c.1 - b.1) - (b.1 - a.1) * (c.0 - b.0);
                let dot = (b.0 - a.0) * (c.0 - b.0) + (b.1 - a.1) * (c.1 - b.1);
                if cross == 0 && dot > 0 {
                    if let Some(l) = cells.last_mut() {
                        *l = c;
                    }
                    continue;
                }
            }
            cells.push(c);
            sweep.push(s);
        }
        self.cells = cells;
        self.sweep = sweep;
    }
}

/// The transit from `a` to `b` on the inflated map: A*, then line-of-sight smoothing.
/// `None` when `b` cannot be reached.
///
/// The core's A* sets up arrays the size of the whole map for every search, which on a
/// 2000 × 2000 map costs more than the search itself when the two ends are a few metres
/// apart, as nearly all transits are. So the search runs on a window around both ends (a
/// margin of 16 cells, then 4 times wider each time no path is found inside) and only falls
/// back to the whole map when the window has grown to it. A path found in a window is a valid
/// path on the map, though not always the shortest the whole map allows.
pub fn transit(
    trav: &Traversability,
    a: (i64, i64),
    b: (i64, i64),
) -> Result<Option<Vec<(i64, i64)>>, CoverError> {
    if a == b {
        return Ok(Some(vec![a]));
    }
    if segment_clear(trav, a, b) {
        return Ok(Some(vec![a, b]));
    }
    let g = *trav.geometry();
    let (w, h) = (i64::from(g.width), i64::from(g.height));
    let mut margin = 16i64;
    loop {
        let x0 = (a.0.min(b.0) - margin).max(0);
        let y0 = (a.1.min(b.1) - margin).max(0);
        let x1 = (a.0.max(b.0) + margin).min(w - 1);
        let y1 = (a.1.max(b.1) + margin).min(h - 1);
        if x0 == 0 && y0 == 0 && x1 == w - 1 && y1 == h - 1 {
            return Ok(astar(trav, a, b)?.map(|p| smooth_path(trav, &p.cells)));
        }
        let geo = GridGeometry::new(
            (x1 - x0 + 1) as u32,
            (y1 - y0 + 1) as u32,
            g.resolution,
            g.origin,
        );
        let mut cells = Vec::with_capacity(geo.len());
        for y in y0..=y1 {
            for x in x0..=x1 {
                cells.push(trav.passage(x, y));
            }
        }
        let window = Grid::from_vec(geo, cells).ok_or(CoverError::Internal("window"))?;
        let sub = Traversability::from_passages(&window, trav.unknown_factor())?;
        if let Some(p) = astar(&sub, (a.0 - x0, a.1 - y0), (b.0 - x0, b.1 - y0))? {
            let cells: Vec<(i64, i64)> = p.cells.iter().map(|&(x, y)| (x + x0, y + y0)).collect();
            return Ok(Some(smooth_path(trav, &cells)));
        }
        margin *= 4;
    }
}

/// Appends a transit from the path's end to `b` (or starts the path at `b`).
pub fn transit_to(
    trav: &Traversability,
    path: &mut CellPath,
    b: (i64, i64),
) -> Result<(), CoverError> {
    let Some(a) = path.end() else {
        path.push(b, false);
        return Ok(());
    };
    let cells = transit(trav, a, b)?.ok_or(CoverError::Internal("transit target unreachable"))?;
    for c in cells.into_iter().skip(1) {
        path.push(c, false);
    }
    Ok(())
}

/// Distance of `p` from the segment `a → b`, cells.
fn deviation(p: (i64, i64), a: (i64, i64), b: (i64, i64)) -> f64 {
    let (dx, dy) = ((b.0 - a.0) as f64, (b.1 - a.1) as f64);
    let (px, py) = ((p.0 - a.0) as f64, (p.1 - a.1) as f64);
    let len2 = dx * dx + dy * dy;
    if len2 == 0.0 {
        return px.hypot(py);
    }
    let t = ((px * dx + py * dy) / len2).clamp(0.0, 1.0);
    (px - t * dx).hypot(py - t * dy)
}

/// Douglas-Peucker simplification of a polyline whose consecutive vertices are clear of
/// each other: a run collapses into one segment only when no dropped vertex lies more than
/// `tol` cells from it and the segment is clear on `trav`. So the result keeps within `tol` of
/// every dropped vertex (what the tool passes over stays within `tol` of the original) and
/// never crosses a blocked cell.
pub fn simplify(trav: &Traversability, pts: &[(i64, i64)], tol: f64) -> Vec<(i64, i64)> {
    if pts.len() < 3 {
        return pts.to_vec();
    }
    let mut keep = vec![false; pts.len()];
    keep[0] = true;
    keep[pts.len() - 1] = true;
    let mut stack = vec![(0usize, pts.len() - 1)];
    while let Some((i, j)) = stack.pop() {
        if j <= i + 1 {
            continue;
        }
        let (mut worst, mut at) = (-1.0, i + 1);
        for k in i + 1..j {
            let d = deviation(pts[k], pts[i], pts[j]);
            if d > worst {
                worst = d;
                at = k;
            }
        }
        if worst <= tol && segment_clear(trav, pts[i], pts[j]) {
            continue;
        }
        keep[at] = true;
        stack.push((i, at));
        stack.push((at, j));
    }
    pts.iter()
        .zip(&keep)
        .filter(|(_, k)| **k)
        .map(|(p, _)| *p)
        .collect()
}
