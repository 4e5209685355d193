//! `[vortex]` and its `[physics]` switches (SPEC §4–5): vortex detection and the vortex forces
//! of Tsuzuki (2021) §3–4, for rotating-cylinder scenes.

use serde::Serialize;

use super::reader::{ConfigError, Range, Reader};
use crate::sph::params::Gate;
use crate::vortex::detect::Method;
use crate::vortex::Circulation;

/// What a scene asks of the vortex dynamics.
#[derive(Clone, Debug, Serialize)]
pub struct VortexConfig {
    /// `[vortex] enabled`: detect clusters and apply the vortex forces. Default false (the
    /// previous model).
    pub enabled: bool,
    /// `[vortex] detect_every`: detect every this many steps (≥ 1; the paper: 1). Between
    /// detections the membership is kept by particle id. Default 1.
    pub detect_every: u64,
    /// `[vortex] q`: a cluster with Γ ≥ qκ is a vortex. Default 1.
    pub q: f64,
    /// `[vortex] xi_h`: ξh (cm); default √(qκ/(2π ω0)).
    pub xi_h: Option<f64>,
    /// `[vortex] circulation`: `"spin"` (Eq. 18, default), `"vorticity"` (Eq. 17, SPH curl) or
    /// `"contour"` (Eq. 16, ∮ v_s·dl around the cluster's Voronoi cell).
    pub circulation: Circulation,
    /// `[vortex] method`: `"mesh"` (default, counts per dp cell) or `"quadtree"` (the paper's
    /// explicit tree): the same leaves.
    #[serde(serialize_with = "method_name")]
    pub method: Method,
    /// `[physics] magnus`: the Magnus force (Eq. 20). Default true.
    pub magnus: bool,
    /// `[physics] vortex_interaction`: the repulsion (Eqs. 24–26). Default true.
    pub interaction: bool,
    /// `[vortex] interaction_circulation`: `"full"` (Γk Γl, Eq. 24 as printed; default) or
    /// `"capped"` (min(Γ, qκ) for each, as Eq. 20 caps the Magnus force; the paper derives the
    /// repulsion for quantised vortices, Eqs. 21–23). Not SPEC's literal reading; the small vortex
    /// scene takes it (it reaches Feynman's count with it, BENCHMARKS.md).
    pub interaction_capped: bool,
    /// `[vortex] damping`: `"none"` (the paper's forces alone; default) or `"mutual_friction"`:
    /// the drag −α ρs κ w + α′ ρs κ ẑ×w on a cluster moving at w relative to the superfluid
    /// around it (SPEC §4; α, α′ from the helium table at the scene's temperature).
    pub damping: bool,
    /// `[vortex] damping_factor`: a factor on α and α′ in that drag (default 1; for measuring
    /// the trade, BENCHMARKS.md).
    pub damping_factor: f64,
    /// `[vortex] gate`: how clusters below qκ take part in the vortex forces: `"pair"` (Eq. 25
    /// as printed, default), `"vortices"` (only vortices feel and exert them) or `"none"`
    /// (every pair repels).
    pub gate: Gate,
    /// `[vortex] capture`: normal particles that no cluster holds, within this many ξh of a
    /// vortex's centre, join that vortex at each detection (default 0: the paper's membership).
    pub capture: f64,
    /// `[vortex] mobility`: μ, a drift of every vortex's members relative to the fluid along the
    /// vortex forces, μ (F_Magnus + F_interaction) / (ρs qκ) (default 0: the paper's forces on
    /// the members alone; CPU and GPU backends, one process).
    pub mobility: f64,
    /// `[vortex] mobility_schedule`: μ against simulated time, `[[t, μ], ...]` with t rising,
    /// linear between the points and held beyond them (an annealing schedule: a hot spell of
    /// mobility, then none). Empty: μ = `mobility` throughout.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub mobility_schedule: Vec<(f64, f64)>,
    /// `[vortex] split`: at each detection a cluster that holds n ≥ 2 quanta (2 ω0 Σ m / ρn0 ≥
    /// n qκ, its members' area at rest density) is divided into n clusters by k-means over its
    /// members' positions, as a multiply quantised vortex splits into single quanta. Default
    /// false (the paper's bundles).
    pub split: bool,
}

