//! Splitting one coverage path among N robots so the longest plan is as short as it can be
//! made by contiguous pieces: the tour-splitting idea of Frederickson, Hecht and Kim ("Approximation
//! algorithms for some routing problems", SIAM J. Computing 7(2), 1978), with the robots'
//! own start poses instead of a common depot and no return.
//!
//! Robot `π(j)` takes the `j`-th contiguous piece of the single-robot path; its plan is the
//! approach from its start (A* on the inflated map) to the piece's first vertex, then the
//! piece (transit at a piece's start or end is dropped: the approach replaces it, and nothing
//! is covered after the last sweep). For a bound `T` on every plan's length, the pieces are
//! cut greedily: each robot in turn takes the longest piece with approach + piece ≤ `T`, the
//! approach measured on a Dijkstra cost field from the robot's start. Binary search finds the
//! least `T` for which the pieces cover the whole path, for every order `π` of the robots
//! (all orders up to [`MAX_PERMUTED`] robots, the robots' index order beyond); the best order
//! wins, ties to the first. Cut points are the path's vertices after long lanes are cut into
//! pieces of at most [`CUT_SPACING_M`].

use cairn_core::planning::{CostField, Traversability};

use crate::CoverError;
use crate::route::{CellPath, transit};

/// Robots up to this count try every order.
pub const MAX_PERMUTED: usize = 6;

/// Longest stretch of a straight axis-aligned lane without a possible cut point, metres.
pub const CUT_SPACING_M: f64 = 1.0;

/// Inserts vertices into axis-aligned segments longer than `every` cells (the new vertices
/// lie on the segment, on cell centres).
fn densify(path: &CellPath, every: i64) -> CellPath {
    let mut out = CellPath::default();
    if let Some(&c) = path.cells.first() {
        out.push(c, false);
    }
    for (k, w) in path.cells.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        let s = path.sweep[k];
        if a.0 == b.0 || a.1 == b.1 {
            let n = (b.0 - a.0).abs().max((b.1 - a.1).abs());
            let (dx, dy) = ((b.0 - a.0).signum(), (b.1 - a.1).signum());
            let mut t = every;
            while t < n {
                out.push((a.0 + dx * t, a.1 + dy * t), s);
                t += every;
            }
        }
        out.push(b, s);
    }
    out
}

fn permutations(n: usize) -> Vec<Vec<usize>> {
    if n > MAX_PERMUTED {
        return vec![(0..n).collect()];
    }
    let mut out = Vec::new();
    let mut p: Vec<usize> = (0..n).collect();
    heap_permute(n, &mut p, &mut out);
    out.sort();
    out
}

fn heap_permute(k: usize, p: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
    if k <= 1 {
        out.push(p.clone());
        return;
    }
    for i in 0..k {
        heap_permute(k - 1, p, out);
        let j = if k.is_multiple_of(2) { i } else { 0 };
        p.swap(j, k - 1);
    }
}

struct Tables {
    /// Arc length at each vertex, metres.
    s: Vec<f64>,
    /// First vertex at or after `i` that starts a sweep segment (or the last vertex).
    next_sweep: Vec<usize>,
    /// Last vertex at or before `i` that ends a sweep segment (or 0).
    last_sweep_end: Vec<usize>,
    /// Approach cost, per robot, to each vertex, metres.
    approach: Vec<Vec<f64>>,
}

impl Tables {
    /// Cuts for bound `t` and order `perm`: per robot slot, the piece `[from, to]` (vertex
    /// indices, `from == to` for an idle robot); `None` when the path is not used up.
    fn cut(&self, perm: &[usize], t: f64) -> Option<Vec<(usize, usize)>> {
        let last = self.s.len() - 1;
        let mut pos = 0;
        let mut out = Vec::with_capacity(perm.len());
        for (j, &r) in perm.iter().enumerate() {
            pos = self.next_sweep[pos];
            if pos >= last {
                out.push((last, last));
                continue;
            }
            let a = self.approach[r][pos];
            if j + 1 == perm.len() {
                let end = self.last_sweep_end[last];
                if a + self.s[end] - self.s[pos] <= t {
                    out.push((pos, end));
                    pos = last;
                    continue;
                }
                return None;
            }
            let budget = t - a;
            if budget <= 0.0 {
                out.push((pos, pos));
                continue;
            }
            // Farthest vertex within the budget.
            let lim = self.s[pos] + budget;
            let q = self
                .s
                .partition_point(|&x| x <= lim)
                .saturating_sub(1)
                .max(pos);
            let end = self.last_sweep_end[q].max(pos);
            out.push((pos, end));
            pos = q;
        }
        (self.next_sweep[pos] >= last).then_some(out)
    }
}

