//! Exact minimum-weight perfect matching on a complete graph with integer costs.
//!
//! Two solvers that must agree: a dynamic programme over subsets, `O(2ⁿ·n)`, for small
//! vertex counts and as the reference in tests; and Edmonds' weighted blossom algorithm
//! (Edmonds, "Paths, trees, and flowers", Canadian J. Math. 1965; the primal-dual weighted
//! version as in Galil, "Efficient algorithms for finding maximum matching in graphs", ACM
//! Computing Surveys 1986), `O(n³)`, for everything else. The blossom code finds a
//! maximum-weight matching; costs `c` become weights `M − c` with `M > (n/2)·max c`, so
//! every perfect matching outweighs every imperfect one and the heaviest perfect matching is
//! the cheapest. Integer costs keep the dual updates exact (no tolerance anywhere).

use std::collections::VecDeque;

/// Vertex counts up to this use the subset programme.
pub const DP_LIMIT: usize = 12;

/// Why a matching was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MatchingError {
    /// A perfect matching needs an even number of vertices.
    #[error("a perfect matching needs an even vertex count, got {0}")]
    OddCount(usize),
    /// The cost matrix is not `n × n`, not symmetric, or has negative entries.
    #[error("costs must be a symmetric n×n matrix of non-negative integers")]
    BadCosts,
    /// Costs so large that the weight transform would overflow.
    #[error("costs too large for exact matching")]
    Overflow,
}

fn check(n: usize, cost: &[i64]) -> Result<(), MatchingError> {
    if n % 2 == 1 {
        return Err(MatchingError::OddCount(n));
    }
    if cost.len() != n * n {
        return Err(MatchingError::BadCosts);
    }
    for i in 0..n {
        for j in 0..n {
            if cost[i * n + j] < 0 || cost[i * n + j] != cost[j * n + i] {
                return Err(MatchingError::BadCosts);
            }
        }
    }
    Ok(())
}

/// Total cost of a matching given as `mate[i]`.
pub fn matching_cost(n: usize, cost: &[i64], mate: &[usize]) -> i64 {
    (0..n)
        .filter(|&i| mate[i] > i)
        .map(|i| cost[i * n + mate[i]])
        .sum()
}

/// The cheapest perfect matching of `n` vertices with symmetric costs `cost[i * n + j]`:
/// `mate[i]` is `i`'s partner. Ties are broken deterministically (the same input gives the
/// same matching).
pub fn min_weight_perfect_matching(n: usize, cost: &[i64]) -> Result<Vec<usize>, MatchingError> {
    check(n, cost)?;
    if n <= DP_LIMIT {
        Ok(subset_dp(n, cost))
    } else {
        Blossom::solve(n, cost)
    }
}

/// The subset programme: `best[S]` is the cheapest perfect matching of the vertex set `S`,
/// pairing `S`'s lowest vertex with each other member in turn.
pub fn subset_dp(n: usize, cost: &[i64]) -> Vec<usize> {
    let full = (1usize << n) - 1;
    let mut best = vec![i64::MAX; full + 1];
    let mut choice = vec![0usize; full + 1];
    best[0] = 0;
    for s in 1..=full {
        if s.count_ones() % 2 == 1 {
            continue;
        }
        let i = s.trailing_zeros() as usize;
        let rest = s & !(1 << i);
        let mut r = rest;
        while r != 0 {
            let j = r.trailing_zeros() as usize;
            r &= r - 1;
            let sub = rest & !(1 << j);
            if best[sub] == i64::MAX {
                continue;
            }
            let c = best[sub] + cost[i * n + j];
            if c < best[s] {
                best[s] = c;
                choice[s] = j;
            }
        }
    }
    let mut mate = vec![0; n];
    let mut s = full;
    while s != 0 {
        let i = s.trailing_zeros() as usize;
        let j = choice[s];
        mate[i] = j;
        mate[j] = i;
        s &= !((1 << i) | (1 << j));
    }
    mate
}

