//! Exact grid traversal of a segment (J. Amanatides and A. Woo, "A fast voxel traversal
//! algorithm for ray tracing", Eurographics 1987; done in integers).
//!
//! Coordinates are continuous *grid* coordinates: cell `(x, y)` spans `[x, x+1) × [y, y+1)`.
//! Convert world points with [`crate::GridGeometry::world_to_grid`].
//!
//! # Boundary rules
//!
//! Both end points are first snapped *down* to a lattice of `2^-16` cell (`floor(v · 2^16)`; at
//! 5 cm cells that is under a micrometre). Snapping down never changes the cell an end point is
//! in, so the first and last visited cells are always `floor(start)` and `floor(end)`. All later
//! decisions are exact integer arithmetic on the snapped points, so the result never depends on
//! rounding and is the same on every machine.
//!
//! On the snapped segment, the visited cells are:
//! 1. every cell whose half-open square `[x, x+1) × [y, y+1)` contains a point of the closed
//!    segment (a point on an edge belongs to the cell whose lower edge it is, as `floor` says);
//! 2. plus, where rule 1 alone would jump diagonally — the segment passes exactly through a cell
//!    corner while moving up-right or down-left — the cell reached by stepping in x first.
//!
//! Rule 2 keeps the visited cells 4-connected: a ray never slips between two cells that only
//! touch at a corner, so a diagonal wall of occupied cells stops line-of-sight checks. Moving
//! up-left or down-right through a corner, rule 1 already yields a 4-connected path (the corner
//! point itself lies in one of the two side cells), and that cell is the one visited.
//!
//! The cells come out in order along the segment, each exactly once, `|Δx| + |Δy| + 1` of them
//! where `Δ` is the difference between the end and start cells.
//!
//! # Speed
//!
//! The inner loop is Bresenham-like: one compare and two additions per cell, on `i64` when the
//! segment is shorter than 16 383 cells (always, for laser rays) and on `i128` above that, so
//! exactness holds for any length.

use crate::{Cell, Grid};

/// Fractional bits of the fixed-point lattice the end points are snapped to.
const FRAC_BITS: u32 = 16;
/// One cell in fixed-point units.
const ONE: i64 = 1 << FRAC_BITS;
/// Largest absolute grid coordinate accepted (cells). Beyond it [`traverse`] visits nothing.
pub const MAX_COORD: f64 = (1u64 << 40) as f64;
/// Cell counts below this keep every error term within `i64` (see [`walk`]).
const FAST_LIMIT: i64 = 1 << 14;

/// Snaps a grid coordinate down onto the fixed-point lattice, or `None` if it is not finite or
/// beyond [`MAX_COORD`].
#[inline]
fn snap(v: f64) -> Option<i64> {
    // v · 2^16 is exact in f64 (a power-of-two scale), so `floor` of it is the exact lattice
    // point below v, and `>> FRAC_BITS` of that equals `floor(v)`.
    (v.is_finite() && v.abs() <= MAX_COORD).then(|| (v * ONE as f64).floor() as i64)
}

/// Whether the straight line from `a` to `b` (world metres) crosses only free cells of `grid`:
/// occupied and unknown cells, and everything outside the grid, block it, as they block a
/// laser beam. Used for radio walls (a link needs line of sight).
pub fn clear_line(grid: &Grid<Cell>, a: [f64; 2], b: [f64; 2]) -> bool {
    let g = grid.geometry();
    let (ga, gb) = (g.world_to_grid(a[0], a[1]), g.world_to_grid(b[0], b[1]));
    let mut clear = true;
    traverse(ga, gb, |x, y| {
        clear = grid.get(x, y) == Some(&Cell::Free);
        clear
    });
    clear
}

/// Visits every cell the segment `start → end` passes through, in order from the cell containing
/// `start` to the cell containing `end` (both included), each exactly once, following the
/// boundary rules of the module docs.
///
/// `visit` returns `false` to stop early. Returns `true` when the traversal reached the end cell.
/// Non-finite input, or a coordinate beyond ±[`MAX_COORD`], visits nothing and returns `false`.
#[inline]
pub fn traverse(start: [f64; 2], end: [f64; 2], visit: impl FnMut(i64, i64) -> bool) -> bool {
    let (Some(sx), Some(sy), Some(ex), Some(ey)) =
        (snap(start[0]), snap(start[1]), snap(end[0]), snap(end[1]))
    else {
        return false;
    };
    traverse_fixed([sx, sy], [ex, ey], visit)
}

