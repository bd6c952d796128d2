//! Line-of-sight shortcutting of grid paths.

use super::{Passage, Traversability};
use crate::raycast::traverse;

/// Whether the straight segment between the centres of cells `a` and `b` crosses only known
/// free traversable cells ([`Passage::Free`]).
///
/// The exact cell traversal checks every cell the segment passes through. A segment that runs
/// exactly through a cell corner touches all four cells there, but a traversal visits only
/// two of them; so the segment is traversed twice, shifted by a hair to either side, and both
/// must be clear. That also forbids corner cutting past an obstacle on 45° segments.
pub fn segment_clear(trav: &Traversability, a: (i64, i64), b: (i64, i64)) -> bool {
    let start = [a.0 as f64 + 0.5, a.1 as f64 + 0.5];
    let end = [b.0 as f64 + 0.5, b.1 as f64 + 0.5];
    let (dx, dy) = (end[0] - start[0], end[1] - start[1]);
    let len = dx.hypot(dy);
    if len == 0.0 {
        return trav.passage(a.0, a.1) == Passage::Free;
    }
    // Far below a cell, far above f64 rounding at grid coordinates.
    const SHIFT: f64 = 1e-6;
    let (nx, ny) = (-dy / len * SHIFT, dx / len * SHIFT);
    let free = |x: i64, y: i64| trav.passage(x, y) == Passage::Free;
    traverse(
        [start[0] + nx, start[1] + ny],
        [end[0] + nx, end[1] + ny],
        free,
    ) && traverse(
        [start[0] - nx, start[1] - ny],
        [end[0] - nx, end[1] - ny],
        free,
    )
}

/// Shortens a path by replacing runs of cells with straight segments where
/// [`segment_clear`] allows: from each kept waypoint, the next kept waypoint is the last path
/// cell before the first one that is not in line of sight. The result starts and ends at the
/// path's ends, every segment is clear (raw path steps through penalised cells are kept as they
/// are), and by the triangle inequality it is never longer than the input.
pub fn smooth_path(trav: &Traversability, cells: &[(i64, i64)]) -> Vec<(i64, i64)> {
    let Some(&first) = cells.first() else {
        return Vec::new();
    };
    let mut out = vec![first];
    let mut anchor = 0;
    while anchor + 1 < cells.len() {
        let mut next = anchor + 1;
        while next + 1 < cells.len() && segment_clear(trav, cells[anchor], cells[next + 1]) {
            next += 1;
        }
        out.push(cells[next]);
        anchor = next;
    }
    out
}

/// Euclidean length of a polyline of cell centres, metres.
pub fn path_length(cells: &[(i64, i64)], resolution: f64) -> f64 {
    cells
        .windows(2)
        .map(|w| {
            let dx = (w[1].0 - w[0].0) as f64;
            let dy = (w[1].1 - w[0].1) as f64;
            dx.hypot(dy)
        })
        .sum::<f64>()
        * resolution
}
