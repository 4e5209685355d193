//! The passes' pair sums for a group of particles at a time in SIMD lanes, one particle per lane:
//! four in f64, eight in f32, in one AVX2 register (x86-64 with AVX2; see [`available`] and
//! `sph::real::vector`). Each lane is one particle i and walks i's own candidate list in ascending
//! order, with the scalar pass's operations in the scalar pass's order (no fused multiply-add, no
//! reassociation), so every lane's sums equal the scalar pass's bit for bit in either precision:
//! the state hash, a resumed run and a run over MPI ranks do not depend on whether the lanes ran
//! (`run.simd`). A lane whose list is shorter than the others' adds +0 after its end, which
//! leaves its sums as they are (a sum that starts at +0 and adds finite values is never −0).
//!
//! Why lanes of particles and not of pairs: several pairs of one particle in lanes would sum its
//! terms in another order, and which pairs share a lane would depend on when the lists were
//! built.

#[cfg(target_arch = "x86_64")]
pub use crate::sph::real::vector::Lane;

use super::View;
use crate::sph::real::Real;

/// Whether the lanes run here: a CPU with AVX2 (either precision).
pub fn available<T: Real>() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// The particles in one group of lanes in precision `T`: 4 in f64, 8 in f32.
pub fn width<T: Real>() -> usize {
    #[cfg(target_arch = "x86_64")]
    {
        <T::Lane as Lane>::N
    }
    #[cfg(not(target_arch = "x86_64"))]
    4
}

/// The lanes' encodings: 0 not chosen yet, 1 AVX2, 2 AVX-512VL.
static ENCODING: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(0);

/// Whether the lanes run in their AVX-512VL encoding: the same lane kernels, the same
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
    ($(#[$m:meta])* pub unsafe fn $name:ident <$($g:ident),*> [$($gen:tt)*] ($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty => $body:ident) => {
        $(#[$m])*
        #[cfg(target_arch = "x86_64")]
        pub unsafe fn $name<$($gen)*>($($arg: $ty),*) -> $ret {
            #[target_feature(enable = "avx2")]
            unsafe fn avx2<$($gen)*>($($arg: $ty),*) -> $ret {
                $body::<$($g),*>($($arg),*)
            }
            #[target_feature(enable = "avx2,avx512f,avx512vl")]
            unsafe fn avx512vl<$($gen)*>($($arg: $ty),*) -> $ret {
                $body::<$($g),*>($($arg),*)
            }
            if evex() {
                avx512vl::<$($g),*>($($arg),*)
            } else {
                avx2::<$($g),*>($($arg),*)
            }
        }
    };
}

/// The lanes' view of the lists and positions.
pub fn geo<'a, T: Real>(v: &View<'a, T>) -> Geo<'a, T> {
    let (cand, count, stride) = v.nb.raw();
    Geo {
        cand,
        count,
        stride,
        x: &v.p.x,
        y: &v.p.y,
        images: v.nb.images(),
    }
}

/// The neighbour lists and positions the lanes walk.
pub struct Geo<'a, E> {
    pub cand: &'a [u32],
    pub count: &'a [u32],
    pub stride: usize,
    pub x: &'a [E],
    pub y: &'a [E],
    /// (lx, ly, periodic in x, periodic in y) of the minimum image.
    pub images: (E, E, bool, bool),
}

impl<E> Geo<'_, E> {
    fn check(&self, arrays: &[usize], il: &[usize]) {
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
/// them (the same values: pass 2 sums W(r) of the same r): group i0/N of N consecutive
/// particles (N = [`width`]) holds `N·stride` values, slot k of lane l at `Nk + l`. Kept only
/// where the whole array stays in the cores' caches ([`W_CACHE_BYTES`]): past that, writing and
/// reading it back costs more than the geometry it saves.
pub type WCache<E> = [E];

/// Cache budget of the [`WCache`]: it pays while it stays in the cores' caches with the state.
/// The cavity at 50 across (3 136 particles, stride 51) needs 1.3 MB in f64.
pub const W_CACHE_BYTES: usize = 2 << 20;

/// Whether `n` particles with candidate lists of `stride` slots keep a [`WCache`] in `T`.
pub fn fits_w_cache<T: Real>(n: usize, stride: usize) -> bool {
    n.next_multiple_of(width::<T>()) * stride * std::mem::size_of::<T>() <= W_CACHE_BYTES
}

/// Lane l of `a`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn at<X: Copy>(a: &impl AsRef<[X]>, l: usize) -> X {
    a.as_ref()[l]
}

