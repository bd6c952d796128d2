//! Exactness of the assignment solver: brute force on every shape up to 7×7, the worked 4×4
//! example of J. Sturm's *Visual Navigation for Flying Robots* lecture on multi-robot
//! coordination (TU München, 2013), forbidden pairs, capacities, extreme magnitudes, warm
//! starts and determinism.
#![allow(clippy::unwrap_used)]

use cairn_core::assign::{
    AssignError, Assignment, CostMatrix, Solver, solve, solve_with_capacities,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

mod common;

const INF: f64 = f64::INFINITY;

/// Best (largest size, then smallest cost) partial injective assignment by exhaustive search.
/// `caps[j]` copies of column `j` may be used.
fn brute(m: &CostMatrix, caps: &[u32]) -> (usize, f64) {
    fn go(
        m: &CostMatrix,
        r: usize,
        left: &mut [u32],
        size: usize,
        cost: f64,
        best: &mut (usize, f64),
    ) {
        if r == m.rows() {
            if size > best.0 || (size == best.0 && cost < best.1) {
                *best = (size, cost);
            }
            return;
        }
        // Prune: even assigning every remaining row cannot beat the best size.
        if size + (m.rows() - r) < best.0 {
            return;
        }
        go(m, r + 1, left, size, cost, best);
        for j in 0..m.cols() {
            let c = m.get(r, j).unwrap();
            if left[j] > 0 && c < INF {
                left[j] -= 1;
                go(m, r + 1, left, size + 1, cost + c, best);
                left[j] += 1;
            }
        }
    }
    let mut best = (0, INF);
    let mut left = caps.to_vec();
    go(m, 0, &mut left, 0, 0.0, &mut best);
    if best.0 == 0 {
        best.1 = 0.0;
    }
    best
}

/// Checks that `a` is a valid assignment of `m` under `caps` and returns (size, cost) recomputed.
fn check_valid(m: &CostMatrix, caps: &[u32], a: &Assignment) -> (usize, f64) {
    assert_eq!(a.row_to_col.len(), m.rows());
    let mut load = vec![0u32; m.cols()];
    let mut cost = 0.0;
    let mut unassigned = Vec::new();
    for (r, t) in a.row_to_col.iter().enumerate() {
        match t {
            Some(j) => {
                let c = m.get(r, *j).unwrap();
                assert!(c < INF, "row {r} got forbidden column {j}");
                load[*j] += 1;
                cost += c;
            }
            None => unassigned.push(r),
        }
    }
    for (j, (&l, &k)) in load.iter().zip(caps).enumerate() {
        assert!(l <= k, "column {j} holds {l} rows, capacity {k}");
    }
    assert_eq!(a.unassigned_rows, unassigned);
    assert_eq!(
        a.total_cost, cost,
        "reported total differs from the pairs' sum"
    );
    (m.rows() - unassigned.len(), cost)
}

fn random_int_matrix(rng: &mut ChaCha8Rng, r: usize, c: usize, hi: i64, p_inf: f64) -> CostMatrix {
    CostMatrix::from_fn(r, c, |_, _| {
        if rng.random_bool(p_inf) {
            INF
        } else {
            rng.random_range(0..hi) as f64
        }
    })
    .unwrap()
}

#[test]
fn seed_example_has_optimum_8() {
    // Robots a–d × targets W–Z from the worked example of Sturm's lecture (TU München, 2013).
    let m = CostMatrix::new(
        4,
        4,
        vec![
            3., 2., 3., 2., //
            2., 5., 6., 3., //
            7., 1., 3., 5., //
            6., 2., 3., 5.,
        ],
    )
    .unwrap();
    let a = solve(&m).unwrap();
    assert_eq!(a.total_cost, 8.0);
    // b–W, c–X, d–Y, a–Z.
    assert_eq!(a.row_to_col, vec![Some(3), Some(0), Some(1), Some(2)]);
    assert!(a.unassigned_rows.is_empty());
}

#[test]
fn brute_force_every_shape_up_to_7x7() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for r in 0..=7 {
        for c in 0..=7 {
            let ones = vec![1u32; c];
            for trial in 0..6 {
                // Small ranges force ties; some trials forbid pairs.
                let hi = [3, 10, 1000][trial % 3];
                let p_inf = if trial < 3 { 0.0 } else { 0.35 };
                let m = random_int_matrix(&mut rng, r, c, hi, p_inf);
                let a = solve(&m).unwrap();
                let got = check_valid(&m, &ones, &a);
                assert_eq!(got, brute(&m, &ones), "{r}x{c} trial {trial}: {m:?}");
            }
            // Real-valued costs: optimum equal up to rounding of the sums.
            let m = CostMatrix::from_fn(r, c, |_, _| rng.random::<f64>()).unwrap();
            let a = solve(&m).unwrap();
            let (n, cost) = check_valid(&m, &ones, &a);
            let (bn, bcost) = brute(&m, &ones);
            assert_eq!(n, bn);
            assert!((cost - bcost).abs() <= 1e-12, "{r}x{c}: {cost} vs {bcost}");
        }
    }
}