#[derive(Debug, Clone, Copy, Default)]
struct Edge {
    u: usize,
    v: usize,
    w: i64,
}

/// The weighted blossom algorithm's state, vertices `1..=n`, blossoms `n+1..`; 0 is "none".
#[derive(Debug)]
struct Blossom {
    n: usize,
    n_x: usize,
    g: Vec<Vec<Edge>>,
    lab: Vec<i64>,
    mate: Vec<usize>,
    slack: Vec<usize>,
    st: Vec<usize>,
    pa: Vec<usize>,
    flower_from: Vec<Vec<usize>>,
    s: Vec<i8>,
    vis: Vec<usize>,
    stamp: usize,
    flower: Vec<Vec<usize>>,
    q: VecDeque<usize>,
}

impl Blossom {
    fn solve(n: usize, cost: &[i64]) -> Result<Vec<usize>, MatchingError> {
        let cmax = cost.iter().copied().max().unwrap_or(0);
        let big = (n as i64 / 2)
            .checked_mul(cmax)
            .and_then(|m| m.checked_add(1))
            .ok_or(MatchingError::Overflow)?;
        // Labels reach about twice the largest weight; keep well clear of overflow.
        if big > i64::MAX / 8 {
            return Err(MatchingError::Overflow);
        }
        let size = 2 * n + 2;
        let mut b = Blossom {
            n,
            n_x: n,
            g: vec![vec![Edge::default(); size]; size],
            lab: vec![0; size],
            mate: vec![0; size],
            slack: vec![0; size],
            st: vec![0; size],
            pa: vec![0; size],
            flower_from: vec![vec![0; n + 1]; size],
            s: vec![-1; size],
            vis: vec![0; size],
            stamp: 0,
            flower: vec![Vec::new(); size],
            q: VecDeque::new(),
        };
        let mut w_max = 0;
        for u in 1..=n {
            for v in 1..=n {
                let w = if u == v {
                    0
                } else {
                    big - cost[(u - 1) * n + (v - 1)]
                };
                b.g[u][v] = Edge { u, v, w };
                w_max = w_max.max(w);
                b.flower_from[u][v] = if u == v { u } else { 0 };
            }
        }
        for u in 0..=n {
            b.st[u] = u;
        }
        for u in 1..=n {
            b.lab[u] = w_max;
        }
        while b.matching() {}
        let mut mate = vec![usize::MAX; n];
        for u in 1..=n {
            let m = b.mate[u];
            if m == 0 {
                return Err(MatchingError::BadCosts);
            }
            mate[u - 1] = m - 1;
        }
        Ok(mate)
    }

    #[inline]
    fn e_delta(&self, e: Edge) -> i64 {
        self.lab[e.u] + self.lab[e.v] - self.g[e.u][e.v].w * 2
    }

    fn update_slack(&mut self, u: usize, x: usize) {
        if self.slack[x] == 0 || self.e_delta(self.g[u][x]) < self.e_delta(self.g[self.slack[x]][x])
        {
            self.slack[x] = u;
        }
    }

    fn set_slack(&mut self, x: usize) {
        self.slack[x] = 0;
        for u in 1..=self.n {
            if self.g[u][x].w > 0 && self.st[u] != x && self.s[self.st[u]] == 0 {
                self.update_slack(u, x);
            }
        }
    }

    fn q_push(&mut self, x: usize) {
        if x <= self.n {
            self.q.push_back(x);
        } else {
            for i in 0..self.flower[x].len() {
                let c = self.flower[x][i];
                self.q_push(c);
            }
        }
    }

    fn set_st(&mut self, x: usize, b: usize) {
        self.st[x] = b;
        if x > self.n {
            for i in 0..self.flower[x].len() {
                let c = self.flower[x][i];
                self.set_st(c, b);
            }
        }
    }

