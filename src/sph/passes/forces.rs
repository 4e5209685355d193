//! Pass 5: every acceleration of a fluid particle in one sum over its neighbours, in this order of
//! accumulation (each term keeps its own sum; they are added in the order listed):
//!
//! 1. pressure, Hu & Adams 2006 with p̃ᵢⱼ, or the Riemann solver of Zhang, Hu & Adams 2017 for
//!    pairs closer than dp; plus the interface pressure k·p0 between unlike fluid particles;
//! 2. viscosity, Morris 1997, on normal particles (the pairs SPEC §3 picks: see [`Viscosity`]);
//! 3. the transport-velocity acceleration b (Adami 2013), when on;
//! 4. the rotational force 2ηr/ρn ∇×ω on normal particles (Tsuzuki 2021 Eq. 8), when on;
//! 5. the thermomechanical force ±σ∇T (Tsuzuki 2021 Eq. 6, difference form), when on;
//! 6. the Hu–Adams surface force from the stresses of pass 4, when on;
//! 7. mutual friction (Tsuzuki 2021 Eqs. 9–10): a normal particle gathers the reaction
//!    Σᵢ gᵢ Wᵢⱼ/mⱼ of its superfluid neighbours from the shares of pass 2, and adds it with its own
//!    friction (zero: only the superfluid has one, from pass 2).

use super::pressure::PressureOut;
use super::{lanes, Gather, View};
use crate::sph::params::SolverParams;
use crate::sph::real::Real;
use crate::sph::state::Kind;
use crate::sph::terms::pressure_hu_adams2006::{inter_particle_pressure, pressure_force_pair};
use crate::sph::terms::riemann_zhang2017::riemann_pressure;
use crate::sph::terms::rotational_viscosity_tsuzuki2021::curl_pair;
use crate::sph::terms::surface_tension_hu_adams2006::{surface_force_pair, Stress};
use crate::sph::terms::thermomechanical_tsuzuki2021::temperature_gradient_pair;
use crate::sph::terms::transport_velocity_adami2013::transport_velocity_pair;
use crate::sph::terms::viscosity_morris1997::{morris_acceleration, species_density};

/// Which pairs of a normal particle are viscous, with which densities.
#[derive(Clone, Copy, Debug)]
pub enum Viscosity<T> {
    /// Inviscid.
    Off,
    /// Every neighbour, μ = ρ ν with ρ the normal fluid's rest density: `eta_sum` = 2μ. The
    /// single fluid, and `two_fluid.viscosity_pairs = "all"`.
    AllPairs { eta_sum: T },
    /// The normal fluid's own viscosity over its own neighbours (SPEC §3):
    /// mⱼ ν (1/ρ̂ᵢ + 1/ρ̂ⱼ) with ρ̂ = ρ · share (ρn/ρ) against normal neighbours; against a wall
    /// particle 2ν Vw with the wall's own volume and the normal-only ghost velocity.
    Species { nu: T, share: T },
}

/// (η sum, ρi, ρj, velocity of j) of the viscous pair i–j for the Morris sum, by selects on
/// the neighbour's kind (the species are drawn at random): a superfluid neighbour gets a zero η
/// sum, so it adds exact zeros. `rho_hat_i` is i's species density, (vxj, vyj) the velocity j
/// shows (a wall's ghost velocity for the single fluid).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn viscous_pair<T: Real>(
    viscosity: Viscosity<T>,
    ghost_n: &[(T, T)],
    rho_i: T,
    rho_hat_i: T,
    kj: Kind,
    j: usize,
    rho_j: T,
    vxj: T,
    vyj: T,
) -> Option<(T, T, T, T, T)> {
    match viscosity {
        Viscosity::Off => None,
        Viscosity::AllPairs { eta_sum } => Some((eta_sum, rho_i, rho_j, vxj, vyj)),
        Viscosity::Species { nu, share } => {
            let wall = kj == Kind::Wall;
            let rj = species_density(rho_j, share);
            let (gx, gy) = ghost_n[j];
            let es = select(
                kj == Kind::Superfluid,
                T::zero(),
                select(wall, (nu + nu) * rho_j, nu * (rho_hat_i + rj)),
            );
            Some((
                es,
                select(wall, rho_j, rho_hat_i),
                select(wall, rho_j, rj),
                select(wall, gx, vxj),
                select(wall, gy, vyj),
            ))
        }
    }
}

