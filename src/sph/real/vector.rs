//! The vectors the lane kernels are written in: four f64 lanes ([`F64x4`]) or eight f32 lanes
//! ([`F32x8`]) in one AVX2 register, one particle per lane. Every operation is one instruction
//! and rounds as the scalar operation it stands for (no fused multiply-add), so a kernel written
//! once over [`Lane`] gives each precision's scalar sums bit for bit.
//!
//! The operators and methods are `#[inline(always)]` without `#[target_feature]`: they run
//! inlined into the kernels of `sph::passes::lanes`, which are compiled with AVX2 enabled, and are
//! called nowhere else.
//!
//! Safety, for every `unsafe` method of [`Lane`]: the CPU has AVX2, and the indices and pointers
//! given are in bounds (the kernels check them once per group, `Geo::check`).
#![allow(clippy::missing_safety_doc)]

use std::arch::x86_64::*;
use std::ops::{Add, Div, Mul, Neg, Sub};

use super::Real;

/// A vector of [`Lane::N`] lanes of [`Lane::E`], with lanes of i32 ([`Lane::K`]) beside it for
/// kinds, counts and masks. A float mask has every bit of a lane set (true) or none (false).
pub trait Lane:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// The scalar of a lane.
    type E: Real;
    /// The number of lanes.
    const N: usize;
    /// N values, one per lane.
    type A<X: Copy + Default>: Copy + Default + AsRef<[X]> + AsMut<[X]>;
    /// N lanes of i32.
    type K: Copy;

    /// N values from `f(lane)`.
    fn arr<X: Copy + Default>(f: impl FnMut(usize) -> X) -> Self::A<X>;

    /// Every lane `x`.
    unsafe fn splat(x: Self::E) -> Self;
    /// Lane l from `a[l]` (`a.len()` ≥ N).
    unsafe fn set(a: &[Self::E]) -> Self;
    /// Lane l from `a[j[l]]`, by scalar loads (on this kind of machine they cost less than the
    /// gather instruction); every `j[l]` < `a.len()`, checked by the caller.
    unsafe fn load(a: &[Self::E], j: &Self::A<usize>) -> Self;
    /// N consecutive values at `p`.
    unsafe fn load_at(p: *const Self::E) -> Self;
    /// Stores the lanes at `p`.
    unsafe fn store_at(self, p: *mut Self::E);
    /// The lanes as values.
    unsafe fn get(self) -> Self::A<Self::E>;
    unsafe fn max(self, o: Self) -> Self;
    unsafe fn min(self, o: Self) -> Self;
    unsafe fn sqrt(self) -> Self;
    /// `self` where `m` is true, else +0.
    unsafe fn and(self, m: Self) -> Self;
    /// `b` where `m` is true, else `self`.
    unsafe fn blend(self, b: Self, m: Self) -> Self;
    /// The masks `self < o` and `self > o` (ordered: false with a NaN).
    unsafe fn lt(self, o: Self) -> Self;
    unsafe fn gt(self, o: Self) -> Self;
    /// Whether any lane of the mask is true.
    unsafe fn any(self) -> bool;
    /// Bit l set where lane l of the mask is true.
    unsafe fn bits(self) -> u32;

    /// i32 lanes from `a[j[l]]`, and every lane `x`.
    unsafe fn k_load(a: &[i32], j: &Self::A<usize>) -> Self::K;
    unsafe fn k_splat(x: i32) -> Self::K;
    /// Lane l from `a[l]` as i32 (each < 2³¹).
    unsafe fn k_set(a: &Self::A<u32>) -> Self::K;
    /// The masks `a == b` and `a > b`, and their and, or and and-not (`!a & b`).
    unsafe fn k_eq(a: Self::K, b: Self::K) -> Self::K;
    unsafe fn k_gt(a: Self::K, b: Self::K) -> Self::K;
    unsafe fn k_and(a: Self::K, b: Self::K) -> Self::K;
    unsafe fn k_or(a: Self::K, b: Self::K) -> Self::K;
    unsafe fn k_andnot(a: Self::K, b: Self::K) -> Self::K;
    /// An i32 mask as a float mask.
    unsafe fn widen(m: Self::K) -> Self;
}

/// Four f64 lanes.
#[derive(Clone, Copy)]
pub struct F64x4(__m256d);

/// Eight f32 lanes.
#[derive(Clone, Copy)]
pub struct F32x8(__m256);

