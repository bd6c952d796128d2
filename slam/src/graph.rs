//! The pose graph: vertices are poses in the map frame (submap origins and scan poses), edges
//! relative-pose measurements with an information matrix, optimised by sparse pose adjustment
//! (Konolige, Grisetti, Kümmerle, Burgard, Limketkai and Vincent, "Efficient Sparse Pose
//! Adjustment for 2D Mapping", IROS 2010): Levenberg–Marquardt on the normal equations, solved by
//! a sparse Cholesky factorisation.
//!
//! The solver is `nalgebra-sparse`'s `CscCholesky`: the workspace's linear algebra already is
//! nalgebra, and a 2D graph's normal matrix is block-banded in the order vertices are made
//! (each scan is tied to the scan before and to the one or two submaps it was inserted into),
//! so the factor's fill stays near the band except under loop closures. It does no fill-reducing
//! ordering; at the sizes a robot builds (a few thousand vertices per hour, see the crate docs)
//! that costs less than a heavier solver's build time would.
//!
//! Loop-closure edges carry a Huber loss (iteratively reweighted), so one wrong closure pulls
//! with bounded force.

use std::collections::BTreeSet;

use cairn_core::Pose2;
use nalgebra::{DVector, Matrix3, Vector3};
use nalgebra_sparse::factorization::CscCholesky;
use nalgebra_sparse::{CooMatrix, CscMatrix};

use crate::se2::edge_residual;

/// One relative-pose measurement: `to`'s pose in `from`'s frame is `z`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edge {
    /// The vertex the measurement is expressed in.
    pub from: usize,
    /// The vertex measured.
    pub to: usize,
    /// The measured pose of `to` in `from`'s frame.
    pub z: Pose2,
    /// Information (inverse covariance) of `z`, in `z`'s frame.
    pub information: Matrix3<f64>,
    /// Huber threshold on the whitened residual's norm; `None` for a plain squared loss.
    pub huber: Option<f64>,
}

/// Settings of [`optimise`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solve {
    /// Levenberg–Marquardt iterations at most.
    pub iterations: usize,
    /// Starting damping, relative to the normal matrix's diagonal.
    pub lambda: f64,
}

impl Default for Solve {
    fn default() -> Self {
        Solve {
            iterations: 15,
            lambda: 1e-4,
        }
    }
}

/// What an optimisation did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Report {
    /// Robust cost before.
    pub initial_cost: f64,
    /// Robust cost after.
    pub final_cost: f64,
    /// Iterations whose step was taken.
    pub accepted: usize,
}

fn robust_weight(chi: f64, huber: Option<f64>) -> f64 {
    match huber {
        Some(k) if chi.sqrt() > k => k / chi.sqrt(),
        _ => 1.0,
    }
}

fn robust_cost(chi: f64, huber: Option<f64>) -> f64 {
    match huber {
        Some(k) if chi.sqrt() > k => 2.0 * k * chi.sqrt() - k * k,
        _ => chi,
    }
}

fn cost(poses: &[Pose2], edges: &[Edge]) -> f64 {
    edges
        .iter()
        .map(|e| {
            let (r, _, _) = edge_residual(poses[e.from], poses[e.to], e.z);
            robust_cost((r.transpose() * e.information * r)[0], e.huber)
        })
        .sum()
}

/// Optimises `poses` in place under `edges`, vertex `fixed` held where it is (the gauge).
/// Edges naming vertices out of range are skipped. Returns `None` if the system could not be
/// factorised at any damping (the poses are then unchanged).
pub fn optimise(poses: &mut [Pose2], edges: &[Edge], fixed: usize, cfg: &Solve) -> Option<Report> {
    let n = poses.len();
    if n == 0 || fixed >= n {
        return None;
    }
    let edges: Vec<Edge> = edges
        .iter()
        .copied()
        .filter(|e| e.from < n && e.to < n && e.from != e.to)
        .collect();
    let pos = ordering(n, &edges);
    let initial_cost = cost(poses, &edges);
    let mut current = initial_cost;
    let mut lambda = cfg.lambda;
    let mut accepted = 0;
    for _ in 0..cfg.iterations {
        let (h, g) = normal_equations(poses, &edges, fixed, &pos);
        let mut step = None;
        for _ in 0..8 {
            if let Some(dx) = solve_damped(&h, &g, lambda, n) {
                let trial: Vec<Pose2> = poses
                    .iter()
                    .enumerate()
                    .map(|(i, p)| match i == fixed {
                        true => *p,
                        false => {
                            let k = 3 * pos[i];
                            Pose2::wrapped(p.x + dx[k], p.y + dx[k + 1], p.yaw + dx[k + 2])
                        }
                    })
                    .collect();
                let c = cost(&trial, &edges);
                if c.is_finite() && c <= current {
                    step = Some((trial, c, dx.norm()));
                    break;
                }
            }
            lambda *= 10.0;
        }
        let Some((trial, c, norm)) = step else { break };
        poses.copy_from_slice(&trial);
        accepted += 1;
        let gain = current - c;
        current = c;
        lambda = (lambda / 10.0).max(1e-9);
        if norm < 1e-7 || gain <= 1e-9 * current.max(1.0) {
            break;
        }
    }
    Some(Report {
        initial_cost,
        final_cost: current,
        accepted,
    })
}

