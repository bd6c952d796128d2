//! A k-d tree over a round's merged targets, built once per round and shared by every robot's
//! row of the cost table.
//!
//! Its one job is to make one exact search cheap: [`TargetIndex::fill_via_nearest_own`], for
//! every target, the robot's own report whose centroid is nearest to the target's centroid (the
//! first of equally near ones, by the squared distance computed exactly as the brute-force scan
//! computes it), and the [`UnreportedCost::ViaNearestOwn`](super::UnreportedCost::ViaNearestOwn)
//! estimate through it. It gives bit-for-bit the result of the scan over everything
//! (proptests in `costs.rs`); the tree only skips work that provably cannot change it.
//!
//! # Why pruning keeps the result exact
//! A node's box is the exact min/max of its targets' centroids. For a report `p` the scan
//! computes `d2(p, t) = fl(fl(dx·dx) + fl(dy·dy))` with `dx = fl(p.x − t.x)`; rounding is
//! monotonic, so over the box `fl(p.x − t.x)` lies between `fl(p.x − lo.x)` and
//! `fl(p.x − hi.x)`, and the same formula on the box's nearest/farthest coordinates gives a
//! computed lower bound `lb2(p) ≤ d2(p, t)` and upper bound `ub2(p) ≥ d2(p, t)` for every `t` in
//! the box — no error terms needed. Two tests drop a candidate `p` from a node:
//! 1. `lb2(p) > ub2(q)` for the candidate `q` of least `ub2`: then `d2(p, t) > d2(q, t)` for
//!    every target `t` in the box.
//! 2. `q` dominates `p` on the whole box: `D(p, t) − D(q, t)` (exact squared distances) is
//!    affine in `t`, so its minimum over the box is at a corner. The test asks every corner for
//!    a computed difference above `DOMINANCE_EPS · (max corner distances of p and q) + TINY`;
//!    the computed squared distances have a relative error below 4 ulp (plus an absolute
//!    subnormal error below `TINY`), so the margin — about 10⁴ times that error — guarantees
//!    `d2(p, t) > d2(q, t)` for the computed values at every `t` in the box. Infinite or NaN
//!    values never pass the test.
//!
//! A dropped candidate is strictly farther than a kept one everywhere in the node, so it can be
//! neither the minimum nor tied with it; the minimum and the first index attaining it are found
//! among the kept candidates, visited in their original order.

use super::targets::MergedTarget;

/// Targets per leaf at most.
const LEAF: usize = 32;
/// No child.
const NONE: u32 = u32::MAX;
/// Relative margin of the dominance test (see the module docs).
const DOMINANCE_EPS: f64 = 1e-12;
/// Absolute margin of the dominance test, above any subnormal rounding error.
const TINY: f64 = 1e-290;

#[derive(Debug, Clone, Copy)]
struct Node {
    lo: [f64; 2],
    hi: [f64; 2],
    start: u32,
    end: u32,
    kids: [u32; 2],
}

/// The k-d tree over the targets' centroids; see the module docs.
#[derive(Debug, Clone, Default)]
pub struct TargetIndex {
    /// Target index of each leaf-order position.
    perm: Vec<u32>,
    /// Centroids in leaf order.
    cx: Vec<f64>,
    cy: Vec<f64>,
    /// Viewpoints in leaf order.
    vx: Vec<f64>,
    vy: Vec<f64>,
    nodes: Vec<Node>,
    /// Targets with a non-finite centroid and that centroid (not in the tree; scanned).
    odd: Vec<(u32, [f64; 2])>,
}

/// A robot's own finite reports, in target order: centroid, path cost, viewpoint.
#[derive(Debug, Clone, Default)]
pub struct OwnReports {
    pub(crate) x: Vec<f64>,
    pub(crate) y: Vec<f64>,
    pub(crate) cost: Vec<f64>,
    pub(crate) vx: Vec<f64>,
    pub(crate) vy: Vec<f64>,
}

impl OwnReports {
    /// Empties the set, keeping the storage.
    pub fn clear(&mut self) {
        self.x.clear();
        self.y.clear();
        self.cost.clear();
        self.vx.clear();
        self.vy.clear();
    }

    /// Adds a report.
    pub fn push(&mut self, centroid: [f64; 2], cost: f64, viewpoint: [f64; 2]) {
        self.x.push(centroid[0]);
        self.y.push(centroid[1]);
        self.cost.push(cost);
        self.vx.push(viewpoint[0]);
        self.vy.push(viewpoint[1]);
    }