macro_rules! operators {
    ($t:ident, $add:ident, $sub:ident, $mul:ident, $div:ident, $xor:ident, $set1:ident) => {
        impl Add for $t {
            type Output = $t;
            #[inline(always)]
            fn add(self, o: $t) -> $t {
                // SAFETY: runs inlined into the AVX2 kernels only (module doc)
                $t(unsafe { $add(self.0, o.0) })
            }
        }
        impl Sub for $t {
            type Output = $t;
            #[inline(always)]
            fn sub(self, o: $t) -> $t {
                // SAFETY: as above
                $t(unsafe { $sub(self.0, o.0) })
            }
        }
        impl Mul for $t {
            type Output = $t;
            #[inline(always)]
            fn mul(self, o: $t) -> $t {
                // SAFETY: as above
                $t(unsafe { $mul(self.0, o.0) })
            }
        }
        impl Div for $t {
            type Output = $t;
            #[inline(always)]
            fn div(self, o: $t) -> $t {
                // SAFETY: as above
                $t(unsafe { $div(self.0, o.0) })
            }
        }
        /// −a as the scalar negation: the sign bit flipped.
        impl Neg for $t {
            type Output = $t;
            #[inline(always)]
            fn neg(self) -> $t {
                // SAFETY: as above
                $t(unsafe { $xor(self.0, $set1(-0.0)) })
            }
        }
    };
}

operators!(
    F64x4,
    _mm256_add_pd,
    _mm256_sub_pd,
    _mm256_mul_pd,
    _mm256_div_pd,
    _mm256_xor_pd,
    _mm256_set1_pd
);
operators!(
    F32x8,
    _mm256_add_ps,
    _mm256_sub_ps,
    _mm256_mul_ps,
    _mm256_div_ps,
    _mm256_xor_ps,
    _mm256_set1_ps
);

