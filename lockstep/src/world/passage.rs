//! Which of a map's free space a robot of a given radius can drive to, and through how narrow a
//! passage: `cairn-sim map info --robot-radius`, on the world's own footprint model (the disc
//! test of [`super::start::legal_centre`], from the largest region, as start placement uses it).
//!
//! Passage widths come from each cell centre's clearance: its distance to the nearest blocking
//! cell's square (everything outside the grid blocks), from an exact Euclidean distance
//! transform of the blocking cells' centres (Felzenszwalb and Huttenlocher, *Distance Transforms
//! of Sampled Functions*, Theory of Computing 8, 2012) and that nearest cell's square. The
//! narrowest passage on the way to a cell is the bottleneck of the widest path to it (the path
//! whose smallest clearance is largest), twice that clearance.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use cairn_core::{Cell, Footprint, Grid};
use serde::Serialize;

use super::WorldError;
use super::start::{largest_region, reachable_from_region};
use super::vehicle::Blocked;

/// What a robot of one footprint can reach of a map.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Passability {
    /// The robot's radius, metres.
    pub robot_radius: f64,
    /// The gap it keeps to obstacle surfaces, metres: it drives as a disc of
    /// `robot_radius + clearance`.
    pub clearance: f64,
    /// Free cells of the map.
    pub free_cells: usize,
    /// Free cells its body can cover from the largest region it can drive in.
    pub reachable_cells: usize,
    /// `reachable_cells / free_cells` (0 for a map without free cells).
    pub reachable_fraction: f64,
    /// The narrowest passage it drives through to reach all of that region, metres (`None`:
    /// it fits nowhere, or the region has no passage narrower than its rooms).
    pub narrowest_passage_m: Option<f64>,
    /// The widest passage into free space it cannot reach, metres: a robot narrower than this
    /// (with its clearance) would reach more (`None`: it reaches every free cell's region or
    /// fits nowhere).
    pub widest_closed_passage_m: Option<f64>,
}

/// [`Passability`] of `map` for a robot of `footprint`: a disc of its
/// [`Footprint::keep_out`], the world's model of where a robot can go.
pub fn passability(map: &Grid<Cell>, footprint: Footprint) -> Result<Passability, WorldError> {
    let Some(footprint) = Footprint::new(footprint.radius, footprint.clearance) else {
        return Err(WorldError::InvalidConfig(format!(
            "robot radius must be > 0 m and clearance >= 0 m (got {} and {})",
            footprint.radius, footprint.clearance
        )));
    };
    let (robot_radius, gap) = (footprint.radius, footprint.clearance);
    let keep_out = footprint.keep_out();
    let blocked = Blocked::new(map);
    let g = *map.geometry();
    let free_cells = map.data().iter().filter(|c| **c == Cell::Free).count();
    let region = largest_region(&blocked, keep_out);
    let Some(seed) = region.iter().position(|&r| r) else {
        return Ok(Passability {
            robot_radius,
            clearance: gap,
            free_cells,
            reachable_cells: 0,
            reachable_fraction: 0.0,
            narrowest_passage_m: None,
            widest_closed_passage_m: None,
        });
    };
    let reach = reachable_from_region(&blocked, keep_out, &region);
    let reachable_cells = reach.iter().filter(|&&r| r).count();
    let clearance = clearance(&blocked);
    // Start the widest-path flood at the region's roomiest cell.
    let seed = (0..g.len())
        .filter(|&i| region[i])
        .max_by(|&a, &b| clearance[a].total_cmp(&clearance[b]).then(b.cmp(&a)))
        .unwrap_or(seed);
    let bottleneck = widest_paths(&blocked, &clearance, seed);
    // A passage on the way to a cell is narrower than the cell itself: cells whose own
    // clearance limits their path (next to a wall) say nothing about passages.
    let narrowest = (0..g.len())
        .filter(|&i| region[i] && clearance[i] > bottleneck[i] + 1e-9)
        .map(|i| bottleneck[i])
        .fold(f64::INFINITY, f64::min);
    // Free cells outside the body's reach, and their passages.
    let widest_closed = (0..g.len())
        .filter(|&i| !blocked.cell(i) && !reach[i] && bottleneck[i] > 0.0)
        .map(|i| bottleneck[i])
        .fold(f64::NEG_INFINITY, f64::max);
    Ok(Passability {
        robot_radius,
        clearance: gap,
        free_cells,
        reachable_cells,
        reachable_fraction: if free_cells == 0 {
            0.0
        } else {
            reachable_cells as f64 / free_cells as f64
        },
        narrowest_passage_m: narrowest.is_finite().then_some(2.0 * narrowest),
        widest_closed_passage_m: widest_closed.is_finite().then_some(2.0 * widest_closed),
    })
}