    /// Number of reports.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    pub(crate) fn all_finite(&self) -> bool {
        self.x.iter().chain(&self.y).all(|v| v.is_finite())
    }

    /// The [`UnreportedCost::ViaNearestOwn`](super::UnreportedCost::ViaNearestOwn) estimate of
    /// `t` by the scan: through the first report nearest to its centroid, +∞ without reports.
    /// `d2` is reused storage for the vectorised search, used when the reports and the centroid
    /// are finite (`finite` says the reports are, [`OwnReports::all_finite`]).
    pub(crate) fn via_nearest(&self, t: &MergedTarget, finite: bool) -> f64 {
        let c = t.centroid;
        let k = if finite && c[0].is_finite() && c[1].is_finite() {
            nearest_finite(self, c)
        } else {
            nearest_scan(self, c)
        };
        k.map_or(f64::INFINITY, |k| {
            self.via(k, t.viewpoint[0], t.viewpoint[1])
        })
    }

    /// The estimate through report `k` to a target with viewpoint `(vx, vy)`: the report's path
    /// cost plus the straight line between the two viewpoints.
    #[inline]
    pub(crate) fn via(&self, k: usize, vx: f64, vy: f64) -> f64 {
        let (dx, dy) = (self.vx[k] - vx, self.vy[k] - vy);
        self.cost[k] + (dx * dx + dy * dy).sqrt()
    }

    #[inline]
    fn d2(&self, k: usize, q: [f64; 2]) -> f64 {
        let (dx, dy) = (self.x[k] - q[0], self.y[k] - q[1]);
        dx * dx + dy * dy
    }
}

/// [`nearest_scan`] for finite reports and a finite `q` (then no distance is NaN): the same
/// first nearest report, by a vectorisable minimum of the squared distances in eight lanes and
/// a second pass that recomputes them (the same arithmetic) up to the first one equal to it.
/// Faster than the scan's branchy loop: see `docs/tuning.md#nearest-own-search`.
pub(crate) fn nearest_finite(own: &OwnReports, q: [f64; 2]) -> Option<usize> {
    const LANES: usize = 8;
    let lt_min = |a: f64, b: f64| if a < b { a } else { b };
    let d2 = |x: f64, y: f64| {
        let (dx, dy) = (x - q[0], y - q[1]);
        dx * dx + dy * dy
    };
    let (xs, ys) = (&own.x, &own.y);
    let mut acc = [f64::INFINITY; LANES];
    let mut xc = xs.chunks_exact(LANES);
    let mut yc = ys.chunks_exact(LANES);
    for (x, y) in (&mut xc).zip(&mut yc) {
        for l in 0..LANES {
            acc[l] = lt_min(d2(x[l], y[l]), acc[l]);
        }
    }
    let best = xc
        .remainder()
        .iter()
        .zip(yc.remainder())
        .map(|(&x, &y)| d2(x, y))
        .chain(acc)
        .fold(f64::INFINITY, lt_min);
    // A lone +inf distance is still the nearest, as in the scan.
    xs.iter().zip(ys).position(|(&x, &y)| d2(x, y) == best)
}

/// `(|nearest|, |farthest|)` of `fl(p − t)` over `t` in `[lo, hi]`, as computed.
#[inline]
fn span(p: f64, lo: f64, hi: f64) -> (f64, f64) {
    let (a, b) = (p - lo, p - hi); // a >= b
    (0.0f64.max(-a).max(b), a.abs().max(b.abs()))
}

/// The first report nearest to `q` by brute force (the reference scan), `None` without reports.
pub(crate) fn nearest_scan(own: &OwnReports, q: [f64; 2]) -> Option<usize> {
    let mut best: Option<(f64, usize)> = None;
    for k in 0..own.len() {
        let d = own.d2(k, q);
        // `min` then "first position equal to it" of the scan, NaN never being the minimum.
        if !d.is_nan() && best.is_none_or(|(b, _)| d < b) {
            best = Some((d, k));
        }
    }
    // The scan starts its minimum at +inf and looks for the first value equal to it, so a
    // lone +inf distance is found too; only all-NaN distances give nothing.
    best.map(|(_, k)| k)
}

