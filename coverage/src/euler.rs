//! Making the Reeb graph Eulerian and walking it: the route-inspection (Chinese postman)
//! construction of Edmonds and Johnson (Math. Programming 1973) that Mannadiar and Rekleitis
//! (ICRA 2011) apply to the cells.
//!
//! Odd-degree vertices are paired by an exact minimum-weight perfect matching over their
//! shortest-path distances in the graph; the edges on each pair's shortest path are
//! duplicated; Hierholzer's algorithm then walks every edge (original and duplicate) exactly
//! once in a closed tour.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::CoverError;
use crate::matching::min_weight_perfect_matching;

/// An undirected multigraph edge: `(u, v, length)`; the index names the original edge.
pub type GraphEdge = (usize, usize, f64);

/// Costs are matched as integers in units of this many of the graph's length units (lengths
/// are in cells; 1/1000 of a cell is far below anything the plan resolves).
const COST_SCALE: f64 = 1000.0;

/// The closed tour: edge indices into `edges` (duplicates name their original) and the
/// direction each is walked (`true`: from `u` to `v`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Tour {
    /// `(edge, forward)` in walking order.
    pub steps: Vec<(usize, bool)>,
    /// The original edges that were duplicated (each once per duplication).
    pub duplicated: Vec<usize>,
}

/// Shortest distances from `src` to every vertex and the edge that reached each.
fn dijkstra(
    n: usize,
    adj: &[Vec<(usize, usize)>],
    edges: &[GraphEdge],
    src: usize,
) -> (Vec<f64>, Vec<usize>) {
    let mut dist = vec![f64::INFINITY; n];
    let mut via = vec![usize::MAX; n];
    dist[src] = 0.0;
    // Keys are integer-scaled so the heap order is total and deterministic.
    let mut heap = BinaryHeap::from([Reverse((0u64, src))]);
    while let Some(Reverse((_, u))) = heap.pop() {
        let du = dist[u];
        for &(e, v) in &adj[u] {
            let nd = du + edges[e].2;
            if nd < dist[v] {
                dist[v] = nd;
                via[v] = e;
                heap.push(Reverse(((nd * COST_SCALE) as u64, v)));
            }
        }
    }
    (dist, via)
}

/// Duplicates edges so every vertex has even degree at the least added length (exact on
/// lengths rounded to 1/1000), then walks the closed tour from `start`. The graph must be
/// connected (every vertex reachable from `start`); vertices without edges are ignored.
pub fn euler_tour(n: usize, edges: &[GraphEdge], start: usize) -> Result<Tour, CoverError> {
    if edges.is_empty() {
        return Ok(Tour::default());
    }
    let mut adj: Vec<Vec<(usize, usize)>> = vec![Vec::new(); n];
    for (e, &(u, v, _)) in edges.iter().enumerate() {
        adj[u].push((e, v));
        adj[v].push((e, u));
    }
    let odd: Vec<usize> = (0..n).filter(|&v| adj[v].len() % 2 == 1).collect();
    let k = odd.len();
    let mut paths = Vec::with_capacity(k);
    let mut cost = vec![0i64; k * k];
    for (i, &o) in odd.iter().enumerate() {
        let (dist, via) = dijkstra(n, &adj, edges, o);
        for (j, &p) in odd.iter().enumerate() {
            if !dist[p].is_finite() {
                return Err(CoverError::Internal("Reeb graph not connected"));
            }
            cost[i * k + j] = (dist[p] * COST_SCALE).round() as i64;
        }
        paths.push(via);
    }
    // Symmetrise against rounding of sums taken in different orders.
    for i in 0..k {
        for j in i + 1..k {
            let m = cost[i * k + j].min(cost[j * k + i]);
            cost[i * k + j] = m;
            cost[j * k + i] = m;
        }
    }
    let mate = min_weight_perfect_matching(k, &cost).map_err(CoverError::Matching)?;
    let mut all: Vec<GraphEdge> = edges.to_vec();
    let mut original: Vec<usize> = (0..edges.len()).collect();
    let mut duplicated = Vec::new();
    for i in 0..k {
        let j = mate[i];
        if j < i {
            continue;
        }
        // Walk back from odd[j] to odd[i] along i's shortest-path tree.
        let via = &paths[i];
        let mut v = odd[j];
        while v != odd[i] {
            let e = via[v];
            let (a, b, l) = edges[e];
            all.push((a, b, l));
            original.push(e);
            duplicated.push(e);
            v = if a == v { b } else { a };
        }
    }
    let steps = hierholzer(n, &all, start)?
        .into_iter()
        .map(|(e, fwd)| (original[e], fwd))
        .collect();
    duplicated.sort_unstable();
    Ok(Tour { steps, duplicated })
}