/// [`traverse`] on end points already on the fixed-point lattice (`2^16` units per cell).
#[inline]
fn traverse_fixed(s: [i64; 2], e: [i64; 2], visit: impl FnMut(i64, i64) -> bool) -> bool {
    let (x, y) = (s[0] >> FRAC_BITS, s[1] >> FRAC_BITS);
    let (cx_end, cy_end) = (e[0] >> FRAC_BITS, e[1] >> FRAC_BITS);
    let n = (cx_end - x).abs() + (cy_end - y).abs();
    let (dx, dy) = (e[0] - s[0], e[1] - s[1]);
    // Distance (fixed-point) from the start to the boundary whose crossing changes the cell. In
    // +x the cell changes *at* the boundary; in -x just *after* it (a point on the lower edge
    // still belongs to the cell), which the tie rule below accounts for. A still axis gets any
    // positive distance: its events never come and `n` never asks for them.
    let ax = match dx {
        0 => ONE,
        d if d > 0 => ((x + 1) << FRAC_BITS) - s[0],
        _ => s[0] - (x << FRAC_BITS),
    };
    let ay = match dy {
        0 => ONE,
        d if d > 0 => ((y + 1) << FRAC_BITS) - s[1],
        _ => s[1] - (y << FRAC_BITS),
    };
    let step = [if dx > 0 { 1 } else { -1 }, if dy > 0 { 1 } else { -1 }];
    // On a tie (a corner), x goes first except when moving up-left: there y changes at the
    // corner and x just after it, so rule 1 already orders y first.
    let threshold = if dx < 0 && dy > 0 { 0 } else { -1 };
    let p = Walk {
        x,
        y,
        n,
        step,
        ax,
        ay,
        dx: dx.abs(),
        dy: dy.abs(),
        threshold,
    };
    if n < FAST_LIMIT {
        walk::<i64>(&p, visit)
    } else {
        walk::<i128>(&p, visit)
    }
}

/// The integer set-up of one traversal.
struct Walk {
    x: i64,
    y: i64,
    n: i64,
    step: [i64; 2],
    ax: i64,
    ay: i64,
    dx: i64,
    dy: i64,
    threshold: i64,
}

/// Integer types wide enough for the error term of a walk.
trait Wide:
    Copy
    + PartialOrd
    + From<i64>
    + std::ops::Mul<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::AddAssign
    + std::ops::SubAssign
{
}
impl Wide for i64 {}
impl Wide for i128 {}

