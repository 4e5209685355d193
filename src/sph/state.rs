//! Particle state as structure-of-arrays, the layout shared by every backend.

use super::real::Real;

/// What a particle is. Wall particles are normal fluid (paper §5.1) that the integrator does not move
/// freely.
#[repr(u8)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// Normal-fluid particle (the only fluid kind of a single-fluid scene).
    Normal = 0,
    /// Superfluid particle.
    Superfluid = 1,
    /// Ghost wall particle with a prescribed motion.
    Wall = 2,
}

impl Kind {
    pub fn is_fluid(self) -> bool {
        self != Kind::Wall
    }
}

/// Structure-of-arrays particle state. Every array has one entry per particle, fluid first or
/// interleaved (the neighbour sort reorders them); `id` keeps the original index.
#[derive(Clone, Debug, Default)]
pub struct Particles<T> {
    pub id: Vec<u32>,
    pub kind: Vec<Kind>,
    /// Position (cm).
    pub x: Vec<T>,
    pub y: Vec<T>,
    /// Velocity (cm/s). For walls: the prescribed wall velocity.
    pub vx: Vec<T>,
    pub vy: Vec<T>,
    /// Acceleration (cm/s²). For walls: the prescribed wall acceleration.
    pub ax: Vec<T>,
    pub ay: Vec<T>,
    /// Mass per unit length (g/cm).
    pub mass: Vec<T>,
    /// Density (g/cm³).
    pub rho: Vec<T>,
    /// Pressure (dyn/cm²).
    pub p: Vec<T>,
    /// Volume m/ρ (cm² per unit length), refreshed with the density every step.
    pub vol: Vec<T>,
    /// Ghost velocity of wall particles for the no-slip condition, 2v_w − ṽ (cm/s); fluid: unused.
    pub gx: Vec<T>,
    pub gy: Vec<T>,
    /// Transport-velocity acceleration b (cm/s²) of fluid particles; zero unless enabled.
    pub bx: Vec<T>,
    pub by: Vec<T>,
}

impl<T: Real> Particles<T> {
    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Appends one particle at rest state (ρ, p filled by the first step).
    #[allow(clippy::too_many_arguments)]
    pub fn push(&mut self, kind: Kind, x: f64, y: f64, vx: f64, vy: f64, mass: f64, rho: f64) {
        self.id.push(self.x.len() as u32);
        self.kind.push(kind);
        self.x.push(T::c(x));
        self.y.push(T::c(y));
        self.vx.push(T::c(vx));
        self.vy.push(T::c(vy));
        self.ax.push(T::zero());
        self.ay.push(T::zero());
        self.mass.push(T::c(mass));
        self.rho.push(T::c(rho));
        self.p.push(T::zero());
        self.vol.push(T::c(mass / rho));
        self.gx.push(T::c(vx));
        self.gy.push(T::c(vy));
        self.bx.push(T::zero());
        self.by.push(T::zero());
    }

    /// Reorders every array by `perm` (new index k holds old particle perm[k]).
    pub fn permute(&mut self, perm: &[u32]) {
        fn apply<V: Copy>(v: &mut Vec<V>, perm: &[u32]) {
            let out: Vec<V> = perm.iter().map(|&k| v[k as usize]).collect();
            *v = out;
        }
        apply(&mut self.id, perm);
        apply(&mut self.kind, perm);
        for v in [
            &mut self.x,
            &mut self.y,
            &mut self.vx,
            &mut self.vy,
            &mut self.ax,
            &mut self.ay,
            &mut self.mass,
            &mut self.rho,
            &mut self.p,
            &mut self.vol,
            &mut self.gx,
            &mut self.gy,
            &mut self.bx,
            &mut self.by,
        ] {
            apply(v, perm);
        }
    }

    /// The same state in f32 (rounded; unchanged when it is f32 already).
    pub fn to_f32(self) -> Particles<f32> {
        self.cast()
    }

    /// The same state in another precision: rounded to the nearest value when it narrows,
    /// exact when it widens or stays.
    pub fn cast<U: Real>(self) -> Particles<U> {
        let f = |v: Vec<T>| v.into_iter().map(|x| U::c(x.f64())).collect();
        Particles {
            id: self.id,
            kind: self.kind,
            x: f(self.x),
            y: f(self.y),
            vx: f(self.vx),
            vy: f(self.vy),
            ax: f(self.ax),
            ay: f(self.ay),
            mass: f(self.mass),
            rho: f(self.rho),
            p: f(self.p),
            vol: f(self.vol),
            gx: f(self.gx),
            gy: f(self.gy),
            bx: f(self.bx),
            by: f(self.by),
        }
    }

    /// Bytes held per particle (for memory estimates).
    pub fn bytes_per_particle() -> usize {
        4 + 1 + 14 * std::mem::size_of::<T>()
    }

