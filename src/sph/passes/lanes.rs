//! The passes' pair sums for four particles at a time in AVX2 lanes (f64, x86-64 with AVX2; see
//! [`available`]). Each lane is one particle i and walks i's own candidate list in ascending
//! order, with the scalar pass's operations in the scalar pass's order (no fused multiply-add, no
//! reassociation), so every lane's sums equal the scalar pass's bit for bit: the state hash, a
//! resumed run and a run over MPI ranks do not depend on whether the lanes ran (`run.simd`).
//! A lane whose list is shorter than the others' adds +0 after its end, which leaves its sums as
//! they are (a sum that starts at +0 and adds finite values is never −0).
//!
//! Why lanes of particles and not of pairs: four pairs of one particle in lanes would sum its
//! terms in another order, and which pairs share a lane would depend on when the lists were
//! built.

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

use super::View;
use crate::sph::real::Real;

/// Whether the lanes run here: f64 on a CPU with AVX2.
pub fn available<T: Real>() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        T::as_f64s(&[]).is_some() && std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// The lanes' encodings: 0 not chosen yet, 1 AVX2, 2 AVX-512VL.
static ENCODING: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(0);

/// Whether the lanes run in their AVX-512VL encoding: the same four-lane kernels, the same
/// operations in the same order (so the same sums bit for bit), compiled with AVX-512F and VL
/// enabled, which gives the compiler 32 vector registers instead of 16 (the force kernel
/// spills less). Chosen once from the CPU, unless [`set_evex`] chose.
pub fn evex() -> bool {
    match ENCODING.load(std::sync::atomic::Ordering::Relaxed) {
        0 => {
            set_evex(true);
            evex()
        }
        e => e == 2,
    }
}

/// Chooses the AVX-512VL encoding (`true`, where the CPU has AVX-512F and VL) or the AVX2 one for
/// every later lane call in this process (the lanes tests run both; the results are the same).
pub fn set_evex(on: bool) {
    #[cfg(target_arch = "x86_64")]
    let on = on
        && std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512vl");
    #[cfg(not(target_arch = "x86_64"))]
    let on = {
        let _ = on;
        false
    };
    ENCODING.store(if on { 2 } else { 1 }, std::sync::atomic::Ordering::Relaxed);
}

/// Defines the public kernel `$name`, which runs `$body` (an `#[inline(always)]` body) compiled
/// for AVX2, or for AVX2 with AVX-512F and VL where [`evex`] says so: one body, two encodings.
macro_rules! encodings {
    ($(#[$m:meta])* pub unsafe fn $name:ident [$($gen:tt)*] ($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty => $body:ident) => {
        $(#[$m])*
        #[cfg(target_arch = "x86_64")]
        pub unsafe fn $name<$($gen)*>($($arg: $ty),*) -> $ret {
            #[target_feature(enable = "avx2")]
            unsafe fn avx2<$($gen)*>($($arg: $ty),*) -> $ret {
                $body($($arg),*)
            }
            #[target_feature(enable = "avx2,avx512f,avx512vl")]
            unsafe fn avx512vl<$($gen)*>($($arg: $ty),*) -> $ret {
                $body($($arg),*)
            }
            if evex() {
                avx512vl($($arg),*)
            } else {
                avx2($($arg),*)
            }
        }
    };
}

/// The slice as f64s (the lanes run only in f64: [`available`]).
pub fn f64s<T: Real>(s: &[T]) -> &[f64] {
    T::as_f64s(s).expect("the lanes run in f64")
}

/// The lanes' view of the lists and positions.
pub fn geo<'a, T: Real>(v: &View<'a, T>) -> Geo<'a> {
    let (cand, count, stride) = v.nb.raw();
    let (lx, ly, px, py) = v.nb.images();
    Geo {
        cand,
        count,
        stride,
        x: f64s(&v.p.x),
        y: f64s(&v.p.y),
        images: (lx.f64(), ly.f64(), px, py),
    }
}

/// The neighbour lists and positions the lanes walk.
pub struct Geo<'a> {
    pub cand: &'a [u32],
    pub count: &'a [u32],
    pub stride: usize,
    pub x: &'a [f64],
    pub y: &'a [f64],
    /// (lx, ly, periodic in x, periodic in y) of the minimum image.
    pub images: (f64, f64, bool, bool),
}

impl Geo<'_> {
    fn check(&self, arrays: &[usize], il: &[usize; 4]) {
        let n = self.x.len();
        assert!(n < (i32::MAX as usize) / 8);
        assert!(self.y.len() == n && self.count.len() >= n && self.cand.len() >= n * self.stride);
        assert!(
            arrays.iter().all(|&a| a >= n),
            "a lane array is shorter than the state"
        );
        assert!(il.iter().all(|&i| i < n));
        assert!(il.iter().all(|&i| self.count[i] as usize <= self.stride));
    }
}

/// Pass 1's kernel values W of every candidate slot, for pass 2 to read instead of recomputing
/// them (the same values: pass 2 sums W(r) of the same r): group i0/4 of four consecutive
/// particles holds `4·stride` values, slot k of lane l at `4k + l`. Kept only where the whole
/// array stays in the cores' caches ([`W_CACHE_BYTES`]): past that, writing and reading it
/// back costs more than the geometry it saves.
pub type WCache = [f64];