/// The minimum image of the lanes' separations, as `grid::min_image` gives each.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn min_image<L: Lane>(d: L, l: L::E, periodic: bool) -> L {
    if !periodic {
        return d;
    }
    let half = L::E::c(0.5) * l;
    let above = d.gt(L::splat(half));
    let below = d.lt(L::splat(-half));
    let lv = L::splat(l);
    d.blend(d + lv, below).blend(d - lv, above)
}

/// One step k of the lanes' walks: the lanes' k-th candidates (a lane past its list's end takes
/// a stale slot, masked out by `valid`), and their separations.
#[cfg(target_arch = "x86_64")]
struct Step<L: Lane> {
    j: L::A<usize>,
    valid: L::K,
    dx: L,
    dy: L,
    r: L,
}

/// Step k's candidates and valid lanes (a [`Step`] without the geometry).
#[cfg(target_arch = "x86_64")]
struct Slots<L: Lane> {
    j: L::A<usize>,
    valid: L::K,
}

/// The lanes' candidate walks.
#[cfg(target_arch = "x86_64")]
struct Walk<'a, L: Lane> {
    g: &'a Geo<'a, L::E>,
    il: L::A<usize>,
    counts: L::A<u32>,
    cnt: L::K,
    xi: L,
    yi: L,
}

#[cfg(target_arch = "x86_64")]
impl<'a, L: Lane> Walk<'a, L> {
    #[inline(always)]
    unsafe fn new(g: &'a Geo<'a, L::E>, il: L::A<usize>) -> Self {
        let counts = L::arr(|l| g.count[at(&il, l)]);
        Walk {
            g,
            il,
            counts,
            cnt: L::k_set(&counts),
            xi: L::load(g.x, &il),
            yi: L::load(g.y, &il),
        }
    }

    fn len(&self) -> usize {
        self.counts.as_ref().iter().copied().max().unwrap_or(0) as usize
    }

    /// Step k's candidates and which lanes are still in their lists, without the separations
    /// (for a pass that reads its kernel values from pass 1's [`WCache`]).
    #[inline(always)]
    unsafe fn slots(&self, k: usize) -> Slots<L> {
        let g = self.g;
        let n = g.x.len();
        // Every lane reads slot k of its row, in range since k < the longest count ≤ stride
        // and cand.len() ≥ n·stride (Geo::check); a lane past its count reads a stale slot,
        // whose terms `valid` masks to +0. The lists hold particle indices (< n) by
        // construction; the clamp keeps every load below in bounds without a branch (a test per
        // lane and step cost the lanes a third of their gain).
        let j =
            L::arr(|l| (*g.cand.get_unchecked(at(&self.il, l) * g.stride + k) as usize).min(n - 1));
        debug_assert!(
            j.as_ref().iter().all(|&j| j < n),
            "a candidate index beyond the state"
        );
        Slots {
            j,
            valid: L::k_gt(self.cnt, L::k_splat(k as i32)),
        }
    }

    #[inline(always)]
    unsafe fn step(&self, k: usize) -> Step<L> {
        let g = self.g;
        let Slots { j, valid } = self.slots(k);
        let (lx, ly, px, py) = g.images;
        let dx = min_image(self.xi - L::load(g.x, &j), lx, px);
        let dy = min_image(self.yi - L::load(g.y, &j), ly, py);
        let r2 = dx * dx + dy * dy;
        Step {
            j,
            valid,
            dx,
            dy,
            r: r2.sqrt(),
        }
    }
}

/// The value `x` (a scene constant such as 2 or 0.25) in every lane, rounded to the lane's
/// precision as the scalar pass's `T::c(x)`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn cst<L: Lane>(x: f64) -> L {
    L::splat(L::E::c(x))
}

