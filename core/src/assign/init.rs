//! Jonker–Volgenant initialisation for square matrices without forbidden pairs.
//!
//! Column reduction, reduction transfer and augmenting row reduction leave most rows matched on
//! tight edges with feasible duals, so the exact shortest-path phase only has a few rows left.
//! They are only valid where every column will end up matched (a square matrix with a perfect
//! matching): they give columns different duals, which a rectangular problem cannot allow for the
//! columns left free.
//!
//! Augmenting row reduction can crawl on spatial matrices (many near-equal second minima, each
//! bump lowering a dual by a sliver), so it runs on a budget of row sweeps; whatever is still
//! unmatched when the budget is spent goes to the exact phase, which is correct from any state
//! these steps leave.

use super::engine::{Engine, NONE, UnitColumns};
use super::kernels;

/// Row sweeps of augmenting row reduction allowed per row of the matrix. Two passes over the free
/// rows rarely need more on uniform costs; on spatial costs the budget stops the crawl.
const ARR_BUDGET_PER_ROW: usize = 4;

/// Runs the initialisation on a square `n × n` matrix and leaves in `free_rows` the rows still
/// unmatched, in increasing order.
pub(crate) fn jv_init(
    c: &[f64],
    n: usize,
    eng: &mut Engine,
    cols: &mut UnitColumns,
    free_rows: &mut Vec<usize>,
    argmin: &mut Vec<usize>,
    wins: &mut Vec<usize>,
) {
    column_reduction(c, n, eng, cols, argmin, wins);
    // Reduction transfer for the rows that won exactly one column: move their slack to the
    // second-best column so other rows see their column as dearer.
    for i in 0..n {
        if wins[i] == 1 {
            let j1 = eng.col4row[i];
            let row = &c[i * n..(i + 1) * n];
            // j1 is at the row minimum (0 after column reduction), so the minimum over the other
            // columns is the runner-up.
            let (_, _, min) = kernels::min2_reduced(row, &eng.v);
            if min.is_finite() {
                eng.v[j1] -= min;
            }
        }
    }
    free_rows.clear();
    free_rows.extend((0..n).filter(|&i| eng.col4row[i] == NONE));

    let mut budget = ARR_BUDGET_PER_ROW.saturating_mul(n);
    for _pass in 0..2 {
        if free_rows.is_empty() || budget == 0 {
            break;
        }
        arr_pass(c, n, eng, cols, free_rows, &mut budget);
    }
    free_rows.sort_unstable();
}

/// `v[j]` = column minimum; each column's first minimal row takes it if that row has nothing yet
/// (columns in reverse order, as in Jonker–Volgenant; a row that wins again keeps the column with
/// the smaller dual). Leaves in `wins[i]` how many columns row `i` was the minimum of.
fn column_reduction(
    c: &[f64],
    n: usize,
    eng: &mut Engine,
    cols: &mut UnitColumns,
    argmin: &mut Vec<usize>,
    wins: &mut Vec<usize>,
) {
    let v = &mut eng.v;
    // One row-major sweep: the matrix streams once instead of being read column by column.
    let arg = argmin;
    arg.clear();
    arg.resize(n, 0);
    v.clear();
    v.extend_from_slice(&c[..n]);
    // Each row is a relaxation with zero duals and zero offset: `v[j] = min(v[j], c[i][j])`,
    // `arg[j] = i` where strictly smaller, which is the vector kernel's exact job (`0 + (c - 0)`
    // is `c`, up to the sign of a zero, which no comparison sees).
    let zeros = vec![0.0; n];
    for i in 1..n {
        let row = &c[i * n..(i + 1) * n];
        let _ = kernels::relax(row, &zeros, v, arg, 0.0, i);
    }
    eng.col4row.clear();
    eng.col4row.resize(n, NONE);
    wins.clear();
    wins.resize(n, 0);
    for j in (0..n).rev() {
        let i = arg[j];
        wins[i] += 1;
        if wins[i] == 1 {
            eng.col4row[i] = j;
            cols.row4col[j] = i;
        } else {
            let j1 = eng.col4row[i];
            if eng.v[j] < eng.v[j1] {
                cols.row4col[j1] = NONE;
                eng.col4row[i] = j;
                cols.row4col[j] = i;
            }
        }
    }
}

/// One pass of augmenting row reduction over `free_rows`, which it replaces with the rows still
/// free afterwards.
fn arr_pass(
    c: &[f64],
    n: usize,
    eng: &mut Engine,
    cols: &mut UnitColumns,
    free_rows: &mut Vec<usize>,
    budget: &mut usize,
) {
    let mut next_free = Vec::with_capacity(free_rows.len());
    let mut k = 0;
    let mut carried = NONE;
    while k < free_rows.len() || carried != NONE {
        let i = if carried != NONE {
            std::mem::replace(&mut carried, NONE)
        } else {
            k += 1;
            free_rows[k - 1]
        };
        if *budget == 0 {
            next_free.push(i);
            continue;
        }
        *budget -= 1;
        let row = &c[i * n..(i + 1) * n];
        let (u1, mut j1, u2) = kernels::min2_reduced(row, &eng.v);
        if j1 == NONE {
            // No finite cost in the row (cannot happen without forbidden pairs): leave it to the
            // exact phase.
            next_free.push(i);
            continue;
        }
        let mut i0 = cols.row4col[j1];
        let lowered = u1 < u2;
        if lowered {
            eng.v[j1] -= u2 - u1;
        } else if i0 != NONE {
            let j2 = first_other_at(row, &eng.v, j1, u2);
            if j2 != NONE {
                j1 = j2;
                i0 = cols.row4col[j2];
            }
        }
        if i0 != NONE {
            eng.col4row[i0] = NONE;
        }
        cols.row4col[j1] = i;
        eng.col4row[i] = j1;
        if i0 != NONE {
            if lowered {
                // The displaced row tries again at once: its best column just got dearer.
                carried = i0;
            } else {
                next_free.push(i0);
            }
        }
    }
    *free_rows = next_free;
}

/// First column other than `skip` where `c[j] - v[j] == target` (`NONE` if there is none).
fn first_other_at(c: &[f64], v: &[f64], skip: usize, target: f64) -> usize {
    c.iter()
        .zip(v)
        .enumerate()
        .position(|(j, (&cj, &vj))| j != skip && cj - vj == target)
        .unwrap_or(NONE)
}