fn method_name<S: serde::Serializer>(m: &Method, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(match m {
        Method::Mesh => "mesh",
        Method::Quadtree => "quadtree",
    })
}

/// Reads `[vortex]` and the vortex switches of `[physics]` (always, so unknown keys are caught).
pub fn read(r: &mut Reader) -> Result<VortexConfig, ConfigError> {
    let enabled = r.bool("vortex.enabled", false)?;
    let detect_every = r.u64("vortex.detect_every", 1, 1, 1_000_000)?;
    let q = r.f64("vortex.q", 1.0, Range::left_open(0.0, 100.0, ""))?;
    let xi_h = r.opt_f64("vortex.xi_h", Range::closed(0.0, 100.0, "cm"))?;
    let circulation = match r
        .choice("vortex.circulation", "spin", Circulation::NAMES)?
        .as_str()
    {
        "vorticity" => Circulation::Vorticity,
        "contour" => Circulation::Contour,
        _ => Circulation::Spin,
    };
    let method = match r
        .choice("vortex.method", "mesh", &["mesh", "quadtree"])?
        .as_str()
    {
        "quadtree" => Method::Quadtree,
        _ => Method::Mesh,
    };
    let magnus = r.bool("physics.magnus", true)?;
    let interaction = r.bool("physics.vortex_interaction", true)?;
    let interaction_capped = r.choice(
        "vortex.interaction_circulation",
        "full",
        &["full", "capped"],
    )? == "capped";
    let damping =
        r.choice("vortex.damping", "none", &["none", "mutual_friction"])? == "mutual_friction";
    let damping_factor = r.f64("vortex.damping_factor", 1.0, Range::closed(0.0, 1e4, ""))?;
    let gate = match r.choice("vortex.gate", "pair", Gate::NAMES)?.as_str() {
        "vortices" => Gate::Vortices,
        "none" => Gate::None,
        _ => Gate::Pair,
    };
    let capture = r.f64("vortex.capture", 0.0, Range::closed(0.0, 10.0, "ξh"))?;
    let mobility = r.opt_f64("vortex.mobility", Range::closed(0.0, 100.0, ""))?;
    let mobility_schedule = r
        .opt_pairs(
            "vortex.mobility_schedule",
            ("time", "mobility"),
            Range::closed(0.0, 1e9, "s"),
            Range::closed(0.0, 100.0, ""),
        )?
        .unwrap_or_default();
    if let Some(w) = mobility_schedule.windows(2).find(|w| w[1].0 <= w[0].0) {
        return Err(ConfigError::new(
            r.file,
            "vortex.mobility_schedule",
            format!(
                "`vortex.mobility_schedule`'s times must rise: {} s follows {} s",
                w[1].0, w[0].0
            ),
        ));
    }
    if mobility.is_some() && !mobility_schedule.is_empty() {
        return Err(ConfigError::new(
            r.file,
            "vortex.mobility_schedule",
            "`vortex.mobility` and `vortex.mobility_schedule` are both set; give the mobility as one of them (a schedule holds its last value beyond its last time)",
        ));
    }
    let mobility = mobility.unwrap_or(0.0);
    let split = r.bool("vortex.split", false)?;
    if split && circulation == Circulation::Contour {
        return Err(ConfigError::new(
            r.file,
            "vortex.split",
            "`vortex.split` = true with `vortex.circulation` = \"contour\" is not built (a split cluster has no Voronoi cell of its own); choose the \"spin\" or \"vorticity\" reading, or leave the split off",
        ));
    }
    Ok(VortexConfig {
        enabled,
        detect_every,
        q,
        xi_h,
        circulation,
        method,
        magnus,
        interaction,
        interaction_capped,
        damping,
        damping_factor,
        gate,
        capture,
        mobility,
        mobility_schedule,
        split,
    })
}