/// The normal fluid's viscous acceleration alone, for `sph.viscous_substeps` > 1: term 2 of
/// [`Forces`] over the same pairs, at the velocities the previous sub-step left (the force pass
/// then runs with [`Viscosity::Off`]).
pub struct ViscousSubstep<'a, T> {
    pub viscosity: Viscosity<T>,
    /// 0.01 h² of the Morris denominator.
    pub eps: T,
    /// The wall's ghost velocity for the normal fluid's viscosity (pass 3).
    pub ghost_n: &'a [(T, T)],
    /// A little more than (2h)²: beyond it every kernel gradient is exactly zero.
    pub beyond2: T,
}

impl<'a, T: Real> ViscousSubstep<'a, T> {
    /// The pass for a scene's viscosity; `ghost_n` is pass 3's output.
    pub fn new(params: &SolverParams, ghost_n: &'a [(T, T)]) -> Self {
        ViscousSubstep {
            viscosity: Viscosity::of(params),
            eps: T::c(0.01 * params.h * params.h),
            ghost_n,
            beyond2: T::c(4.0 * params.h * params.h * (1.0 + 1e-3)),
        }
    }
}

impl<T: Real> ViscousSubstep<'_, T> {
    /// The viscous pairs of normal particle i: writes each pair's neighbour j and Morris
    /// coefficient s (the acceleration is Σ s (vᵢ − uⱼ), uⱼ the velocity j shows: its own, or a
    /// wall's ghost velocity, [`ViscousSubstep::shown`]), in pair order, skipping the pairs whose
    /// s is zero (superfluid neighbours, candidates beyond 2h), and returns their number. The
    /// coefficients read positions and densities only, so the sub-steps of one step share them.
    /// `j_out` and `s_out` hold at least the particle's candidate count.
    pub fn row(&self, v: &View<'_, T>, i: usize, j_out: &mut [u32], s_out: &mut [T]) -> usize {
        let (p, k) = (v.p, v.kernel);
        let n = p.len();
        let (rho, mass, kind) = (&p.rho[..n], &p.mass[..n], &p.kind[..n]);
        let rho_i = p.rho[i];
        let rho_hat_i = self.viscosity.density(rho_i);
        let zero = T::zero();
        let species = matches!(self.viscosity, Viscosity::Species { .. });
        // 1: the candidates that can give a nonzero s (not beyond the support; in the species'
        // viscosity, not superfluid), kept in order without a branch per candidate (a normal
        // particle's neighbours are mostly superfluid, in no order the branch predictor sees),
        // their r² in s_out
        let mut kept = 0;
        v.pairs(i, |q| {
            let j = q.j.min(n - 1);
            j_out[kept] = j as u32;
            s_out[kept] = q.r2;
            kept += usize::from(q.r2 < self.beyond2 && !(species && kind[j] == Kind::Superfluid));
        });
        // 2: their coefficients, the zeros dropped (slot `count` ≤ m is read before it is written)
        let mut count = 0;
        for m in 0..kept {
            let (j, r2) = (j_out[m] as usize, s_out[m]);
            let pair = viscous_pair(
                self.viscosity,
                self.ghost_n,
                rho_i,
                rho_hat_i,
                kind[j],
                j,
                rho[j],
                zero,
                zero,
            );
            if let Some((es, ri, rj, _, _)) = pair {
                let r = r2.sqrt();
                // morris_acceleration's coefficient, with a unit velocity difference
                let (s, _) = morris_acceleration(
                    mass[j],
                    es,
                    ri,
                    rj,
                    k.grad_factor(r),
                    r * r,
                    self.eps,
                    T::one(),
                    zero,
                );
                j_out[count] = j as u32;
                s_out[count] = s;
                count += usize::from(s != zero);
            }
        }
        count
    }

    /// The velocity particle j shows in the viscous sum: a wall's ghost velocity (pass 3's
    /// normal-only one for the species' viscosity, the Adami one in `gx, gy` for all pairs), a
    /// fluid particle's own.
    #[inline(always)]
    pub fn shown(&self, p: &crate::sph::state::Particles<T>, j: usize) -> (T, T) {
        match (p.kind[j], self.viscosity) {
            (Kind::Wall, Viscosity::Species { .. }) => self.ghost_n[j],
            (Kind::Wall, _) => (p.gx[j], p.gy[j]),
            _ => (p.vx[j], p.vy[j]),
        }
    }

    /// The acceleration Σ s (vᵢ − uⱼ) of one row at the current velocities.
    #[inline(always)]
    pub fn apply_row(
        &self,
        p: &crate::sph::state::Particles<T>,
        i: usize,
        js: &[u32],
        ss: &[T],
    ) -> (T, T) {
        let (vxi, vyi) = (p.vx[i], p.vy[i]);
        let (mut ax, mut ay) = (T::zero(), T::zero());
        for (&j, &s) in js.iter().zip(ss) {
            let (ux, uy) = self.shown(p, j as usize);
            ax += s * (vxi - ux);
            ay += s * (vyi - uy);
        }
        (ax, ay)
    }
}

