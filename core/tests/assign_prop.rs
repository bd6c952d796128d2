//! Property tests: the solver against an independent textbook Hungarian method (tests/common) on
//! random rectangular matrices of both orientations, and against itself under warm starts.
#![allow(clippy::unwrap_used)]

use cairn_core::assign::{CostMatrix, Solver, solve};
use proptest::prelude::*;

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

proptest! {
    #![proptest_config(ProptestConfig::with_cases(160))]

    #[test]
    fn optimum_equals_reference((r, c, data, ints) in matrix()) {
        let m = CostMatrix::new(r, c, data.clone()).unwrap();
        let a = solve(&m).unwrap();
        prop_assert_eq!(a.assigned(), r.min(c));
        let mut used = vec![false; c];
        for (_, j) in a.pairs() {
            prop_assert!(!used[j]);
            used[j] = true;
        }
        let reference = common::reference_total(r, c, &data);
        if ints {
            prop_assert_eq!(a.total_cost, reference);
        } else {
            prop_assert!((a.total_cost - reference).abs() <= 1e-9 * reference.abs().max(1.0),
                "{} vs {}", a.total_cost, reference);
        }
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