/// Per cell (row-major), the distance from its centre to the nearest blocking cell's square,
/// metres (0 for blocking cells).
fn clearance(blocked: &Blocked) -> Vec<f64> {
    let g = *blocked.geometry();
    // Pad by one blocking ring: everything outside the grid blocks.
    let (w, h) = (g.width as usize + 2, g.height as usize + 2);
    let inside = |x: usize, y: usize| {
        x >= 1 && y >= 1 && x <= g.width as usize && y <= g.height as usize && {
            !blocked.cell((y - 1) * g.width as usize + (x - 1))
        }
    };
    // Per padded cell, the nearest blocking centre (by squared distance), in two 1-D passes
    // that keep the argmin: columns, then rows.
    let mut col: Vec<(f64, usize)> = vec![(f64::INFINITY, 0); w * h];
    let mut f = vec![0.0; h];
    let mut out = vec![(0.0, 0usize); h.max(w)];
    for x in 0..w {
        for (y, v) in f.iter_mut().enumerate() {
            *v = if inside(x, y) { f64::INFINITY } else { 0.0 };
        }
        edt_1d(&f, &mut out[..h]);
        for y in 0..h {
            // The nearest blocking cell of this column is in row `out[y].1`.
            col[y * w + x] = (out[y].0, out[y].1 * w + x);
        }
    }
    let mut near = vec![0usize; w * h];
    let mut fr = vec![0.0; w];
    for y in 0..h {
        let row = &col[y * w..(y + 1) * w];
        for (x, v) in fr.iter_mut().enumerate() {
            *v = row[x].0;
        }
        edt_1d(&fr, &mut out[..w]);
        for x in 0..w {
            near[y * w + x] = row[out[x].1].1;
        }
    }
    let res = g.resolution;
    let mut c = vec![0.0; g.len()];
    for y in 1..=g.height as usize {
        for x in 1..=g.width as usize {
            if !inside(x, y) {
                continue;
            }
            let b = near[y * w + x];
            let (bx, by) = ((b % w) as f64, (b / w) as f64);
            // Distance from this centre to the blocking cell's square, in cells.
            let dx = ((bx - x as f64).abs() - 0.5).max(0.0);
            let dy = ((by - y as f64).abs() - 0.5).max(0.0);
            c[(y - 1) * g.width as usize + (x - 1)] = dx.hypot(dy) * res;
        }
    }
    c
}

/// The 1-D squared distance transform of the sampled function `f` (0 at sites and +∞ elsewhere
/// for the first pass, the first pass's squared distances for the second) with its argmin:
/// `out[q] = (min_p (q − p)² + f[p], p)`, or `(∞, 0)` everywhere when `f` has no finite value.
fn edt_1d(f: &[f64], out: &mut [(f64, usize)]) {
    // The lower envelope of the parabolas rooted at the finite samples: apexes `v`, and where
    // each starts to be lowest, `z`.
    let mut v: Vec<usize> = Vec::new();
    let mut z: Vec<f64> = Vec::new();
    let meet = |p: usize, q: usize| {
        ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q - p) as f64)
    };
    for q in (0..f.len()).filter(|&q| f[q].is_finite()) {
        let mut s = f64::NEG_INFINITY;
        // The first parabola starts at −∞, so it is never dropped.
        while let (Some(&p), Some(&start)) = (v.last(), z.last()) {
            s = meet(p, q);
            if s > start {
                break;
            }
            v.pop();
            z.pop();
            s = f64::NEG_INFINITY;
        }
        v.push(q);
        z.push(s);
    }
    if v.is_empty() {
        out.fill((f64::INFINITY, 0));
        return;
    }
    let mut k = 0;
    for (q, o) in out.iter_mut().enumerate() {
        while k + 1 < v.len() && z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        let d = q as f64 - p as f64;
        *o = (d * d + f[p], p);
    }
}

