//! The kernels with AVX-512F intrinsics: the AVX2 kernels' loops at twice the width, with mask
//! registers instead of blends for the argmin and the predecessor stores ([`super::simd`] holds
//! the loops).

use std::arch::x86_64::{
    __m512d, __m512i, __mmask8, _CMP_LT_OQ, _mm512_add_pd, _mm512_cmp_pd_mask, _mm512_loadu_pd,
    _mm512_mask_blend_pd, _mm512_mask_storeu_epi64, _mm512_max_pd, _mm512_min_pd,
    _mm512_set1_epi64, _mm512_set1_pd, _mm512_setr_pd, _mm512_setzero_pd, _mm512_storeu_pd,
    _mm512_sub_pd,
};

type V = __m512d;
type M = __mmask8;
type R = __m512i;
const W: usize = 8;

#[inline]
#[target_feature(enable = "avx512f")]
fn splat(x: f64) -> V {
    _mm512_set1_pd(x)
}

#[inline]
#[target_feature(enable = "avx512f")]
fn zero() -> V {
    _mm512_setzero_pd()
}

#[inline]
#[target_feature(enable = "avx512f")]
fn lane_index() -> [V; 2] {
    [
        _mm512_setr_pd(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0),
        _mm512_setr_pd(8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0),
    ]
}

super::simd::binary_ops!("avx512f"; sub => _mm512_sub_pd, add => _mm512_add_pd, min => _mm512_min_pd, max => _mm512_max_pd);

#[inline]
#[target_feature(enable = "avx512f")]
fn lt(a: V, b: V) -> M {
    _mm512_cmp_pd_mask::<_CMP_LT_OQ>(a, b)
}

#[inline]
#[target_feature(enable = "avx512f")]
fn select(m: M, a: V, b: V) -> V {
    _mm512_mask_blend_pd(m, a, b)
}

#[inline]
#[target_feature(enable = "avx512f")]
fn splat_row(row: usize) -> R {
    _mm512_set1_epi64(row as i64)
}

/// # Safety
/// `p` points to 8 readable `f64`.
#[inline]
#[target_feature(enable = "avx512f")]
unsafe fn load(p: *const f64) -> V {
    // SAFETY: the caller's contract.
    unsafe { _mm512_loadu_pd(p) }
}

/// # Safety
/// `p` points to 8 writable `f64`.
#[inline]
#[target_feature(enable = "avx512f")]
unsafe fn store(p: *mut f64, v: V) {
    // SAFETY: the caller's contract.
    unsafe { _mm512_storeu_pd(p, v) }
}

/// # Safety
/// `p` points to 8 writable `usize` of 64 bits.
#[inline]
#[target_feature(enable = "avx512f")]
unsafe fn store_rows_where(p: *mut usize, m: M, r: R) {
    // SAFETY: the caller's contract; lanes outside the mask are not touched.
    unsafe { _mm512_mask_storeu_epi64(p.cast(), m, r) }
}

super::simd::simd_kernels!("avx512f");