impl<T: Real> Gather<T> for ViscousSubstep<'_, T> {
    type Out = (T, T);

    fn gathers(&self, kind: Kind) -> bool {
        kind == Kind::Normal && !matches!(self.viscosity, Viscosity::Off)
    }

    /// [`ViscousSubstep::row`] then [`ViscousSubstep::apply_row`]: the force pass's viscous
    /// term bit for bit (the skipped pairs add exact zeros there).
    fn gather(&self, v: &View<'_, T>, i: usize) -> (T, T) {
        let m = v.nb.stride.max(1);
        let (mut js, mut ss) = (vec![0u32; m], vec![T::zero(); m]);
        let c = self.row(v, i, &mut js, &mut ss);
        self.apply_row(v.p, i, &js[..c], &ss[..c])
    }
}

impl<T: Real> Viscosity<T> {
    /// The density ρ̂ᵢ that particle i carries in this viscous sum: its species density in
    /// `Species`, its own otherwise.
    #[inline(always)]
    fn density(self, rho_i: T) -> T {
        match self {
            Viscosity::Species { share, .. } => species_density(rho_i, share),
            _ => rho_i,
        }
    }

    /// The viscosity a scene's parameters ask for (SPEC §3).
    pub fn of(params: &SolverParams) -> Self {
        let tf = params.two_fluid.as_ref();
        let eta = T::c(super::rest_densities::<f64>(params)[Kind::Normal as usize] * params.nu);
        if params.nu <= 0.0 {
            Viscosity::Off
        } else if tf.is_none_or(|t| t.viscosity_all_pairs) {
            Viscosity::AllPairs { eta_sum: eta + eta }
        } else {
            let t = tf.expect("two-fluid");
            Viscosity::Species {
                nu: T::c(params.nu),
                share: T::c(t.rho_n / (t.rho_s + t.rho_n)),
            }
        }
    }
}

/// The force pass's constants and the inputs of earlier passes it reads.
pub struct Forces<'a, T> {
    /// Sum the pressure and viscous terms (off only to evaluate other terms alone, in tests).
    pub base: bool,
    /// Sound speed by kind (for the Riemann solver).
    pub speed: [T; 3],
    /// Pairs closer than dp (and farther than `tiny`) use the Riemann pressure, when `riemann`.
    pub riemann: bool,
    pub dp: T,
    pub tiny: T,
    /// Extra pressure k·p0 of unlike fluid pairs; zero = none.
    pub interface: T,
    pub viscosity: Viscosity<T>,
    /// 0.01 h² of the Morris denominator.
    pub eps: T,
    /// The wall's ghost velocity for the normal fluid's viscosity (pass 3).
    pub ghost_n: &'a [(T, T)],
    /// Transport-velocity background pressure p_t, when on.
    pub transport: Option<T>,
    /// (2ηr/ρn, spin ω0 of normal and wall particles), when the rotational force is on.
    pub rotational: Option<(T, T)>,
    /// (dT/dx, σ on the superfluid, −σ ρs/ρn on the normal fluid), when a gradient is set.
    pub thermomechanical: Option<(T, T, T)>,
    /// Surface stresses of pass 4, when surface tension is on.
    pub surface: Option<&'a [Stress<T>]>,
    /// Pass 2's friction and reaction shares, when mutual friction is on.
    pub friction: Option<&'a [PressureOut<T>]>,
    /// The velocity each particle shows its neighbours in the Riemann pressure and the single
    /// fluid's viscosity (a wall's ghost velocity, a fluid particle's own), x and y: the lanes
    /// read it in one load where the gather selects by kind. The lanes serve only with it.
    pub shown: Option<(&'a [T], &'a [T])>,
}