/// Cache budget of the [`WCache`]: it pays while it stays in the cores' caches with the state.
/// The cavity at 50 across (3 136 particles, stride 51) needs 1.3 MB.
pub const W_CACHE_BYTES: usize = 2 << 20;

/// Whether `n` particles with candidate lists of `stride` slots keep a [`WCache`].
pub fn fits_w_cache(n: usize, stride: usize) -> bool {
    n.next_multiple_of(4) * stride * 8 <= W_CACHE_BYTES
}

/// Four values at indices `j` (each < the array's length, checked by the caller), by scalar
/// loads: on this kind of machine they cost less than the gather instruction.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn load4(a: &[f64], j: [usize; 4]) -> __m256d {
    _mm256_set_pd(
        *a.get_unchecked(j[3]),
        *a.get_unchecked(j[2]),
        *a.get_unchecked(j[1]),
        *a.get_unchecked(j[0]),
    )
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn kinds4(kind: &[i32], j: [usize; 4]) -> __m128i {
    _mm_set_epi32(
        *kind.get_unchecked(j[3]),
        *kind.get_unchecked(j[2]),
        *kind.get_unchecked(j[1]),
        *kind.get_unchecked(j[0]),
    )
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn set4(a: [f64; 4]) -> __m256d {
    _mm256_loadu_pd(a.as_ptr())
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn get4(v: __m256d) -> [f64; 4] {
    let mut a = [0.0; 4];
    _mm256_storeu_pd(a.as_mut_ptr(), v);
    a
}

/// −a, as the scalar negation (the sign bit flipped).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn neg(a: __m256d) -> __m256d {
    _mm256_xor_pd(a, _mm256_set1_pd(-0.0))
}

/// An i32 lane mask widened to the f64 lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn widen(m: __m128i) -> __m256d {
    _mm256_castsi256_pd(_mm256_cvtepi32_epi64(m))
}

/// The minimum image of four separations, as `grid::min_image` gives each.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn min_image4(d: __m256d, l: f64, periodic: bool) -> __m256d {
    if !periodic {
        return d;
    }
    let above = _mm256_cmp_pd::<_CMP_GT_OQ>(d, _mm256_set1_pd(0.5 * l));
    let below = _mm256_cmp_pd::<_CMP_LT_OQ>(d, _mm256_set1_pd(-(0.5 * l)));
    let lv = _mm256_set1_pd(l);
    let r = _mm256_blendv_pd(d, _mm256_add_pd(d, lv), below);
    _mm256_blendv_pd(r, _mm256_sub_pd(d, lv), above)
}

/// One step k of four lanes' walks: the lanes' k-th candidates (a lane past its list's end takes
/// its own particle, masked out by `valid`), and their separations.
#[cfg(target_arch = "x86_64")]
struct Step {
    j: [usize; 4],
    valid: __m128i,
    dx: __m256d,
    dy: __m256d,
    r: __m256d,
}

/// Step k's candidates and valid lanes (a [`Step`] without the geometry).
#[cfg(target_arch = "x86_64")]
struct Slots {
    j: [usize; 4],
    valid: __m128i,
}

/// The four lanes' candidate walks.
#[cfg(target_arch = "x86_64")]
struct Walk<'a> {
    g: &'a Geo<'a>,
    il: [usize; 4],
    counts: [u32; 4],
    cnt: __m128i,
    xi: __m256d,
    yi: __m256d,
}

#[cfg(target_arch = "x86_64")]
impl<'a> Walk<'a> {
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn new(g: &'a Geo<'a>, il: [usize; 4]) -> Self {
        let counts = il.map(|i| g.count[i]);
        Walk {
            g,
            il,
            counts,
            cnt: _mm_loadu_si128(counts.as_ptr() as *const __m128i),
            xi: set4(il.map(|i| g.x[i])),
            yi: set4(il.map(|i| g.y[i])),
        }
    }

    fn len(&self) -> usize {
        self.counts.iter().copied().max().unwrap_or(0) as usize
    }

    /// Step k's candidates and which lanes are still in their lists, without the separations
    /// (for a pass that reads its kernel values from pass 1's [`WCache`]).
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn slots(&self, k: usize) -> Slots {
        let g = self.g;
        let n = g.x.len();
        // Every lane reads slot k of its row, in range since k < the longest count ≤ stride
        // and cand.len() ≥ n·stride (Geo::check); a lane past its count reads a stale slot,
        // whose terms `valid` masks to +0. The lists hold particle indices (< n) by
        // construction; the clamp keeps every load below in bounds without a branch (a test per
        // lane and step cost the lanes a third of their gain).
        let j: [usize; 4] = std::array::from_fn(|l| {
            (*g.cand.get_unchecked(self.il[l] * g.stride + k) as usize).min(n - 1)
        });
        debug_assert!(
            j.iter().all(|&j| j < n),
            "a candidate index beyond the state"
        );
        Slots {
            j,
            valid: _mm_cmpgt_epi32(self.cnt, _mm_set1_epi32(k as i32)),
        }
    }

    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn step(&self, k: usize) -> Step {
        let g = self.g;
        let Slots { j, valid } = self.slots(k);
        let (lx, ly, px, py) = g.images;
        let dx = min_image4(_mm256_sub_pd(self.xi, load4(g.x, j)), lx, px);
        let dy = min_image4(_mm256_sub_pd(self.yi, load4(g.y, j)), ly, py);
        let r2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
        Step {
            j,
            valid,
            dx,
            dy,
            r: _mm256_sqrt_pd(r2),
        }
    }
}

