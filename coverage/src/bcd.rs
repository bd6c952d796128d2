//! Boustrophedon cellular decomposition on a grid and its Reeb graph (Choset and Pignon, FSR
//! 1997; the graph as Mannadiar and Rekleitis, ICRA 2010/2011, use it).
//!
//! A vertical sweep line moves along `x`. In each column the reachable cells form runs
//! (*segments*). Between column `x` and `x + 1`, segments that overlap in `y` are connected
//! (4-connectivity); the connected groups of that overlap relation are the events. A group of
//! one segment on each side continues a cell; any other group (a split, a merge, a cell born
//! or dying at an obstacle's side) is a critical point: a vertex of the Reeb graph where the
//! cells on its left end and the cells on its right begin. Every cell is so a run of
//! consecutive columns with exactly one segment each, consecutive segments overlapping: it can
//! be swept with lanes along `y` and its boundary walked column by column. The cells are the
//! graph's edges; each joins its left and right critical points.

use crate::region::Frame;

/// One cell of the decomposition (frame coordinates).
#[derive(Debug, Clone, PartialEq)]
pub struct BcdCell {
    /// First column.
    pub x0: i64,
    /// Per column from `x0`, the segment `(y0, y1)`, both included.
    pub segs: Vec<(i64, i64)>,
    /// Reeb-graph vertex at the left end.
    pub left: usize,
    /// Reeb-graph vertex at the right end.
    pub right: usize,
}

impl BcdCell {
    /// One past the last column.
    pub fn x1(&self) -> i64 {
        self.x0 + self.segs.len() as i64
    }

    /// Number of grid cells.
    pub fn area(&self) -> i64 {
        self.segs.iter().map(|s| s.1 - s.0 + 1).sum()
    }
}

/// The decomposition and its Reeb graph.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Decomposition {
    /// The cells: the graph's edges.
    pub cells: Vec<BcdCell>,
    /// Each vertex's position (frame cell coordinates, continuous): the middle of the event's
    /// extent on the boundary between the two columns.
    pub vertices: Vec<[f64; 2]>,
}

impl Decomposition {
    /// Length of a transit through cell `c` from one end to the other, in cells: along the
    /// segments' midpoints from the left vertex to the right one.
    pub fn transit_length(&self, c: usize) -> f64 {
        let cell = &self.cells[c];
        let mid = |i: usize| {
            let s = cell.segs[i];
            [
                cell.x0 as f64 + i as f64 + 0.5,
                (s.0 + s.1) as f64 / 2.0 + 0.5,
            ]
        };
        let d = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
        let mut len = d(self.vertices[cell.left], mid(0));
        for i in 1..cell.segs.len() {
            len += d(mid(i - 1), mid(i));
        }
        len + d(mid(cell.segs.len() - 1), self.vertices[cell.right])
    }
}