#[test]
fn capacities_match_brute_force_on_copies() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for r in 0..=6 {
        for c in 1..=4 {
            for trial in 0..5 {
                let caps: Vec<u32> = (0..c).map(|_| rng.random_range(0..=3)).collect();
                let p_inf = if trial % 2 == 0 { 0.0 } else { 0.3 };
                let m = random_int_matrix(&mut rng, r, c, 20, p_inf);
                let a = solve_with_capacities(&m, &caps).unwrap();
                let got = check_valid(&m, &caps, &a);
                assert_eq!(got, brute(&m, &caps), "{r}x{c} caps {caps:?}: {m:?}");
            }
        }
    }
}

#[test]
fn capacities_all_one_equal_plain_solve() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let m = random_int_matrix(&mut rng, 9, 5, 50, 0.1);
    let a = solve(&m).unwrap();
    let b = solve_with_capacities(&m, &[1; 5]).unwrap();
    assert_eq!(a, b);
}

#[test]
fn duplicated_targets_when_robots_outnumber_targets() {
    // Three robots, two targets; target 0 may take two robots.
    let m = CostMatrix::new(3, 2, vec![1., 5., 2., 6., 9., 1.]).unwrap();
    let a = solve_with_capacities(&m, &[2, 1]).unwrap();
    assert_eq!(a.row_to_col, vec![Some(0), Some(0), Some(1)]);
    assert_eq!(a.total_cost, 4.0);
}

#[test]
fn forbidden_rows_and_infeasible_cases() {
    // Row 1 can go nowhere; rows 0 and 2 compete for column 0, and only row 2 can take column 1.
    let m = CostMatrix::new(3, 2, vec![1., INF, INF, INF, 5., 2.]).unwrap();
    let a = solve(&m).unwrap();
    assert_eq!(a.row_to_col, vec![Some(0), None, Some(1)]);
    assert_eq!(a.unassigned_rows, vec![1]);
    assert_eq!(a.total_cost, 3.0);

    // Everything forbidden.
    let m = CostMatrix::new(2, 3, vec![INF; 6]).unwrap();
    let a = solve(&m).unwrap();
    assert_eq!(a.unassigned_rows, vec![0, 1]);
    assert_eq!(a.total_cost, 0.0);

    // Two rows want only column 0: the cheaper one gets it, whichever comes first.
    let m = CostMatrix::new(2, 2, vec![10., INF, 1., INF]).unwrap();
    let a = solve(&m).unwrap();
    assert_eq!(a.row_to_col, vec![None, Some(0)]);
    let m = CostMatrix::new(2, 2, vec![1., INF, 10., INF]).unwrap();
    assert_eq!(solve(&m).unwrap().row_to_col, vec![Some(0), None]);
}

#[test]
fn empty_and_degenerate_shapes() {
    let m = CostMatrix::new(0, 5, vec![]).unwrap();
    assert_eq!(solve(&m).unwrap(), Assignment::default());
    let m = CostMatrix::new(3, 0, vec![]).unwrap();
    let a = solve(&m).unwrap();
    assert_eq!(a.unassigned_rows, vec![0, 1, 2]);
    let m = CostMatrix::new(1, 1, vec![-4.5]).unwrap();
    assert_eq!(solve(&m).unwrap().total_cost, -4.5);
}

#[test]
fn all_equal_costs() {
    for (r, c) in [(5, 5), (3, 8), (8, 3), (40, 40)] {
        let m = CostMatrix::from_fn(r, c, |_, _| 2.5).unwrap();
        let a = solve(&m).unwrap();
        let ones = vec![1; c];
        let (n, cost) = check_valid(&m, &ones, &a);
        assert_eq!(n, r.min(c));
        assert_eq!(cost, 2.5 * r.min(c) as f64);
    }
}