/// W(r) of the cubic spline, as `CubicSpline::w`: σ/4 [(2 − q)₊³ − 4(1 − q)₊³].
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn w<L: Lane>(r: L, inv_h: L::E, sigma: L::E) -> L {
    let zero = cst::<L>(0.0);
    let q = r * L::splat(inv_h);
    let a = (cst::<L>(2.0) - q).max(zero);
    let b = (cst::<L>(1.0) - q).max(zero);
    let a3 = a * a * a;
    let b3 = cst::<L>(4.0) * b * b * b;
    L::splat(sigma * L::E::c(0.25)) * (a3 - b3)
}

/// Pass 1's Σ W of particles i0..i0 + N, calling `collide(lane, j, dx, dy, r)` in each lane's
/// order for its pairs with r·r < `dc2` (the pair collisions, summed by the caller); with
/// `cache`, the group's [`WCache`] rows, each step's N values of W are written there too. AVX2
/// only: in the AVX-512VL encoding it ran at half the speed (the callback in its loop makes the
/// compiler spill around it; BENCHMARKS.md).
///
/// # Safety
/// The CPU must have AVX2 ([`available`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
pub unsafe fn density4<L: Lane>(
    g: &Geo<L::E>,
    inv_h: L::E,
    sigma: L::E,
    dc2: L::E,
    i0: usize,
    cache: Option<&mut [L::E]>,
    collide: impl FnMut(usize, usize, L::E, L::E, L::E),
) -> L::A<L::E> {
    // without collisions (dc2 ≤ 0: no pair is closer), a loop with no call in it
    if dc2 > L::E::c(0.0) {
        density4_sums::<L, true>(g, inv_h, sigma, dc2, i0, cache, collide)
    } else {
        density4_sums::<L, false>(g, inv_h, sigma, dc2, i0, cache, collide)
    }
}

/// [`density4`]'s loop, with the collision test only when `COLLIDE`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn density4_sums<L: Lane, const COLLIDE: bool>(
    g: &Geo<L::E>,
    inv_h: L::E,
    sigma: L::E,
    dc2: L::E,
    i0: usize,
    mut cache: Option<&mut [L::E]>,
    mut collide: impl FnMut(usize, usize, L::E, L::E, L::E),
) -> L::A<L::E> {
    let il = L::arr(|l| i0 + l);
    g.check(&[], il.as_ref());
    let walk = Walk::<L>::new(g, il);
    if let Some(c) = &cache {
        assert!(c.len() >= L::N * walk.len());
    }
    let dcv = L::splat(dc2);
    let mut acc = cst::<L>(0.0);
    for k in 0..walk.len() {
        let s = walk.step(k);
        let vm = L::widen(s.valid);
        let w = w(s.r, inv_h, sigma);
        if let Some(c) = cache.as_deref_mut() {
            // in bounds: asserted above
            w.store_at(c.as_mut_ptr().add(L::N * k));
        }
        acc = acc + w.and(vm);
        if !COLLIDE {
            continue;
        }
        let rr = s.r * s.r;
        let hit = rr.lt(dcv).and(vm).bits();
        if hit != 0 {
            let (dx, dy, r) = (s.dx.get(), s.dy.get(), s.r.get());
            for l in 0..L::N {
                if hit & (1 << l) != 0 {
                    collide(l, at(&s.j, l), at(&dx, l), at(&dy, l), at(&r, l));
                }
            }
        }
    }
    acc.get()
}

/// Pass 2's sums of particles i0..i0 + N (see `passes::pressure`).
#[cfg(target_arch = "x86_64")]
pub struct InterpolantSums<L: Lane> {
    /// Σ pⱼVⱼW and Σ VⱼW over fluid neighbours, from the self terms on.
    pub num: L::A<L::E>,
    pub den: L::A<L::E>,
    /// Σ wc (vᵢ − vⱼ) and Σ wc, wc = W on normal (and, with `walls`, wall) neighbours.
    pub sx: L::A<L::E>,
    pub sy: L::A<L::E>,
    pub sw: L::A<L::E>,
}