/// W(r) of the cubic spline, as `CubicSpline::w`: σ/4 [(2 − q)₊³ − 4(1 − q)₊³].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn w4(r: __m256d, inv_h: f64, sigma: f64) -> __m256d {
    let zero = _mm256_setzero_pd();
    let q = _mm256_mul_pd(r, _mm256_set1_pd(inv_h));
    let a = _mm256_max_pd(_mm256_sub_pd(_mm256_set1_pd(2.0), q), zero);
    let b = _mm256_max_pd(_mm256_sub_pd(_mm256_set1_pd(1.0), q), zero);
    let a3 = _mm256_mul_pd(_mm256_mul_pd(a, a), a);
    let b3 = _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(4.0), b), b), b);
    _mm256_mul_pd(_mm256_set1_pd(sigma * 0.25), _mm256_sub_pd(a3, b3))
}

/// Pass 1's Σ W of particles i0..i0 + 4, calling `collide(lane, j, dx, dy, r)` in each lane's
/// order for its pairs with r·r < `dc2` (the pair collisions, summed by the caller); with
/// `cache`, the group's [`WCache`] rows, each step's four W are written there too. AVX2 only:
/// in the AVX-512VL encoding it ran at half the speed (the callback in its loop makes the
/// compiler spill around it; BENCHMARKS.md).
///
/// # Safety
/// The CPU must have AVX2 ([`available`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
pub unsafe fn density4(
    g: &Geo,
    inv_h: f64,
    sigma: f64,
    dc2: f64,
    i0: usize,
    cache: Option<&mut [f64]>,
    collide: impl FnMut(usize, usize, f64, f64, f64),
) -> [f64; 4] {
    // without collisions (dc2 ≤ 0: no pair is closer), a loop with no call in it
    if dc2 > 0.0 {
        density4_sums::<true>(g, inv_h, sigma, dc2, i0, cache, collide)
    } else {
        density4_sums::<false>(g, inv_h, sigma, dc2, i0, cache, collide)
    }
}

/// [`density4`]'s loop, with the collision test only when `COLLIDE`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn density4_sums<const COLLIDE: bool>(
    g: &Geo,
    inv_h: f64,
    sigma: f64,
    dc2: f64,
    i0: usize,
    mut cache: Option<&mut [f64]>,
    mut collide: impl FnMut(usize, usize, f64, f64, f64),
) -> [f64; 4] {
    let il = std::array::from_fn(|l| i0 + l);
    g.check(&[], &il);
    let walk = Walk::new(g, il);
    if let Some(c) = &cache {
        assert!(c.len() >= 4 * walk.len());
    }
    let dcv = _mm256_set1_pd(dc2);
    let mut acc = _mm256_setzero_pd();
    for k in 0..walk.len() {
        let s = walk.step(k);
        let vm = widen(s.valid);
        let w = w4(s.r, inv_h, sigma);
        if let Some(c) = cache.as_deref_mut() {
            // in bounds: asserted above
            _mm256_storeu_pd(c.as_mut_ptr().add(4 * k), w);
        }
        acc = _mm256_add_pd(acc, _mm256_and_pd(vm, w));
        if !COLLIDE {
            continue;
        }
        let rr = _mm256_mul_pd(s.r, s.r);
        let hit = _mm256_movemask_pd(_mm256_and_pd(vm, _mm256_cmp_pd::<_CMP_LT_OQ>(rr, dcv)));
        if hit != 0 {
            let (dx, dy, r) = (get4(s.dx), get4(s.dy), get4(s.r));
            for l in 0..4 {
                if hit & (1 << l) != 0 {
                    collide(l, s.j[l], dx[l], dy[l], r[l]);
                }
            }
        }
    }
    get4(acc)
}

/// Pass 2's sums of particles i0..i0 + 4 (see `passes::pressure`).
pub struct InterpolantSums {
    /// Σ pⱼVⱼW and Σ VⱼW over fluid neighbours, from the self terms on.
    pub num: [f64; 4],
    pub den: [f64; 4],
    /// Σ wc (vᵢ − vⱼ) and Σ wc, wc = W on normal (and, with `walls`, wall) neighbours.
    pub sx: [f64; 4],
    pub sy: [f64; 4],
    pub sw: [f64; 4],
}

/// What pass 2 reads besides the geometry.
pub struct InterpolantInput<'a> {
    pub kind: &'a [i32],
    pub p_tait: &'a [f64],
    pub vol: &'a [f64],
    pub vx: &'a [f64],
    pub vy: &'a [f64],
    pub inv_h: f64,
    pub sigma: f64,
    pub interpolate: bool,
    /// Some(walls) when the friction sums are wanted (for every lane; the caller keeps those
    /// of its superfluid particles).
    pub friction: Option<bool>,
}

