//! The rotating cylinder of Tsuzuki (2021), previous model (two-fluid SPH without vortex
//! dynamics): rigid-rotation fits of both species against Ω, the clustering of the normal
//! particles against its shuffled baselines, the radial profile (profile.csv), and the derived
//! two-fluid constants the manifest records.

use std::path::Path;

use serde_json::json;

use super::Validation;
use crate::analysis::{clustering, rotation};
use crate::config::Scene;
use crate::error::Result;
use crate::output::{write_atomic, write_json};
use crate::physics::helium;
use crate::sph::state::{Kind, Snapshot};

/// `[scene] kind = "rotating_cylinder"`.
pub struct RotatingCylinder;

const COLUMNS: &[&str] = &[
    "kinetic_energy_superfluid",
    "kinetic_energy_normal",
    "angular_momentum",
    "angular_momentum_superfluid",
    "angular_momentum_normal",
    "omega_fit_superfluid",
    "omega_fit_normal",
    "cluster_size",
    "cluster_size_shuffled",
    "cluster_size_rings",
];

impl Validation for RotatingCylinder {
    fn resolution(&self, scene: &Scene) -> (&'static str, u64) {
        ("cylinder.resolution", scene.cylinder.resolution)
    }

    /// The helium's total density.
    fn rest_density(&self, scene: &Scene) -> f64 {
        scene.cylinder.helium.density
    }

    fn reference_speed(&self, scene: &Scene) -> f64 {
        scene.cylinder.wall_speed()
    }

    fn kappa(&self, scene: &Scene) -> Option<f64> {
        Some(scene.cylinder.kappa)
    }

    /// Kinetic energy per species, angular momentum (of the fluid and per species), rigid-rotation fits and the clustering
    /// measure with its two baselines.
    fn metrics_columns(&self) -> &'static [&'static str] {
        COLUMNS
    }

    fn row_values(&self, scene: &Scene, s: &Snapshot, step: u64) -> Vec<f64> {
        let dp = scene.cylinder.dp();
        let c = clustering::clustering(s, dp, 3.0 * dp, 2, scene.seed.wrapping_add(step));
        vec![
            rotation::kinetic_energy(s, Kind::Superfluid),
            rotation::kinetic_energy(s, Kind::Normal),
            rotation::angular_momentum(s),
            rotation::angular_momentum_of(s, Kind::Superfluid),
            rotation::angular_momentum_of(s, Kind::Normal),
            rotation::omega_fit(s, Kind::Superfluid),
            rotation::omega_fit(s, Kind::Normal),
            c.measure,
            c.shuffled,
            c.rings,
        ]
    }

    fn two_fluid_constants(&self, scene: &Scene) -> Option<serde_json::Value> {
        let c = &scene.cylinder;
        Some(json!({
            "rho_s": c.rho_s(),
            "rho_n": c.rho_n(),
            "eta": c.eta(),
            "eta_source": "η = ηr = 0.566 κ ρn (paper §5.1); the helium table's ηn (eta_table) is not used",
            "eta_table": c.helium.eta_n,
            "kinematic_viscosity_normal": scene.viscosity(),
            "spin_omega0": c.spin(),
            "line_density0": c.line_density,
            "friction_coefficient0": crate::sph::terms::mutual_friction_tsuzuki2021::friction_coefficient(
                c.rho_s(), c.helium.alpha, c.kappa, c.line_density),
            "entropy_sigma0": helium::entropy_sigma0(c.temperature, c.helium.density),
            "entropy_sigma": c.entropy(),
            "entropy_scale_ce": helium::ENTROPY_SCALE,
            "feynman_vortex_count": helium::feynman_density(c.omega, c.kappa)
                * std::f64::consts::PI * (0.5 * c.diameter).powi(2),
        }))
    }

    /// Writes profile.csv and validation.json.
    fn results(
        &self,
        scene: &Scene,
        s: &Snapshot,
        time: f64,
        dir: &Path,
        _steady_at: Option<f64>,
    ) -> Result<serde_json::Value> {
        let c = &scene.cylinder;
        let radius = 0.5 * c.diameter;
        write_atomic(
            &dir.join("profile.csv"),
            rotation::profile_csv(s, radius, 20, c.omega).as_bytes(),
        )?;
        let ws = rotation::omega_fit(s, Kind::Superfluid);
        let wn = rotation::omega_fit(s, Kind::Normal);
        let rel = |w: f64| {
            if c.omega > 0.0 {
                Some((w - c.omega).abs() / c.omega)
            } else {
                None
            }
        };
        let cl = clustering::clustering(s, c.dp(), 3.0 * c.dp(), 5, scene.seed);
        let val = json!({
            "benchmark": if scene.vortex.enabled {
                "rotating cylinder, two-fluid model with vortex dynamics (Tsuzuki 2021 §3–4)"
            } else {
                "rotating cylinder, two-fluid model (Tsuzuki 2021, previous model without vortex dynamics)"
            },
            "omega": c.omega,
            "omega_fit_superfluid": ws,
            "omega_fit_normal": wn,
            "omega_fit_superfluid_rel_error": rel(ws),
            "omega_fit_normal_rel_error": rel(wn),
            "clustering": cl,
            "clustering_over_shuffled": cl.measure / cl.shuffled.max(1e-300),
            "clustering_over_rings": cl.measure / cl.rings.max(1e-300),
            "feynman_vortex_count": helium::feynman_density(c.omega, c.kappa) * std::f64::consts::PI * radius * radius,
            "spin_omega0": c.spin(),
            "entropy_sigma0": helium::entropy_sigma0(c.temperature, c.helium.density),
            "entropy_sigma": c.entropy(),
            "line_density_end": c.line_density / (1.0 + c.line_density * c.beta_v * time),
            "end_time": time,
        });
        write_json(&dir.join("validation.json"), &val)?;
        Ok(val)
    }
}
