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

/// The runs of legal cells of column `x`.
fn column_segments(frame: &Frame, x: i64) -> Vec<(i64, i64)> {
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
