//! Property tests: the solver against an independent textbook Hungarian method (tests/common) on
//! random rectangular matrices of both orientations, and against itself under warm starts.
#![allow(clippy::unwrap_used)]

use cairn_core::assign::{Assignment, CostMatrix, Solver, solve};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

mod common;

fn matrix() -> impl Strategy<Value = (usize, usize, Vec<f64>, bool)> {
    (1usize..24, 1usize..24, any::<bool>()).prop_flat_map(|(r, c, ints)| {
        let vals = if ints {
            proptest::collection::vec((0i32..6).prop_map(f64::from), r * c).boxed()
        } else {
            proptest::collection::vec(-1e3f64..1e3, r * c).boxed()
        };
        (Just(r), Just(c), vals, Just(ints))
    })
}

/// `a` assigns as many pairs as the matrix allows, at the reference optimum's total: exactly
/// for integer costs, to 1e-9 relative otherwise.
fn equals_reference(
    a: &Assignment,
    r: usize,
    c: usize,
    data: &[f64],
    ints: bool,
) -> Result<(), TestCaseError> {
    prop_assert_eq!(a.assigned(), r.min(c));
    let reference = common::reference_total(r, c, data);
    if ints {
        prop_assert_eq!(a.total_cost, reference);
    } else {
        prop_assert!(
            (a.total_cost - reference).abs() <= 1e-9 * reference.abs().max(1.0),
            "{} vs {}",
            a.total_cost,
            reference
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(160))]

    #[test]
    fn optimum_equals_reference((r, c, data, ints) in matrix()) {
        let m = CostMatrix::new(r, c, data.clone()).unwrap();
        let a = solve(&m).unwrap();
        let mut used = vec![false; c];
        for (_, j) in a.pairs() {
            prop_assert!(!used[j]);
            used[j] = true;
        }
        equals_reference(&a, r, c, &data, ints)?;
    }

    #[test]
    fn warm_start_equals_cold((r, c, data, _ints) in matrix(), edits in proptest::collection::vec((any::<prop::sample::Index>(), 0i32..6), 1..8)) {
        // Integer-valued so that equal optima compare exactly.
        let data: Vec<f64> = data.iter().map(|x| x.abs().round()).collect();
        let mut solver = Solver::new();
        let first = CostMatrix::new(r, c, data.clone()).unwrap();
        solver.solve_warm(&first).unwrap();
        let mut next = data;
        for (ix, val) in edits {
            let k = ix.index(next.len());
            next[k] = f64::from(val);
        }
        let m = CostMatrix::new(r, c, next).unwrap();
        let warm = solver.solve_warm(&m).unwrap();
        let cold = solve(&m).unwrap();
        prop_assert_eq!(warm.assigned(), cold.assigned());
        prop_assert_eq!(warm.total_cost, cold.total_cost);
    }
}

/// Sizes past the kernels' vector widths (8 and 16 lanes per iteration) with ragged tails, both
/// orientations and squares (which take the Jonker–Volgenant initialisation).
fn wide_matrix() -> impl Strategy<Value = (usize, usize, Vec<f64>, bool)> {
    (
        prop_oneof![
            (17usize..40).prop_map(|n| (n, n)),
            (3usize..20, 20usize..70),
            (20usize..70, 3usize..20),
        ],
        any::<bool>(),
    )
        .prop_flat_map(|((r, c), ints)| {
            let vals = if ints {
                // Few distinct values: many ties, which end searches at tied free columns.
                proptest::collection::vec((0i32..4).prop_map(f64::from), r * c).boxed()
            } else {
                proptest::collection::vec(0f64..1.0, r * c).boxed()
            };
            (Just(r), Just(c), vals, Just(ints))
        })
}