    fn get_pr(&mut self, b: usize, xr: usize) -> usize {
        let pr = self.flower[b].iter().position(|&x| x == xr).unwrap_or(0);
        if pr % 2 == 1 {
            self.flower[b][1..].reverse();
            self.flower[b].len() - pr
        } else {
            pr
        }
    }

    fn set_match(&mut self, u: usize, v: usize) {
        self.mate[u] = self.g[u][v].v;
        if u > self.n {
            let e = self.g[u][v];
            let xr = self.flower_from[u][e.u];
            let pr = self.get_pr(u, xr);
            for i in 0..pr {
                let (a, c) = (self.flower[u][i], self.flower[u][i ^ 1]);
                self.set_match(a, c);
            }
            self.set_match(xr, v);
            self.flower[u].rotate_left(pr);
        }
    }

    fn augment(&mut self, mut u: usize, mut v: usize) {
        loop {
            let xnv = self.st[self.mate[u]];
            self.set_match(u, v);
            if xnv == 0 {
                return;
            }
            let p = self.st[self.pa[xnv]];
            self.set_match(xnv, p);
            u = p;
            v = xnv;
        }
    }

    fn get_lca(&mut self, mut u: usize, mut v: usize) -> usize {
        self.stamp += 1;
        while u != 0 || v != 0 {
            if u != 0 {
                if self.vis[u] == self.stamp {
                    return u;
                }
                self.vis[u] = self.stamp;
                u = self.st[self.mate[u]];
                if u != 0 {
                    u = self.st[self.pa[u]];
                }
            }
            std::mem::swap(&mut u, &mut v);
        }
        0
    }

    /// Pushes the blossom path from `from` up to (not including) `lca` into blossom `b`'s
    /// flower, queueing the outer vertices met on the way.
    fn push_path(&mut self, b: usize, from: usize, lca: usize) {
        let mut x = from;
        while x != lca {
            self.flower[b].push(x);
            let y = self.st[self.mate[x]];
            self.flower[b].push(y);
            self.q_push(y);
            x = self.st[self.pa[y]];
        }
    }
    fn add_blossom(&mut self, u: usize, lca: usize, v: usize) {
        let mut b = self.n + 1;
        while b <= self.n_x && self.st[b] != 0 {
            b += 1;
        }
        if b > self.n_x {
            self.n_x += 1;
        }
        self.lab[b] = 0;
        self.s[b] = 0;
        self.mate[b] = self.mate[lca];
        self.flower[b].clear();
        self.flower[b].push(lca);
        self.push_path(b, u, lca);
        self.flower[b][1..].reverse();
        self.push_path(b, v, lca);
        self.set_st(b, b);
        for x in 1..=self.n_x {
            self.g[b][x].w = 0;
            self.g[x][b].w = 0;
        }
        for x in 1..=self.n {
            self.flower_from[b][x] = 0;
        }
        for i in 0..self.flower[b].len() {
            let xs = self.flower[b][i];
            for x in 1..=self.n_x {
                if self.g[b][x].w == 0 || self.e_delta(self.g[xs][x]) < self.e_delta(self.g[b][x]) {
                    self.g[b][x] = self.g[xs][x];
                    self.g[x][b] = self.g[x][xs];
                }
            }
            for x in 1..=self.n {
                if self.flower_from[xs][x] != 0 {
                    self.flower_from[b][x] = xs;
                }
            }
        }
        self.set_slack(b);
    }

    fn expand_blossom(&mut self, b: usize) {
        for i in 0..self.flower[b].len() {
            let c = self.flower[b][i];
            self.set_st(c, c);
        }
        let xr = self.flower_from[b][self.g[b][self.pa[b]].u];
        let pr = self.get_pr(b, xr);
        let mut i = 0;
        while i < pr {
            let xs = self.flower[b][i];
            let xns = self.flower[b][i + 1];
            self.pa[xs] = self.g[xns][xs].u;
            self.s[xs] = 1;
            self.s[xns] = 0;
            self.slack[xs] = 0;
            self.set_slack(xns);
            self.q_push(xns);
            i += 2;
        }
        self.s[xr] = 1;
        self.pa[xr] = self.pa[b];
        for i in pr + 1..self.flower[b].len() {
            let xs = self.flower[b][i];
            self.s[xs] = -1;
            self.set_slack(xs);
        }
        self.st[b] = 0;
    }

