//! The kernels written with AVX-512F intrinsics: the AVX2 kernels' loops at twice the width, with
//! mask registers instead of blends for the predecessor stores. Bit-identical results, for the
//! same reasons (see the `avx2` module).

use std::arch::x86_64::{
    __m512d, _CMP_LT_OQ, _mm512_add_pd, _mm512_cmp_pd_mask, _mm512_loadu_pd, _mm512_mask_blend_pd,
    _mm512_mask_storeu_epi64, _mm512_max_pd, _mm512_min_pd, _mm512_set1_epi64, _mm512_set1_pd,
    _mm512_setr_pd, _mm512_setzero_pd, _mm512_storeu_pd, _mm512_sub_pd,
};

use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};

use super::NONE;

/// How far ahead in the cost row the sweeps prefetch, in elements: the rows of a large matrix
/// come from L3 or memory, and the hardware prefetcher alone left the sweeps waiting on them.
const PREFETCH: usize = 256;

/// Elements per loop iteration: two 8-lane vectors.
const STEP: usize = 16;

/// Per-lane minima and first indices combined into the overall minimum and its first index
/// (`NONE` when everything is `+inf`).
#[inline]
#[target_feature(enable = "avx512f")]
fn combine(acc: [__m512d; 2], arg: [__m512d; 2]) -> (f64, usize) {
    let (mut a, mut g) = ([0.0f64; STEP], [0.0f64; STEP]);
    // SAFETY: each array holds 16 f64, two unaligned 8-lane stores fill it exactly.
    unsafe {
        _mm512_storeu_pd(a.as_mut_ptr(), acc[0]);
        _mm512_storeu_pd(a.as_mut_ptr().add(8), acc[1]);
        _mm512_storeu_pd(g.as_mut_ptr(), arg[0]);
        _mm512_storeu_pd(g.as_mut_ptr().add(8), arg[1]);
    }
    let best = a
        .iter()
        .copied()
        .fold(f64::INFINITY, |x, y| if y < x { y } else { x });
    if best == f64::INFINITY {
        return (best, NONE);
    }
    let mut at = NONE;
    for l in 0..STEP {
        if a[l] == best {
            at = at.min(g[l] as usize);
        }
    }
    (best, at)
}

#[inline]
#[target_feature(enable = "avx512f")]
fn lane_index() -> [__m512d; 2] {
    [
        _mm512_setr_pd(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0),
        _mm512_setr_pd(8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0),
    ]
}

/// See [`super::min_reduced`].
#[target_feature(enable = "avx512f")]
pub(super) fn min_reduced(c: &[f64], v: &[f64]) -> (f64, usize) {
    let n = c.len().min(v.len());
    let (c, v) = (&c[..n], &v[..n]);
    let inf = _mm512_set1_pd(f64::INFINITY);
    let (mut acc, mut arg, mut idx) = ([inf; 2], [_mm512_setzero_pd(); 2], lane_index());
    let step = _mm512_set1_pd(STEP as f64);
    let mut j = 0;
    while j + STEP <= n {
        for u in 0..2 {
            let o = j + 8 * u;
            // SAFETY: o + 8 <= n and both slices have n elements; a prefetch never faults.
            let x = unsafe {
                _mm_prefetch::<_MM_HINT_T0>(c.as_ptr().wrapping_add(o + PREFETCH).cast());
                _mm512_sub_pd(
                    _mm512_loadu_pd(c.as_ptr().add(o)),
                    _mm512_loadu_pd(v.as_ptr().add(o)),
                )
            };
            let take = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(x, acc[u]);
            acc[u] = _mm512_min_pd(x, acc[u]);
            arg[u] = _mm512_mask_blend_pd(take, arg[u], idx[u]);
            idx[u] = _mm512_add_pd(idx[u], step);
        }
        j += STEP;
    }
    let (mut best, mut at) = combine(acc, arg);
    for t in j..n {
        let x = c[t] - v[t];
        if x < best {
            (best, at) = (x, t);
        }
    }
    (best, at)
}

