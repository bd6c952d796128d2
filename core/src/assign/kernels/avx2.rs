//! The kernels with AVX2 intrinsics: 4-lane vectors, blends for the argmin and masked stores for
//! the predecessors ([`super::simd`] holds the loops).
//!
//! The portable bodies in the parent module do not vectorise: the compiler keeps the argmin
//! bookkeeping and the predecessor update as scalar compare-and-branch code.

use std::arch::x86_64::{
    __m256d, __m256i, _CMP_LT_OQ, _mm256_add_pd, _mm256_blendv_pd, _mm256_castpd_si256,
    _mm256_cmp_pd, _mm256_loadu_pd, _mm256_maskstore_epi64, _mm256_max_pd, _mm256_min_pd,
    _mm256_set1_epi64x, _mm256_set1_pd, _mm256_setr_pd, _mm256_setzero_pd, _mm256_storeu_pd,
    _mm256_storeu_si256, _mm256_sub_pd,
};

type V = __m256d;
/// AVX2 compares into a vector whose lanes are all ones or all zeros.
type M = __m256d;
type R = __m256i;
const W: usize = 4;

#[inline]
#[target_feature(enable = "avx2")]
fn splat(x: f64) -> V {
    _mm256_set1_pd(x)
}

#[inline]
#[target_feature(enable = "avx2")]
fn zero() -> V {
    _mm256_setzero_pd()
}

#[inline]
#[target_feature(enable = "avx2")]
fn lane_index() -> [V; 2] {
    [
        _mm256_setr_pd(0.0, 1.0, 2.0, 3.0),
        _mm256_setr_pd(4.0, 5.0, 6.0, 7.0),
    ]
}

super::simd::binary_ops!("avx2"; sub => _mm256_sub_pd, add => _mm256_add_pd, min => _mm256_min_pd, max => _mm256_max_pd);

#[inline]
#[target_feature(enable = "avx2")]
fn lt(a: V, b: V) -> M {
    _mm256_cmp_pd::<_CMP_LT_OQ>(a, b)
}

#[inline]
#[target_feature(enable = "avx2")]
fn select(m: M, a: V, b: V) -> V {
    _mm256_blendv_pd(a, b, m)
}

#[inline]
#[target_feature(enable = "avx2")]
fn splat_row(row: usize) -> R {
    _mm256_set1_epi64x(row as i64)
}

/// # Safety
/// `p` points to 4 readable `f64`.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn load(p: *const f64) -> V {
    // SAFETY: the caller's contract.
    unsafe { _mm256_loadu_pd(p) }
}

/// # Safety
/// `p` points to 4 writable `f64`.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn store(p: *mut f64, v: V) {
    // SAFETY: the caller's contract.
    unsafe { _mm256_storeu_pd(p, v) }
}

/// # Safety
/// `p` points to 4 writable `usize` of 64 bits.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn store_rows_where(p: *mut usize, m: M, r: R) {
    // SAFETY: the caller's contract; lanes outside the mask are not touched.
    unsafe { _mm256_maskstore_epi64(p.cast(), _mm256_castpd_si256(m), r) }
}

super::simd::simd_kernels!("avx2");

/// See [`super::init_labels`].
#[target_feature(enable = "avx2")]
pub(super) fn init_labels(c: &[f64], v: &[f64], d: &mut [f64], pred: &mut [usize], row: usize) {
    let n = d.len();
    let (c, v, pred) = (&c[..n], &v[..n], &mut pred[..n]);
    let rv = splat_row(row);
    let mut j = 0;
    while j + W <= n {
        // SAFETY: j + 4 <= n and all four slices have n elements; usize is 64 bits here.
        unsafe {
            store(
                d.as_mut_ptr().add(j),
                sub(load(c.as_ptr().add(j)), load(v.as_ptr().add(j))),
            );
            _mm256_storeu_si256(pred.as_mut_ptr().add(j).cast(), rv);
        }
        j += W;
    }
    for t in j..n {
        d[t] = c[t] - v[t];
        pred[t] = row;
    }
}