/// The robots' plans (map frame cells) from `starts`, splitting `single` (which starts at
/// `starts[0]`), and the longest plan's length in metres.
pub fn split(
    trav: &Traversability,
    single: &CellPath,
    starts: &[(i64, i64)],
) -> Result<Vec<CellPath>, CoverError> {
    let res = trav.geometry().resolution;
    let n = starts.len();
    if n == 0 {
        return Ok(Vec::new());
    }
    if n == 1 || single.cells.len() < 2 {
        let mut only = vec![single.clone()];
        for &s in &starts[1..] {
            let mut p = CellPath::default();
            p.push(s, false);
            only.push(p);
        }
        return Ok(only);
    }
    let every = ((CUT_SPACING_M / res).round() as i64).max(1);
    let path = densify(single, every);
    let m = path.cells.len();
    let mut s = vec![0.0; m];
    for i in 1..m {
        let (a, b) = (path.cells[i - 1], path.cells[i]);
        s[i] = s[i - 1] + ((b.0 - a.0) as f64).hypot((b.1 - a.1) as f64) * res;
    }
    let mut next_sweep = vec![m - 1; m];
    for i in (0..m - 1).rev() {
        next_sweep[i] = if path.sweep[i] { i } else { next_sweep[i + 1] };
    }
    let mut last_sweep_end = vec![0; m];
    for i in 1..m {
        last_sweep_end[i] = if path.sweep[i - 1] {
            i
        } else {
            last_sweep_end[i - 1]
        };
    }
    let mut approach = Vec::with_capacity(n);
    for &st in starts {
        let field = CostField::compute(trav, st)?;
        approach.push(
            path.cells
                .iter()
                .map(|c| field.cost(c.0, c.1))
                .collect::<Vec<f64>>(),
        );
    }
    let tables = Tables {
        s,
        next_sweep,
        last_sweep_end,
        approach,
    };
    let total = tables.s[m - 1];
    let far = tables
        .approach
        .iter()
        .flat_map(|a| a.iter().copied().filter(|c| c.is_finite()))
        .fold(0.0, f64::max);
    // (bound, pieces, order)
    type Best = (f64, Vec<(usize, usize)>, Vec<usize>);
    let mut best: Option<Best> = None;
    for perm in permutations(n) {
        let (mut lo, mut hi) = (total / n as f64, total + far + 1.0);
        if tables.cut(&perm, hi).is_none() {
            continue;
        }
        // 50 halvings: far below a millimetre on any map that fits in memory.
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if tables.cut(&perm, mid).is_some() {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        if best.as_ref().is_none_or(|b| hi < b.0) {
            let cuts = tables.cut(&perm, hi).ok_or(CoverError::Internal("split"))?;
            best = Some((hi, cuts, perm));
        }
    }
    let (_, cuts, perm) = best.ok_or(CoverError::Internal("no split"))?;
    let mut plans = vec![CellPath::default(); n];
    for (j, &r) in perm.iter().enumerate() {
        let (from, to) = cuts[j];
        let mut p = CellPath::default();
        p.push(starts[r], false);
        if to > from {
            let approach = transit(trav, starts[r], path.cells[from])?.ok_or(
                CoverError::Internal("a piece given to a robot that cannot reach it"),
            )?;
            for c in approach.into_iter().skip(1) {
                p.push(c, false);
            }
            for i in from..to {
                p.push(path.cells[i + 1], path.sweep[i]);
            }
        }
        p.merge_collinear();
        plans[r] = p;
    }
    Ok(plans)
}
