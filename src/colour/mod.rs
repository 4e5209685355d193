//! The colours of the house, shared by the frames (`render`) and the Rerun recording
//! (`telemetry`), and named in scene files (`output.colormap`): the perceptual colour maps and the
//! fixed palettes of the categorical fields.

#[rustfmt::skip]
mod tables;

use serde::Serialize;

use tables::{CIVIDIS, COOLWARM, MAGMA, VIRIDIS};

/// A named 256-entry colour map.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ColourMap {
    Viridis,
    Magma,
    Cividis,
    Coolwarm,
}

impl ColourMap {
    pub const NAMES: &'static [&'static str] = &["viridis", "magma", "cividis", "coolwarm"];

    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "viridis" => Some(Self::Viridis),
            "magma" => Some(Self::Magma),
            "cividis" => Some(Self::Cividis),
            "coolwarm" => Some(Self::Coolwarm),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Viridis => "viridis",
            Self::Magma => "magma",
            Self::Cividis => "cividis",
            Self::Coolwarm => "coolwarm",
        }
    }

    pub fn table(self) -> &'static [[u8; 3]; 256] {
        match self {
            Self::Viridis => &VIRIDIS,
            Self::Magma => &MAGMA,
            Self::Cividis => &CIVIDIS,
            Self::Coolwarm => &COOLWARM,
        }
    }

    /// Colour of t ∈ [0, 1].
    pub fn at(self, t: f64) -> [u8; 3] {
        let t = if t.is_finite() {
            t.clamp(0.0, 1.0)
        } else {
            0.0
        };
        self.table()[(t * 255.0).round() as usize]
    }
}

/// Background outside all particles.
pub const BACKGROUND: [u8; 3] = [0, 0, 0];
/// Species colours (paper Fig. 2 style): normal particles bright, superfluid dark blue, walls
/// grey. Their grey levels (ImageJ's (R+G+B)/3: 162, 72, 90) put the normal fluid alone above any
/// automatic threshold, so a species frame can be counted as it is.
pub const NORMAL: [u8; 3] = [255, 190, 40];
pub const SUPERFLUID: [u8; 3] = [30, 70, 115];
pub const WALL: [u8; 3] = [90, 90, 90];

/// Distinct colours for cluster ids (0 = not in a cluster).
pub fn cluster_colour(id: usize) -> [u8; 3] {
    if id == 0 {
        return SUPERFLUID;
    }
    // Golden-ratio hues at full value, so neighbouring ids differ.
    let h = (id as f64 * 0.618_033_988_75).fract() * 6.0;
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    let (r, g, b) = match h as u32 {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    let f = |v: f64| (80.0 + 175.0 * v) as u8;
    [f(r), f(g), f(b)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_run_dark_to_light_or_diverge() {
        let lum = |c: [u8; 3]| c[0] as u32 + c[1] as u32 + c[2] as u32;
        for m in [ColourMap::Viridis, ColourMap::Magma, ColourMap::Cividis] {
            assert!(lum(m.at(0.0)) < lum(m.at(0.5)) && lum(m.at(0.5)) < lum(m.at(1.0)));
        }
        let c = ColourMap::Coolwarm;
        assert!(c.at(0.0)[2] > c.at(0.0)[0] && c.at(1.0)[0] > c.at(1.0)[2]);
    }

    #[test]
    fn names_parse_back() {
        for name in ColourMap::NAMES {
            assert_eq!(ColourMap::parse(name).map(ColourMap::name), Some(*name));
        }
        assert_eq!(ColourMap::parse("jet"), None);
    }
}
