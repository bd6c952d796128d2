//! Exact grid traversal of a segment (Amanatides & Woo, 1987).
//!
//! Coordinates are continuous *grid* coordinates: cell `(x, y)` spans `[x, x+1) × [y, y+1)`.
//! Convert world points with [`crate::GridGeometry::world_to_grid`].
//!
//! Boundary rules (deterministic): a point lying exactly on a cell edge belongs to the cell whose
//! lower edge it is (`floor`). When the segment crosses a vertex exactly (an x and a y boundary at
//! the same parameter), the x step is taken first, so the visited cells stay 4-connected.

/// Visits every cell the segment `start → end` passes through, in order from the cell containing
/// `start` to the cell containing `end` (both included), each exactly once.
///
/// `visit` returns `false` to stop early. Returns `true` when the traversal reached the end cell.
/// Non-finite input visits nothing and returns `false`.
pub fn traverse(start: [f64; 2], end: [f64; 2], mut visit: impl FnMut(i64, i64) -> bool) -> bool {
    if !(start[0].is_finite() && start[1].is_finite() && end[0].is_finite() && end[1].is_finite()) {
        return false;
    }
    let mut x = start[0].floor() as i64;
    let mut y = start[1].floor() as i64;
    let ex = end[0].floor() as i64;
    let ey = end[1].floor() as i64;
    let dx = end[0] - start[0];
    let dy = end[1] - start[1];
    let step_x: i64 = if dx > 0.0 { 1 } else { -1 };
    let step_y: i64 = if dy > 0.0 { 1 } else { -1 };
    // Parameter t in [0, 1] along the segment at which the next x (y) boundary is crossed.
    let t_delta_x = if dx != 0.0 {
        (1.0 / dx).abs()
    } else {
        f64::INFINITY
    };
    let t_delta_y = if dy != 0.0 {
        (1.0 / dy).abs()
    } else {
        f64::INFINITY
    };
    let mut t_max_x = if dx > 0.0 {
        ((x + 1) as f64 - start[0]) / dx
    } else if dx < 0.0 {
        (x as f64 - start[0]) / dx
    } else {
        f64::INFINITY
    };
    let mut t_max_y = if dy > 0.0 {
        ((y + 1) as f64 - start[1]) / dy
    } else if dy < 0.0 {
        (y as f64 - start[1]) / dy
    } else {
        f64::INFINITY
    };
    // The number of cells is fixed by the end cell; bounding the loop by it keeps the traversal
    // exact even when floating-point steps would drift past the end.
    let n = (ex - x).abs() + (ey - y).abs();
    if !visit(x, y) {
        return false;
    }
    for _ in 0..n {
        if t_max_x <= t_max_y && x != ex {
            x += step_x;
            t_max_x += t_delta_x;
        } else if y != ey {
            y += step_y;
            t_max_y += t_delta_y;
        } else {
            x += step_x;
            t_max_x += t_delta_x;
        }
        if !visit(x, y) {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cells(a: [f64; 2], b: [f64; 2]) -> Vec<(i64, i64)> {
        let mut v = Vec::new();
        traverse(a, b, |x, y| {
            v.push((x, y));
            true
        });
        v
    }

    #[test]
    fn horizontal_and_single_cell() {
        assert_eq!(
            cells([0.5, 0.5], [3.5, 0.5]),
            vec![(0, 0), (1, 0), (2, 0), (3, 0)]
        );
        assert_eq!(cells([0.2, 0.3], [0.7, 0.9]), vec![(0, 0)]);
        assert_eq!(cells([2.5, 0.5], [0.5, 0.5]), vec![(2, 0), (1, 0), (0, 0)]);
    }

    #[test]
    fn diagonal_through_vertex_steps_x_first() {
        assert_eq!(cells([0.5, 0.5], [1.5, 1.5]), vec![(0, 0), (1, 0), (1, 1)]);
    }

    #[test]
    fn non_finite_visits_nothing() {
        assert!(cells([f64::NAN, 0.0], [1.0, 1.0]).is_empty());
    }
}