/// Per cell, the largest clearance `c` such that a 4-connected path of cells with clearance at
/// least `c` joins it to `seed` (0 for blocking cells and cells no such path reaches).
fn widest_paths(blocked: &Blocked, clearance: &[f64], seed: usize) -> Vec<f64> {
    #[derive(PartialEq)]
    struct Item(f64, usize);
    impl Eq for Item {}
    impl PartialOrd for Item {
        fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
            Some(self.cmp(o))
        }
    }
    impl Ord for Item {
        fn cmp(&self, o: &Self) -> Ordering {
            self.0.total_cmp(&o.0).then(o.1.cmp(&self.1))
        }
    }
    let g = *blocked.geometry();
    let mut best = vec![0.0f64; g.len()];
    let mut done = vec![false; g.len()];
    best[seed] = clearance[seed];
    let mut heap = BinaryHeap::from([Item(clearance[seed], seed)]);
    while let Some(Item(b, i)) = heap.pop() {
        if done[i] {
            continue;
        }
        done[i] = true;
        let (x, y) = g.coords(i);
        let (x, y) = (i64::from(x), i64::from(y));
        for (nx, ny) in [(x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)] {
            if let Some(ni) = g.index(nx, ny)
                && !done[ni]
                && !blocked.cell(ni)
            {
                let nb = b.min(clearance[ni]);
                if nb > best[ni] {
                    best[ni] = nb;
                    heap.push(Item(nb, ni));
                }
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A footprint of radius `r` without clearance.
    fn disc(r: f64) -> Footprint {
        Footprint {
            radius: r,
            clearance: 0.0,
        }
    }
    use cairn_core::GridGeometry;

    /// Two 4 × 4 m rooms side by side at `res` m per cell, joined by one door `door` cells wide.
    fn two_rooms(res: f64, door: i64) -> Grid<Cell> {
        let n = (4.0 / res).round() as i64;
        let (w, h) = (2 * n + 3, n + 2);
        let g = GridGeometry::new(w as u32, h as u32, res, [0.0, 0.0]);
        let mut grid = Grid::filled(g, Cell::Free);
        for y in 0..h {
            for x in 0..w {
                let wall = x == 0 || y == 0 || x == w - 1 || y == h - 1;
                let mid = x == n + 1 && !(y >= h / 2 && y < h / 2 + door);
                if (wall || mid)
                    && let Some(c) = grid.get_mut(x, y)
                {
                    *c = Cell::Occupied;
                }
            }
        }
        grid
    }

    #[test]
    fn the_clearance_narrows_what_a_robot_passes() {
        // A 0.45 m door at 0.05 m per cell (9 cells): a bare 0.2 m disc passes (0.40 m), the
        // same robot keeping the agents' 0.035 m from walls does not (0.47 m).
        let map = two_rooms(0.05, 9);
        let bare = passability(&map, disc(0.2)).unwrap();
        assert!(bare.reachable_fraction > 0.97, "{bare:?}");
        let kept = Footprint::new(0.2, 0.035).unwrap();
        let p = passability(&map, kept).unwrap();
        assert!(p.reachable_fraction < 0.55, "{p:?}");
        assert_eq!(p.clearance, 0.035);
        let door = p.widest_closed_passage_m.unwrap();
        assert!((0.4..0.47).contains(&door), "{p:?}");
        assert!(
            passability(
                &map,
                Footprint {
                    radius: 0.2,
                    clearance: -0.1
                }
            )
            .is_err()
        );
    }

    #[test]
    fn a_one_cell_door_is_closed_to_a_wider_robot_and_open_to_a_narrower_one() {
        // Doors of one 0.2 m cell: closed to a 0.2 m-radius robot (0.4 m wide), open to 0.05 m.
        let map = two_rooms(0.2, 1);
        let wide = passability(&map, disc(0.2)).unwrap();
        assert!(wide.reachable_fraction < 0.55, "{wide:?}");
        assert!(wide.reachable_fraction > 0.45, "{wide:?}");
        let door = wide.widest_closed_passage_m.unwrap();
        assert!((door - 0.2).abs() < 1e-9, "the 1-cell door: {door}");
        let narrow = passability(&map, disc(0.05)).unwrap();
        assert!(narrow.reachable_fraction > 0.99, "{narrow:?}");
        assert_eq!(narrow.widest_closed_passage_m, None);
        assert!((narrow.narrowest_passage_m.unwrap() - 0.2).abs() < 1e-9);
        // The same building at 0.05 m per cell with a 0.8 m door: open to a 0.2 m robot.
        let fine = passability(&two_rooms(0.05, 16), disc(0.2)).unwrap();
        assert!(fine.reachable_fraction > 0.97, "{fine:?}");
        // An even number of cells has no centre cell: half a cell lost each side at most.
        let width = fine.narrowest_passage_m.unwrap();
        assert!((0.75 - 1e-9..=0.8 + 1e-9).contains(&width), "{fine:?}");
    }

    #[test]
    fn clearance_matches_brute_force() {
        let mut map = two_rooms(0.1, 3);
        for (x, y) in [(5, 7), (12, 30), (30, 12), (60, 20)] {
            if let Some(c) = map.get_mut(x, y) {
                *c = Cell::Occupied;
            }
        }
        let b = Blocked::new(&map);
        let c = clearance(&b);
        let g = *map.geometry();
        let (w, h) = (i64::from(g.width), i64::from(g.height));
        for i in (0..g.len()).step_by(7) {
            let (x, y) = g.coords(i);
            let (x, y) = (i64::from(x), i64::from(y));
            if b.cell(i) {
                continue;
            }
            let mut best = f64::INFINITY;
            for by in -1..=h {
                for bx in -1..=w {
                    if b.at(bx, by) {
                        let dx = ((bx - x).abs() as f64 - 0.5).max(0.0);
                        let dy = ((by - y).abs() as f64 - 0.5).max(0.0);
                        best = best.min(dx.hypot(dy) * g.resolution);
                    }
                }
            }
            // The transform finds the nearest blocking centre; its square is at most a
            // fraction of a cell farther than the nearest square.
            assert!(c[i] >= best - 1e-9, "({x},{y}): {} < {best}", c[i]);
            assert!(
                c[i] <= best + 0.3 * g.resolution,
                "({x},{y}): {} > {best}",
                c[i]
            );
        }
    }

    #[test]
    fn bad_radius_is_an_error() {
        let map = two_rooms(0.2, 1);
        assert!(passability(&map, disc(0.0)).is_err());
        assert!(passability(&map, disc(f64::NAN)).is_err());
        let none = passability(&map, disc(5.0)).unwrap();
        assert_eq!(none.reachable_cells, 0);
        assert_eq!(none.narrowest_passage_m, None);
    }
}