/// What pass 2 reads besides the geometry.
pub struct InterpolantInput<'a, E> {
    pub kind: &'a [i32],
    /// pⱼVⱼ (the Tait pressure, as `pressure_interpolant_term` forms it) and Vⱼ of a fluid
    /// particle, +0 of a wall: the interpolant's terms over fluid neighbours without a test of
    /// kinds. Read only with `interpolate` (else they may be empty).
    pub pv: &'a [E],
    pub vf: &'a [E],
    pub vx: &'a [E],
    pub vy: &'a [E],
    pub inv_h: E,
    pub sigma: E,
    pub interpolate: bool,
    /// Some(walls) when the friction sums are wanted (for every lane; the caller keeps those
    /// of its superfluid particles).
    pub friction: Option<bool>,
}

encodings! {
    /// Pass 2's sums of particles i0..i0 + N, `num0`/`den0` their self terms.
    ///
    /// # Safety
    /// The CPU must have AVX2 ([`available`]).
    pub unsafe fn interpolant4<L> [L: Lane](g: &Geo<L::E>, d: &InterpolantInput<L::E>, i0: usize, num0: L::A<L::E>, den0: L::A<L::E>, cache: Option<&WCache<L::E>>) -> InterpolantSums<L> => interpolant4_body
}

#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn interpolant4_body<L: Lane>(
    g: &Geo<L::E>,
    d: &InterpolantInput<L::E>,
    i0: usize,
    num0: L::A<L::E>,
    den0: L::A<L::E>,
    cache: Option<&WCache<L::E>>,
) -> InterpolantSums<L> {
    let il = L::arr(|l| i0 + l);
    // pv and vf are read (and kept by the caller) only where the interpolant is on
    let read = |a: &[L::E]| if d.interpolate { a.len() } else { usize::MAX };
    g.check(
        &[d.kind.len(), read(d.pv), read(d.vf), d.vx.len(), d.vy.len()],
        il.as_ref(),
    );
    let walk = Walk::<L>::new(g, il);
    let zero = cst::<L>(0.0);
    let vxi = L::load(d.vx, &il);
    let vyi = L::load(d.vy, &il);
    let (normal, wall) = (L::k_splat(0), L::k_splat(2));
    let mut num = L::set(num0.as_ref());
    let mut den = L::set(den0.as_ref());
    let (mut sx, mut sy, mut sw) = (zero, zero, zero);
    if let Some(c) = cache {
        assert!(c.len() >= L::N * walk.len());
    }
    for k in 0..walk.len() {
        let (s, w) = match cache {
            // in bounds: asserted above
            Some(c) => (walk.slots(k), L::load_at(c.as_ptr().add(L::N * k))),
            None => {
                let s = walk.step(k);
                let w = w(s.r, d.inv_h, d.sigma);
                (
                    Slots {
                        j: s.j,
                        valid: s.valid,
                    },
                    w,
                )
            }
        };
        let vm = L::widen(s.valid);
        if d.interpolate {
            // a wall's terms are +0 (its pv and vf are), as the scalar pass leaves them out
            let a = L::load(d.pv, &s.j) * w;
            num = num + a.and(vm);
            den = den + (L::load(d.vf, &s.j) * w).and(vm);
        }
        if let Some(walls) = d.friction {
            let kj = L::k_load(d.kind, &s.j);
            let mut take = L::k_eq(kj, normal);
            if walls {
                take = L::k_or(take, L::k_eq(kj, wall));
            }
            let wc = w.and(L::widen(take));
            let ex = wc * (vxi - L::load(d.vx, &s.j));
            let ey = wc * (vyi - L::load(d.vy, &s.j));
            sx = sx + ex.and(vm);
            sy = sy + ey.and(vm);
            sw = sw + wc.and(vm);
        }
    }
    InterpolantSums {
        num: num.get(),
        den: den.get(),
        sx: sx.get(),
        sy: sy.get(),
        sw: sw.get(),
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

/// What pass 5's pressure sums read besides the geometry (the state, kinds as i32).
pub struct PressureInput<'a, E> {
    pub kind: &'a [i32],
    pub vol: &'a [E],
    pub rho: &'a [E],
    pub p: &'a [E],
    pub vx: &'a [E],
    pub vy: &'a [E],
    /// The velocity each particle shows its neighbours: a wall's ghost velocity, a fluid
    /// particle's own (`Forces::shown`).
    pub ux: &'a [E],
    pub uy: &'a [E],
    pub inv_h: E,
    /// ((σ·0.25)·(1/h))·(1/h), ∇W's constant in the scalar order.
    pub grad: E,
    pub riemann: bool,
    pub dp: E,
    pub tiny: E,
    pub speed: [E; 3],
    /// k·p0 of unlike fluid pairs; 0 = none.
    pub interface: E,
}

impl<E: Real> PressureInput<'_, E> {
    /// The pressure terms present, as bits.
    fn mask(&self) -> u8 {
        (if self.riemann { RIEMANN } else { 0 })
            | (if self.interface > E::zero() {
                INTERFACE
            } else {
                0
            })
    }
}