    fn on_found_edge(&mut self, e: Edge) -> bool {
        let u = self.st[e.u];
        let v = self.st[e.v];
        if self.s[v] == -1 {
            self.pa[v] = e.u;
            self.s[v] = 1;
            let nu = self.st[self.mate[v]];
            self.slack[v] = 0;
            self.slack[nu] = 0;
            self.s[nu] = 0;
            self.q_push(nu);
        } else if self.s[v] == 0 {
            let lca = self.get_lca(u, v);
            if lca == 0 {
                self.augment(u, v);
                self.augment(v, u);
                return true;
            }
            self.add_blossom(u, lca, v);
        }
        false
    }

    /// One augmentation: `true` when the matching grew.
    fn matching(&mut self) -> bool {
        for x in 1..=self.n_x {
            self.s[x] = -1;
            self.slack[x] = 0;
        }
        self.q.clear();
        for x in 1..=self.n_x {
            if self.st[x] == x && self.mate[x] == 0 {
                self.pa[x] = 0;
                self.s[x] = 0;
                self.q_push(x);
            }
        }
        if self.q.is_empty() {
            return false;
        }
        loop {
            while let Some(u) = self.q.pop_front() {
                if self.s[self.st[u]] == 1 {
                    continue;
                }
                for v in 1..=self.n {
                    if self.g[u][v].w > 0 && self.st[u] != self.st[v] {
                        if self.e_delta(self.g[u][v]) == 0 {
                            if self.on_found_edge(self.g[u][v]) {
                                return true;
                            }
                        } else {
                            let sv = self.st[v];
                            self.update_slack(u, sv);
                        }
                    }
                }
            }
            let mut d = i64::MAX;
            for b in self.n + 1..=self.n_x {
                if self.st[b] == b && self.s[b] == 1 {
                    d = d.min(self.lab[b] / 2);
                }
            }
            for x in 1..=self.n_x {
                if self.st[x] == x && self.slack[x] != 0 {
                    let e = self.e_delta(self.g[self.slack[x]][x]);
                    if self.s[x] == -1 {
                        d = d.min(e);
                    } else if self.s[x] == 0 {
                        d = d.min(e / 2);
                    }
                }
            }
            for u in 1..=self.n {
                match self.s[self.st[u]] {
                    0 => {
                        if self.lab[u] <= d {
                            return false;
                        }
                        self.lab[u] -= d;
                    }
                    1 => self.lab[u] += d,
                    _ => {}
                }
            }
            for b in self.n + 1..=self.n_x {
                if self.st[b] == b {
                    match self.s[self.st[b]] {
                        0 => self.lab[b] += d * 2,
                        1 => self.lab[b] -= d * 2,
                        _ => {}
                    }
                }
            }
            self.q.clear();
            for x in 1..=self.n_x {
                if self.st[x] == x
                    && self.slack[x] != 0
                    && self.st[self.slack[x]] != x
                    && self.e_delta(self.g[self.slack[x]][x]) == 0
                    && self.on_found_edge(self.g[self.slack[x]][x])
                {
                    return true;
                }
            }
            for b in self.n + 1..=self.n_x {
                if self.st[b] == b && self.s[b] == 1 && self.lab[b] == 0 {
                    self.expand_blossom(b);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn valid(n: usize, mate: &[usize]) -> bool {
        mate.len() == n && (0..n).all(|i| mate[i] < n && mate[i] != i && mate[mate[i]] == i)
    }

    fn symmetric(n: usize, raw: &[i64]) -> Vec<i64> {
        let mut c = vec![0; n * n];
        for i in 0..n {
            for j in i + 1..n {
                c[i * n + j] = raw[i * n + j];
                c[j * n + i] = raw[i * n + j];
            }
        }
        c
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        /// The blossom solver finds a perfect matching exactly as cheap as the subset
        /// programme's (the brute-force optimum) on random costs, including many ties.
        #[test]
        fn blossom_matches_brute_force(
            half in 1usize..8,
            raw in proptest::collection::vec(0i64..40, 14 * 14),
        ) {
            let n = 2 * half;
            let c = symmetric(n, &raw);
            let dp = subset_dp(n, &c);
            let bl = Blossom::solve(n, &c).unwrap();
            prop_assert!(valid(n, &dp));
            prop_assert!(valid(n, &bl));
            prop_assert_eq!(matching_cost(n, &c, &bl), matching_cost(n, &c, &dp));
        }

        /// Points in the plane (metric costs, as the planner's): same optimum.
        #[test]
        fn blossom_matches_brute_force_on_points(
            pts in proptest::collection::vec((0i64..1000, 0i64..1000), 2..15),
        ) {
            let n = pts.len() / 2 * 2;
            let mut c = vec![0; n * n];
            for i in 0..n {
                for j in 0..n {
                    let (dx, dy) = ((pts[i].0 - pts[j].0) as f64, (pts[i].1 - pts[j].1) as f64);
                    c[i * n + j] = dx.hypot(dy).round() as i64;
                }
            }
            let dp = subset_dp(n, &c);
            let bl = Blossom::solve(n, &c).unwrap();
            prop_assert!(valid(n, &bl));
            prop_assert_eq!(matching_cost(n, &c, &bl), matching_cost(n, &c, &dp));
        }
    }

    /// Brute force by enumerating every perfect matching (independent of the programme).
    fn enumerate(n: usize, c: &[i64], used: &mut Vec<bool>) -> i64 {
        let Some(i) = (0..n).find(|&i| !used[i]) else {
            return 0;
        };
        used[i] = true;
        let mut best = i64::MAX;
        for j in i + 1..n {
            if !used[j] {
                used[j] = true;
                best = best.min(c[i * n + j] + enumerate(n, c, used));
                used[j] = false;
            }
        }
        used[i] = false;
        best
    }

    #[test]
    fn subset_programme_agrees_with_enumeration() {
        let n = 10;
        let mut state = 12345u64;
        for _ in 0..20 {
            let raw: Vec<i64> = (0..n * n)
                .map(|_| {
                    state = state
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    ((state >> 33) % 100) as i64
                })
                .collect();
            let c = symmetric(n, &raw);
            let dp = subset_dp(n, &c);
            assert!(valid(n, &dp));
            assert_eq!(
                matching_cost(n, &c, &dp),
                enumerate(n, &c, &mut vec![false; n])
            );
        }
    }

    #[test]
    fn refuses_odd_counts_and_asymmetric_costs() {
        assert_eq!(
            min_weight_perfect_matching(3, &[0; 9]),
            Err(MatchingError::OddCount(3))
        );
        assert_eq!(
            min_weight_perfect_matching(2, &[0, 1, 2, 0]),
            Err(MatchingError::BadCosts)
        );
        assert_eq!(min_weight_perfect_matching(0, &[]), Ok(vec![]));
    }

    #[test]
    fn large_instances_run_and_are_perfect() {
        // 60 points on a line: the optimum pairs neighbours, cost 30.
        let n = 60;
        let c: Vec<i64> = (0..n * n)
            .map(|k| ((k / n) as i64 - (k % n) as i64).abs())
            .collect();
        let m = min_weight_perfect_matching(n, &c).unwrap();
        assert!(valid(n, &m));
        assert_eq!(matching_cost(n, &c, &m), 30);
    }
}
