//! Sections of the rotating-cylinder scene (two-fluid model, SPEC §2–3): `[cylinder]`, `[helium]`,
//! `[two_fluid]`, `[spin]`, `[physics]`.

use serde::Serialize;

use super::reader::{ConfigError, Range, Reader};
use crate::physics::helium;

/// Whether both species share one rest density (SPEC §2 `species_density`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SpeciesDensity {
    /// Every particle has mass ρ0 dp²; ρs, ρn are coefficients of the equations.
    Equal,
    /// Rest densities (ρs/ρ)ρ0 and (ρn/ρ)ρ0, number-density summation, per-species Tait.
    Partial,
}

/// The interfacial tension between the species (SPEC §2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum InterfaceModel {
    /// No interfacial force.
    None,
    /// An extra pressure k·p0 added to p̃ᵢⱼ of unlike fluid pairs.
    PairPressure,
    /// The colour-function surface stress of Hu & Adams (2006), α = k·p0·dp (dyn/cm).
    HuAdamsCsf,
}

/// Which neighbours the viscosity of a normal particle sums over.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ViscosityPairs {
    /// Normal and wall neighbours (SPEC §3 default).
    Normal,
    /// Every neighbour.
    All,
}

/// Which fluid neighbours the wall's ghost velocity averages, for the normal fluid's viscosity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GhostVelocity {
    /// The normal fluid only (SPEC §3): the ghost mirrors the fluid whose viscosity uses it.
    Normal,
    /// Every fluid neighbour, both species (the first implementation).
    AllFluid,
}

/// Where the fluid particles start.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Layout {
    /// Concentric rings at (k + ½) dp, matching the ring wall.
    Rings,
    /// The square lattice of the bounding square (the paper's 500×500).
    Lattice,
}

/// Initial state of the fluid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum InitialState {
    /// At rest; the wall starts at Ω (spin-up).
    Rest,
    /// Already in solid-body rotation v = Ω × r.
    Rigid,
}

/// Everything the rotating cylinder adds to a scene.
#[derive(Clone, Debug, Serialize)]
pub struct CylinderConfig {
    /// `[cylinder] diameter`: inner diameter D (cm). Default 0.2.
    pub diameter: f64,
    /// `[cylinder] omega`: wall angular velocity Ω, counter-clockwise (rad/s). Default 5.
    pub omega: f64,
    /// `[cylinder] wall_omega`: angular velocity of the wall (rad/s); default Ω. A different value
    /// (0: a stopped wall) gives spin-down or spin-up experiments from `initial_state = "rigid"`.
    pub wall_omega: f64,
    /// `[cylinder] resolution`: particles across D. Default 500.
    pub resolution: u64,
    /// `[cylinder] layout`: `"rings"` or `"lattice"`. Default `"rings"`.
    pub layout: Layout,
    /// `[cylinder] initial_state`: `"rest"` (spin-up) or `"rigid"`. Default `"rest"`.
    pub initial_state: InitialState,
    /// `[cylinder] temperature`: T (K), within the helium table, below the lambda point.
    /// Default 1.6.
    pub temperature: f64,
    /// `[cylinder] temperature_gradient`: dT/dx across the cylinder (K/cm); non-zero turns on the
    /// thermomechanical term. Default 0.
    pub temperature_gradient: f64,
    /// Resolved helium properties (table at T, then `[helium]` overrides).
    pub helium: helium::Helium,
    /// `[helium] kappa`: quantum of circulation κ (cm²/s). Default h/m4 = 9.97e-4.
    pub kappa: f64,
    /// `[two_fluid] species_density`: `"equal"` or `"partial"`. Default `"equal"`.
    pub species_density: SpeciesDensity,
    /// `[two_fluid] interface_model`: `"pair_pressure"`, `"hu_adams_csf"` or `"none"`. Default
    /// `"pair_pressure"`.
    pub interface_model: InterfaceModel,
    /// `[two_fluid] interface_tension`: k; the pair pressure is k·p0, the Hu–Adams surface-stress
    /// coefficient α = k·p0·dp (dyn/cm). Default 0.02: with the corrected two-fluid terms it gives
    /// compact round groups of up to about 70 particles that stay (BENCHMARKS.md, "Clustering");
    /// 0.01 now coarsens into large irregular patches, 0.03 and above give smaller groups.
    pub interface_tension: f64,
    /// `[two_fluid] interface_pressure`: the pair pressure itself (dyn/cm²), in place of k·p0, so
    /// that it stays put when Ω, the diameter or `sph.sound_speed_factor` move c0 (p0 = ρ0c0²/7
    /// scales as (F Ω R)²). Only with `interface_model = "pair_pressure"`, and not beside
    /// `interface_tension`. Default: unset (k·p0).
    pub interface_pressure: Option<f64>,
    /// `[two_fluid] viscosity_pairs`: `"normal"` or `"all"`. Default `"normal"`.
    pub viscosity_pairs: ViscosityPairs,
    /// `[two_fluid] wall_friction`: the superfluid's mutual friction also acts against the wall
    /// particles (normal fluid, paper §5.1). Default true; false is the first implementation.
    pub wall_friction: bool,
    /// `[two_fluid] ghost_velocity`: `"normal"` (the wall's no-slip ghost velocity in the normal
    /// fluid's viscosity averages the normal fluid only) or `"all_fluid"` (every fluid
    /// neighbour, the first implementation). Default `"normal"`.
    pub ghost_velocity: GhostVelocity,
    /// `[two_fluid] beta_v`: Vinen decay coefficient βv (cm²/s). Default 3e-4.
    pub beta_v: f64,
    /// `[two_fluid] eta`: η = ηr (poise); default 0.566 κ ρn (paper §5.1). A scene that raises κ
    /// to scale the vortex count sets it to keep the physical viscosity.
    pub eta_override: Option<f64>,
    /// `[two_fluid] line_density`: initial vortex line density L(0) (cm⁻²). Default 2Ω/κ.
    pub line_density: f64,
    /// `[spin] c_omega`: Cω, spin ω0 = Cω ΩR/(0.5 dp). Default 0.01.
    pub c_omega: f64,
    /// `[physics] mutual_friction`. Default true.
    pub mutual_friction: bool,
    /// `[physics] rotational_force`: the 2ηr ∇×ω term. Default true.
    pub rotational_force: bool,
    /// `[physics] viscosity`: the (η + ηr)∇²vn term. Default true.
    pub viscosity: bool,
}