/// The float methods of [`Lane`] that both vectors have in the same shape, from their
/// intrinsics.
macro_rules! float_methods {
    ($t:ident, $e:ty, $set1:ident, $loadu:ident, $storeu:ident, $max:ident, $min:ident, $sqrt:ident, $and:ident, $blendv:ident, $cmp:ident, $movemask:ident) => {
        #[inline(always)]
        unsafe fn splat(x: $e) -> Self {
            $t($set1(x))
        }
        #[inline(always)]
        unsafe fn set(a: &[$e]) -> Self {
            $t($loadu(a[..Self::N].as_ptr()))
        }
        #[inline(always)]
        unsafe fn load_at(p: *const $e) -> Self {
            $t($loadu(p))
        }
        #[inline(always)]
        unsafe fn store_at(self, p: *mut $e) {
            $storeu(p, self.0)
        }
        #[inline(always)]
        unsafe fn get(self) -> Self::A<$e> {
            let mut a = Self::A::<$e>::default();
            $storeu(a.as_mut_ptr(), self.0);
            a
        }
        #[inline(always)]
        unsafe fn max(self, o: Self) -> Self {
            $t($max(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn min(self, o: Self) -> Self {
            $t($min(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn sqrt(self) -> Self {
            $t($sqrt(self.0))
        }
        #[inline(always)]
        unsafe fn and(self, m: Self) -> Self {
            $t($and(m.0, self.0))
        }
        #[inline(always)]
        unsafe fn blend(self, b: Self, m: Self) -> Self {
            $t($blendv(self.0, b.0, m.0))
        }
        #[inline(always)]
        unsafe fn lt(self, o: Self) -> Self {
            $t($cmp::<_CMP_LT_OQ>(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn gt(self, o: Self) -> Self {
            $t($cmp::<_CMP_GT_OQ>(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn any(self) -> bool {
            $movemask(self.0) != 0
        }
        #[inline(always)]
        unsafe fn bits(self) -> u32 {
            $movemask(self.0) as u32
        }
    };
}

impl Lane for F64x4 {
    type E = f64;
    const N: usize = 4;
    type A<X: Copy + Default> = [X; 4];
    type K = __m128i;

    float_methods!(
        F64x4,
        f64,
        _mm256_set1_pd,
        _mm256_loadu_pd,
        _mm256_storeu_pd,
        _mm256_max_pd,
        _mm256_min_pd,
        _mm256_sqrt_pd,
        _mm256_and_pd,
        _mm256_blendv_pd,
        _mm256_cmp_pd,
        _mm256_movemask_pd
    );

    #[inline(always)]
    fn arr<X: Copy + Default>(f: impl FnMut(usize) -> X) -> [X; 4] {
        std::array::from_fn(f)
    }
    #[inline(always)]
    unsafe fn load(a: &[f64], j: &[usize; 4]) -> Self {
        F64x4(_mm256_set_pd(
            *a.get_unchecked(j[3]),
            *a.get_unchecked(j[2]),
            *a.get_unchecked(j[1]),
            *a.get_unchecked(j[0]),
        ))
    }
    #[inline(always)]
    unsafe fn k_load(a: &[i32], j: &[usize; 4]) -> __m128i {
        _mm_set_epi32(
            *a.get_unchecked(j[3]),
            *a.get_unchecked(j[2]),
            *a.get_unchecked(j[1]),
            *a.get_unchecked(j[0]),
        )
    }
    #[inline(always)]
    unsafe fn k_splat(x: i32) -> __m128i {
        _mm_set1_epi32(x)
    }
    #[inline(always)]
    unsafe fn k_set(a: &[u32; 4]) -> __m128i {
        _mm_loadu_si128(a.as_ptr() as *const __m128i)
    }
    #[inline(always)]
    unsafe fn k_eq(a: __m128i, b: __m128i) -> __m128i {
        _mm_cmpeq_epi32(a, b)
    }
    #[inline(always)]
    unsafe fn k_gt(a: __m128i, b: __m128i) -> __m128i {
        _mm_cmpgt_epi32(a, b)
    }
    #[inline(always)]
    unsafe fn k_and(a: __m128i, b: __m128i) -> __m128i {
        _mm_and_si128(a, b)
    }
    #[inline(always)]
    unsafe fn k_or(a: __m128i, b: __m128i) -> __m128i {
        _mm_or_si128(a, b)
    }
    #[inline(always)]
    unsafe fn k_andnot(a: __m128i, b: __m128i) -> __m128i {
        _mm_andnot_si128(a, b)
    }
    #[inline(always)]
    unsafe fn widen(m: __m128i) -> Self {
        F64x4(_mm256_castsi256_pd(_mm256_cvtepi32_epi64(m)))
    }
}

impl Lane for F32x8 {
    type E = f32;
    const N: usize = 8;
    type A<X: Copy + Default> = [X; 8];
    type K = __m256i;

    float_methods!(
        F32x8,
        f32,
        _mm256_set1_ps,
        _mm256_loadu_ps,
        _mm256_storeu_ps,
        _mm256_max_ps,
        _mm256_min_ps,
        _mm256_sqrt_ps,
        _mm256_and_ps,
        _mm256_blendv_ps,
        _mm256_cmp_ps,
        _mm256_movemask_ps
    );

    #[inline(always)]
    fn arr<X: Copy + Default>(f: impl FnMut(usize) -> X) -> [X; 8] {
        std::array::from_fn(f)
    }
    #[inline(always)]
    unsafe fn load(a: &[f32], j: &[usize; 8]) -> Self {
        F32x8(_mm256_set_ps(
            *a.get_unchecked(j[7]),
            *a.get_unchecked(j[6]),
            *a.get_unchecked(j[5]),
            *a.get_unchecked(j[4]),
            *a.get_unchecked(j[3]),
            *a.get_unchecked(j[2]),
            *a.get_unchecked(j[1]),
            *a.get_unchecked(j[0]),
        ))
    }
    #[inline(always)]
    unsafe fn k_load(a: &[i32], j: &[usize; 8]) -> __m256i {
        _mm256_set_epi32(
            *a.get_unchecked(j[7]),
            *a.get_unchecked(j[6]),
            *a.get_unchecked(j[5]),
            *a.get_unchecked(j[4]),
            *a.get_unchecked(j[3]),
            *a.get_unchecked(j[2]),
            *a.get_unchecked(j[1]),
            *a.get_unchecked(j[0]),
        )
    }
    #[inline(always)]
    unsafe fn k_splat(x: i32) -> __m256i {
        _mm256_set1_epi32(x)
    }
    #[inline(always)]
    unsafe fn k_set(a: &[u32; 8]) -> __m256i {
        _mm256_loadu_si256(a.as_ptr() as *const __m256i)
    }
    #[inline(always)]
    unsafe fn k_eq(a: __m256i, b: __m256i) -> __m256i {
        _mm256_cmpeq_epi32(a, b)
    }
    #[inline(always)]
    unsafe fn k_gt(a: __m256i, b: __m256i) -> __m256i {
        _mm256_cmpgt_epi32(a, b)
    }
    #[inline(always)]
    unsafe fn k_and(a: __m256i, b: __m256i) -> __m256i {
        _mm256_and_si256(a, b)
    }
    #[inline(always)]
    unsafe fn k_or(a: __m256i, b: __m256i) -> __m256i {
        _mm256_or_si256(a, b)
    }
    #[inline(always)]
    unsafe fn k_andnot(a: __m256i, b: __m256i) -> __m256i {
        _mm256_andnot_si256(a, b)
    }
    #[inline(always)]
    unsafe fn widen(m: __m256i) -> Self {
        F32x8(_mm256_castsi256_ps(m))
    }
}