encodings! {
    /// Pass 2's sums of particles i0..i0 + 4, `num0`/`den0` their self terms.
    ///
    /// # Safety
    /// The CPU must have AVX2 ([`available`]).
    pub unsafe fn interpolant4[](g: &Geo, d: &InterpolantInput, i0: usize, num0: [f64; 4], den0: [f64; 4], cache: Option<&WCache>) -> InterpolantSums => interpolant4_body
}

#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn interpolant4_body(
    g: &Geo,
    d: &InterpolantInput,
    i0: usize,
    num0: [f64; 4],
    den0: [f64; 4],
    cache: Option<&WCache>,
) -> InterpolantSums {
    let il = std::array::from_fn(|l| i0 + l);
    g.check(
        &[
            d.kind.len(),
            d.p_tait.len(),
            d.vol.len(),
            d.vx.len(),
            d.vy.len(),
        ],
        &il,
    );
    let walk = Walk::new(g, il);
    let zero = _mm256_setzero_pd();
    let vxi = set4(il.map(|i| d.vx[i]));
    let vyi = set4(il.map(|i| d.vy[i]));
    let (normal, wall) = (_mm_set1_epi32(0), _mm_set1_epi32(2));
    let mut num = set4(num0);
    let mut den = set4(den0);
    let (mut sx, mut sy, mut sw) = (zero, zero, zero);
    if let Some(c) = cache {
        assert!(c.len() >= 4 * walk.len());
    }
    for k in 0..walk.len() {
        let (s, w) = match cache {
            // in bounds: asserted above
            Some(c) => (walk.slots(k), _mm256_loadu_pd(c.as_ptr().add(4 * k))),
            None => {
                let s = walk.step(k);
                let w = w4(s.r, d.inv_h, d.sigma);
                (
                    Slots {
                        j: s.j,
                        valid: s.valid,
                    },
                    w,
                )
            }
        };
        let kj = kinds4(d.kind, s.j);
        if d.interpolate {
            let m = widen(_mm_andnot_si128(_mm_cmpeq_epi32(kj, wall), s.valid));
            let vj = load4(d.vol, s.j);
            let pj = load4(d.p_tait, s.j);
            let a = _mm256_mul_pd(_mm256_mul_pd(pj, vj), w);
            num = _mm256_add_pd(num, _mm256_and_pd(m, a));
            den = _mm256_add_pd(den, _mm256_and_pd(m, _mm256_mul_pd(vj, w)));
        }
        if let Some(walls) = d.friction {
            let mut take = _mm_cmpeq_epi32(kj, normal);
            if walls {
                take = _mm_or_si128(take, _mm_cmpeq_epi32(kj, wall));
            }
            let wc = _mm256_and_pd(widen(take), w);
            let vm = widen(s.valid);
            let ex = _mm256_mul_pd(wc, _mm256_sub_pd(vxi, load4(d.vx, s.j)));
            let ey = _mm256_mul_pd(wc, _mm256_sub_pd(vyi, load4(d.vy, s.j)));
            sx = _mm256_add_pd(sx, _mm256_and_pd(vm, ex));
            sy = _mm256_add_pd(sy, _mm256_and_pd(vm, ey));
            sw = _mm256_add_pd(sw, _mm256_and_pd(vm, wc));
        }
    }
    InterpolantSums {
        num: get4(num),
        den: get4(den),
        sx: get4(sx),
        sy: get4(sy),
        sw: get4(sw),
    }
}

// The terms of pass 5 as bits, for the kernels specialised to a scene's set of terms: a term
// whose bit is clear is left out of the loop at compile time (the caller's set has no such
// term); `ANY` keeps every term and tests each at run time.
const RIEMANN: u8 = 1;
const INTERFACE: u8 = 2;
const SPECIES: u8 = 4;
const ALL_PAIRS: u8 = 8;
const TRANSPORT: u8 = 16;
const SPIN: u8 = 32;
const SHARE: u8 = 64;
const ANY: u8 = 127;

/// What pass 5's pressure sums read besides the geometry (the f64 state, kinds as i32).
pub struct PressureInput<'a> {
    pub kind: &'a [i32],
    pub vol: &'a [f64],
    pub rho: &'a [f64],
    pub p: &'a [f64],
    pub vx: &'a [f64],
    pub vy: &'a [f64],
    /// The velocity each particle shows its neighbours: a wall's ghost velocity, a fluid
    /// particle's own (`Forces::shown`).
    pub ux: &'a [f64],
    pub uy: &'a [f64],
    pub inv_h: f64,
    /// ((σ·0.25)·(1/h))·(1/h), ∇W's constant in the scalar order.
    pub grad: f64,
    pub riemann: bool,
    pub dp: f64,
    pub tiny: f64,
    pub speed: [f64; 3],
    /// k·p0 of unlike fluid pairs; 0 = none.
    pub interface: f64,
}

impl PressureInput<'_> {
    /// The pressure terms present, as bits.
    fn mask(&self) -> u8 {
        (if self.riemann { RIEMANN } else { 0 })
            | (if self.interface > 0.0 { INTERFACE } else { 0 })
    }
}

/// Four lane particles' own values, for pass 5.
#[cfg(target_arch = "x86_64")]
struct LaneParticles {
    rho: __m256d,
    p: __m256d,
    vx: __m256d,
    vy: __m256d,
    /// Vᵢ²
    vol2: __m256d,
    /// The kind's sound speed, and the kind.
    speed: __m256d,
    kind: __m128i,
}