/// Reads the cylinder sections (always asked for, so unknown keys are caught in any scene).
pub fn read(r: &mut Reader, rotating: bool) -> Result<CylinderConfig, ConfigError> {
    let file = r.file.to_string();
    let diameter = r.f64("cylinder.diameter", 0.2, Range::left_open(0.0, 1e6, "cm"))?;
    let omega = r.f64("cylinder.omega", 5.0, Range::closed(0.0, 1e6, "rad/s"))?;
    let wall_omega = r
        .opt_f64("cylinder.wall_omega", Range::closed(-1e6, 1e6, "rad/s"))?
        .unwrap_or(omega);
    let resolution = r.u64("cylinder.resolution", 500, 8, 100_000)?;
    let layout = match r
        .choice("cylinder.layout", "rings", &["rings", "lattice"])?
        .as_str()
    {
        "lattice" => Layout::Lattice,
        _ => Layout::Rings,
    };
    let initial_state = match r
        .choice("cylinder.initial_state", "rest", &["rest", "rigid"])?
        .as_str()
    {
        "rigid" => InitialState::Rigid,
        _ => InitialState::Rest,
    };
    let temperature = r.f64("cylinder.temperature", 1.6, Range::left_open(0.0, 1e3, "K"))?;
    let temperature_gradient = r.f64(
        "cylinder.temperature_gradient",
        0.0,
        Range::closed(-1e3, 1e3, "K/cm"),
    )?;
    let mut he = match helium::at(temperature) {
        Ok(h) => h,
        Err(e) if rotating => {
            return Err(ConfigError::new(
                &file,
                "cylinder.temperature",
                format!("`cylinder.temperature` = {temperature}: {e}"),
            ))
        }
        Err(_) => helium::at(1.6).map_err(|e| ConfigError::new(&file, "", e))?,
    };
    let rs = r.opt_f64("helium.rho_s_fraction", Range::left_open(0.0, 1.0, ""))?;
    let rn = r.opt_f64("helium.rho_n_fraction", Range::left_open(0.0, 1.0, ""))?;
    match (rs, rn) {
        (Some(s), Some(n)) if (s + n - 1.0).abs() > 1e-9 => {
            return Err(ConfigError::new(
                &file,
                "helium.rho_n_fraction",
                format!(
                    "`helium.rho_s_fraction` + `helium.rho_n_fraction` = {s} + {n} = {} must be 1",
                    s + n
                ),
            ))
        }
        (Some(s), _) => {
            he.rho_s_fraction = s;
            he.rho_n_fraction = 1.0 - s;
        }
        (None, Some(n)) => {
            he.rho_n_fraction = n;
            he.rho_s_fraction = 1.0 - n;
        }
        (None, None) => {}
    }
    if rotating && (he.rho_s_fraction >= 1.0 || he.rho_n_fraction >= 1.0) {
        let (key, v) = if rs.is_some() || rn.is_none() {
            ("helium.rho_s_fraction", he.rho_s_fraction)
        } else {
            ("helium.rho_n_fraction", he.rho_n_fraction)
        };
        return Err(ConfigError::new(
            &file,
            key,
            format!(
                "`{key}` = {v} leaves no {} fluid: the two-fluid model divides by both ρs and ρn (mutual friction, the normal fluid's viscosity); use a fraction in (0, 1)",
                if he.rho_s_fraction >= 1.0 { "normal" } else { "superfluid" }
            ),
        ));
    }
    if let Some(a) = r.opt_f64("helium.alpha", Range::closed(0.0, 10.0, ""))? {
        he.alpha = a;
    }
    if let Some(a) = r.opt_f64("helium.alpha_prime", Range::closed(-10.0, 10.0, ""))? {
        he.alpha_prime = a;
    }
    if let Some(d) = r.opt_f64("helium.density", Range::left_open(0.0, 10.0, "g/cm³"))? {
        he.density = d;
    }
    let kappa = r.f64(
        "helium.kappa",
        helium::KAPPA,
        Range::left_open(0.0, 1.0, "cm²/s"),
    )?;
    let species_density = match r
        .choice("two_fluid.species_density", "equal", &["equal", "partial"])?
        .as_str()
    {
        "partial" => SpeciesDensity::Partial,
        _ => SpeciesDensity::Equal,
    };
    let interface_model = match r
        .choice(
            "two_fluid.interface_model",
            "pair_pressure",
            &["pair_pressure", "hu_adams_csf", "none"],
        )?
        .as_str()
    {
        "none" => InterfaceModel::None,
        "hu_adams_csf" => InterfaceModel::HuAdamsCsf,
        _ => InterfaceModel::PairPressure,
    };
    let tension = r.opt_f64(
        "two_fluid.interface_tension",
        Range::closed(0.0, 1.0, "× p0"),
    )?;
    let interface_pressure = r.opt_f64(
        "two_fluid.interface_pressure",
        Range::closed(0.0, 1e9, "dyn/cm²"),
    )?;
    if let Some(p) = interface_pressure {
        let why = if tension.is_some() {
            Some("set one of the two: `interface_tension` is the pressure as k·p0 (it follows c0²), `interface_pressure` the pressure itself")
        } else if interface_model != InterfaceModel::PairPressure {
            Some("it is the pair pressure of `two_fluid.interface_model = \"pair_pressure\"`")
        } else {
            None
        };
        if let Some(why) = why {
            return Err(ConfigError::new(
                &file,
                "two_fluid.interface_pressure",
                format!("`two_fluid.interface_pressure` = {p}: {why}"),
            ));
        }
    }
    let interface_tension = tension.unwrap_or(0.02);
    let viscosity_pairs = match r
        .choice("two_fluid.viscosity_pairs", "normal", &["normal", "all"])?
        .as_str()
    {
        "all" => ViscosityPairs::All,
        _ => ViscosityPairs::Normal,
    };
    let wall_friction = r.bool("two_fluid.wall_friction", true)?;
    let ghost_velocity = match r
        .choice(
            "two_fluid.ghost_velocity",
            "normal",
            &["normal", "all_fluid"],
        )?
        .as_str()
    {
        "all_fluid" => GhostVelocity::AllFluid,
        _ => GhostVelocity::Normal,
    };
    let beta_v = r.f64("two_fluid.beta_v", 3e-4, Range::closed(0.0, 1.0, "cm²/s"))?;
    let eta_override = r.opt_f64("two_fluid.eta", Range::left_open(0.0, 1e3, "P"))?;
    let line_density = r
        .opt_f64("two_fluid.line_density", Range::closed(0.0, 1e12, "cm⁻²"))?
        .unwrap_or(2.0 * omega / kappa);
    let c_omega = r.f64("spin.c_omega", 0.01, Range::closed(0.0, 10.0, ""))?;
    let mutual_friction = r.bool("physics.mutual_friction", true)?;
    let rotational_force = r.bool("physics.rotational_force", true)?;
    let viscosity = r.bool("physics.viscosity", true)?;
    Ok(CylinderConfig {
        diameter,
        omega,
        wall_omega,
        resolution,
        layout,
        initial_state,
        temperature,
        temperature_gradient,
        helium: he,
        kappa,
        species_density,
        interface_model,
        interface_tension,
        interface_pressure,
        viscosity_pairs,
        wall_friction,
        ghost_velocity,
        beta_v,
        eta_override,
        line_density,
        c_omega,
        mutual_friction,
        rotational_force,
        viscosity,
    })
}