impl<'a, T: Real> Forces<'a, T> {
    /// The pass for a scene: every term the parameters turn on. `friction` (when mutual friction
    /// is on), `ghost_n` and `surface` are the outputs of passes 2, 3 and 4.
    pub fn new(
        params: &SolverParams,
        friction: Option<&'a [PressureOut<T>]>,
        ghost_n: &'a [(T, T)],
        surface: Option<&'a [Stress<T>]>,
    ) -> Self {
        let tf = params.two_fluid.as_ref();
        // with sub-steps the viscosity is a pass of its own ([`ViscousSubstep`])
        let viscosity = if params.viscous_substeps > 1 {
            Viscosity::Off
        } else {
            Viscosity::of(params)
        };
        Forces {
            base: true,
            speed: match tf {
                Some(t) => t.sound_speed.map(T::c),
                None => [T::c(params.c0); 3],
            },
            riemann: params.riemann,
            dp: T::c(params.dp),
            tiny: T::c(1e-9 * params.dp),
            interface: T::c(tf.map_or(0.0, |t| t.interface_pressure)),
            viscosity,
            eps: T::c(0.01 * params.h * params.h),
            ghost_n,
            transport: (params.transport_pressure > 0.0).then(|| T::c(params.transport_pressure)),
            rotational: tf.and_then(|t| t.rotational.map(|c| (T::c(c), T::c(t.spin)))),
            thermomechanical: tf.and_then(|t| {
                t.thermomechanical
                    .map(|(g, sigma)| (T::c(g), T::c(sigma), -T::c(sigma * (t.rho_s / t.rho_n))))
            }),
            surface,
            friction,
            shown: None,
        }
    }
}

/// `a` where `c`, else `b`, written so that the compiler can blend instead of branch.
#[inline(always)]
fn select<T: Real>(c: bool, a: T, b: T) -> T {
    if c {
        a
    } else {
        b
    }
}

/// One particle's running sums, one pair per term.
#[derive(Clone, Copy, Debug, Default)]
struct Sums<T> {
    fx: T,
    fy: T,
    avx: T,
    avy: T,
    tbx: T,
    tby: T,
    cx: T,
    cy: T,
    tx: T,
    ty: T,
    sfx: T,
    sfy: T,
    gx: T,
    gy: T,
}

/// One fluid particle's accelerations.
#[derive(Clone, Copy, Debug, Default)]
pub struct Accel<T> {
    /// Every term (cm/s²).
    pub ax: T,
    pub ay: T,
    /// Transport-velocity acceleration b.
    pub bx: T,
    pub by: T,
}

impl<T: Real> Gather<T> for Forces<'_, T> {
    type Out = Accel<T>;

    fn gathers(&self, kind: Kind) -> bool {
        kind.is_fluid()
    }

    /// Dispatches to the sum compiled for this particle's terms: a normal particle has viscosity,
    /// the rotational force and the friction reaction, a superfluid one none of them. Terms a sum does not have
    /// cost it nothing (their accumulators would otherwise fill the registers and spill).
    #[inline]
    fn gather(&self, v: &View<'_, T>, i: usize) -> Accel<T> {
        let ki = v.p.kind[i];
        let normal = ki == Kind::Normal;
        let visc = normal && self.base && !matches!(self.viscosity, Viscosity::Off);
        let rot = normal && self.rotational.is_some();
        let fric = normal && self.friction.is_some();
        let extra =
            self.transport.is_some() || self.thermomechanical.is_some() || self.surface.is_some();
        macro_rules! sum {
            ($($v:literal, $r:literal, $f:literal, $e:literal);*) => {
                match (visc, rot, fric, extra) {
                    $(($v, $r, $f, $e) => self.sum::<$v, $r, $f, $e>(v, i),)*
                }
            };
        }
        sum!(
            false, false, false, false; false, false, false, true;
            false, false, true, false; false, false, true, true;
            false, true, false, false; false, true, false, true;
            false, true, true, false; false, true, true, true;
            true, false, false, false; true, false, false, true;
            true, false, true, false; true, false, true, true;
            true, true, false, false; true, true, false, true;
            true, true, true, false; true, true, true, true
        )
    }
}