/// Where each vertex goes in the normal equations: minimum degree (Tinney and Walker, "Direct
/// solutions of sparse network equations by optimally ordered triangular factorization", Proc.
/// IEEE 1967; George and Liu, "The evolution of the minimum degree ordering algorithm", SIAM
/// Review 1989), on the graph of vertices (3×3 blocks): the vertex with the fewest neighbours
/// in the elimination graph goes next, ties to the lower index, and its neighbours become a
/// clique. Loop closures tie a node to submaps far back along the chain; a bandwidth order
/// (reverse Cuthill-McKee, used before) filled the factor between them: on a 300 s office run
/// with 480 closures the factor held 293,000 entries and a factorisation took 62 ms.
/// `pos[v]` is vertex `v`'s block.
fn ordering(n: usize, edges: &[Edge]) -> Vec<usize> {
    let mut adjacent = vec![BTreeSet::new(); n];
    for e in edges {
        adjacent[e.from].insert(e.to);
        adjacent[e.to].insert(e.from);
    }
    let mut queue: BTreeSet<(usize, usize)> = (0..n).map(|v| (adjacent[v].len(), v)).collect();
    let mut pos = vec![0; n];
    let mut next = 0;
    while let Some((_, v)) = queue.pop_first() {
        pos[v] = next;
        next += 1;
        let neighbours: Vec<usize> = std::mem::take(&mut adjacent[v]).into_iter().collect();
        for &u in &neighbours {
            queue.remove(&(adjacent[u].len(), u));
            adjacent[u].remove(&v);
        }
        for (i, &a) in neighbours.iter().enumerate() {
            for &b in &neighbours[i + 1..] {
                adjacent[a].insert(b);
                adjacent[b].insert(a);
            }
        }
        for &u in &neighbours {
            queue.insert((adjacent[u].len(), u));
        }
    }
    pos
}

/// `H = Σ Jᵀ w Ω J`, `g = Σ Jᵀ w Ω e` over the edges, with a stiff prior holding `fixed`; vertex
/// `v`'s block at `pos[v]`.
fn normal_equations(
    poses: &[Pose2],
    edges: &[Edge],
    fixed: usize,
    pos: &[usize],
) -> (CscMatrix<f64>, DVector<f64>) {
    let n = poses.len();
    let mut coo = CooMatrix::new(3 * n, 3 * n);
    let mut g = DVector::zeros(3 * n);
    let put = |coo: &mut CooMatrix<f64>, a: usize, b: usize, m: &Matrix3<f64>| {
        let (a, b) = (pos[a], pos[b]);
        for r in 0..3 {
            for c in 0..3 {
                coo.push(3 * a + r, 3 * b + c, m[(r, c)]);
            }
        }
    };
    for e in edges {
        let (r, ja, jb) = edge_residual(poses[e.from], poses[e.to], e.z);
        let chi = (r.transpose() * e.information * r)[0];
        let omega = e.information * robust_weight(chi, e.huber);
        let (ta, tb) = (ja.transpose() * omega, jb.transpose() * omega);
        put(&mut coo, e.from, e.from, &(ta * ja));
        put(&mut coo, e.from, e.to, &(ta * jb));
        put(&mut coo, e.to, e.from, &(tb * ja));
        put(&mut coo, e.to, e.to, &(tb * jb));
        let (ga, gb): (Vector3<f64>, Vector3<f64>) = (ta * r, tb * r);
        for k in 0..3 {
            g[3 * pos[e.from] + k] += ga[k];
            g[3 * pos[e.to] + k] += gb[k];
        }
    }
    put(&mut coo, fixed, fixed, &(Matrix3::identity() * 1e12));
    // Every vertex gets a diagonal entry, so the damping has a slot even for a vertex no edge
    // reaches (held in place by the damping alone).
    for i in 0..n {
        put(&mut coo, i, i, &(Matrix3::identity() * 1e-9));
    }
    (CscMatrix::from(&coo), g)
}