#[cfg(target_arch = "x86_64")]
impl LaneParticles {
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn new(g: &Geo, d: &PressureInput, ki: i32, il: [usize; 4]) -> Self {
        g.check(
            &[
                d.kind.len(),
                d.vol.len(),
                d.rho.len(),
                d.p.len(),
                d.vx.len(),
                d.vy.len(),
                d.ux.len(),
                d.uy.len(),
            ],
            &il,
        );
        assert!((0..3).contains(&ki));
        let vol = set4(il.map(|i| d.vol[i]));
        LaneParticles {
            rho: set4(il.map(|i| d.rho[i])),
            p: set4(il.map(|i| d.p[i])),
            vx: set4(il.map(|i| d.vx[i])),
            vy: set4(il.map(|i| d.vy[i])),
            vol2: _mm256_mul_pd(vol, vol),
            speed: _mm256_set1_pd(d.speed[ki as usize]),
            kind: _mm_set1_epi32(ki),
        }
    }
}

/// One step's pressure pair of pass 5, as the scalar pass: ∇W's factor f, the neighbours' kinds,
/// volumes and densities, and −(Vᵢ² + Vⱼ²) p̃ f (p̃ Hu–Adams, the Riemann pressure for pairs closer
/// than dp, plus the interface pressure between unlike fluid particles).
#[cfg(target_arch = "x86_64")]
struct PressurePair {
    f: __m256d,
    kj: __m128i,
    vol_j: __m256d,
    rho_j: __m256d,
    sv: __m256d,
    /// The neighbours' shown velocities, where the kernel's terms load them anyway.
    u: Option<(__m256d, __m256d)>,
}

// Not `#[target_feature]`, so that it can be `#[inline(always)]`: it runs inlined into the AVX2
// kernels below (as a call it cost the force lanes a quarter of their time).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn pressure_pair4<const M: u8>(
    d: &PressureInput,
    i: &LaneParticles,
    s: &Step,
    all_pairs: bool,
) -> PressurePair {
    let zero = _mm256_setzero_pd();
    let r = s.r;
    // ∇W's factor, as CubicSpline::grad_factor
    let q = _mm256_mul_pd(r, _mm256_set1_pd(d.inv_h));
    let a = _mm256_max_pd(_mm256_sub_pd(_mm256_set1_pd(2.0), q), zero);
    let b = _mm256_max_pd(_mm256_sub_pd(_mm256_set1_pd(1.0), q), zero);
    let num = _mm256_sub_pd(
        _mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(12.0), b), b),
        _mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(3.0), a), a),
    );
    let f = _mm256_div_pd(
        _mm256_mul_pd(_mm256_set1_pd(d.grad), num),
        _mm256_max_pd(q, _mm256_set1_pd(1e-12)),
    );
    let kj = kinds4(d.kind, s.j);
    // the single fluid's viscosity (`all_pairs`) reads the shown velocities too: loaded once
    let u = (M & ALL_PAIRS != 0 && all_pairs).then(|| (load4(d.ux, s.j), load4(d.uy, s.j)));
    let vol_j = load4(d.vol, s.j);
    let rho_j = load4(d.rho, s.j);
    let p_j = load4(d.p, s.j);
    // p̃ = (ρj pi + ρi pj)/(ρi + ρj)
    let mut pt = _mm256_div_pd(
        _mm256_add_pd(_mm256_mul_pd(rho_j, i.p), _mm256_mul_pd(i.rho, p_j)),
        _mm256_add_pd(i.rho, rho_j),
    );
    if M & RIEMANN != 0 && d.riemann {
        let close = _mm256_and_pd(
            _mm256_and_pd(
                _mm256_cmp_pd::<_CMP_LT_OQ>(r, _mm256_set1_pd(d.dp)),
                _mm256_cmp_pd::<_CMP_GT_OQ>(r, _mm256_set1_pd(d.tiny)),
            ),
            widen(s.valid),
        );
        if _mm256_movemask_pd(close) != 0 {
            let riemann = riemann4(d, s, kj, (i.rho, i.p, i.vx, i.vy), (rho_j, p_j), i.speed, u);
            pt = _mm256_blendv_pd(pt, riemann, close);
        }
    }
    let wall = _mm_set1_epi32(2);
    if M & INTERFACE != 0 && d.interface > 0.0 {
        let like = _mm_or_si128(_mm_cmpeq_epi32(kj, i.kind), _mm_cmpeq_epi32(kj, wall));
        let unlike = widen(_mm_andnot_si128(like, _mm_set1_epi32(-1)));
        pt = _mm256_add_pd(pt, _mm256_and_pd(unlike, _mm256_set1_pd(d.interface)));
    }
    let sv = _mm256_mul_pd(
        _mm256_mul_pd(neg(_mm256_add_pd(i.vol2, _mm256_mul_pd(vol_j, vol_j))), pt),
        f,
    );
    PressurePair {
        f,
        kj,
        vol_j,
        rho_j,
        sv,
        u,
    }
}