impl CylinderConfig {
    /// Particle spacing dp (cm).
    pub fn dp(&self) -> f64 {
        self.diameter / self.resolution as f64
    }
    /// Wall speed ΩR (cm/s), the reference speed vmax.
    pub fn wall_speed(&self) -> f64 {
        0.5 * self.omega * self.diameter
    }
    /// Spin ω0 = Cω vmax/(0.5 dp) (rad/s).
    pub fn spin(&self) -> f64 {
        self.c_omega * self.wall_speed() / (0.5 * self.dp())
    }
    /// ρs and ρn (g/cm³), the coefficients of the equations.
    pub fn rho_s(&self) -> f64 {
        self.helium.rho_s_fraction * self.helium.density
    }
    pub fn rho_n(&self) -> f64 {
        self.helium.rho_n_fraction * self.helium.density
    }
    /// η = ηr = 0.566 κ ρn (paper §5.1), or `two_fluid.eta` (poise).
    pub fn eta(&self) -> f64 {
        self.eta_override
            .unwrap_or(0.566 * self.kappa * self.rho_n())
    }
    /// Entropy σ = Ce σ0 (erg/(g K)).
    pub fn entropy(&self) -> f64 {
        helium::ENTROPY_SCALE * helium::entropy_sigma0(self.temperature, self.helium.density)
    }
}