/// The lane particles' own values, for pass 5.
#[cfg(target_arch = "x86_64")]
struct LaneParticles<L: Lane> {
    rho: L,
    p: L,
    vx: L,
    vy: L,
    /// Vᵢ²
    vol2: L,
    /// The kind's sound speed, and the kind.
    speed: L,
    kind: L::K,
}

#[cfg(target_arch = "x86_64")]
impl<L: Lane> LaneParticles<L> {
    #[inline(always)]
    unsafe fn new(g: &Geo<L::E>, d: &PressureInput<L::E>, ki: i32, il: &L::A<usize>) -> Self {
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
            il.as_ref(),
        );
        assert!((0..3).contains(&ki));
        let vol = L::load(d.vol, il);
        LaneParticles {
            rho: L::load(d.rho, il),
            p: L::load(d.p, il),
            vx: L::load(d.vx, il),
            vy: L::load(d.vy, il),
            vol2: vol * vol,
            speed: L::splat(d.speed[ki as usize]),
            kind: L::k_splat(ki),
        }
    }
}

/// One step's pressure pair of pass 5, as the scalar pass: ∇W's factor f, the neighbours' kinds,
/// volumes and densities, and −(Vᵢ² + Vⱼ²) p̃ f (p̃ Hu–Adams, the Riemann pressure for pairs closer
/// than dp, plus the interface pressure between unlike fluid particles).
#[cfg(target_arch = "x86_64")]
struct PressurePair<L: Lane> {
    f: L,
    kj: L::K,
    vol_j: L,
    rho_j: L,
    sv: L,
    /// The neighbours' shown velocities, where the kernel's terms load them anyway.
    u: Option<(L, L)>,
}

// Not `#[target_feature]`, so that it can be `#[inline(always)]`: it runs inlined into the AVX2
// kernels below (as a call it cost the force lanes a quarter of their time).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn pressure_pair4<L: Lane, const M: u8>(
    d: &PressureInput<L::E>,
    i: &LaneParticles<L>,
    s: &Step<L>,
    all_pairs: bool,
) -> PressurePair<L> {
    let zero = cst::<L>(0.0);
    let r = s.r;
    // ∇W's factor, as CubicSpline::grad_factor
    let q = r * L::splat(d.inv_h);
    let a = (cst::<L>(2.0) - q).max(zero);
    let b = (cst::<L>(1.0) - q).max(zero);
    let num = cst::<L>(12.0) * b * b - cst::<L>(3.0) * a * a;
    let f = L::splat(d.grad) * num / q.max(cst::<L>(1e-12));
    let kj = L::k_load(d.kind, &s.j);
    // the single fluid's viscosity (`all_pairs`) reads the shown velocities too: loaded once
    let u = (M & ALL_PAIRS != 0 && all_pairs).then(|| (L::load(d.ux, &s.j), L::load(d.uy, &s.j)));
    let vol_j = L::load(d.vol, &s.j);
    let rho_j = L::load(d.rho, &s.j);
    let p_j = L::load(d.p, &s.j);
    // p̃ = (ρj pi + ρi pj)/(ρi + ρj)
    let mut pt = (rho_j * i.p + i.rho * p_j) / (i.rho + rho_j);
    if M & RIEMANN != 0 && d.riemann {
        let close = r
            .lt(L::splat(d.dp))
            .and(r.gt(L::splat(d.tiny)))
            .and(L::widen(s.valid));
        if close.any() {
            let riemann = riemann4(d, s, kj, (i.rho, i.p, i.vx, i.vy), (rho_j, p_j), i.speed, u);
            pt = pt.blend(riemann, close);
        }
    }
    let wall = L::k_splat(2);
    if M & INTERFACE != 0 && d.interface > L::E::c(0.0) {
        let like = L::k_or(L::k_eq(kj, i.kind), L::k_eq(kj, wall));
        let unlike = L::widen(L::k_andnot(like, L::k_splat(-1)));
        pt = pt + L::splat(d.interface).and(unlike);
    }
    let sv = -(i.vol2 + vol_j * vol_j) * pt * f;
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
    /// pairs closer than dp, plus the interface pressure) of the lane particles `il` of kind `ki`,
    /// for particles whose sum has no other term (the superfluid's: see `Forces::lanes_serve`).
    ///
    /// # Safety
    /// The CPU must have AVX2 ([`available`]).
    pub unsafe fn pressure_force4<L> [L: Lane](g: &Geo<L::E>, d: &PressureInput<L::E>, ki: i32, il: L::A<usize>) -> (L::A<L::E>, L::A<L::E>) => pressure_force4_body
}