/// The runs of legal cells of column `x`, as `(first, last)` rows.
pub(crate) fn column_segments(frame: &Frame, x: i64) -> Vec<(i64, i64)> {
    let mut out = Vec::new();
    let mut y = 0;
    while y < frame.height {
        if frame.is_legal(x, y) {
            let y0 = y;
            while y + 1 < frame.height && frame.is_legal(x, y + 1) {
                y += 1;
            }
            out.push((y0, y));
        }
        y += 1;
    }
    out
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// Decomposes the frame's reachable cells.
pub fn decompose(frame: &Frame) -> Decomposition {
    let mut d = Decomposition::default();
    // Open cells: per segment of the previous column, the index of its cell.
    let mut prev: Vec<(i64, i64)> = Vec::new();
    let mut prev_cell: Vec<usize> = Vec::new();
    for x in 0..=frame.width {
        let next = if x < frame.width {
            column_segments(frame, x)
        } else {
            Vec::new()
        };
        // Union-find over prev (0..p) and next (p..p+n) segments joined by overlaps.
        let (p, n) = (prev.len(), next.len());
        let mut parent: Vec<usize> = (0..p + n).collect();
        let (mut i, mut j) = (0, 0);
        while i < p && j < n {
            let (a, b) = (prev[i], next[j]);
            if a.0 <= b.1 && b.0 <= a.1 {
                let (ri, rj) = (find(&mut parent, i), find(&mut parent, p + j));
                parent[ri.max(rj)] = ri.min(rj);
            }
            if a.1 < b.1 { i += 1 } else { j += 1 }
        }
        // Groups in order of their smallest member (deterministic).
        let mut groups: Vec<(usize, Vec<usize>, Vec<usize>)> = Vec::new();
        let mut group_of = vec![usize::MAX; p + n];
        for k in 0..p + n {
            let r = find(&mut parent, k);
            if group_of[r] == usize::MAX {
                group_of[r] = groups.len();
                groups.push((r, Vec::new(), Vec::new()));
            }
            let gi = group_of[r];
            if k < p {
                groups[gi].1.push(k);
            } else {
                groups[gi].2.push(k - p);
            }
        }
        let mut next_cell = vec![usize::MAX; n];
        for (_, left, right) in &groups {
            if left.len() == 1 && right.len() == 1 {
                let c = prev_cell[left[0]];
                d.cells[c].segs.push(next[right[0]]);
                next_cell[right[0]] = c;
                continue;
            }
            // A critical point on the boundary between columns x - 1 and x.
            let lo = left
                .iter()
                .map(|&k| prev[k].0)
                .chain(right.iter().map(|&k| next[k].0))
                .min()
                .unwrap_or(0);
            let hi = left
                .iter()
                .map(|&k| prev[k].1)
                .chain(right.iter().map(|&k| next[k].1))
                .max()
                .unwrap_or(0);
            let v = d.vertices.len();
            d.vertices.push([x as f64, (lo + hi) as f64 / 2.0 + 0.5]);
            for &k in left {
                d.cells[prev_cell[k]].right = v;
            }
            for &k in right {
                next_cell[k] = d.cells.len();
                d.cells.push(BcdCell {
                    x0: x,
                    segs: vec![next[k]],
                    left: v,
                    right: usize::MAX,
                });
            }
        }
        prev = next;
        prev_cell = next_cell;
    }
    d
}

/// A cell as it is swept: per column from `x0`, its segments in increasing `y`. Decomposition
/// cells have one per column; [`merge_islands`] joins cells around small obstacles, whose
/// columns then have several (a lane crossing the obstacle goes around it).
#[derive(Debug, Clone, PartialEq)]
pub struct SweepCell {
    /// First column.
    pub x0: i64,
    /// Per column, the segments `(y0, y1)` (both included), sorted.
    pub cols: Vec<Vec<(i64, i64)>>,
    /// Reeb-graph vertex at the left end.
    pub left: usize,
    /// Reeb-graph vertex at the right end.
    pub right: usize,
}

impl SweepCell {
    /// One past the last column.
    pub fn x1(&self) -> i64 {
        self.x0 + self.cols.len() as i64
    }

    /// The segments of column `x` (empty outside the cell).
    pub fn col(&self, x: i64) -> &[(i64, i64)] {
        usize::try_from(x - self.x0)
            .ok()
            .and_then(|i| self.cols.get(i))
            .map_or(&[], Vec::as_slice)
    }

    /// Lowest and highest row of column `x` (clamped into the cell).
    pub fn span(&self, x: i64) -> (i64, i64) {
        let c = self.col(x.clamp(self.x0, self.x1() - 1));
        (c.first().map_or(0, |s| s.0), c.last().map_or(-1, |s| s.1))
    }

    /// Length of a transit from one end to the other, cells: along the columns' mid-heights
    /// from the left vertex to the right one.
    pub fn transit_length(&self, vertices: &[[f64; 2]]) -> f64 {
        let mid = |i: usize| {
            let (lo, hi) = self.span(self.x0 + i as i64);
            [
                self.x0 as f64 + i as f64 + 0.5,
                (lo + hi) as f64 / 2.0 + 0.5,
            ]
        };
        let d = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
        let n = self.cols.len();
        let mut len = d(vertices[self.left], mid(0));
        for i in 1..n {
            len += d(mid(i - 1), mid(i));
        }
        len + d(mid(n - 1), vertices[self.right])
    }
}

/// Joins the cells around small obstacles: parallel cells between the same two critical points
/// (the cells above and below an island, as a chair leg makes) at most `max_cols` columns wide
/// become one cell with two segments per column; then a vertex left with one cell ending and
/// one starting there is no longer critical and the two cells are concatenated. Repeated until
/// nothing changes. On a cluttered map this removes most of the decomposition's cells, each of
/// which would cost a visit of its own; the price is a detour around the island on each lane
/// that crosses it.
pub fn merge_islands(d: &Decomposition, max_cols: i64) -> Vec<SweepCell> {
    let mut cells: Vec<Option<SweepCell>> = d
        .cells
        .iter()
        .map(|c| {
            Some(SweepCell {
                x0: c.x0,
                cols: c.segs.iter().map(|&s| vec![s]).collect(),
                left: c.left,
                right: c.right,
            })
        })
        .collect();
    loop {
        let mut changed = false;
        // Parallel narrow cells.
        let mut by_ends: std::collections::BTreeMap<(usize, usize), Vec<usize>> =
            Default::default();
        for (k, c) in cells.iter().enumerate() {
            if let Some(c) = c
                && (c.cols.len() as i64) <= max_cols
            {
                by_ends.entry((c.left, c.right)).or_default().push(k);
            }
        }
        for ks in by_ends.values().filter(|ks| ks.len() >= 2) {
            let first = ks[0];
            for &k in &ks[1..] {
                let Some(other) = cells[k].take() else {
                    continue;
                };
                if let Some(c) = cells[first].as_mut() {
                    for (col, extra) in c.cols.iter_mut().zip(other.cols) {
                        col.extend(extra);
                        col.sort_unstable();
                    }
                }
            }
            changed = true;
        }
        // Vertices with one cell ending and one starting.
        let mut ending = vec![Vec::new(); d.vertices.len()];
        let mut starting = vec![Vec::new(); d.vertices.len()];
        for (k, c) in cells.iter().enumerate() {
            if let Some(c) = c {
                ending[c.right].push(k);
                starting[c.left].push(k);
            }
        }
        for v in 0..d.vertices.len() {
            let (a, b) = match (ending[v].as_slice(), starting[v].as_slice()) {
                (&[a], &[b]) => (a, b),
                _ => continue,
            };
            if a == b || cells[a].is_none() {
                continue;
            }
            let Some(next) = cells[b].take() else {
                continue;
            };
            if let Some(c) = cells[a].as_mut() {
                c.cols.extend(next.cols);
                c.right = next.right;
                // The merged cell now ends where `next` did.
                ending[next.right].retain(|&k| k != b);
                ending[next.right].push(a);
            }
            changed = true;
        }
        if !changed {
            break;
        }
    }
    cells.into_iter().flatten().collect()
}

/// Groups cells into chains to sweep in one go: at every critical point, the cell ending
/// there and the cell starting there whose boundary spans overlap most (ties to the lower
/// index) are joined. A split or merge then costs only the side branch a visit of its own, not
/// a break of the main run of columns; the Reeb graph (and its tour) stays as it is and only
/// orders the chains. Each chain lists its cells left to right; every cell is in one chain.
pub fn chains(cells: &[SweepCell], vertices: usize) -> Vec<Vec<usize>> {
    let mut ending = vec![Vec::new(); vertices];
    let mut starting = vec![Vec::new(); vertices];
    for (k, c) in cells.iter().enumerate() {
        ending[c.right].push(k);
        starting[c.left].push(k);
    }
    let mut next = vec![usize::MAX; cells.len()];
    let mut has_prev = vec![false; cells.len()];
    for v in 0..vertices {
        let mut best: Option<(i64, usize, usize)> = None;
        for &a in &ending[v] {
            let (alo, ahi) = cells[a].span(cells[a].x1() - 1);
            for &b in &starting[v] {
                let (blo, bhi) = cells[b].span(cells[b].x0);
                let overlap = ahi.min(bhi) - alo.max(blo);
                if best.is_none_or(|(o, _, _)| overlap > o) {
                    best = Some((overlap, a, b));
                }
            }
        }
        if let Some((_, a, b)) = best {
            next[a] = b;
            has_prev[b] = true;
        }
    }
    let mut out = Vec::new();
    for (k, &prev) in has_prev.iter().enumerate() {
        if prev {
            continue;
        }
        let mut chain = vec![k];
        let mut at = k;
        while next[at] != usize::MAX {
            at = next[at];
            chain.push(at);
        }
        out.push(chain);
    }
    out
}

/// The cells of a chain as one cell (their columns in order).
pub fn join(cells: &[SweepCell], chain: &[usize]) -> SweepCell {
    let first = &cells[chain[0]];
    let mut cols = Vec::new();
    for &k in chain {
        cols.extend(cells[k].cols.iter().cloned());
    }
    SweepCell {
        x0: first.x0,
        cols,
        left: first.left,
        right: cells[chain[chain.len() - 1]].right,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::region::Axis;
    use cairn_core::planning::{Passage, Traversability};
    use cairn_core::{Grid, GridGeometry};

    /// A frame from rows drawn top first, `.` legal.
    pub(crate) fn frame(rows: &[&str]) -> Frame {
        let h = rows.len();
        let w = rows[0].len();
        let mut legal = vec![false; w * h];
        for (r, row) in rows.iter().enumerate() {
            for (x, ch) in row.chars().enumerate() {
                legal[(h - 1 - r) * w + x] = ch == '.';
            }
        }
        let g = GridGeometry::new(w as u32, h as u32, 1.0, [0.0, 0.0]);
        let passages = Grid::from_vec(
            g,
            legal
                .iter()
                .map(|&l| if l { Passage::Free } else { Passage::Blocked })
                .collect(),
        )
        .unwrap();
        Frame {
            axis: Axis::X,
            trav: Traversability::from_passages(&passages, 1.0).unwrap(),
            tool: legal.clone(),
            legal,
            width: w as i64,
            height: h as i64,
        }
    }

    #[test]
    fn an_obstacle_in_a_room_makes_four_cells_and_four_vertices() {
        let f = frame(&[
            ".........", //
            ".........",
            "...##....",
            "...##....",
            ".........",
        ]);
        let d = decompose(&f);
        // Left of the obstacle, above, below, right of it.
        assert_eq!(d.cells.len(), 4, "{d:?}");
        // Birth at the left wall, split, merge, death at the right wall.
        assert_eq!(d.vertices.len(), 4);
        let area: i64 = d.cells.iter().map(BcdCell::area).sum();
        assert_eq!(area, 45 - 4);
        let mut degree = vec![0; d.vertices.len()];
        for c in &d.cells {
            degree[c.left] += 1;
            degree[c.right] += 1;
        }
        assert_eq!(degree, vec![1, 3, 3, 1]);
    }
}
