//! Four adjacent values at a time: the arithmetic of a replay's inner loops, on plain arrays
//! or in one AVX2 register.
//!
//! LLVM leaves the replay's loops over four rows scalar (the sums end in scattered stores),
//! so the AVX2 build spells its vectors out. Both implementations do the same IEEE operations
//! lane by lane in the same order, so they give the same results bit for bit.

/// Operations on four `f64` lanes.
///
/// # Safety
///
/// Every method is `unsafe`: [`Avx2`]'s need a processor with AVX2, and the loads and stores
/// read and write four values from their pointer on.
pub(crate) trait Lanes {
    /// Four values.
    type V: Copy;

    /// The four values from `p` on.
    unsafe fn load(p: *const f64) -> Self::V;

    /// Writes `v` to the four places from `p` on.
    unsafe fn store(p: *mut f64, v: Self::V);

    /// `x` in every lane.
    unsafe fn splat(x: f64) -> Self::V;

    /// `a * b` lane by lane.
    unsafe fn mul(a: Self::V, b: Self::V) -> Self::V;

    /// `a + b` lane by lane.
    unsafe fn add(a: Self::V, b: Self::V) -> Self::V;

    /// `a - b` lane by lane.
    unsafe fn sub(a: Self::V, b: Self::V) -> Self::V;

    /// `|x| > m ? |x| : m` lane by lane: `m` where `x` is NaN, as the replay's `larger`.
    unsafe fn larger_abs(m: Self::V, x: Self::V) -> Self::V;

    /// The lanes, first to last.
    unsafe fn lanes(v: Self::V) -> [f64; 4];
}

/// Lanes as plain arrays, for processors without AVX2.
pub(crate) struct Portable;

impl Lanes for Portable {
    type V = [f64; 4];

    #[inline(always)]
    unsafe fn load(p: *const f64) -> [f64; 4] {
        // SAFETY: by the caller's promise, `p` reads four values.
        unsafe { p.cast::<[f64; 4]>().read_unaligned() }
    }

    #[inline(always)]
    unsafe fn store(p: *mut f64, v: [f64; 4]) {
        // SAFETY: by the caller's promise, `p` writes four values.
        unsafe { p.cast::<[f64; 4]>().write_unaligned(v) }
    }

    #[inline(always)]
    unsafe fn splat(x: f64) -> [f64; 4] {
        [x; 4]
    }

    #[inline(always)]
    unsafe fn mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
        std::array::from_fn(|i| a[i] * b[i])
    }

    #[inline(always)]
    unsafe fn add(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
        std::array::from_fn(|i| a[i] + b[i])
    }

    #[inline(always)]
    unsafe fn sub(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
        std::array::from_fn(|i| a[i] - b[i])
    }

    #[inline(always)]
    unsafe fn larger_abs(m: [f64; 4], x: [f64; 4]) -> [f64; 4] {
        std::array::from_fn(|i| if x[i].abs() > m[i] { x[i].abs() } else { m[i] })
    }

    #[inline(always)]
    unsafe fn lanes(v: [f64; 4]) -> [f64; 4] {
        v
    }
}

/// Lanes in one AVX2 register.
#[cfg(target_arch = "x86_64")]
pub(crate) struct Avx2;

#[cfg(target_arch = "x86_64")]
impl Lanes for Avx2 {
    type V = std::arch::x86_64::__m256d;

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn load(p: *const f64) -> Self::V {
        // SAFETY: by the caller's promise, `p` reads four values.
        unsafe { std::arch::x86_64::_mm256_loadu_pd(p) }
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn store(p: *mut f64, v: Self::V) {
        // SAFETY: by the caller's promise, `p` writes four values.
        unsafe { std::arch::x86_64::_mm256_storeu_pd(p, v) }
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn splat(x: f64) -> Self::V {
        std::arch::x86_64::_mm256_set1_pd(x)
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn mul(a: Self::V, b: Self::V) -> Self::V {
        std::arch::x86_64::_mm256_mul_pd(a, b)
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn add(a: Self::V, b: Self::V) -> Self::V {
        std::arch::x86_64::_mm256_add_pd(a, b)
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn sub(a: Self::V, b: Self::V) -> Self::V {
        std::arch::x86_64::_mm256_sub_pd(a, b)
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn larger_abs(m: Self::V, x: Self::V) -> Self::V {
        use std::arch::x86_64::{_mm256_andnot_pd, _mm256_max_pd, _mm256_set1_pd};
        // `max_pd(a, b)` is `a > b ? a : b`, `b` when either is NaN.
        _mm256_max_pd(_mm256_andnot_pd(_mm256_set1_pd(-0.0), x), m)
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn lanes(v: Self::V) -> [f64; 4] {
        let mut out = [0.0; 4];
        // SAFETY: `out` holds four values.
        unsafe { std::arch::x86_64::_mm256_storeu_pd(out.as_mut_ptr(), v) };
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The operations of both implementations on values with NaN, zeros of both signs and
    /// rounding-sensitive products, compared bit for bit.
    fn operations<L: Lanes>(a: [f64; 4], b: [f64; 4]) -> Vec<u64> {
        // SAFETY: the arrays hold four values; `Avx2` is called only where the processor
        // has AVX2.
        unsafe {
            let (x, y) = (L::load(a.as_ptr()), L::load(b.as_ptr()));
            let mut stored = [0.0; 4];
            L::store(
                stored.as_mut_ptr(),
                L::sub(L::add(L::mul(x, y), L::splat(0.1)), y),
            );
            [L::lanes(L::larger_abs(x, y)), stored]
                .iter()
                .flatten()
                .map(|v| v.to_bits())
                .collect()
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_lanes_are_the_portable_ones_bit_for_bit() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let a = [1.0 / 3.0, -0.0, f64::NAN, -7.25];
        let b = [3.0000001, f64::NAN, 0.0, -7.5];
        for (a, b) in [(a, b), (b, a)] {
            assert_eq!(operations::<Portable>(a, b), operations::<Avx2>(a, b));
        }
    }

    #[test]
    fn larger_abs_keeps_the_running_value_against_nan_and_smaller_magnitudes() {
        let m = [1.0, 1.0, 1.0, 0.0];
        let x = [f64::NAN, -0.5, -2.0, -0.0];
        // SAFETY: plain arrays.
        let got = unsafe { Portable::lanes(Portable::larger_abs(m, x)) };
        assert_eq!(
            got.map(f64::to_bits),
            [1.0, 1.0, 2.0, 0.0].map(f64::to_bits)
        );
    }
}
