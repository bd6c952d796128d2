//! The dense inner loops of the solver.
//!
//! Every shortest-path step and every initialisation pass is one contiguous sweep over a cost row
//! and the column arrays, so these few functions are where the time goes. On x86-64 with AVX2
//! (checked at run time) they run as hand-written vector code (`avx2`): the compiler does not
//! vectorise the portable bodies below (it keeps the argmin bookkeeping and the predecessor update
//! as compare-and-branch scalar code); chosen by measurement, see
//! `docs/tuning.md#assign-kernels`. The portable bodies are the reference and the fallback; both
//! give bit-identical results (tested).

/// Defines `pub(crate) fn $name` that runs `avx512::$name` when the CPU has AVX-512F (for the
/// kernels marked `avx512`), else `avx2::$name` when it has AVX2, else the portable `$body`. The
/// checks are cached atomic loads.
macro_rules! dispatch {
    (avx512; $($rest:tt)*) => { dispatch!(@def true; $($rest)*); };
    ($(#[$doc:meta])* $name:ident, $($rest:tt)*) => {
        dispatch!(@def false; $(#[$doc])* $name, $($rest)*);
    };
    (@def $wide:tt; $(#[$doc:meta])* $name:ident, $body:ident, ($($arg:ident: $ty:ty),*) -> $ret:ty) => {
        $(#[$doc])*
        #[inline]
        pub(crate) fn $name($($arg: $ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            {
                dispatch!(@wide $wide; $name, ($($arg),*));
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2, checked on the line above.
                    return unsafe { avx2::$name($($arg),*) };
                }
            }
            $body($($arg),*)
        }
    };
    (@wide true; $name:ident, ($($arg:ident),*)) => {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F, checked on the line above.
            return unsafe { avx512::$name($($arg),*) };
        }
    };
    (@wide false; $name:ident, ($($arg:ident),*)) => {};
}

dispatch!(
    avx512;
    /// Minimum of `c[j] - v[j]` and the first column reaching it (`usize::MAX` when the slice is
    /// empty or every value is `+inf`).
    min_reduced, min_reduced_body, (c: &[f64], v: &[f64]) -> (f64, usize)
);
dispatch!(
    avx512;
    /// The two smallest values of `c[j] - v[j]` over distinct columns and the first column of the
    /// smallest: `(u1, j1, u2)` with `u1 <= u2` (`j1 == usize::MAX` when every value is `+inf`;
    /// `u2 == +inf` when there is no second column).
    min2_reduced, min2_reduced_body, (c: &[f64], v: &[f64]) -> (f64, usize, f64)
);
dispatch!(
    /// Starts a shortest-path search from `row`: `d[j] = c[j] - v[j]`, `pred[j] = row`.
    init_labels, init_labels_body,
    (c: &[f64], v: &[f64], d: &mut [f64], pred: &mut [usize], row: usize) -> ()
);
dispatch!(
    avx512;
    /// Relaxes every column through `row`: `d[j] = min(d[j], h + (c[j] - v[j]))`, recording `row`
    /// as the predecessor where it improves. Returns the minimum label over all columns and the
    /// first column holding it (`usize::MAX` when all are `+inf`).
    relax, relax_body,
    (c: &[f64], v: &[f64], d: &mut [f64], pred: &mut [usize], h: f64, row: usize) -> (f64, usize)
);

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
#[cfg(target_arch = "x86_64")]
mod simd;

/// "No column", as in the engine.
const NONE: usize = usize::MAX;

/// Lanes per chunk: two AVX registers or four SSE2 registers of `f64`.
const LANES: usize = 8;

/// `a < b ? a : b`, the form that maps to a single `minpd`.
#[inline(always)]
fn lt_min(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

#[inline(always)]
fn fold_lanes(acc: [f64; LANES]) -> f64 {
    acc.iter().copied().fold(f64::INFINITY, lt_min)
}

/// Minimum of `c[j] - v[j]` and the first column reaching it (`usize::MAX` when the slice is
/// empty or every value is `+inf`).
#[inline(always)]
fn min_reduced_body(c: &[f64], v: &[f64]) -> (f64, usize) {
    let n = c.len().min(v.len());
    let (c, v) = (&c[..n], &v[..n]);
    let mut acc = [f64::INFINITY; LANES];
    let mut cc = c.chunks_exact(LANES);
    let mut vc = v.chunks_exact(LANES);
    for (cs, vs) in (&mut cc).zip(&mut vc) {
        for l in 0..LANES {
            acc[l] = lt_min(cs[l] - vs[l], acc[l]);
        }
    }
    let mut best = fold_lanes(acc);
    for (&cj, &vj) in cc.remainder().iter().zip(vc.remainder()) {
        best = lt_min(cj - vj, best);
    }
    if best == f64::INFINITY {
        return (best, usize::MAX);
    }
    // A second, short-circuiting pass finds the first index; the row is still in cache.
    let arg = c
        .iter()
        .zip(v)
        .position(|(&cj, &vj)| cj - vj == best)
        .unwrap_or(usize::MAX);
    (best, arg)
}

/// Starts a shortest-path search from `row`: `d[j] = c[j] - v[j]`, `pred[j] = row`.
#[inline(always)]
fn init_labels_body(c: &[f64], v: &[f64], d: &mut [f64], pred: &mut [usize], row: usize) {
    let n = d.len();
    let (c, v, pred) = (&c[..n], &v[..n], &mut pred[..n]);
    for (((&cj, &vj), dj), pj) in c.iter().zip(v).zip(d.iter_mut()).zip(pred.iter_mut()) {
        *dj = cj - vj;
        *pj = row;
    }
}

/// Two smallest values of `c[j] - v[j]` over distinct columns and the first column of the
/// smallest (see [`min2_reduced`]).
fn min2_reduced_body(c: &[f64], v: &[f64]) -> (f64, usize, f64) {
    let n = c.len().min(v.len());
    min2_from(&c[..n], &v[..n], 0, (f64::INFINITY, NONE, f64::INFINITY))
}

/// Relaxes every column through `row`: `d[j] = min(d[j], h + (c[j] - v[j]))`, recording `row` as
/// the predecessor where it improves. Returns the minimum label over all columns afterwards.
///
/// Columns already settled carry `d = +inf` and `v = -inf`, so `c - v = +inf` never improves them
/// and they never win the minimum: no mask is needed.
#[inline(always)]
fn relax_body(
    c: &[f64],
    v: &[f64],
    d: &mut [f64],
    pred: &mut [usize],
    h: f64,
    row: usize,
) -> (f64, usize) {
    let n = d.len();
    let (c, v, pred) = (&c[..n], &v[..n], &mut pred[..n]);
    let mut acc = [f64::INFINITY; LANES];
    // Chunk index at which each lane's minimum was first seen: the argmin comes out of the same
    // sweep instead of a second pass over the labels.
    let mut arg = [0u64; LANES];
    let mut cc = c.chunks_exact(LANES);
    let mut vc = v.chunks_exact(LANES);
    let mut dc = d.chunks_exact_mut(LANES);
    let mut pc = pred.chunks_exact_mut(LANES);
    let chunks = (&mut cc).zip(&mut vc).zip(&mut dc).zip(&mut pc);
    for (k, (((cs, vs), ds), ps)) in (0u64..).zip(chunks) {
        for l in 0..LANES {
            let x = h + (cs[l] - vs[l]);
            let old = ds[l];
            let better = x < old;
            let new = if better { x } else { old };
            ds[l] = new;
            ps[l] = if better { row } else { ps[l] };
            let take = new < acc[l];
            acc[l] = if take { new } else { acc[l] };
            arg[l] = if take { k } else { arg[l] };
        }
    }
    let base = n - cc.remainder().len();
    relax_from(c, v, d, pred, (h, row), base, lanes_argmin(acc, arg))
}

/// Combines per-lane minima and first chunk indices into the overall minimum and its first
/// index (`usize::MAX` when everything is `+inf`).
#[inline(always)]
fn lanes_argmin(acc: [f64; LANES], arg: [u64; LANES]) -> (f64, usize) {
    let g: [f64; LANES] = std::array::from_fn(|l| (arg[l] as usize * LANES + l) as f64);
    first_min(&acc, &g)
}

// The scalar pieces every body shares: the vector kernels fold their lanes and finish the
// columns past their last full step with these, so all of them agree with the portable bodies by
// construction.

/// The overall minimum of per-lane minima `a` and the first column holding it, where `g[l]` is
/// the column (an exact integer in an `f64`) at which lane `l` first reached its minimum
/// (`NONE` when everything is `+inf`).
#[inline(always)]
fn first_min<const L: usize>(a: &[f64; L], g: &[f64; L]) -> (f64, usize) {
    let best = a.iter().copied().fold(f64::INFINITY, lt_min);
    if best == f64::INFINITY {
        return (best, NONE);
    }
    let mut at = NONE;
    for l in 0..L {
        if a[l] == best {
            at = at.min(g[l] as usize);
        }
    }
    (best, at)
}

/// [`first_min`] for the two smallest values: lane `l` holds its smallest `a1[l]` (first seen at
/// column `g[l]`) and its runner-up `a2[l]`. Returns `(u1, j1, u2)` as [`min2_reduced`] does.
#[inline(always)]
fn first_min2<const L: usize>(a1: &[f64; L], a2: &[f64; L], g: &[f64; L]) -> (f64, usize, f64) {
    let (mut u1, mut j1, mut lane) = (f64::INFINITY, NONE, NONE);
    for l in 0..L {
        let gl = g[l] as usize;
        if a1[l] < u1 || (a1[l] == u1 && a1[l] != f64::INFINITY && gl < j1) {
            (u1, j1, lane) = (a1[l], gl, l);
        }
    }
    let mut u2 = f64::INFINITY;
    for l in 0..L {
        let other = if l == lane { a2[l] } else { a1[l] };
        if other < u2 {
            u2 = other;
        }
    }
    (u1, j1, u2)
}

/// Continues a minimum of `c[j] - v[j]` over the columns from `from` on.
#[inline(always)]
fn min_from(c: &[f64], v: &[f64], from: usize, (mut best, mut at): (f64, usize)) -> (f64, usize) {
    for t in from..c.len().min(v.len()) {
        let x = c[t] - v[t];
        if x < best {
            (best, at) = (x, t);
        }
    }
    (best, at)
}

/// Continues the two smallest values of `c[j] - v[j]` over the columns from `from` on.
#[inline(always)]
fn min2_from(
    c: &[f64],
    v: &[f64],
    from: usize,
    (mut u1, mut j1, mut u2): (f64, usize, f64),
) -> (f64, usize, f64) {
    for t in from..c.len().min(v.len()) {
        let x = c[t] - v[t];
        if x < u1 {
            (u2, u1, j1) = (u1, x, t);
        } else if x < u2 {
            u2 = x;
        }
    }
    (u1, j1, u2)
}

/// Continues [`relax`] over the columns from `from` on: `through` is `(h, row)`, `best` the
/// minimum label and its column so far.
#[inline(always)]
fn relax_from(
    c: &[f64],
    v: &[f64],
    d: &mut [f64],
    pred: &mut [usize],
    (h, row): (f64, usize),
    from: usize,
    (mut best, mut at): (f64, usize),
) -> (f64, usize) {
    for t in from..d.len() {
        let x = h + (c[t] - v[t]);
        if x < d[t] {
            d[t] = x;
            pred[t] = row;
        }
        if d[t] < best {
            (best, at) = (d[t], t);
        }
    }
    (best, at)
}

/// Minimum of `d` and its first index (`usize::MAX` when all `+inf`); a plain scan for the rare
/// cases outside the fused sweeps.
pub(crate) fn argmin(d: &[f64]) -> (f64, usize) {
    let mut best = (f64::INFINITY, usize::MAX);
    for (j, &x) in d.iter().enumerate() {
        if x < best.0 {
            best = (x, j);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_reduced_finds_first_minimum() {
        let c: Vec<f64> = (0..19).map(|j| ((j * 7) % 5) as f64).collect();
        let v = vec![0.0; 19];
        let (m, j) = min_reduced(&c, &v);
        assert_eq!(m, 0.0);
        assert_eq!(j, 0);
        let c2: Vec<f64> = (0..19).map(|j| if j == 17 { -1.0 } else { 3.0 }).collect();
        assert_eq!(min_reduced(&c2, &v), (-1.0, 17));
        assert_eq!(
            min_reduced(&[f64::INFINITY; 3], &[0.0; 3]),
            (f64::INFINITY, usize::MAX)
        );
    }

    #[test]
    fn relax_matches_serial_scan() {
        let n = 21;
        let c: Vec<f64> = (0..n).map(|j| ((j * 13) % 7) as f64).collect();
        let v: Vec<f64> = (0..n).map(|j| (j % 3) as f64).collect();
        let mut d: Vec<f64> = (0..n).map(|j| ((j * 5) % 11) as f64).collect();
        let mut pred = vec![9; n];
        let (d0, h) = (d.clone(), 0.5);
        let (best, at) = relax(&c, &v, &mut d, &mut pred, h, 4);
        assert_eq!((best, at), argmin(&d));
        for j in 0..n {
            let x = h + (c[j] - v[j]);
            assert_eq!(d[j], d0[j].min(x));
            assert_eq!(pred[j], if x < d0[j] { 4 } else { 9 });
        }
        assert_eq!(best, d.iter().copied().fold(f64::INFINITY, f64::min));
    }

    #[test]
    fn min2_reduced_takes_runner_up_over_distinct_columns() {
        for n in [1usize, 5, 8, 13, 33] {
            for seed in 0..6usize {
                let c: Vec<f64> = (0..n).map(|j| ((j * 7 + seed * 3) % 5) as f64).collect();
                let v: Vec<f64> = (0..n).map(|j| ((j + seed) % 3) as f64 * 0.5).collect();
                let x: Vec<f64> = c.iter().zip(&v).map(|(a, b)| a - b).collect();
                let (u1, j1, u2) = min2_reduced(&c, &v);
                assert_eq!((u1, j1), argmin(&x));
                assert_eq!((u1, j1), min_reduced(&c, &v));
                let mut sorted = x.clone();
                sorted.sort_by(f64::total_cmp);
                assert_eq!(u2, sorted.get(1).copied().unwrap_or(f64::INFINITY), "n {n}");
                assert_eq!(
                    (u1, j1, u2),
                    min2_reduced_body(&c, &v),
                    "portable body differs, n {n}"
                );
            }
        }
        let inf = f64::INFINITY;
        assert_eq!(min2_reduced(&[inf; 9], &[0.0; 9]), (inf, NONE, inf));
    }

    /// The AVX2 kernels against the portable bodies directly: on a CPU with AVX-512 the dispatched
    /// functions never reach them.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_kernels_equal_portable_bodies() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        for n in [0usize, 3, 8, 17, 64, 101] {
            let c: Vec<f64> = (0..n).map(|j| ((j * 37) % 11) as f64 * 0.25).collect();
            let v: Vec<f64> = (0..n).map(|j| ((j * 5) % 7) as f64 * 0.5).collect();
            // SAFETY: AVX2 support is checked above.
            unsafe {
                assert_eq!(avx2::min_reduced(&c, &v), min_reduced_body(&c, &v));
                assert_eq!(avx2::min2_reduced(&c, &v), min2_reduced_body(&c, &v));
                let (mut d1, mut p1) = (vec![0.0; n], vec![0; n]);
                let (mut d2, mut p2) = (vec![0.0; n], vec![0; n]);
                avx2::init_labels(&c, &v, &mut d1, &mut p1, 3);
                init_labels_body(&c, &v, &mut d2, &mut p2, 3);
                assert_eq!((&d1, &p1), (&d2, &p2));
                let c2: Vec<f64> = (0..n).map(|j| ((j * 13) % 9) as f64 * 0.5).collect();
                let r1 = avx2::relax(&c2, &v, &mut d1, &mut p1, 0.75, 8);
                let r2 = relax_body(&c2, &v, &mut d2, &mut p2, 0.75, 8);
                assert_eq!((r1, &d1, &p1), (r2, &d2, &p2));
            }
        }
    }

    #[test]
    fn vector_kernels_equal_portable_bodies() {
        for n in [0usize, 3, 8, 17, 64, 101] {
            let c: Vec<f64> = (0..n).map(|j| ((j * 37) % 11) as f64 * 0.25).collect();
            let v: Vec<f64> = (0..n).map(|j| ((j * 5) % 7) as f64 * 0.5).collect();
            assert_eq!(min_reduced(&c, &v), min_reduced_body(&c, &v));
            assert_eq!(min2_reduced(&c, &v), min2_reduced_body(&c, &v));
            let (mut d1, mut p1) = (vec![0.0; n], vec![0; n]);
            let (mut d2, mut p2) = (vec![0.0; n], vec![0; n]);
            init_labels(&c, &v, &mut d1, &mut p1, 3);
            init_labels_body(&c, &v, &mut d2, &mut p2, 3);
            assert_eq!((&d1, &p1), (&d2, &p2));
            let c2: Vec<f64> = (0..n).map(|j| ((j * 13) % 9) as f64 * 0.5).collect();
            let r1 = relax(&c2, &v, &mut d1, &mut p1, 0.75, 8);
            let r2 = relax_body(&c2, &v, &mut d2, &mut p2, 0.75, 8);
            assert_eq!((r1, &d1, &p1), (r2, &d2, &p2));
        }
    }
}
