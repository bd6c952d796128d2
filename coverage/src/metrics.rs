//! How good a coverage is: the tool's swept area rasterised against the tool-reachable area,
//! length against the area / width lower bound, area swept more than once, turns.

use cairn_core::{Grid, GridGeometry};
use serde::Serialize;

/// A sample point per cell, a hair off its centre: a tool edge that runs exactly through a
/// row of cell centres (lanes an integer number of cells apart) then counts those cells to
/// one side only, neither twice nor never.
pub(crate) const SAMPLE_OFFSET: [f64; 2] = [0.013_7, 0.007_1];
const SAMPLE: [f64; 2] = [0.5 + SAMPLE_OFFSET[0], 0.5 + SAMPLE_OFFSET[1]];

/// Two sweeps of a cell count as separate passes when the robot travelled more than this many
/// tool widths between them (a U-turn's connector and both lanes are one pass at their seam).
const NEW_PASS_WIDTHS: f64 = 2.0;

/// Coverage figures of one or more paths.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Metrics {
    /// Tool-reachable free area, m².
    pub tool_area_m2: f64,
    /// Part of it the tool passed over, m².
    pub swept_m2: f64,
    /// `swept_m2 / tool_area_m2`.
    pub swept_fraction: f64,
    /// Part of it passed over in two or more separate passes, as a fraction of the area.
    pub redundancy: f64,
    /// Total path length, metres.
    pub length_m: f64,
    /// Length over the lower bound `tool_area / tool_width`.
    pub length_ratio: f64,
    /// Heading changes of at least [`TURN_ANGLE_DEG`] degrees.
    pub turns: usize,
}

/// Smallest heading change counted as a turn, degrees.
pub const TURN_ANGLE_DEG: f64 = 30.0;

/// Path length, metres.
pub fn length(points: &[[f64; 2]]) -> f64 {
    points
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum()
}

/// Vertices where the heading changes by at least [`TURN_ANGLE_DEG`] (zero-length segments
/// are skipped).
pub fn turns(points: &[[f64; 2]]) -> usize {
    let min = TURN_ANGLE_DEG.to_radians();
    let mut last: Option<f64> = None;
    let mut n = 0;
    for w in points.windows(2) {
        let (dx, dy) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
        if dx.hypot(dy) < 1e-9 {
            continue;
        }
        let h = dy.atan2(dx);
        if let Some(l) = last {
            let d = cairn_core::wrap_angle(h - l).abs();
            if d >= min - 1e-9 {
                n += 1;
            }
        }
        last = Some(h);
    }
    n
}