impl TargetIndex {
    /// Builds the tree over `targets`' centroids.
    pub fn new(targets: &[MergedTarget]) -> Self {
        let mut pts: Vec<([f64; 2], u32)> = Vec::with_capacity(targets.len());
        let mut odd = Vec::new();
        for (j, t) in targets.iter().enumerate() {
            if t.centroid.iter().all(|v| v.is_finite()) {
                pts.push((t.centroid, j as u32));
            } else {
                odd.push((j as u32, t.centroid));
            }
        }
        let mut nodes = Vec::with_capacity(4 * pts.len() / LEAF + 2);
        if !pts.is_empty() {
            let n = pts.len();
            build(&mut nodes, &mut pts, 0, n);
        }
        let perm: Vec<u32> = pts.iter().map(|p| p.1).collect();
        let pick = |f: fn(&MergedTarget) -> f64| -> Vec<f64> {
            perm.iter().map(|&j| f(&targets[j as usize])).collect()
        };
        Self {
            cx: pts.iter().map(|p| p.0[0]).collect(),
            cy: pts.iter().map(|p| p.0[1]).collect(),
            vx: pick(|t| t.viewpoint[0]),
            vy: pick(|t| t.viewpoint[1]),
            perm,
            nodes,
            odd,
        }
    }

    /// Number of targets indexed (all of them, including those with non-finite centroids).
    pub fn len(&self) -> usize {
        self.perm.len() + self.odd.len()
    }

    /// Whether there are no targets.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Writes into `row` (one entry per target, in target order) the
    /// [`UnreportedCost::ViaNearestOwn`](super::UnreportedCost::ViaNearestOwn) estimate of every
    /// target: `cost + |viewpoint − target viewpoint|` of the report nearest to it (+∞ without
    /// reports). `scratch` is reused storage.
    pub fn fill_via_nearest_own(
        &self,
        own: &OwnReports,
        targets: &[MergedTarget],
        row: &mut [f64],
        scratch: &mut SearchScratch,
    ) {
        debug_assert_eq!(row.len(), self.len());
        if own.is_empty() {
            row.fill(f64::INFINITY);
            return;
        }
        let via_scan = |j: usize| own.via_nearest(&targets[j], false);
        if !own.all_finite() {
            for (j, c) in row.iter_mut().enumerate() {
                *c = via_scan(j);
            }
            return;
        }
        if !self.perm.is_empty() {
            // Every position is written by the search (the root's range is all of them).
            scratch.out.resize(self.perm.len(), 0.0);
            self.search(own, scratch);
            for (&j, &c) in self.perm.iter().zip(&scratch.out) {
                row[j as usize] = c;
            }
        }
        for &(j, _) in &self.odd {
            row[j as usize] = via_scan(j as usize);
        }
    }