/// The stepping loop. The next x event is at parameter `ax/dx`, the next y event at `ay/dy`;
/// `err = ay·dx − ax·dy` compares them without division, and each step moves it by one cell's
/// worth. Magnitudes stay below `2^32 · (n+2)^2`, inside `i64` for `n < FAST_LIMIT`.
#[inline(always)]
fn walk<T: Wide>(p: &Walk, mut visit: impl FnMut(i64, i64) -> bool) -> bool {
    let (mut x, mut y) = (p.x, p.y);
    let mut err = T::from(p.ay) * T::from(p.dx) - T::from(p.ax) * T::from(p.dy);
    let dec_x = T::from(ONE) * T::from(p.dy);
    let inc_y = T::from(ONE) * T::from(p.dx);
    let threshold = T::from(p.threshold);
    let zero = T::from(0);
    // One call site for `visit`, so that it is inlined into the loop.
    let mut k = 0;
    loop {
        if !visit(x, y) {
            return false;
        }
        if k == p.n {
            break;
        }
        k += 1;
        // Selects, not branches: the x/y choice follows the slope and mispredicts often,
        // while conditional moves cost the same every step.
        let go_x = err > threshold;
        x += if go_x { p.step[0] } else { 0 };
        y += if go_x { 0 } else { p.step[1] };
        err -= if go_x { dec_x } else { zero };
        err += if go_x { zero } else { inc_y };
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::collections::BTreeSet;

    fn cells(a: [f64; 2], b: [f64; 2]) -> Vec<(i64, i64)> {
        let mut v = Vec::new();
        traverse(a, b, |x, y| {
            v.push((x, y));
            true
        });
        v
    }

    /// A bound on the segment parameter `t`, as the fraction `num / den` (`den > 0`).
    #[derive(Clone, Copy)]
    struct Bound {
        num: i128,
        den: i128,
        open: bool,
    }

    fn less(a: Bound, b: Bound) -> bool {
        a.num * b.den < b.num * a.den
    }
    fn equal(a: Bound, b: Bound) -> bool {
        a.num * b.den == b.num * a.den
    }

    /// Narrows `[lo, hi]` to the `t` where `cell_lo <= s + t·d < cell_lo + ONE`.
    /// Returns false when no `t` of the axis qualifies at all.
    fn clip(s: i64, d: i64, cell_lo: i64, lo: &mut Bound, hi: &mut Bound) -> bool {
        let (s, d, c0, c1) = (
            s as i128,
            d as i128,
            cell_lo as i128,
            (cell_lo + ONE) as i128,
        );
        let (new_lo, new_hi) = match d {
            0 => return c0 <= s && s < c1,
            d if d > 0 => (
                Bound {
                    num: c0 - s,
                    den: d,
                    open: false,
                },
                Bound {
                    num: c1 - s,
                    den: d,
                    open: true,
                },
            ),
            d => (
                Bound {
                    num: s - c1,
                    den: -d,
                    open: true,
                },
                Bound {
                    num: s - c0,
                    den: -d,
                    open: false,
                },
            ),
        };
        if less(*lo, new_lo) || (equal(*lo, new_lo) && new_lo.open) {
            *lo = new_lo;
        }
        if less(new_hi, *hi) || (equal(new_hi, *hi) && new_hi.open) {
            *hi = new_hi;
        }
        true
    }

    /// Rule 1: does the closed snapped segment meet the half-open cell?
    fn meets(s: [i64; 2], e: [i64; 2], cx: i64, cy: i64) -> bool {
        let mut lo = Bound {
            num: 0,
            den: 1,
            open: false,
        };
        let mut hi = Bound {
            num: 1,
            den: 1,
            open: false,
        };
        if !clip(s[0], e[0] - s[0], cx * ONE, &mut lo, &mut hi)
            || !clip(s[1], e[1] - s[1], cy * ONE, &mut lo, &mut hi)
        {
            return false;
        }
        less(lo, hi) || (equal(lo, hi) && !lo.open && !hi.open)
    }

    /// Is the lattice corner `(a, b)` (in cells) on the closed snapped segment?
    fn on_segment(s: [i64; 2], e: [i64; 2], a: i64, b: i64) -> bool {
        let (px, py) = ((a * ONE - s[0]) as i128, (b * ONE - s[1]) as i128);
        let (dx, dy) = ((e[0] - s[0]) as i128, (e[1] - s[1]) as i128);
        let dot = px * dx + py * dy;
        px * dy - py * dx == 0 && dot >= 0 && dot <= dx * dx + dy * dy
    }

    /// The module's rules, checked cell by cell over the bounding box.
    fn brute_force(s: [i64; 2], e: [i64; 2]) -> BTreeSet<(i64, i64)> {
        let (x0, x1) = ((s[0].min(e[0]) >> FRAC_BITS), (s[0].max(e[0]) >> FRAC_BITS));
        let (y0, y1) = ((s[1].min(e[1]) >> FRAC_BITS), (s[1].max(e[1]) >> FRAC_BITS));
        let (dx, dy) = (e[0] - s[0], e[1] - s[1]);
        let mut out = BTreeSet::new();
        for cx in x0..=x1 {
            for cy in y0..=y1 {
                if meets(s, e, cx, cy) {
                    out.insert((cx, cy));
                }
            }
        }
        // Rule 2: corners passed up-right (after leaving the start) or down-left (before the
        // end) add the x-first cell.
        for a in x0..=x1 + 1 {
            for b in y0..=y1 + 1 {
                if !on_segment(s, e, a, b) {
                    continue;
                }
                let at_start = a * ONE == s[0] && b * ONE == s[1];
                let at_end = a * ONE == e[0] && b * ONE == e[1];
                if dx > 0 && dy > 0 && !at_start {
                    out.insert((a, b - 1));
                }
                if dx < 0 && dy < 0 && !at_end {
                    out.insert((a - 1, b));
                }
            }
        }
        out
    }

    fn fixed_cells(s: [i64; 2], e: [i64; 2]) -> Vec<(i64, i64)> {
        let mut v = Vec::new();
        assert!(traverse_fixed(s, e, |x, y| {
            v.push((x, y));
            true
        }));
        v
    }

    /// Checks order, 4-connectivity and uniqueness, and equality with the brute force.
    fn check(s: [i64; 2], e: [i64; 2]) {
        let v = fixed_cells(s, e);
        assert_eq!(v[0], (s[0] >> FRAC_BITS, s[1] >> FRAC_BITS));
        assert_eq!(*v.last().unwrap(), (e[0] >> FRAC_BITS, e[1] >> FRAC_BITS));
        for w in v.windows(2) {
            let step = (w[1].0 - w[0].0).abs() + (w[1].1 - w[0].1).abs();
            assert_eq!(step, 1, "not 4-connected: {w:?} for {s:?} -> {e:?}");
        }
        let set: BTreeSet<_> = v.iter().copied().collect();
        assert_eq!(set.len(), v.len(), "duplicate cells for {s:?} -> {e:?}");
        assert_eq!(set, brute_force(s, e), "cells differ for {s:?} -> {e:?}");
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
    fn corners_follow_the_rules() {
        // Up-right and down-left through a corner: the x-first cell fills the diagonal jump.
        assert_eq!(cells([0.5, 0.5], [1.5, 1.5]), vec![(0, 0), (1, 0), (1, 1)]);
        assert_eq!(cells([1.5, 1.5], [0.5, 0.5]), vec![(1, 1), (0, 1), (0, 0)]);
        // Down-right and up-left: the corner point (1, 1) itself lies in cell (1, 1).
        assert_eq!(cells([0.5, 1.5], [1.5, 0.5]), vec![(0, 1), (1, 1), (1, 0)]);
        assert_eq!(cells([1.5, 0.5], [0.5, 1.5]), vec![(1, 0), (1, 1), (0, 1)]);
    }

    #[test]
    fn edges_belong_to_the_upper_cell() {
        // Running along the edge y = 1 stays in row 1.
        assert_eq!(cells([0.5, 1.0], [2.5, 1.0]), vec![(0, 1), (1, 1), (2, 1)]);
        // Starting on x = 1 and moving -x: the start point is in cell 1.
        assert_eq!(cells([1.0, 0.5], [0.5, 0.5]), vec![(1, 0), (0, 0)]);
        // Ending exactly on x = 2 moving +x reaches cell 2.
        assert_eq!(cells([0.5, 0.5], [2.0, 0.5]), vec![(0, 0), (1, 0), (2, 0)]);
        // Negative coordinates floor downwards.
        assert_eq!(cells([-0.5, -0.5], [-2.0, -0.5]), vec![(-1, -1), (-2, -1)]);
    }

    #[test]
    fn stops_early_when_asked() {
        let mut n = 0;
        assert!(!traverse([0.5, 0.5], [9.5, 0.5], |_, _| {
            n += 1;
            n < 3
        }));
        assert_eq!(n, 3);
    }

    #[test]
    fn non_finite_or_huge_visits_nothing() {
        assert!(cells([f64::NAN, 0.0], [1.0, 1.0]).is_empty());
        assert!(cells([0.0, 0.0], [f64::INFINITY, 1.0]).is_empty());
        assert!(cells([0.0, 0.0], [MAX_COORD * 2.0, 1.0]).is_empty());
    }

    #[test]
    fn long_segments_use_the_wide_path_exactly() {
        // Longer than FAST_LIMIT: the i128 path; the count and the ends still hold.
        let s = [3 * ONE / 7, 5];
        let e = [40_000 * ONE + 12_345, 17_001 * ONE + 99];
        let v = fixed_cells(s, e);
        assert_eq!(v.len() as i64, 40_000 + 17_001 + 1);
        assert_eq!(*v.last().unwrap(), (40_000, 17_001));
        for w in v.windows(2) {
            assert_eq!((w[1].0 - w[0].0).abs() + (w[1].1 - w[0].1).abs(), 1);
        }
    }

    /// Fixed-point coordinates within a few cells; `coarse` puts them on a quarter-cell lattice
    /// so edges, corners and axis-parallel segments come up often.
    fn coord(coarse: bool) -> BoxedStrategy<i64> {
        if coarse {
            (-24i64..24).prop_map(|q| q * ONE / 4).boxed()
        } else {
            (-6 * ONE..6 * ONE).boxed()
        }
    }

    fn segment() -> impl Strategy<Value = ([i64; 2], [i64; 2])> {
        any::<bool>().prop_flat_map(|coarse| {
            (coord(coarse), coord(coarse), coord(coarse), coord(coarse))
                .prop_map(|(a, b, c, d)| ([a, b], [c, d]))
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        #[test]
        fn equals_brute_force((s, e) in segment()) {
            check(s, e);
        }

        #[test]
        fn reversal_visits_the_same_cells_up_to_corner_rules((s, e) in segment()) {
            // Reversing only changes which corner cell rule 2 picks; every rule-1 cell stays.
            let fwd: BTreeSet<_> = fixed_cells(s, e).into_iter().collect();
            let back: BTreeSet<_> = fixed_cells(e, s).into_iter().collect();
            for c in fwd.symmetric_difference(&back) {
                prop_assert!(!meets(s, e, c.0, c.1), "cell {c:?} differs but meets the segment");
            }
        }

        #[test]
        fn float_input_snaps_down_and_follows_the_rules(
            a in -8.0f64..8.0, b in -8.0f64..8.0, c in -8.0f64..8.0, d in -8.0f64..8.0,
        ) {
            let v = cells([a, b], [c, d]);
            prop_assert_eq!(v[0], (a.floor() as i64, b.floor() as i64));
            prop_assert_eq!(*v.last().unwrap(), (c.floor() as i64, d.floor() as i64));
            check([snap(a).unwrap(), snap(b).unwrap()], [snap(c).unwrap(), snap(d).unwrap()]);
        }
    }
}