/// Calls `f(x, y, t)` for every cell of a `w × h` grid whose sample point lies within `r`
/// cells of the segment `a → b` (grid coordinates), `t` in `[0, 1]` where along the segment
/// the nearest point is.
pub(crate) fn capsule(
    a: [f64; 2],
    b: [f64; 2],
    r: f64,
    w: i64,
    h: i64,
    mut f: impl FnMut(i64, i64, f64),
) {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let r2 = r * r;
    let x0 = ((a[0].min(b[0]) - r - 1.0).floor() as i64).max(0);
    let x1 = ((a[0].max(b[0]) + r + 1.0).ceil() as i64).min(w - 1);
    let y0 = ((a[1].min(b[1]) - r - 1.0).floor() as i64).max(0);
    let y1 = ((a[1].max(b[1]) + r + 1.0).ceil() as i64).min(h - 1);
    for y in y0..=y1 {
        for x in x0..=x1 {
            let (px, py) = (x as f64 + SAMPLE[0] - a[0], y as f64 + SAMPLE[1] - a[1]);
            let t = if len2 > 0.0 {
                ((px * dx + py * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (ex, ey) = (px - t * dx, py - t * dy);
            if ex * ex + ey * ey <= r2 {
                f(x, y, t);
            }
        }
    }
}

/// Per cell, the number of separate passes of a tool `width` metres wide along `paths` (world
/// metres); passes of different paths add up.
pub fn passes(geometry: &GridGeometry, paths: &[&[[f64; 2]]], width: f64) -> Vec<u16> {
    let g = geometry;
    let (w, h) = (i64::from(g.width), i64::from(g.height));
    let r = width / 2.0 / g.resolution;
    let gap = NEW_PASS_WIDTHS * width / g.resolution;
    let mut count = vec![0u16; g.len()];
    let mut last = vec![f64::NEG_INFINITY; g.len()];
    for path in paths {
        last.fill(f64::NEG_INFINITY);
        let pts: Vec<[f64; 2]> = path.iter().map(|p| g.world_to_grid(p[0], p[1])).collect();
        let mut s = 0.0;
        let segs: Vec<([f64; 2], [f64; 2])> = match pts.as_slice() {
            [only] => vec![(*only, *only)],
            _ => pts.windows(2).map(|w| (w[0], w[1])).collect(),
        };
        for (a, b) in segs {
            let seg = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            capsule(a, b, r, w, h, |x, y, t| {
                let i = (y * w + x) as usize;
                // Where along the path the tool passed nearest the cell.
                let at = s + t * seg;
                if at - last[i] > gap {
                    count[i] = count[i].saturating_add(1);
                }
                last[i] = at;
            });
            s += seg;
        }
    }
    count
}

/// The figures of `paths` against the tool-reachable `area`.
pub fn evaluate(area: &Grid<bool>, paths: &[&[[f64; 2]]], width: f64) -> Metrics {
    let g = area.geometry();
    let count = passes(g, paths, width);
    let cell = g.resolution * g.resolution;
    let (mut total, mut swept, mut twice) = (0usize, 0usize, 0usize);
    for (&a, &c) in area.data().iter().zip(&count) {
        if a {
            total += 1;
            swept += usize::from(c >= 1);
            twice += usize::from(c >= 2);
        }
    }
    let length_m: f64 = paths.iter().map(|p| length(p)).sum();
    let tool_area_m2 = total as f64 * cell;
    let frac = |n: usize| {
        if total > 0 {
            n as f64 / total as f64
        } else {
            0.0
        }
    };
    Metrics {
        tool_area_m2,
        swept_m2: swept as f64 * cell,
        swept_fraction: frac(swept),
        redundancy: frac(twice),
        length_m,
        length_ratio: if tool_area_m2 > 0.0 {
            length_m / (tool_area_m2 / width)
        } else {
            0.0
        },
        turns: paths.iter().map(|p| turns(p)).sum(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_straight_pass_sweeps_its_width_once() {
        let g = GridGeometry::new(20, 20, 0.1, [0.0, 0.0]);
        let area = Grid::filled(g, true);
        // A lane along x at y = 1.0 m, tool 0.6 m wide: rows whose sample lies in [0.7, 1.3].
        let path = [[0.0, 1.0], [2.0, 1.0]];
        let m = evaluate(&area, &[&path], 0.6);
        assert!((m.swept_m2 - 6.0 * 20.0 * 0.01).abs() < 1e-9, "{m:?}");
        assert_eq!(m.redundancy, 0.0);
        assert_eq!(m.turns, 0);
        // Back and forth over the same lane: every swept cell twice.
        let back = [[0.0, 1.0], [2.0, 1.0], [2.0, 1.0001], [0.0, 1.0]];
        let m2 = evaluate(&area, &[&back], 0.6);
        // (except near the U-turn, where the two passes are one)
        assert!(m2.redundancy > 0.6 * m2.swept_fraction, "{m2:?}");
        assert!(m2.redundancy < m2.swept_fraction, "{m2:?}");
        assert_eq!(turns(&back), 2);
        // Two lanes exactly a tool width apart: no cell is left out between them, none twice.
        let two = [[0.0, 0.5], [2.0, 0.5], [2.0, 1.1], [0.0, 1.1]];
        let counts = passes(&g, &[&two], 0.6);
        for y in 3..13 {
            assert_eq!(counts[(y * 20 + 10) as usize], 1, "row {y}");
        }
    }

    #[test]
    fn turns_count_corners_not_straight_runs() {
        let p = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [2.1, 2.0]];
        assert_eq!(turns(&p), 1);
        assert_eq!(length(&[[0.0, 0.0], [3.0, 4.0]]), 5.0);
    }
}
