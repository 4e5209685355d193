//! Helium II at saturated vapour pressure: the Donnelly & Barenghi (1998) table shipped as
//! `data/helium_properties.csv`, interpolated linearly in T; the entropy σ0 of Tsuzuki (2021)
//! Eq. (3); Feynman's vortex density 2Ω/κ.

const DATA: &str = include_str!("../../data/helium_properties.csv");

/// Lambda point (K).
pub const T_LAMBDA: f64 = 2.1768;
/// Quantum of circulation h/m4 (cm²/s).
pub const KAPPA: f64 = 9.97e-4;
/// First sound speed of He II near 1.6 K (cm/s), for Eq. (3)'s phonon term.
pub const FIRST_SOUND: f64 = 2.383e4;
/// Boltzmann constant (erg/K) and reduced Planck constant (erg s).
pub const K_B: f64 = 1.380649e-16;
pub const HBAR: f64 = 1.054571817e-27;
/// Roton parameters of Eq. (3): effective mass μ (g), momentum p0 (g cm/s), gap Δ (K).
pub const ROTON_MU: f64 = 1.72e-24;
pub const ROTON_P0: f64 = 2.1e-19;
pub const ROTON_DELTA: f64 = 8.9;
/// Scale factor Ce of the entropy (SPEC §2).
pub const ENTROPY_SCALE: f64 = 1.428e-3;

/// Properties at one temperature.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Helium {
    /// T (K).
    pub temperature: f64,
    /// Total density ρ (g/cm³).
    pub density: f64,
    pub rho_s_fraction: f64,
    pub rho_n_fraction: f64,
    /// Normal-fluid viscosity ηn (poise).
    pub eta_n: f64,
    /// Mutual-friction coefficient α.
    pub alpha: f64,
    /// Mutual-friction coefficient α′ (the transverse one).
    pub alpha_prime: f64,
}

fn rows() -> Vec<[f64; 7]> {
    DATA.lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("T_K"))
        .filter_map(|l| {
            let f: Vec<f64> = l.split(',').filter_map(|v| v.trim().parse().ok()).collect();
            (f.len() >= 7).then(|| [f[0], f[1], f[2], f[3], f[4], f[5], f[6]])
        })
        .collect()
}

/// The table's temperature range (K).
pub fn range() -> (f64, f64) {
    let r = rows();
    (r[0][0], r[r.len() - 1][0])
}

/// Interpolated properties, or why T is not allowed.
pub fn at(t: f64) -> Result<Helium, String> {
    let r = rows();
    let (lo, hi) = range();
    if t >= T_LAMBDA {
        return Err(format!(
            "{t} K is at or above the lambda point {T_LAMBDA} K: there is no superfluid"
        ));
    }
    if !(lo..=hi).contains(&t) {
        return Err(format!(
            "{t} K is outside the helium table's range [{lo}, {hi}] K (Donnelly & Barenghi fits)"
        ));
    }
    let k = r
        .iter()
        .position(|row| row[0] >= t)
        .unwrap_or(r.len() - 1)
        .max(1);
    let (a, b) = (r[k - 1], r[k]);
    let s = if b[0] > a[0] {
        (t - a[0]) / (b[0] - a[0])
    } else {
        0.0
    };
    let lerp = |i: usize| a[i] + s * (b[i] - a[i]);
    Ok(Helium {
        temperature: t,
        density: lerp(1),
        rho_s_fraction: lerp(2),
        rho_n_fraction: lerp(3),
        eta_n: lerp(4),
        alpha: lerp(5),
        alpha_prime: lerp(6),
    })
}

/// σ0 of the paper's Eq. (3) (erg/(g K)): the phonon and roton terms over the mass density ρ = NM.
pub fn entropy_sigma0(t: f64, density: f64) -> f64 {
    let pi = std::f64::consts::PI;
    let phonon =
        2.0 * pi * pi * K_B.powi(4) * t.powi(3) / (45.0 * HBAR.powi(3) * FIRST_SOUND.powi(3));
    let roton = (K_B / (2.0 * pi)).powf(1.5)
        * ROTON_MU.sqrt()
        * ROTON_P0
        * ROTON_P0
        * ROTON_DELTA
        * (-ROTON_DELTA / t).exp()
        / (HBAR.powi(3) * t.sqrt());
    (phonon + roton) / density
}

/// Feynman's rule: vortex number density 2Ω/κ (cm⁻²).
pub fn feynman_density(omega: f64, kappa: f64) -> f64 {
    2.0 * omega / kappa
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_and_refuses() {
        let h = at(1.6).unwrap();
        assert_eq!(h.rho_s_fraction, 0.8376);
        assert_eq!(h.alpha, 0.0968);
        assert_eq!(h.alpha_prime, 0.0161);
        let h = at(1.625).unwrap();
        assert!((h.rho_s_fraction - 0.5 * (0.8376 + 0.8066)).abs() < 1e-12);
        assert!(at(2.1768).unwrap_err().contains("lambda"));
        assert!(at(2.16).unwrap_err().contains("range"));
        assert!(at(1.2).unwrap_err().contains("range"));
        assert!(at(2.15).is_ok() && at(1.4).is_ok());
    }

    /// Eq. (3) by hand at 1.6 K, ρ = 0.14521 g/cm³, c = 2.383e4 cm/s:
    /// phonon 2π² k⁴ T³/(45 ħ³ c³) = 19.7392 · 3.6336e-64 · 4.096 / (45 · 1.17281e-81 · 1.35324e13)
    ///   = 2.9378e-62 / 7.1418e-67 = 4.1135e4;
    /// roton (k/2π)^1.5 √μ p0² Δ e^(−Δ/T)/(ħ³ √T)
    ///   = 1.0300e-25 · 1.31149e-12 · 4.41e-38 · 8.9 · 3.8367e-3 / (1.17281e-81 · 1.264911)
    ///   = 2.0342e-76 / 1.48350e-81 = 1.3712e5;
    /// σ0 = (4.1135e4 + 1.3712e5)/0.14521 = 1.2276e6 erg/(g K).
    #[test]
    fn entropy_matches_hand_calculation() {
        let s = entropy_sigma0(1.6, 0.14521);
        assert!((s / 1.2276e6 - 1.0).abs() < 1e-3, "σ0 = {s:e}");
        assert!(entropy_sigma0(1.8, 0.14535) > s, "entropy grows with T");
    }

    #[test]
    fn feynman() {
        assert!((feynman_density(5.0, 1e-3) - 1.0e4).abs() < 1e-9);
    }
}