    /// The tree search, with AVX2 code where the CPU has it (the same IEEE operations in the same
    /// order, so bit-identical to the portable code: no FMA contraction, sqrt correctly rounded).
    fn search(&self, own: &OwnReports, s: &mut SearchScratch) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            unsafe { self.search_avx2(own, s) };
            return;
        }
        self.search_portable(own, s);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn search_avx2(&self, own: &OwnReports, s: &mut SearchScratch) {
        self.search_body(own, s);
    }

    fn search_portable(&self, own: &OwnReports, s: &mut SearchScratch) {
        self.search_body(own, s);
    }

    /// Depth-first over the tree with an explicit stack of `(node, candidates from, to)`;
    /// candidate segments live on `s.c*` like a stack: a node's kept candidates are appended
    /// after its parent's segment, and everything after a popped entry's segment belongs to
    /// subtrees already finished.
    #[inline(always)]
    fn search_body(&self, own: &OwnReports, s: &mut SearchScratch) {
        let n = own.len();
        s.cx.clear();
        s.cy.clear();
        s.ck.clear();
        s.cx.extend_from_slice(&own.x);
        s.cy.extend_from_slice(&own.y);
        for k in 0..n {
            s.ck.push(k as u64);
        }
        s.stack.clear();
        s.stack.push((0, 0, n as u32));
        while let Some((node, from, to)) = s.stack.pop() {
            let nd = self.nodes[node as usize];
            let (from, to) = (from as usize, to as usize);
            s.cx.truncate(to);
            s.cy.truncate(to);
            s.ck.truncate(to);
            if to - from > 1 {
                filter(&nd, s, from, to);
            } else {
                copy_within(s, from);
            }
            let end = s.cx.len();
            let (a, b) = (nd.start as usize, nd.end as usize);
            if end - to == 1 {
                let k = s.ck[to] as usize;
                let (ovx, ovy, oc) = (own.vx[k], own.vy[k], own.cost[k]);
                for ((o, &x), &y) in s.out[a..b]
                    .iter_mut()
                    .zip(&self.vx[a..b])
                    .zip(&self.vy[a..b])
                {
                    let (dx, dy) = (ovx - x, ovy - y);
                    *o = oc + (dx * dx + dy * dy).sqrt();
                }
            } else if nd.kids[0] == NONE {
                // A scan over the few candidates left, candidates outside so that the inner
                // loop runs over the leaf's contiguous coordinates.
                let (bx, by) = (&self.cx[a..b], &self.cy[a..b]);
                let best = &mut s.best[..b - a];
                let arg = &mut s.arg[..b - a];
                let (x0, y0) = (s.cx[to], s.cy[to]);
                for ((d, &x), &y) in best.iter_mut().zip(bx).zip(by) {
                    let (dx, dy) = (x0 - x, y0 - y);
                    *d = dx * dx + dy * dy;
                }
                arg.fill(s.ck[to]);
                let rest = (&s.cx[to + 1..end], &s.cy[to + 1..end], &s.ck[to + 1..end]);
                for ((&ox, &oy), &ok) in rest.0.iter().zip(rest.1).zip(rest.2) {
                    for (((d, k), &x), &y) in best.iter_mut().zip(arg.iter_mut()).zip(bx).zip(by) {
                        let (dx, dy) = (ox - x, oy - y);
                        let e = dx * dx + dy * dy;
                        let better = e < *d;
                        *d = if better { e } else { *d };
                        *k = if better { ok } else { *k };
                    }
                }
                for (i, &k) in (a..b).zip(arg.iter()) {
                    s.out[i] = own.via(k as usize, self.vx[i], self.vy[i]);
                }
            } else {
                s.stack.push((nd.kids[1], to as u32, end as u32));
                s.stack.push((nd.kids[0], to as u32, end as u32));
            }
        }
    }
}

/// Reusable storage of [`TargetIndex::fill_via_nearest_own`].
#[derive(Debug, Clone)]
pub struct SearchScratch {
    /// Candidate segments: report centroid and index.
    cx: Vec<f64>,
    cy: Vec<f64>,
    ck: Vec<u64>,
    /// Per candidate of the node being filtered: upper bound, then whether it stays.
    ub: Vec<f64>,
    keep: Vec<u64>,
    stack: Vec<(u32, u32, u32)>,
    /// The estimates in leaf order.
    out: Vec<f64>,
    /// Per leaf target: least squared distance so far and its candidate.
    best: [f64; LEAF],
    arg: [u64; LEAF],
}

impl Default for SearchScratch {
    fn default() -> Self {
        Self {
            cx: Vec::new(),
            cy: Vec::new(),
            ck: Vec::new(),
            ub: Vec::new(),
            keep: Vec::new(),
            stack: Vec::new(),
            out: Vec::new(),
            best: [0.0; LEAF],
            arg: [0; LEAF],
        }
    }
}

/// Appends candidate `i` of the segments again (a node with one candidate keeps it).
#[inline(always)]
fn copy_within(s: &mut SearchScratch, i: usize) {
    let (x, y, k) = (s.cx[i], s.cy[i], s.ck[i]);
    s.cx.push(x);
    s.cy.push(y);
    s.ck.push(k);
}

