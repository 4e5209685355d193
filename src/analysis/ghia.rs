//! Lid-driven cavity centrelines against Ghia, Ghia & Shin (1982), J. Comput. Phys. 48:387–411,
//! Tables I and II (shipped as `data/ghia1982_centrelines.csv`).

use serde::Serialize;

use super::interpolate::velocity_at;
use crate::sph::state::Snapshot;

const DATA: &str = include_str!("../../data/ghia1982_centrelines.csv");

/// One reference point.
#[derive(Clone, Debug)]
pub struct GhiaPoint {
    pub line: &'static str,
    pub coord: f64,
    pub re100: f64,
    pub re1000: f64,
}

/// The 17 + 17 reference points.
pub fn reference() -> Vec<GhiaPoint> {
    DATA.lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("table"))
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            if f.len() != 5 {
                return None;
            }
            let line = if f[0] == "u_vertical_centreline" {
                "u_vertical_centreline"
            } else {
                "v_horizontal_centreline"
            };
            Some(GhiaPoint {
                line,
                coord: f[2].parse().ok()?,
                re100: f[3].parse().ok()?,
                re1000: f[4].parse().ok()?,
            })
        })
        .collect()
}

/// Reference values exist for Re = 100 and 1000 only.
pub fn reference_value(p: &GhiaPoint, reynolds: f64) -> Option<f64> {
    if (reynolds - 100.0).abs() < 1e-9 {
        Some(p.re100)
    } else if (reynolds - 1000.0).abs() < 1e-9 {
        Some(p.re1000)
    } else {
        None
    }
}

/// A sampled centreline point (normalised coordinate and velocity / lid speed).
#[derive(Clone, Debug, Serialize)]
pub struct Sample {
    pub line: &'static str,
    pub coord: f64,
    pub velocity: f64,
}

/// Samples u(x = L/2, y) and v(x, y = L/2) at the given normalised coordinates.
pub fn sample_line(
    s: &Snapshot,
    h: f64,
    size: f64,
    lid: f64,
    line: &'static str,
    coord: f64,
) -> Sample {
    let (x, y) = if line == "u_vertical_centreline" {
        (0.5 * size, coord * size)
    } else {
        (coord * size, 0.5 * size)
    };
    let (u, v) = velocity_at(s, h, x, y).unwrap_or((f64::NAN, f64::NAN));
    let velocity = if line == "u_vertical_centreline" {
        u
    } else {
        v
    } / lid;
    Sample {
        line,
        coord,
        velocity,
    }
}

/// RMS and max error of one centreline.
#[derive(Clone, Debug, Serialize)]
pub struct LineError {
    pub rms: f64,
    pub max: f64,
    pub points: usize,
}

/// Errors of the samples at Ghia's coordinates against the reference at `reynolds`.
pub fn errors(samples: &[(GhiaPoint, Sample)], reynolds: f64, line: &str) -> Option<LineError> {
    let d: Vec<f64> = samples
        .iter()
        .filter(|(g, _)| g.line == line)
        .map(|(g, s)| reference_value(g, reynolds).map(|r| s.velocity - r))
        .collect::<Option<Vec<f64>>>()?;
    if d.is_empty() {
        return None;
    }
    let rms = (d.iter().map(|e| e * e).sum::<f64>() / d.len() as f64).sqrt();
    let max = d.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    Some(LineError {
        rms,
        max,
        points: d.len(),
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn reference_parses() {
        let r = super::reference();
        assert_eq!(r.len(), 34);
        assert_eq!(
            r.iter()
                .filter(|p| p.line == "u_vertical_centreline")
                .count(),
            17
        );
        let mid = r
            .iter()
            .find(|p| p.line == "u_vertical_centreline" && p.coord == 0.5)
            .unwrap();
        assert_eq!(mid.re100, -0.20581);
    }
}