/// Forbidden pairs as a large finite cost: when `BIG` exceeds every finite total, the reference's
/// optimum uses as few `BIG` pairs as possible, i.e. it is the maximum assignment of minimum cost.
const BIG: f64 = 1e6;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn wide_matrices_equal_reference((r, c, data, ints) in wide_matrix()) {
        let m = CostMatrix::new(r, c, data.clone()).unwrap();
        let a = solve(&m).unwrap();
        equals_reference(&a, r, c, &data, ints)?;
        // A reused solver gives the same answer as a fresh one.
        let mut s = Solver::new();
        s.solve(&CostMatrix::new(c, r, vec![0.0; r * c]).unwrap()).unwrap();
        prop_assert_eq!(s.solve(&m).unwrap(), a);
    }

    #[test]
    fn forbidden_pairs_give_largest_cheapest_assignment(
        (r, c, data, _ints) in wide_matrix(),
        p_inf in 0.0f64..0.9,
        inf_row in any::<prop::sample::Index>(),
    ) {
        // Integer costs so that totals compare exactly; a hash of the index decides forbidden.
        let mut costs: Vec<f64> = data.iter().enumerate().map(|(k, x)| {
            let h = ((k as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40) as f64 / (1u64 << 24) as f64;
            if h < p_inf { f64::INFINITY } else { (x * 4.0).round() }
        }).collect();
        let dead = inf_row.index(r);
        for x in &mut costs[dead * c..(dead + 1) * c] {
            *x = f64::INFINITY;
        }
        let m = CostMatrix::new(r, c, costs.clone()).unwrap();
        let a = solve(&m).unwrap();
        prop_assert_eq!(a.row_to_col[dead], None);
        let mut used = vec![false; c];
        for (i, j) in a.pairs() {
            prop_assert!(costs[i * c + j].is_finite());
            prop_assert!(!used[j]);
            used[j] = true;
        }
        let big: Vec<f64> = costs.iter().map(|&x| if x.is_finite() { x } else { BIG }).collect();
        let reference = common::reference_total(r, c, &big);
        let missing = (r.min(c) - a.assigned()) as f64;
        prop_assert_eq!(a.total_cost + missing * BIG, reference);
    }

    #[test]
    fn capacities_equal_copied_columns(
        (r, c, data, _ints) in wide_matrix(),
        caps in proptest::collection::vec(0u32..4, 70),
    ) {
        let caps = &caps[..c];
        let costs: Vec<f64> = data.iter().map(|x| (x * 5.0).round()).collect();
        let m = CostMatrix::new(r, c, costs.clone()).unwrap();
        let a = cairn_core::assign::solve_with_capacities(&m, caps).unwrap();
        // The same problem with column j copied caps[j] times, for the reference.
        let copies: Vec<usize> = (0..c).flat_map(|j| std::iter::repeat_n(j, caps[j] as usize)).collect();
        let wide: Vec<f64> = (0..r).flat_map(|i| copies.iter().map(move |&j| (i, j)))
            .map(|(i, j)| costs[i * c + j]).collect();
        let reference = common::reference_total(r, copies.len(), &wide);
        prop_assert_eq!(a.assigned(), r.min(copies.len()));
        prop_assert_eq!(a.total_cost, reference);
        let mut load = vec![0u32; c];
        for (_, j) in a.pairs() {
            load[j] += 1;
            prop_assert!(load[j] <= caps[j]);
        }
    }

    #[test]
    fn huge_integer_costs_are_exact(
        (r, c, data, _ints) in wide_matrix(),
        scale in 30u32..44,
        negative in any::<bool>(),
    ) {
        // Integers near 2^44 in magnitude (the LAPMAT1 i64 path's exactness range for these
        // sizes): every dual and reduced cost stays an exact integer in f64.
        let s = f64::from(1u32 << (scale - 20)) * f64::from(1u32 << 20);
        let costs: Vec<f64> = data.iter().map(|x| {
            let v = (x * 7.0).round() * s + x.to_bits() as f64 % 1000.0;
            if negative { -v } else { v }
        }).collect();
        let m = CostMatrix::new(r, c, costs.clone()).unwrap();
        let a = solve(&m).unwrap();
        prop_assert_eq!(a.total_cost, common::reference_total(r, c, &costs));
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Round-to-round warm starts on wide matrices: small changes (which the repair re-tightens
    /// by raising duals), large ones (which drop matches) and new forbidden pairs.
    #[test]
    fn warm_start_on_wide_matrices_equals_cold(
        (r, c, data, _ints) in wide_matrix(),
        bumps in proptest::collection::vec((any::<prop::sample::Index>(), -3i32..4), 1..40),
    ) {
        let first: Vec<f64> = data.iter().map(|x| (x * 20.0).round()).collect();
        let mut solver = Solver::new();
        solver.solve_warm(&CostMatrix::new(r, c, first.clone()).unwrap()).unwrap();
        let mut next = first;
        for (ix, bump) in bumps {
            let k = ix.index(next.len());
            next[k] = if bump == 3 { f64::INFINITY } else { (next[k] + f64::from(bump)).max(0.0) };
        }
        let m = CostMatrix::new(r, c, next.clone()).unwrap();
        let warm = solver.solve_warm(&m).unwrap();
        let cold = solve(&m).unwrap();
        prop_assert_eq!(warm.assigned(), cold.assigned());
        prop_assert_eq!(warm.total_cost, cold.total_cost);
        let big: Vec<f64> = next.iter().map(|&x| if x.is_finite() { x } else { BIG }).collect();
        let missing = (r.min(c) - warm.assigned()) as f64;
        prop_assert_eq!(warm.total_cost + missing * BIG, common::reference_total(r, c, &big));
        // And once more from the state this warm solve left.
        prop_assert_eq!(solver.solve_warm(&m).unwrap().total_cost, cold.total_cost);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    /// What `Solver::column_duals` promises, on wide matrices with forbidden pairs: with each
    /// matched row's dual taken from its edge, no reduced cost of a matched row is negative,
    /// and every free column carries the largest dual. Tall matrices have no duals to show.
    #[test]
    fn column_duals_certify_the_optimum(
        (r, c, data, _ints) in wide_matrix(),
        p_inf in prop_oneof![Just(0.0f64), 0.0f64..0.6],
        warm in any::<bool>(),
    ) {
        let costs: Vec<f64> = data.iter().enumerate().map(|(k, &x)| {
            let h = ((k as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40) as f64 / (1u64 << 24) as f64;
            if h < p_inf { f64::INFINITY } else { x }
        }).collect();
        let m = CostMatrix::new(r, c, costs.clone()).unwrap();
        let mut s = Solver::new();
        if warm {
            s.solve_warm(&m).unwrap();
        }
        let a = if warm { s.solve_warm(&m).unwrap() } else { s.solve(&m).unwrap() };
        let Some(v) = s.column_duals() else {
            prop_assert!(r > c);
            return Ok(());
        };
        prop_assert!(r <= c);
        prop_assert_eq!(v.len(), c);
        let vmax = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut used = vec![false; c];
        for (i, j) in a.pairs() {
            used[j] = true;
            let u = costs[i * c + j] - v[j];
            for (k, &x) in costs[i * c..(i + 1) * c].iter().enumerate() {
                prop_assert!(x - u - v[k] >= -1e-9, "row {} col {}: {}", i, k, x - u - v[k]);
            }
        }
        for (j, &taken) in used.iter().enumerate() {
            if !taken {
                prop_assert_eq!(v[j], vmax, "free column {}", j);
            }
        }
        // After a solve with capacities there are none.
        s.solve_with_capacities(&m, &vec![2; c]).unwrap();
        prop_assert!(s.column_duals().is_none());
    }
}