impl<T: Real> Forces<'_, T> {
    /// The sum of particle i with viscosity (`VISC`), the rotational force (`ROT`), the
    /// mutual-friction reaction (`FRIC`) and the rarer terms (`EXTRA`: transport velocity, thermomechanical,
    /// surface force) compiled in or out.
    #[inline(always)]
    fn sum<const VISC: bool, const ROT: bool, const FRIC: bool, const EXTRA: bool>(
        &self,
        v: &View<'_, T>,
        i: usize,
    ) -> Accel<T> {
        let (p, k) = (v.p, v.kernel);
        let zero = T::zero();
        let (rho_i, p_i, vol_i) = (p.rho[i], p.p[i], p.vol[i]);
        let ki = p.kind[i];
        let (vxi, vyi) = (p.vx[i], p.vy[i]);
        // superfluid particles are inviscid
        let viscosity = if VISC { self.viscosity } else { Viscosity::Off };
        let rho_hat_i = viscosity.density(rho_i);
        let has_interface = self.interface > zero;
        let rotational = self.rotational.filter(|_| ROT);
        let spin_of = |kj: Kind, spin: T| if kj == Kind::Superfluid { zero } else { spin };
        let reaction = self.friction.filter(|_| FRIC);
        let stress_i = self.surface.map(|s| s[i]);
        let (mut fx, mut fy) = (zero, zero);
        let (mut avx, mut avy) = (zero, zero);
        let (mut tbx, mut tby) = (zero, zero);
        let (mut cx, mut cy) = (zero, zero);
        let (mut tx, mut ty) = (zero, zero);
        let (mut sfx, mut sfy) = (zero, zero);
        let (mut gx, mut gy) = (zero, zero);
        // every index below is < n (the lists hold particle indices): one test of j, not one
        // per array
        let n = p.len();
        let kind = &p.kind[..n];
        let (vol, rho, pr, mass) = (&p.vol[..n], &p.rho[..n], &p.p[..n], &p.mass[..n]);
        let (vx, vy, wx, wy) = (&p.vx[..n], &p.vy[..n], &p.gx[..n], &p.gy[..n]);
        let ghost_n = self.ghost_n;
        let reaction = reaction.map(|s| &s[..n]);
        v.pairs(i, |q| {
            // < n already (the lists hold particle indices); the clamp tells the compiler so,
            // and every load below goes without a bounds test
            let j = q.j.min(n - 1);
            let (dx, dy) = (q.dx, q.dy);
            let r = q.r2.sqrt();
            let f = k.grad_factor(r);
            let kj = kind[j];
            let vol_j = vol[j];
            if self.base {
                let (rho_j, p_j, m_j) = (rho[j], pr[j], mass[j]);
                let (vxj, vyj) = if kj == Kind::Wall {
                    (wx[j], wy[j])
                } else {
                    (vx[j], vy[j])
                };
                let mut pt = if self.riemann && r < self.dp && r > self.tiny {
                    let c = T::c(0.5) * (self.speed[ki as usize] + self.speed[kj as usize]);
                    riemann_pressure(rho_i, p_i, vxi, vyi, rho_j, p_j, vxj, vyj, dx, dy, r, c)
                } else {
                    inter_particle_pressure(rho_i, p_i, rho_j, p_j)
                };
                if has_interface {
                    pt += select(kj != ki && kj != Kind::Wall, self.interface, zero);
                }
                let (a, b) = pressure_force_pair(vol_i, vol_j, pt, f, dx, dy);
                fx += a;
                fy += b;
                if let Some(p_t) = self.transport.filter(|_| EXTRA) {
                    let (a, b) = transport_velocity_pair(vol_i, vol_j, p_t, f, dx, dy);
                    tbx += a;
                    tby += b;
                }
                let pair =
                    viscous_pair(viscosity, ghost_n, rho_i, rho_hat_i, kj, j, rho_j, vxj, vyj);
                if let Some((es, ri, rj, ux, uy)) = pair {
                    let (a, b) = morris_acceleration(
                        m_j,
                        es,
                        ri,
                        rj,
                        f,
                        r * r,
                        self.eps,
                        vxi - ux,
                        vyi - uy,
                    );
                    avx += a;
                    avy += b;
                }
            }
            if let Some((_, spin)) = rotational {
                let (a, b) = curl_pair(vol_j, f, dx, dy, spin + spin_of(kj, spin));
                cx += a;
                cy += b;
            }
            if let Some((g, _, _)) = self.thermomechanical.filter(|_| EXTRA) {
                // Tⱼ − Tᵢ = g (xⱼ − xᵢ) = −g dx
                let (a, b) = temperature_gradient_pair(vol_j, -g * dx, f, dx, dy);
                tx += a;
                ty += b;
            }
            if let (Some(s), Some(si), true) = (self.surface, stress_i, EXTRA) {
                if kj.is_fluid() {
                    let (a, b) = surface_force_pair(vol_i, si, vol_j, s[j], f, dx, dy);
                    sfx += a;
                    sfy += b;
                }
            }
            if let Some(shares) = reaction {
                // W times 1 or 0 (W ≥ 0, so exactly W or +0): no branch on the random kind
                let w = k.w(r) * T::c(f64::from(u8::from(kj == Kind::Superfluid)));
                let g = &shares[j];
                gx += g.share_x * w;
                gy += g.share_y * w;
            }
        });
        let sums = Sums {
            fx,
            fy,
            avx,
            avy,
            tbx,
            tby,
            cx,
            cy,
            tx,
            ty,
            sfx,
            sfy,
            gx,
            gy,
        };
        self.finish::<FRIC>(v, i, sums)
    }

    /// A particle's accelerations from its sums (each term's own, added in the listed order).
    #[inline(always)]
    fn finish<const FRIC: bool>(&self, v: &View<'_, T>, i: usize, s: Sums<T>) -> Accel<T> {
        let p = v.p;
        let zero = T::zero();
        let (m_i, ki) = (p.mass[i], p.kind[i]);
        let (mut ax, mut ay) = (s.fx / m_i + s.avx, s.fy / m_i + s.avy);
        if let Some((coef, _)) = self.rotational {
            // zero on superfluid particles (added all the same, as a sum of separate passes did)
            ax += coef * s.cx;
            ay += coef * s.cy;
        }
        if let Some((_, s_s, s_n)) = self.thermomechanical {
            let sigma = if ki == Kind::Superfluid { s_s } else { s_n };
            ax += sigma * s.tx;
            ay += sigma * s.ty;
        }
        if self.surface.is_some() {
            ax += s.sfx / m_i;
            ay += s.sfy / m_i;
        }
        if let Some(fr) = self.friction {
            // the reaction (normal particles) and the particle's own friction (superfluid ones)
            let (rx, ry) = if FRIC {
                (s.gx / m_i, s.gy / m_i)
            } else {
                (zero, zero)
            };
            ax += rx + fr[i].fax;
            ay += ry + fr[i].fay;
        }
        let (bx, by) = if self.transport.is_some() {
            (s.tbx / m_i, s.tby / m_i)
        } else {
            (zero, zero)
        };
        Accel { ax, ay, bx, by }
    }
}