/// Appends the candidates of segment `from..to` that may be nearest to some target of `nd`
/// (both tests of the module docs), in order. Branch-free passes over the segment, so they
/// vectorise.
#[inline(always)]
fn filter(nd: &Node, s: &mut SearchScratch, from: usize, to: usize) {
    let (lo, hi) = (nd.lo, nd.hi);
    let len = to - from;
    s.ub.resize(len, 0.0);
    s.keep.resize(len, 0);
    let SearchScratch {
        cx, cy, ub, keep, ..
    } = s;
    let (xs, ys) = (&cx[from..to], &cy[from..to]);
    let (ub, keep) = (&mut ub[..len], &mut keep[..len]);
    for ((u, &x), &y) in ub.iter_mut().zip(xs).zip(ys) {
        let (_, fx) = span(x, lo[0], hi[0]);
        let (_, fy) = span(y, lo[1], hi[1]);
        *u = fx * fx + fy * fy;
    }
    // The candidate of least upper bound, the first of equal ones.
    let q_ub = ub.iter().fold(f64::INFINITY, |m, &v| m.min(v));
    let q = ub.iter().position(|&v| v == q_ub).unwrap_or(0);
    let (qx, qy) = (xs[q], ys[q]);
    let corners = [
        [lo[0], lo[1]],
        [hi[0], lo[1]],
        [lo[0], hi[1]],
        [hi[0], hi[1]],
    ];
    let d2 = |x: f64, y: f64, c: [f64; 2]| {
        let (dx, dy) = (x - c[0], y - c[1]);
        dx * dx + dy * dy
    };
    let dq = corners.map(|c| d2(qx, qy, c));
    let mq = dq[0].max(dq[1]).max(dq[2].max(dq[3]));
    for ((k, &x), &y) in keep.iter_mut().zip(xs).zip(ys) {
        let (nx, _) = span(x, lo[0], hi[0]);
        let (ny, _) = span(y, lo[1], hi[1]);
        let far = nx * nx + ny * ny > q_ub;
        let dp = corners.map(|c| d2(x, y, c));
        let mp = dp[0].max(dp[1]).max(dp[2].max(dp[3]));
        let margin = DOMINANCE_EPS * (mp + mq) + TINY;
        // `q` itself has differences of 0 and is never "dominated"; NaN differences fail.
        let dominated = (dp[0] - dq[0] > margin)
            & (dp[1] - dq[1] > margin)
            & (dp[2] - dq[2] > margin)
            & (dp[3] - dq[3] > margin);
        *k = u64::from(!(far | dominated));
    }
    // Branch-free compaction after the segment: every candidate is written, the write
    // position only advances past kept ones.
    let SearchScratch {
        cx, cy, ck, keep, ..
    } = s;
    cx.resize(to + len, 0.0);
    cy.resize(to + len, 0.0);
    ck.resize(to + len, 0);
    let mut w = to;
    for (r, &kept) in (from..to).zip(keep.iter()) {
        cx[w] = cx[r];
        cy[w] = cy[r];
        ck[w] = ck[r];
        w += usize::from(kept != 0);
    }
    cx.truncate(w);
    cy.truncate(w);
    ck.truncate(w);
}

fn build(nodes: &mut Vec<Node>, pts: &mut [([f64; 2], u32)], start: usize, end: usize) -> u32 {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for (c, _) in &pts[start..end] {
        for ((l, h), &v) in lo.iter_mut().zip(hi.iter_mut()).zip(c) {
            *l = l.min(v);
            *h = h.max(v);
        }
    }
    let id = nodes.len() as u32;
    nodes.push(Node {
        lo,
        hi,
        start: start as u32,
        end: end as u32,
        kids: [NONE; 2],
    });
    if end - start > LEAF {
        let axis = usize::from(hi[1] - lo[1] > hi[0] - lo[0]);
        let mid = start + (end - start) / 2;
        pts[start..end].select_nth_unstable_by(mid - start, |a, b| {
            a.0[axis].total_cmp(&b.0[axis]).then(a.1.cmp(&b.1))
        });
        let l = build(nodes, pts, start, mid);
        let r = build(nodes, pts, mid, end);
        nodes[id as usize].kids = [l, r];
    }
    id
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        #[test]
        fn nearest_finite_is_the_scans_first_nearest(
            pts in prop::collection::vec((-12i32..12, -12i32..12), 0..70),
            q in (-20i32..20, -20i32..20),
            step in prop_oneof![Just(1.0f64), Just(0.1), Just(1e5), Just(1e160)],
        ) {
            // Lattices make exact ties common; the first of them must win in both. At 1e160
            // apart, distances overflow to +inf, and the first report must still win.
            let mut own = OwnReports::default();
            for &(x, y) in &pts {
                own.push([f64::from(x) * step, f64::from(y) * step], 1.0, [0.0, 0.0]);
            }
            let q = [f64::from(q.0) * step, f64::from(q.1) * step];
            prop_assert_eq!(nearest_finite(&own, q), nearest_scan(&own, q));
        }
    }

    #[test]
    fn an_empty_index_finds_nothing() {
        let index = TargetIndex::new(&[]);
        assert!(index.is_empty());
    }
}