#[test]
fn huge_and_tiny_magnitudes_are_exact() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    // Power-of-two scales are exact, so the optimum scales exactly with the matrix.
    for scale in [
        2f64.powi(900),
        2f64.powi(985),
        2f64.powi(-900),
        f64::from_bits(1u64 << 14),
        1.0,
    ] {
        for (r, c) in [(6, 6), (4, 7), (7, 3)] {
            let base = random_int_matrix(&mut rng, r, c, 1000, 0.1);
            let m = CostMatrix::from_fn(r, c, |i, j| base.get(i, j).unwrap() * scale).unwrap();
            let ones = vec![1; c];
            let a = solve(&m).unwrap();
            let got = check_valid(&m, &ones, &a);
            let (bn, bcost) = brute(&base, &ones);
            assert_eq!(got, (bn, bcost * scale), "scale {scale:e} {r}x{c}");
        }
    }
    // Mixed magnitudes in one matrix: the huge entries must be avoided.
    let m = CostMatrix::new(2, 2, vec![1e-300, 1e300, 1e300, 3e-300]).unwrap();
    assert_eq!(solve(&m).unwrap().row_to_col, vec![Some(0), Some(1)]);
}

#[test]
fn invalid_input_is_an_error() {
    assert_eq!(
        CostMatrix::new(2, 2, vec![0.; 3]),
        Err(AssignError::DataLength {
            rows: 2,
            cols: 2,
            len: 3
        })
    );
    assert_eq!(
        CostMatrix::new(1, 2, vec![0., f64::NAN]),
        Err(AssignError::NotANumber { row: 0, col: 1 })
    );
    assert_eq!(
        CostMatrix::new(2, 1, vec![0., f64::NEG_INFINITY]),
        Err(AssignError::NegativeInfinity { row: 1, col: 0 })
    );
    assert!(matches!(
        CostMatrix::new(1, 1, vec![-1e301]),
        Err(AssignError::OutOfRange { row: 0, col: 0, .. })
    ));
    assert!(matches!(
        CostMatrix::new(usize::MAX, 2, vec![]),
        Err(AssignError::TooLarge { .. })
    ));
    let m = CostMatrix::new(1, 2, vec![0., 1.]).unwrap();
    assert_eq!(
        solve_with_capacities(&m, &[1]),
        Err(AssignError::CapacityLength { cols: 2, got: 1 })
    );
}

#[test]
fn deterministic_and_reusable() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut solver = Solver::new();
    for (r, c) in [(30, 30), (20, 50), (50, 20), (12, 12)] {
        let m = random_int_matrix(&mut rng, r, c, 4, 0.05);
        let a = solve(&m).unwrap();
        let b = solver.solve(&m).unwrap();
        let again = solver.solve(&m).unwrap();
        assert_eq!(a, b);
        assert_eq!(b, again);
    }
}

#[test]
fn warm_start_stays_exact_across_rounds() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    for (r, c, p_inf) in [
        (7, 7, 0.0),
        (6, 7, 0.0),
        (7, 5, 0.0),
        (7, 7, 0.2),
        (5, 7, 0.25),
    ] {
        let ones = vec![1; c];
        let mut solver = Solver::new();
        let mut base = random_int_matrix(&mut rng, r, c, 100, p_inf);
        for round in 0..12 {
            let a = solver.solve_warm(&base).unwrap();
            let got = check_valid(&base, &ones, &a);
            assert_eq!(got, brute(&base, &ones), "{r}x{c} round {round}");
            // Perturb a few entries, sometimes forbidding or re-allowing pairs.
            let mut data = base.clone().into_data();
            for _ in 0..3 {
                let k = rng.random_range(0..data.len());
                data[k] = if rng.random_bool(p_inf) {
                    INF
                } else {
                    rng.random_range(0..100) as f64
                };
            }
            base = CostMatrix::new(r, c, data).unwrap();
        }
    }
}

#[test]
fn larger_spatial_matrices_match_reference() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    for (r, c) in [(40, 40), (25, 300), (300, 25), (120, 120)] {
        let robots: Vec<(f64, f64)> = (0..r).map(|_| (rng.random(), rng.random())).collect();
        let targets: Vec<(f64, f64)> = (0..c).map(|_| (rng.random(), rng.random())).collect();
        let m = CostMatrix::from_fn(r, c, |i, j| {
            let (a, b) = (robots[i], targets[j]);
            ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
        })
        .unwrap();
        let a = solve(&m).unwrap();
        let reference = common::reference_total(r, c, m.data());
        let rel = (a.total_cost - reference).abs() / reference.abs().max(1e-300);
        assert!(
            rel <= 1e-12,
            "{r}x{c}: {} vs reference {reference}",
            a.total_cost
        );
        assert_eq!(a.assigned(), r.min(c));
    }
}