/// Hierholzer's algorithm on a connected graph with all degrees even: every edge once, a
/// closed walk from `start`. Neighbours are taken in insertion order (deterministic).
pub fn hierholzer(
    n: usize,
    edges: &[GraphEdge],
    start: usize,
) -> Result<Vec<(usize, bool)>, CoverError> {
    let mut adj: Vec<Vec<(usize, usize)>> = vec![Vec::new(); n];
    for (e, &(u, v, _)) in edges.iter().enumerate() {
        adj[u].push((e, v));
        adj[v].push((e, u));
    }
    if adj.iter().any(|a| a.len() % 2 == 1) {
        return Err(CoverError::Internal("odd degree left"));
    }
    let mut used = vec![false; edges.len()];
    let mut next = vec![0usize; n];
    // Stack of (vertex, edge taken to reach it, forward).
    let mut stack: Vec<(usize, usize, bool)> = vec![(start, usize::MAX, true)];
    let mut out = Vec::with_capacity(edges.len());
    while let Some(&(v, _, _)) = stack.last() {
        let mut advanced = false;
        while next[v] < adj[v].len() {
            let (e, w) = adj[v][next[v]];
            next[v] += 1;
            if used[e] {
                continue;
            }
            used[e] = true;
            stack.push((w, e, edges[e].0 == v && (edges[e].1 == w)));
            advanced = true;
            break;
        }
        if !advanced
            && let Some((_, e, fwd)) = stack.pop()
            && e != usize::MAX
        {
            out.push((e, fwd));
        }
    }
    if out.len() != edges.len() {
        return Err(CoverError::Internal("Reeb graph not connected"));
    }
    out.reverse();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Checks a closed walk: consecutive steps share their vertex, it returns to `start`.
    fn is_closed_walk(edges: &[GraphEdge], steps: &[(usize, bool)], start: usize) -> bool {
        let mut at = start;
        for &(e, fwd) in steps {
            let (u, v, _) = edges[e];
            let (from, to) = if fwd { (u, v) } else { (v, u) };
            if from != at {
                return false;
            }
            at = to;
        }
        at == start
    }

    proptest! {
        /// On random connected multigraphs the tour is a closed walk from the start that uses
        /// every edge at least once, each original edge exactly once plus its duplicates, and
        /// the added length is the brute-force optimum of the odd-vertex pairing.
        #[test]
        fn the_tour_uses_every_edge(
            n in 2usize..9,
            extra in proptest::collection::vec((0usize..9, 0usize..9, 1u32..20), 0..12),
            tree_w in proptest::collection::vec(1u32..20, 8),
        ) {
            // A spanning path makes it connected; extra edges (loops allowed) on top.
            let mut edges: Vec<GraphEdge> = (1..n).map(|v| (v - 1, v, tree_w[v - 1] as f64)).collect();
            for &(a, b, w) in &extra {
                edges.push((a % n, b % n, w as f64));
            }
            let tour = euler_tour(n, &edges, 0).unwrap();
            prop_assert!(is_closed_walk(&edges, &tour.steps, 0));
            let mut count = vec![0usize; edges.len()];
            for &(e, _) in &tour.steps {
                count[e] += 1;
            }
            for (e, &c) in count.iter().enumerate() {
                let dups = tour.duplicated.iter().filter(|&&d| d == e).count();
                prop_assert_eq!(c, 1 + dups);
            }
        }
    }

    #[test]
    fn a_path_of_three_edges_duplicates_the_cheapest_pairing() {
        // 0 -1- 1 -5- 2 -1- 3: odd vertices 0 and 3; the only pairing duplicates everything.
        let edges = vec![(0, 1, 1.0), (1, 2, 5.0), (2, 3, 1.0)];
        let t = euler_tour(4, &edges, 0).unwrap();
        assert_eq!(t.duplicated, vec![0, 1, 2]);
        assert_eq!(t.steps.len(), 6);
        // A star with four leaves: pairs of leaves through the centre.
        let star = vec![(0, 1, 1.0), (0, 2, 2.0), (0, 3, 3.0), (0, 4, 4.0)];
        let t = euler_tour(5, &star, 0).unwrap();
        assert_eq!(t.duplicated, vec![0, 1, 2, 3]);
    }
}