/// See [`super::min2_reduced`].
#[target_feature(enable = "avx512f")]
pub(super) fn min2_reduced(c: &[f64], v: &[f64]) -> (f64, usize, f64) {
    let n = c.len().min(v.len());
    let (c, v) = (&c[..n], &v[..n]);
    let inf = _mm512_set1_pd(f64::INFINITY);
    let (mut m1, mut m2) = ([inf; 2], [inf; 2]);
    let (mut arg, mut idx) = ([_mm512_setzero_pd(); 2], lane_index());
    let step = _mm512_set1_pd(STEP as f64);
    let mut j = 0;
    while j + STEP <= n {
        for u in 0..2 {
            let o = j + 8 * u;
            // SAFETY: o + 8 <= n and both slices have n elements; a prefetch never faults.
            let x = unsafe {
                _mm_prefetch::<_MM_HINT_T0>(c.as_ptr().wrapping_add(o + PREFETCH).cast());
                _mm512_sub_pd(
                    _mm512_loadu_pd(c.as_ptr().add(o)),
                    _mm512_loadu_pd(v.as_ptr().add(o)),
                )
            };
            let take = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(x, m1[u]);
            // The runner-up becomes the old minimum when x wins, else min(runner-up, x).
            m2[u] = _mm512_min_pd(_mm512_max_pd(m1[u], x), m2[u]);
            m1[u] = _mm512_min_pd(x, m1[u]);
            arg[u] = _mm512_mask_blend_pd(take, arg[u], idx[u]);
            idx[u] = _mm512_add_pd(idx[u], step);
        }
        j += STEP;
    }
    let (mut a1, mut a2, mut g) = ([0.0f64; STEP], [0.0f64; STEP], [0.0f64; STEP]);
    // SAFETY: each array holds 16 f64, two unaligned 8-lane stores fill it exactly.
    unsafe {
        _mm512_storeu_pd(a1.as_mut_ptr(), m1[0]);
        _mm512_storeu_pd(a1.as_mut_ptr().add(8), m1[1]);
        _mm512_storeu_pd(a2.as_mut_ptr(), m2[0]);
        _mm512_storeu_pd(a2.as_mut_ptr().add(8), m2[1]);
        _mm512_storeu_pd(g.as_mut_ptr(), arg[0]);
        _mm512_storeu_pd(g.as_mut_ptr().add(8), arg[1]);
    }
    let (mut u1, mut j1, mut lane) = (f64::INFINITY, NONE, NONE);
    if j > 0 {
        for l in 0..STEP {
            let gl = g[l] as usize;
            if a1[l] < u1 || (a1[l] == u1 && a1[l] != f64::INFINITY && gl < j1) {
                (u1, j1, lane) = (a1[l], gl, l);
            }
        }
    }
    let mut u2 = f64::INFINITY;
    if j > 0 {
        for l in 0..STEP {
            let other = if l == lane { a2[l] } else { a1[l] };
            if other < u2 {
                u2 = other;
            }
        }
    }
    for t in j..n {
        let x = c[t] - v[t];
        if x < u1 {
            u2 = u1;
            (u1, j1) = (x, t);
        } else if x < u2 {
            u2 = x;
        }
    }
    (u1, j1, u2)
}

/// See [`super::relax`].
#[target_feature(enable = "avx512f")]
pub(super) fn relax(
    c: &[f64],
    v: &[f64],
    d: &mut [f64],
    pred: &mut [usize],
    h: f64,
    row: usize,
) -> (f64, usize) {
    let n = d.len();
    let (c, v, pred) = (&c[..n], &v[..n], &mut pred[..n]);
    let inf = _mm512_set1_pd(f64::INFINITY);
    let hv = _mm512_set1_pd(h);
    let rv = _mm512_set1_epi64(row as i64);
    let (mut acc, mut arg, mut idx) = ([inf; 2], [_mm512_setzero_pd(); 2], lane_index());
    let step = _mm512_set1_pd(STEP as f64);
    let mut j = 0;
    while j + STEP <= n {
        for u in 0..2 {
            let o = j + 8 * u;
            // SAFETY: o + 8 <= n and all four slices have n elements; usize is 64 bits here.
            // A prefetch is only a hint and never faults, so its address may run past the row.
            unsafe {
                _mm_prefetch::<_MM_HINT_T0>(c.as_ptr().wrapping_add(o + PREFETCH).cast());
                let x = _mm512_add_pd(
                    hv,
                    _mm512_sub_pd(
                        _mm512_loadu_pd(c.as_ptr().add(o)),
                        _mm512_loadu_pd(v.as_ptr().add(o)),
                    ),
                );
                let old = _mm512_loadu_pd(d.as_ptr().add(o));
                let better = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(x, old);
                let new = _mm512_min_pd(x, old);
                _mm512_storeu_pd(d.as_mut_ptr().add(o), new);
                _mm512_mask_storeu_epi64(pred.as_mut_ptr().add(o).cast(), better, rv);
                let take = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(new, acc[u]);
                acc[u] = _mm512_min_pd(new, acc[u]);
                arg[u] = _mm512_mask_blend_pd(take, arg[u], idx[u]);
                idx[u] = _mm512_add_pd(idx[u], step);
            }
        }
        j += STEP;
    }
    let (mut best, mut at) = combine(acc, arg);
    for t in j..n {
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