encodings! {
    /// Pass 5's pressure sums Σ −(Vᵢ² + Vⱼ²) p̃ ∇ᵢW (Hu–Adams with p̃, the Riemann pressure for
    /// pairs closer than dp, plus the interface pressure) of four particles `il` of kind `ki`, for
    /// particles whose sum has no other term (the superfluid's: see `Forces::lanes_serve`).
    ///
    /// # Safety
    /// The CPU must have AVX2 ([`available`]).
    pub unsafe fn pressure_force4[](g: &Geo, d: &PressureInput, ki: i32, il: [usize; 4]) -> ([f64; 4], [f64; 4]) => pressure_force4_body
}

/// [`pressure_force4`]'s body: specialised to the cylinder's pressure terms (Riemann and interface
/// pressure), else the kernel that tests each.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn pressure_force4_body(
    g: &Geo,
    d: &PressureInput,
    ki: i32,
    il: [usize; 4],
) -> ([f64; 4], [f64; 4]) {
    const TWO_FLUID: u8 = RIEMANN | INTERFACE;
    match d.mask() {
        TWO_FLUID => pressure_force4_terms::<TWO_FLUID>(g, d, ki, il),
        _ => pressure_force4_terms::<ANY>(g, d, ki, il),
    }
}

/// [`pressure_force4`]'s loop for the pressure terms `M` may hold (as [`normal_force4_terms`]).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn pressure_force4_terms<const M: u8>(
    g: &Geo,
    d: &PressureInput,
    ki: i32,
    il: [usize; 4],
) -> ([f64; 4], [f64; 4]) {
    let lane = LaneParticles::new(g, d, ki, il);
    let walk = Walk::new(g, il);
    let (mut fx, mut fy) = (_mm256_setzero_pd(), _mm256_setzero_pd());
    for k in 0..walk.len() {
        let s = walk.step(k);
        let sv = pressure_pair4::<M>(d, &lane, &s, false).sv;
        let vm = widen(s.valid);
        fx = _mm256_add_pd(fx, _mm256_and_pd(vm, _mm256_mul_pd(sv, s.dx)));
        fy = _mm256_add_pd(fy, _mm256_and_pd(vm, _mm256_mul_pd(sv, s.dy)));
    }
    (get4(fx), get4(fy))
}

/// The Morris factor mⱼ η / (ρᵢ ρⱼ) · f · r² / (r² + ε) of four pairs, as
/// `viscosity_morris1997::morris_acceleration` (r² as r·r).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn morris4(
    m_j: __m256d,
    eta_sum: __m256d,
    rho_i: __m256d,
    rho_j: __m256d,
    f: __m256d,
    r: __m256d,
    eps: f64,
) -> __m256d {
    let r2 = _mm256_mul_pd(r, r);
    _mm256_div_pd(
        _mm256_mul_pd(
            _mm256_mul_pd(
                _mm256_div_pd(_mm256_mul_pd(m_j, eta_sum), _mm256_mul_pd(rho_i, rho_j)),
                f,
            ),
            r2,
        ),
        _mm256_add_pd(r2, _mm256_set1_pd(eps)),
    )
}

/// The Riemann pressure of four pairs, as `riemann_zhang2017::riemann_pressure`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn riemann4(
    d: &PressureInput,
    s: &Step,
    kj: __m128i,
    (rho_i, p_i, vxi, vyi): (__m256d, __m256d, __m256d, __m256d),
    (rho_j, p_j): (__m256d, __m256d),
    speed_i: __m256d,
    u: Option<(__m256d, __m256d)>,
) -> __m256d {
    let zero = _mm256_setzero_pd();
    let (vxj, vyj) = u.unwrap_or_else(|| (load4(d.ux, s.j), load4(d.uy, s.j)));
    let k64 = _mm256_cvtepi32_epi64(kj);
    let speed_j = _mm256_blendv_pd(
        _mm256_blendv_pd(
            _mm256_set1_pd(d.speed[0]),
            _mm256_set1_pd(d.speed[1]),
            _mm256_castsi256_pd(_mm256_cmpeq_epi64(k64, _mm256_set1_epi64x(1))),
        ),
        _mm256_set1_pd(d.speed[2]),
        _mm256_castsi256_pd(_mm256_cmpeq_epi64(k64, _mm256_set1_epi64x(2))),
    );
    let c = _mm256_mul_pd(_mm256_set1_pd(0.5), _mm256_add_pd(speed_i, speed_j));
    let ex = _mm256_div_pd(s.dx, s.r);
    let ey = _mm256_div_pd(s.dy, s.r);
    let ul = neg(_mm256_add_pd(
        _mm256_mul_pd(ex, vxi),
        _mm256_mul_pd(ey, vyi),
    ));
    let ur = neg(_mm256_add_pd(
        _mm256_mul_pd(ex, vxj),
        _mm256_mul_pd(ey, vyj),
    ));
    let zl = _mm256_mul_pd(rho_i, c);
    let zr = _mm256_mul_pd(rho_j, c);
    let du = _mm256_sub_pd(ul, ur);
    let beta = _mm256_min_pd(
        _mm256_mul_pd(
            _mm256_set1_pd(3.0),
            _mm256_max_pd(_mm256_div_pd(du, c), zero),
        ),
        _mm256_set1_pd(1.0),
    );
    let num = _mm256_add_pd(
        _mm256_add_pd(_mm256_mul_pd(zl, p_j), _mm256_mul_pd(zr, p_i)),
        _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(zl, zr), du), beta),
    );
    _mm256_div_pd(num, _mm256_add_pd(zl, zr))
}