/// Solves `(H + λ·diag(H)) dx = −g`.
fn solve_damped(
    h: &CscMatrix<f64>,
    g: &DVector<f64>,
    lambda: f64,
    n: usize,
) -> Option<DVector<f64>> {
    let mut damped = h.clone();
    let (offsets, indices, values) = damped.csc_data_mut();
    for col in 0..3 * n {
        for k in offsets[col]..offsets[col + 1] {
            if indices[k] == col {
                values[k] *= 1.0 + lambda;
                values[k] += lambda * 1e-6;
            }
        }
    }
    let chol = CscCholesky::factor(&damped).ok()?;
    let dx = chol.solve(&(-g));
    let dx = DVector::from_column_slice(dx.as_slice());
    dx.iter().all(|v| v.is_finite()).then_some(dx)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::se2::{between, compose};

    fn info(t: f64, r: f64) -> Matrix3<f64> {
        Matrix3::from_diagonal(&Vector3::new(t, t, r))
    }

    /// A square loop driven with a biased odometry; one loop closure puts the end back.
    #[test]
    fn a_loop_closure_pulls_a_drifted_square_shut() {
        let truth: Vec<Pose2> = (0..16)
            .map(|i| {
                let side = i / 4;
                let along = (i % 4) as f64;
                let yaw = side as f64 * std::f64::consts::FRAC_PI_2;
                let corner = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]][side];
                Pose2::wrapped(
                    corner[0] + along * yaw.cos(),
                    corner[1] + along * yaw.sin(),
                    yaw,
                )
            })
            .collect();
        let mut edges = Vec::new();
        let mut drifted = vec![truth[0]];
        for i in 1..truth.len() {
            let mut z = between(truth[i - 1], truth[i]);
            z.yaw += 0.02; // heading bias
            drifted.push(compose(drifted[i - 1], z));
            edges.push(Edge {
                from: i - 1,
                to: i,
                z,
                information: info(100.0, 100.0),
                huber: None,
            });
        }
        // Closure: the last pose seen from the first, exactly.
        let closure = between(truth[0], truth[15]);
        edges.push(Edge {
            from: 0,
            to: 15,
            z: closure,
            information: info(1e4, 1e4),
            huber: Some(3.0),
        });
        let before: f64 = drifted
            .iter()
            .zip(&truth)
            .map(|(a, b)| a.distance(b))
            .fold(0.0, f64::max);
        let mut poses = drifted.clone();
        let report = optimise(&mut poses, &edges, 0, &Solve::default()).expect("solved");
        let after: f64 = poses
            .iter()
            .zip(&truth)
            .map(|(a, b)| a.distance(b))
            .fold(0.0, f64::max);
        assert!(report.final_cost < report.initial_cost);
        assert!(after < before / 3.0, "max error {before} -> {after}");
        assert_eq!(poses[0], truth[0]);
    }

    #[test]
    fn a_wrong_closure_under_huber_moves_the_graph_less_than_without() {
        let truth: Vec<Pose2> = (0..10).map(|i| Pose2::new(i as f64, 0.0, 0.0)).collect();
        let mut edges: Vec<Edge> = (1..10)
            .map(|i| Edge {
                from: i - 1,
                to: i,
                z: between(truth[i - 1], truth[i]),
                information: info(1e4, 1e4),
                huber: None,
            })
            .collect();
        let wrong = Pose2::new(5.0, 3.0, 0.0);
        let spoil = |huber| {
            let mut e = edges.clone();
            e.push(Edge {
                from: 2,
                to: 8,
                z: wrong,
                information: info(100.0, 100.0),
                huber,
            });
            let mut p = truth.clone();
            optimise(&mut p, &e, 0, &Solve::default());
            p[8].distance(&truth[8])
        };
        let plain = spoil(None);
        let robust = spoil(Some(1.0));
        assert!(robust < plain / 2.0, "huber {robust} plain {plain}");
        edges.clear();
    }

    #[test]
    fn the_ordering_is_a_permutation() {
        let edges: Vec<Edge> = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 2)]
            .iter()
            .map(|&(from, to)| Edge {
                from,
                to,
                z: Pose2::default(),
                information: Matrix3::identity(),
                huber: None,
            })
            .collect();
        let mut pos = ordering(6, &edges);
        pos.sort_unstable();
        assert_eq!(pos, (0..6).collect::<Vec<_>>());
    }

    #[test]
    fn edges_out_of_range_are_skipped() {
        let mut poses = vec![Pose2::default(), Pose2::new(1.0, 0.0, 0.0)];
        let edges = [Edge {
            from: 0,
            to: 7,
            z: Pose2::default(),
            information: Matrix3::identity(),
            huber: None,
        }];
        assert!(optimise(&mut poses, &edges, 0, &Solve::default()).is_some());
        assert_eq!(poses[1], Pose2::new(1.0, 0.0, 0.0));
        assert!(optimise(&mut poses, &edges, 5, &Solve::default()).is_none());
    }
}