/// [`pressure_force4`]'s body: specialised to the cylinder's pressure terms (Riemann and interface
/// pressure), else the kernel that tests each.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn pressure_force4_body<L: Lane>(
    g: &Geo<L::E>,
    d: &PressureInput<L::E>,
    ki: i32,
    il: L::A<usize>,
) -> (L::A<L::E>, L::A<L::E>) {
    const TWO_FLUID: u8 = RIEMANN | INTERFACE;
    match d.mask() {
        TWO_FLUID => pressure_force4_terms::<L, TWO_FLUID>(g, d, ki, il),
        _ => pressure_force4_terms::<L, ANY>(g, d, ki, il),
    }
}

/// [`pressure_force4`]'s loop for the pressure terms `M` may hold (as [`normal_force4_terms`]).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn pressure_force4_terms<L: Lane, const M: u8>(
    g: &Geo<L::E>,
    d: &PressureInput<L::E>,
    ki: i32,
    il: L::A<usize>,
) -> (L::A<L::E>, L::A<L::E>) {
    let lane = LaneParticles::<L>::new(g, d, ki, &il);
    let walk = Walk::<L>::new(g, il);
    let (mut fx, mut fy) = (cst::<L>(0.0), cst::<L>(0.0));
    for k in 0..walk.len() {
        let s = walk.step(k);
        let sv = pressure_pair4::<L, M>(d, &lane, &s, false).sv;
        let vm = L::widen(s.valid);
        fx = fx + (sv * s.dx).and(vm);
        fy = fy + (sv * s.dy).and(vm);
    }
    (fx.get(), fy.get())
}

/// The Morris factor mⱼ η / (ρᵢ ρⱼ) · f · r² / (r² + ε) of the lanes' pairs, as
/// `viscosity_morris1997::morris_acceleration` (r² as r·r).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn morris4<L: Lane>(m_j: L, eta_sum: L, rho_i: L, rho_j: L, f: L, r: L, eps: L::E) -> L {
    let r2 = r * r;
    m_j * eta_sum / (rho_i * rho_j) * f * r2 / (r2 + L::splat(eps))
}

/// The Riemann pressure of the lanes' pairs, as `riemann_zhang2017::riemann_pressure`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn riemann4<L: Lane>(
    d: &PressureInput<L::E>,
    s: &Step<L>,
    kj: L::K,
    (rho_i, p_i, vxi, vyi): (L, L, L, L),
    (rho_j, p_j): (L, L),
    speed_i: L,
    u: Option<(L, L)>,
) -> L {
    let zero = cst::<L>(0.0);
    let (vxj, vyj) = u.unwrap_or_else(|| (L::load(d.ux, &s.j), L::load(d.uy, &s.j)));
    let speed_j = L::splat(d.speed[0])
        .blend(L::splat(d.speed[1]), L::widen(L::k_eq(kj, L::k_splat(1))))
        .blend(L::splat(d.speed[2]), L::widen(L::k_eq(kj, L::k_splat(2))));
    let c = cst::<L>(0.5) * (speed_i + speed_j);
    let ex = s.dx / s.r;
    let ey = s.dy / s.r;
    let ul = -(ex * vxi + ey * vyi);
    let ur = -(ex * vxj + ey * vyj);
    let zl = rho_i * c;
    let zr = rho_j * c;
    let du = ul - ur;
    let beta = (cst::<L>(3.0) * (du / c).max(zero)).min(cst::<L>(1.0));
    (zl * p_j + zr * p_i + zl * zr * du * beta) / (zl + zr)
}