/// The normal fluid's extra force terms of pass 5 (see `passes::forces`), by lanes.
pub struct NormalTerms<S, G> {
    /// Viscosity over the normal fluid's own pairs: (ν, share ρn/ρ, the Morris ε = 0.01 h²).
    pub species_viscosity: Option<(f64, f64, f64)>,
    /// Viscosity over every pair (the single fluid): (2μ, ε).
    pub all_pairs_viscosity: Option<(f64, f64)>,
    /// The transport velocity's background pressure p_t.
    pub transport: Option<f64>,
    /// The rotational force's spin ω0 (its coefficient is applied by the caller).
    pub spin: Option<f64>,
    /// Pass 2's reaction share (share_x, share_y) of particle j, when mutual friction is on.
    pub share: Option<S>,
    /// The walls' normal-only ghost velocity of particle j.
    pub ghost_n: G,
}

impl<S, G> NormalTerms<S, G> {
    /// The normal fluid's terms present, as bits.
    fn mask(&self) -> u8 {
        let bit = |on: bool, b: u8| if on { b } else { 0 };
        bit(self.species_viscosity.is_some(), SPECIES)
            | bit(self.all_pairs_viscosity.is_some(), ALL_PAIRS)
            | bit(self.transport.is_some(), TRANSPORT)
            | bit(self.spin.is_some(), SPIN)
            | bit(self.share.is_some(), SHARE)
    }
}

encodings! {
    /// Pass 5's sums of four normal particles `il` in lanes: the pressure sums of
    /// [`pressure_force4`], the Morris viscosity over the species' pairs, the rotational force's
    /// curl, the mutual friction's reaction and the transport velocity's b, each in the scalar
    /// pass's order. Returns (fx, fy, avx, avy, cx, cy, gx, gy, tbx, tby).
    ///
    /// # Safety
    /// The CPU must have AVX2 ([`available`]).
    pub unsafe fn normal_force4[S: Fn(usize) -> (f64, f64), G: Fn(usize) -> (f64, f64)](g: &Geo, d: &PressureInput, t: &NormalTerms<S, G>, mass: &[f64], sigma: f64, il: [usize; 4]) -> [[f64; 4]; 10] => normal_force4_body
}

/// [`normal_force4`]'s body: the kernel specialised to the term sets that the scenes use (the
/// single-fluid cavity's, the two-fluid cylinder's), so that the compiler keeps only their
/// values live across the loop; any other set runs the kernel that tests every term.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn normal_force4_body<S: Fn(usize) -> (f64, f64), G: Fn(usize) -> (f64, f64)>(
    g: &Geo,
    d: &PressureInput,
    t: &NormalTerms<S, G>,
    mass: &[f64],
    sigma: f64,
    il: [usize; 4],
) -> [[f64; 4]; 10] {
    const CAVITY: u8 = RIEMANN | ALL_PAIRS | TRANSPORT;
    const TWO_FLUID: u8 = RIEMANN | INTERFACE | SPECIES | SPIN | SHARE;
    match d.mask() | t.mask() {
        CAVITY => normal_force4_terms::<S, G, CAVITY>(g, d, t, mass, sigma, il),
        TWO_FLUID => normal_force4_terms::<S, G, TWO_FLUID>(g, d, t, mass, sigma, il),
        _ => normal_force4_terms::<S, G, ANY>(g, d, t, mass, sigma, il),
    }
}

/// [`normal_force4`]'s loop for the terms `M` may hold (a bit set; each present term is still
/// tested at run time, so `ANY` serves every scene).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn normal_force4_terms<
    S: Fn(usize) -> (f64, f64),
    G: Fn(usize) -> (f64, f64),
    const M: u8,
