//! The vector kernels, written once for any x86-64 vector width.
//!
//! [`simd_kernels!`] expands to `min_reduced`, `min2_reduced` and `relax` inside a module that
//! defines, all as `#[inline]` functions with the module's target feature:
//! - `V`, the vector of `f64` lanes, `M`, its comparison mask, `R`, a vector of `usize` rows;
//! - `W`, lanes per vector;
//! - `splat(f64) -> V`, `zero() -> V`, `lane_index() -> [V; 2]` (lanes `0..2W` as `f64`);
//! - `sub`, `add`, `min`, `max` on two `V`;
//! - `lt(a, b) -> M` (`a < b`, ordered, quiet), `select(m, a, b) -> V` (`b` where `m`, else
//!   `a`);
//! - `splat_row(usize) -> R`;
//! - unsafe `load(*const f64) -> V`, `store(*mut f64, V)`, `store_rows_where(*mut usize, M,
//!   R)` (unaligned).
//!
//! Each loop step takes two vectors (`2W` elements) for instruction-level parallelism, and every
//! lane keeps the first column at which its minimum appears. The columns past the last full step
//! and the fold of the lanes are the parent module's scalar code, so results are bit-identical
//! to the portable bodies: `min` is `a < b ? a : b`, the select the scalar code uses, and the
//! first column over all lanes is the first column overall. Column indices are carried as `f64`
//! lanes (exact below 2^53, far above any matrix width).

/// Expands to the vector kernels for the target feature `$feature` (see the module docs for what
/// the invoking module must define).
macro_rules! simd_kernels {
    ($feature:literal) => {
        /// How far ahead in the cost row the sweeps prefetch, in elements: the rows of a large
        /// matrix come from L3 or memory, and the hardware prefetcher alone left the sweeps
        /// waiting on them.
        const PREFETCH: usize = 256;

        /// Elements per loop iteration: two vectors.
        const STEP: usize = 2 * W;

        /// The two vectors' lanes as one array.
        #[inline]
        #[target_feature(enable = $feature)]
        fn lanes(v: [V; 2]) -> [f64; STEP] {
            let mut a = [0.0f64; STEP];
            // SAFETY: the array holds 2W f64, two unaligned W-lane stores fill it exactly.
            unsafe {
                store(a.as_mut_ptr(), v[0]);
                store(a.as_mut_ptr().add(W), v[1]);
            }
            a
        }

        /// `c[o..o + W] - v[o..o + W]`, prefetching the cost row ahead.
        ///
        /// # Safety
        /// `o + W` is at most the length of both slices.
        #[inline]
        #[target_feature(enable = $feature)]
        unsafe fn reduced(c: &[f64], v: &[f64], o: usize) -> V {
            // SAFETY: the caller keeps o + W within both slices; a prefetch never faults, so its
            // address may run past the row.
            unsafe {
                std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                    c.as_ptr().wrapping_add(o + PREFETCH).cast(),
                );
                sub(load(c.as_ptr().add(o)), load(v.as_ptr().add(o)))
            }
        }

        /// See [`super::min_reduced`].
        #[target_feature(enable = $feature)]
        pub(super) fn min_reduced(c: &[f64], v: &[f64]) -> (f64, usize) {
            let n = c.len().min(v.len());
            let (c, v) = (&c[..n], &v[..n]);
            let (mut acc, mut arg, mut idx) =
                ([splat(f64::INFINITY); 2], [zero(); 2], lane_index());
            let step = splat(STEP as f64);
            let mut j = 0;
            while j + STEP <= n {
                for u in 0..2 {
                    // SAFETY: j + STEP <= n, so this vector's W elements are within both slices.
                    let x = unsafe { reduced(c, v, j + W * u) };
                    let take = lt(x, acc[u]);
                    acc[u] = min(x, acc[u]);
                    arg[u] = select(take, arg[u], idx[u]);
                    idx[u] = add(idx[u], step);
                }
                j += STEP;
            }
            super::min_from(c, v, j, super::first_min(&lanes(acc), &lanes(arg)))
        }

        /// See [`super::min2_reduced`].
        #[target_feature(enable = $feature)]
        pub(super) fn min2_reduced(c: &[f64], v: &[f64]) -> (f64, usize, f64) {
            let n = c.len().min(v.len());
            let (c, v) = (&c[..n], &v[..n]);
            let (mut m1, mut m2) = ([splat(f64::INFINITY); 2], [splat(f64::INFINITY); 2]);
            let (mut arg, mut idx) = ([zero(); 2], lane_index());
            let step = splat(STEP as f64);
            let mut j = 0;
            while j + STEP <= n {
                for u in 0..2 {
                    // SAFETY: j + STEP <= n, so this vector's W elements are within both slices.
                    let x = unsafe { reduced(c, v, j + W * u) };
                    let take = lt(x, m1[u]);
                    // The runner-up becomes the old minimum when x wins, else min(runner-up, x).
                    m2[u] = min(max(m1[u], x), m2[u]);
                    m1[u] = min(x, m1[u]);
                    arg[u] = select(take, arg[u], idx[u]);
                    idx[u] = add(idx[u], step);
                }
                j += STEP;
            }
            let start = if j > 0 {
                super::first_min2(&lanes(m1), &lanes(m2), &lanes(arg))
            } else {
                (f64::INFINITY, super::NONE, f64::INFINITY)
            };
            super::min2_from(c, v, j, start)
        }

        /// See [`super::relax`].
        #[target_feature(enable = $feature)]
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
            let (hv, rv) = (splat(h), splat_row(row));
            let (mut acc, mut arg, mut idx) =
                ([splat(f64::INFINITY); 2], [zero(); 2], lane_index());
            let step = splat(STEP as f64);
            let mut j = 0;
            while j + STEP <= n {
                for u in 0..2 {
                    let o = j + W * u;
                    // SAFETY: o + W <= n and all four slices have n elements; usize is 64 bits
                    // here.
                    let new = unsafe {
                        let x = add(hv, reduced(c, v, o));
                        let old = load(d.as_ptr().add(o));
                        let better = lt(x, old);
                        let new = min(x, old);
                        store(d.as_mut_ptr().add(o), new);
                        store_rows_where(pred.as_mut_ptr().add(o), better, rv);
                        new
                    };
                    let take = lt(new, acc[u]);
                    acc[u] = min(new, acc[u]);
                    arg[u] = select(take, arg[u], idx[u]);
                    idx[u] = add(idx[u], step);
                }
                j += STEP;
            }
            let lanes_min = super::first_min(&lanes(acc), &lanes(arg));
            super::relax_from(c, v, d, pred, (h, row), j, lanes_min)
        }
    };
}

/// Defines each `fn $name(a: V, b: V) -> V` as the intrinsic `$intrinsic(a, b)` with the target
/// feature `$feature`.
macro_rules! binary_ops {
    ($feature:literal; $($name:ident => $intrinsic:ident),* $(,)?) => {
        $(
            #[inline]
            #[target_feature(enable = $feature)]
            fn $name(a: V, b: V) -> V {
                $intrinsic(a, b)
            }
        )*
    };
}

pub(super) use {binary_ops, simd_kernels};