/// The normal fluid's extra force terms of pass 5 (see `passes::forces`), by lanes.
pub struct NormalTerms<E, S, G> {
    /// Viscosity over the normal fluid's own pairs: (ν, share ρn/ρ, the Morris ε = 0.01 h²).
    pub species_viscosity: Option<(E, E, E)>,
    /// Viscosity over every pair (the single fluid): (2μ, ε).
    pub all_pairs_viscosity: Option<(E, E)>,
    /// The transport velocity's background pressure p_t.
    pub transport: Option<E>,
    /// The rotational force's spin ω0 (its coefficient is applied by the caller).
    pub spin: Option<E>,
    /// Pass 2's reaction share (share_x, share_y) of particle j, when mutual friction is on.
    pub share: Option<S>,
    /// The walls' normal-only ghost velocity of particle j.
    pub ghost_n: G,
}

impl<E, S, G> NormalTerms<E, S, G> {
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
    /// Pass 5's sums of the lane normal particles `il`: the pressure sums of
    /// [`pressure_force4`], the Morris viscosity over the species' pairs, the rotational force's
    /// curl, the mutual friction's reaction and the transport velocity's b, each in the scalar
    /// pass's order. Returns (fx, fy, avx, avy, cx, cy, gx, gy, tbx, tby).
    ///
    /// # Safety
    /// The CPU must have AVX2 ([`available`]).
    pub unsafe fn normal_force4<L, S, G> [L: Lane, S: Fn(usize) -> (L::E, L::E), G: Fn(usize) -> (L::E, L::E)](g: &Geo<L::E>, d: &PressureInput<L::E>, t: &NormalTerms<L::E, S, G>, mass: &[L::E], sigma: L::E, il: L::A<usize>) -> [L::A<L::E>; 10] => normal_force4_body
}

/// [`normal_force4`]'s body: the kernel specialised to the term sets that the scenes use (the
/// single-fluid cavity's, the two-fluid cylinder's), so that the compiler keeps only their
/// values live across the loop; any other set runs the kernel that tests every term.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn normal_force4_body<
    L: Lane,
    S: Fn(usize) -> (L::E, L::E),
    G: Fn(usize) -> (L::E, L::E),
>(
    g: &Geo<L::E>,
    d: &PressureInput<L::E>,
    t: &NormalTerms<L::E, S, G>,
    mass: &[L::E],
    sigma: L::E,
    il: L::A<usize>,
) -> [L::A<L::E>; 10] {
    const CAVITY: u8 = RIEMANN | ALL_PAIRS | TRANSPORT;
    const TWO_FLUID: u8 = RIEMANN | INTERFACE | SPECIES | SPIN | SHARE;
    match d.mask() | t.mask() {
        CAVITY => normal_force4_terms::<L, S, G, CAVITY>(g, d, t, mass, sigma, il),
        TWO_FLUID => normal_force4_terms::<L, S, G, TWO_FLUID>(g, d, t, mass, sigma, il),
        _ => normal_force4_terms::<L, S, G, ANY>(g, d, t, mass, sigma, il),
    }
}

/// [`normal_force4`]'s loop for the terms `M` may hold (a bit set; each present term is still
/// tested at run time, so `ANY` serves every scene).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn normal_force4_terms<
    L: Lane,
    S: Fn(usize) -> (L::E, L::E),
    G: Fn(usize) -> (L::E, L::E),
    const M: u8,