>(
    g: &Geo,
    d: &PressureInput,
    t: &NormalTerms<S, G>,
    mass: &[f64],
    sigma: f64,
    il: [usize; 4],
) -> [[f64; 4]; 10] {
    assert!(mass.len() >= g.x.len());
    let lane = LaneParticles::new(g, d, 0, il);
    let walk = Walk::new(g, il);
    let zero = _mm256_setzero_pd();
    let one = _mm256_set1_pd(1.0);
    let (rho_i, vxi, vyi) = (lane.rho, lane.vx, lane.vy);
    let sf = _mm_set1_epi32(1);
    let rho_hat_i = t
        .species_viscosity
        .filter(|_| M & SPECIES != 0)
        .map(|(_, share, _)| _mm256_mul_pd(rho_i, _mm256_set1_pd(share)));
    let mut acc = [zero; 10];
    for k in 0..walk.len() {
        let s = walk.step(k);
        let (dx, dy, r) = (s.dx, s.dy, s.r);
        let PressurePair {
            f,
            kj,
            vol_j,
            rho_j,
            sv,
            u,
        } = pressure_pair4::<M>(d, &lane, &s, t.all_pairs_viscosity.is_some());
        let vm = widen(s.valid);
        let is_wall = widen(_mm_cmpeq_epi32(kj, _mm_set1_epi32(2)));
        let is_sf = widen(_mm_cmpeq_epi32(kj, sf));
        let vol_i2 = lane.vol2;
        acc[0] = _mm256_add_pd(acc[0], _mm256_and_pd(vm, _mm256_mul_pd(sv, dx)));
        acc[1] = _mm256_add_pd(acc[1], _mm256_and_pd(vm, _mm256_mul_pd(sv, dy)));
        if let Some(p_t) = t.transport.filter(|_| M & TRANSPORT != 0) {
            // −(Vi² + Vj²) p_t f (dx, dy)
            let st = _mm256_mul_pd(
                _mm256_mul_pd(
                    neg(_mm256_add_pd(vol_i2, _mm256_mul_pd(vol_j, vol_j))),
                    _mm256_set1_pd(p_t),
                ),
                f,
            );
            acc[8] = _mm256_add_pd(acc[8], _mm256_and_pd(vm, _mm256_mul_pd(st, dx)));
            acc[9] = _mm256_add_pd(acc[9], _mm256_and_pd(vm, _mm256_mul_pd(st, dy)));
        }
        if let Some((eta_sum, eps)) = t.all_pairs_viscosity.filter(|_| M & ALL_PAIRS != 0) {
            let m_j = load4(mass, s.j);
            let (vxj, vyj) = u.unwrap_or_else(|| (load4(d.ux, s.j), load4(d.uy, s.j)));
            let es = _mm256_set1_pd(eta_sum);
            let sm = morris4(m_j, es, rho_i, rho_j, f, r, eps);
            let ax = _mm256_mul_pd(sm, _mm256_sub_pd(vxi, vxj));
            let ay = _mm256_mul_pd(sm, _mm256_sub_pd(vyi, vyj));
            acc[2] = _mm256_add_pd(acc[2], _mm256_and_pd(vm, ax));
            acc[3] = _mm256_add_pd(acc[3], _mm256_and_pd(vm, ay));
        }
        if let (Some((nu, share, eps)), Some(rho_hat_i)) =
            (t.species_viscosity.filter(|_| M & SPECIES != 0), rho_hat_i)
        {
            // (η sum, ρi, ρj, velocity of j) of the pair, by kind: a superfluid neighbour adds
            // exact zeros
            let m_j = load4(mass, s.j);
            // a wall's velocity here is its normal-only ghost velocity (below)
            let (vxj, vyj) = (load4(d.vx, s.j), load4(d.vy, s.j));
            let gn = s.j.map(&t.ghost_n);
            let (gnx, gny) = (set4(gn.map(|g| g.0)), set4(gn.map(|g| g.1)));
            let nuv = _mm256_set1_pd(nu);
            let rj = _mm256_mul_pd(rho_j, _mm256_set1_pd(share));
            let es = _mm256_blendv_pd(
                _mm256_blendv_pd(
                    _mm256_mul_pd(nuv, _mm256_add_pd(rho_hat_i, rj)),
                    _mm256_mul_pd(_mm256_add_pd(nuv, nuv), rho_j),
                    is_wall,
                ),
                zero,
                is_sf,
            );
            let ri = _mm256_blendv_pd(rho_hat_i, rho_j, is_wall);
            let rjj = _mm256_blendv_pd(rj, rho_j, is_wall);
            let ux = _mm256_blendv_pd(vxj, gnx, is_wall);
            let uy = _mm256_blendv_pd(vyj, gny, is_wall);
            let sm = morris4(m_j, es, ri, rjj, f, r, eps);
            let ax = _mm256_mul_pd(sm, _mm256_sub_pd(vxi, ux));
            let ay = _mm256_mul_pd(sm, _mm256_sub_pd(vyi, uy));
            acc[2] = _mm256_add_pd(acc[2], _mm256_and_pd(vm, ax));
            acc[3] = _mm256_add_pd(acc[3], _mm256_and_pd(vm, ay));
        }
        if let Some(spin) = t.spin.filter(|_| M & SPIN != 0) {
            let sp = _mm256_set1_pd(spin);
            let spin_sum = _mm256_add_pd(sp, _mm256_blendv_pd(sp, zero, is_sf));
            let sc = _mm256_mul_pd(_mm256_mul_pd(vol_j, f), spin_sum);
            acc[4] = _mm256_add_pd(acc[4], _mm256_and_pd(vm, _mm256_mul_pd(sc, dy)));
            acc[5] = _mm256_add_pd(acc[5], _mm256_and_pd(vm, _mm256_mul_pd(neg(sc), dx)));
        }
        if let Some(share) = t.share.as_ref().filter(|_| M & SHARE != 0) {
            let w = _mm256_mul_pd(w4(r, d.inv_h, sigma), _mm256_and_pd(is_sf, one));
            let sh = s.j.map(share);
            let (shx, shy) = (set4(sh.map(|g| g.0)), set4(sh.map(|g| g.1)));
            acc[6] = _mm256_add_pd(acc[6], _mm256_and_pd(vm, _mm256_mul_pd(shx, w)));
            acc[7] = _mm256_add_pd(acc[7], _mm256_and_pd(vm, _mm256_mul_pd(shy, w)));
        }
    }
    acc.map(|a| get4(a))
}