    /// Encodes the particle arrays (bit-exact).
    pub fn encode(&self) -> Vec<u8> {
        let p = self;
        let n = p.len();
        let mut out = Vec::with_capacity(n * (5 + 16 * T::BYTES));
        for &id in &p.id {
            out.extend_from_slice(&id.to_le_bytes());
        }
        out.extend(p.kind.iter().map(|&k| k as u8));
        for v in [
            &p.x, &p.y, &p.vx, &p.vy, &p.ax, &p.ay, &p.mass, &p.rho, &p.p, &p.vol, &p.gx, &p.gy,
            &p.bx, &p.by,
        ] {
            for &x in v.iter() {
                x.put_le(&mut out);
            }
        }
        out
    }

    /// Bytes [`Particles::encode`] writes for `n` particles.
    pub fn encoded_len(n: usize) -> usize {
        n * (4 + 1 + 14 * T::BYTES)
    }

    /// Decodes what [`Particles::encode`] wrote for `n` particles.
    pub fn decode(bytes: &[u8], n: usize) -> Result<Particles<T>, String> {
        let need = Self::encoded_len(n);
        if bytes.len() != need {
            return Err(format!(
                "payload holds {} bytes, {need} expected for {n} particles in {}",
                bytes.len(),
                T::NAME
            ));
        }
        let mut at = 0;
        let mut p = Particles::<T> {
            id: (0..n)
                .map(|k| u32::from_le_bytes(bytes[4 * k..4 * k + 4].try_into().unwrap_or([0; 4])))
                .collect(),
            ..Default::default()
        };
        at += 4 * n;
        p.kind = bytes[at..at + n]
            .iter()
            .map(|&b| match b {
                0 => Ok(Kind::Normal),
                1 => Ok(Kind::Superfluid),
                2 => Ok(Kind::Wall),
                other => Err(format!("unknown particle kind {other}")),
            })
            .collect::<Result<_, _>>()?;
        at += n;
        let mut take = || {
            let v: Vec<T> = (0..n)
                .map(|k| T::get_le(&bytes[at + k * T::BYTES..]))
                .collect();
            at += n * T::BYTES;
            v
        };
        p.x = take();
        p.y = take();
        p.vx = take();
        p.vy = take();
        p.ax = take();
        p.ay = take();
        p.mass = take();
        p.rho = take();
        p.p = take();
        p.vol = take();
        p.gx = take();
        p.gy = take();
        p.bx = take();
        p.by = take();
        Ok(p)
    }
}

/// A backend-independent f64 copy of the state, in original particle order, for output and analysis.
#[derive(Clone, Debug, Default)]
pub struct Snapshot {
    pub kind: Vec<Kind>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    pub mass: Vec<f64>,
    pub rho: Vec<f64>,
    pub p: Vec<f64>,
    /// Velocity to use when interpolating: the fluid velocity, or the ghost velocity of a wall.
    pub interp_vx: Vec<f64>,
    pub interp_vy: Vec<f64>,
}

impl Snapshot {
    pub fn from_particles<T: Real>(p: &Particles<T>) -> Self {
        let n = p.len();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_unstable_by_key(|&k| p.id[k]);
        let f = |v: &Vec<T>| order.iter().map(|&k| v[k].f64()).collect::<Vec<f64>>();
        let is_wall: Vec<bool> = order.iter().map(|&k| p.kind[k] == Kind::Wall).collect();
        let vx = f(&p.vx);
        let vy = f(&p.vy);
        let gx = f(&p.gx);
        let gy = f(&p.gy);
        let pick = |a: &Vec<f64>, b: &Vec<f64>| {
            (0..n)
                .map(|k| if is_wall[k] { b[k] } else { a[k] })
                .collect::<Vec<f64>>()
        };
        Snapshot {
            kind: order.iter().map(|&k| p.kind[k]).collect(),
            x: f(&p.x),
            y: f(&p.y),
            interp_vx: pick(&vx, &gx),
            interp_vy: pick(&vy, &gy),
            vx,
            vy,
            mass: f(&p.mass),
            rho: f(&p.rho),
            p: f(&p.p),
        }
    }

    /// Kinetic energy of the fluid particles (erg/cm).
    pub fn kinetic_energy(&self) -> f64 {
        (0..self.x.len())
            .filter(|&k| self.kind[k].is_fluid())
            .map(|k| 0.5 * self.mass[k] * (self.vx[k].powi(2) + self.vy[k].powi(2)))
            .sum()
    }

    /// Largest fluid speed (cm/s).
    pub fn max_speed(&self) -> f64 {
        (0..self.x.len())
            .filter(|&k| self.kind[k].is_fluid())
            .map(|k| self.vx[k].hypot(self.vy[k]))
            .fold(0.0, f64::max)
    }
}