>(
    g: &Geo<L::E>,
    d: &PressureInput<L::E>,
    t: &NormalTerms<L::E, S, G>,
    mass: &[L::E],
    sigma: L::E,
    il: L::A<usize>,
) -> [L::A<L::E>; 10] {
    assert!(mass.len() >= g.x.len());
    let lane = LaneParticles::<L>::new(g, d, 0, &il);
    let walk = Walk::<L>::new(g, il);
    let zero = cst::<L>(0.0);
    let one = cst::<L>(1.0);
    let (rho_i, vxi, vyi) = (lane.rho, lane.vx, lane.vy);
    let sf = L::k_splat(1);
    let rho_hat_i = t
        .species_viscosity
        .filter(|_| M & SPECIES != 0)
        .map(|(_, share, _)| rho_i * L::splat(share));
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
        } = pressure_pair4::<L, M>(d, &lane, &s, t.all_pairs_viscosity.is_some());
        let vm = L::widen(s.valid);
        let is_wall = L::widen(L::k_eq(kj, L::k_splat(2)));
        let is_sf = L::widen(L::k_eq(kj, sf));
        let vol_i2 = lane.vol2;
        acc[0] = acc[0] + (sv * dx).and(vm);
        acc[1] = acc[1] + (sv * dy).and(vm);
        if let Some(p_t) = t.transport.filter(|_| M & TRANSPORT != 0) {
            // −(Vi² + Vj²) p_t f (dx, dy)
            let st = -(vol_i2 + vol_j * vol_j) * L::splat(p_t) * f;
            acc[8] = acc[8] + (st * dx).and(vm);
            acc[9] = acc[9] + (st * dy).and(vm);
        }
        if let Some((eta_sum, eps)) = t.all_pairs_viscosity.filter(|_| M & ALL_PAIRS != 0) {
            let m_j = L::load(mass, &s.j);
            let (vxj, vyj) = u.unwrap_or_else(|| (L::load(d.ux, &s.j), L::load(d.uy, &s.j)));
            let es = L::splat(eta_sum);
            let sm = morris4(m_j, es, rho_i, rho_j, f, r, eps);
            let ax = sm * (vxi - vxj);
            let ay = sm * (vyi - vyj);
            acc[2] = acc[2] + ax.and(vm);
            acc[3] = acc[3] + ay.and(vm);
        }
        if let (Some((nu, share, eps)), Some(rho_hat_i)) =
            (t.species_viscosity.filter(|_| M & SPECIES != 0), rho_hat_i)
        {
            // (η sum, ρi, ρj, velocity of j) of the pair, by kind: a superfluid neighbour adds
            // exact zeros
            let m_j = L::load(mass, &s.j);
            // a wall's velocity here is its normal-only ghost velocity (below)
            let (vxj, vyj) = (L::load(d.vx, &s.j), L::load(d.vy, &s.j));
            let gn = L::arr(|l| (t.ghost_n)(at(&s.j, l)));
            let gnx = L::set(L::arr(|l| at(&gn, l).0).as_ref());
            let gny = L::set(L::arr(|l| at(&gn, l).1).as_ref());
            let nuv = L::splat(nu);
            let rj = rho_j * L::splat(share);
            let es = (nuv * (rho_hat_i + rj))
                .blend((nuv + nuv) * rho_j, is_wall)
                .blend(zero, is_sf);
            let ri = rho_hat_i.blend(rho_j, is_wall);
            let rjj = rj.blend(rho_j, is_wall);
            let ux = vxj.blend(gnx, is_wall);
            let uy = vyj.blend(gny, is_wall);
            let sm = morris4(m_j, es, ri, rjj, f, r, eps);
            let ax = sm * (vxi - ux);
            let ay = sm * (vyi - uy);
            acc[2] = acc[2] + ax.and(vm);
            acc[3] = acc[3] + ay.and(vm);
        }
        if let Some(spin) = t.spin.filter(|_| M & SPIN != 0) {
            let sp = L::splat(spin);
            let spin_sum = sp + sp.blend(zero, is_sf);
            let sc = vol_j * f * spin_sum;
            acc[4] = acc[4] + (sc * dy).and(vm);
            acc[5] = acc[5] + (-sc * dx).and(vm);
        }
        if let Some(share) = t.share.as_ref().filter(|_| M & SHARE != 0) {
            let w = w(r, d.inv_h, sigma) * one.and(is_sf);
            let sh = L::arr(|l| share(at(&s.j, l)));
            let shx = L::set(L::arr(|l| at(&sh, l).0).as_ref());
            let shy = L::set(L::arr(|l| at(&sh, l).1).as_ref());
            acc[6] = acc[6] + (shx * w).and(vm);
            acc[7] = acc[7] + (shy * w).and(vm);
        }
    }
    acc.map(|a| a.get())
}