impl<T: Real> Forces<'_, T> {
    /// Whether [`Forces::gather_lanes`] serves particles of kind `kind` in this pass, where
    /// [`lanes::available`]: the fluid kinds, in a scene without a temperature gradient or
    /// surface tension (and, for the superfluid, without the transport velocity).
    pub fn lanes_serve(&self, kind: Kind) -> bool {
        // the normal fluid's lanes also sum the transport velocity and the viscosity over all
        // pairs (the single fluid's terms)
        let transport = self.transport.is_some() && kind != Kind::Normal;
        let extra = transport || self.thermomechanical.is_some() || self.surface.is_some();
        kind.is_fluid() && self.base && !extra && self.shown.is_some() && lanes::available::<T>()
    }

    /// The gathers of the particles `il` (N = [`lanes::width`] of them, as many as `out` holds)
    /// of kind `kind`, one that [`Forces::lanes_serve`], in SIMD lanes: equal to
    /// [`Gather::gather`] of each bit for bit. `kind32` holds the kinds as i32.
    pub fn gather_lanes(
        &self,
        v: &View<'_, T>,
        kind32: &[i32],
        kind: Kind,
        il: &[usize],
        out: &mut [Accel<T>],
    ) {
        assert!(self.lanes_serve(kind));
        assert!(il.len() == lanes::width::<T>() && out.len() == il.len());
        assert!(il.iter().all(|&i| v.p.kind[i] == kind));
        #[cfg(target_arch = "x86_64")]
        {
            let p = v.p;
            let (inv_h, sigma) = v.kernel.constants();
            let (ux, uy) = self.shown.expect("lanes_serve");
            let input = lanes::PressureInput {
                kind: kind32,
                vol: &p.vol,
                rho: &p.rho,
                p: &p.p,
                vx: &p.vx,
                vy: &p.vy,
                ux,
                uy,
                inv_h,
                grad: sigma * T::c(0.25) * inv_h * inv_h,
                riemann: self.riemann,
                dp: self.dp,
                tiny: self.tiny,
                speed: self.speed,
                interface: self.interface,
            };
            use lanes::Lane;
            let il = T::Lane::arr(|l| il[l]);
            if kind == Kind::Normal {
                return self.normal_lanes(v, &input, sigma, il, out);
            }
            // SAFETY: AVX2 is present (lanes_serve, asserted above)
            let (fx, fy) = unsafe {
                lanes::pressure_force4::<T::Lane>(&lanes::geo(v), &input, kind as i32, il)
            };
            for (l, o) in out.iter_mut().enumerate() {
                let sums = Sums {
                    fx: fx.as_ref()[l],
                    fy: fy.as_ref()[l],
                    ..Sums::default()
                };
                *o = self.finish::<false>(v, il.as_ref()[l], sums);
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        unreachable!("no lanes on this target: {kind32:?} {out:?}");
    }

    /// [`Forces::gather_lanes`] of the lanes' normal particles.
    #[cfg(target_arch = "x86_64")]
    fn normal_lanes(
        &self,
        v: &View<'_, T>,
        input: &lanes::PressureInput<T>,
        sigma: T,
        il: <T::Lane as lanes::Lane>::A<usize>,
        out: &mut [Accel<T>],
    ) {
        let p = v.p;
        let species_viscosity = match self.viscosity {
            Viscosity::Species { nu, share } => Some((nu, share, self.eps)),
            _ => None,
        };
        let all_pairs_viscosity = match self.viscosity {
            Viscosity::AllPairs { eta_sum } => Some((eta_sum, self.eps)),
            _ => None,
        };
        let ghost_n = self.ghost_n;
        let shares = self.friction;
        let terms = lanes::NormalTerms {
            species_viscosity,
            all_pairs_viscosity,
            transport: self.transport,
            spin: self.rotational.map(|(_, spin)| spin),
            share: shares.map(|s| move |j: usize| (s[j].share_x, s[j].share_y)),
            ghost_n: |j: usize| ghost_n[j],
        };
        // SAFETY: AVX2 is present (lanes_serve, asserted by the caller)
        let s = unsafe {
            lanes::normal_force4::<T::Lane, _, _>(&lanes::geo(v), input, &terms, &p.mass, sigma, il)
        };
        for (l, o) in out.iter_mut().enumerate() {
            let t = |a: usize| s[a].as_ref()[l];
            let sums = Sums {
                fx: t(0),
                fy: t(1),
                avx: t(2),
                avy: t(3),
                cx: t(4),
                cy: t(5),
                gx: t(6),
                gy: t(7),
                tbx: t(8),
                tby: t(9),
                ..Sums::default()
            };
            let i = il.as_ref()[l];
            *o = if self.friction.is_some() {
                self.finish::<true>(v, i, sums)
            } else {
                self.finish::<false>(v, i, sums)
            };
        }
    }
}
