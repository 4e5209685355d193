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

/// Background outside all particles (the default `output.background`).
pub const BACKGROUND: [u8; 3] = [0, 0, 0];

/// `output.background`: the colour outside the particles and of the annotation margins, and the
/// ink that suits it. Black is the default and the one to count on: the species frame's normal
/// fluid is then the brightest thing in it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Background {
    #[default]
    Black,
    White,
}

impl Background {
    pub const NAMES: &'static [&'static str] = &["black", "white"];

    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "black" => Some(Self::Black),
            "white" => Some(Self::White),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Black => "black",
            Self::White => "white",
        }
    }

    /// The fill colour.
    pub fn fill(self) -> [u8; 3] {
        match self {
            Self::Black => BACKGROUND,
            Self::White => [255, 255, 255],
        }
    }

    /// Text and lines on it.
    pub fn ink(self) -> [u8; 3] {
        match self {
            Self::Black => [235, 235, 235],
            Self::White => [20, 20, 20],
        }
    }

    /// Secondary marks on it (sub-quantum cluster centres, tick marks' faint kin).
    pub fn faint(self) -> [u8; 3] {
        match self {
            Self::Black => [150, 150, 150],
            Self::White => [120, 120, 120],
        }
    }

    /// A sequential colour map's colour for an arrow of relative strength t ∈ [0, 1]: strong
    /// arrows light on black, dark on white, and never the background's own end of the map.
    pub fn arrow(self, map: ColourMap, t: f64) -> [u8; 3] {
        let t = t.clamp(0.0, 1.0);
        match self {
            Self::Black => map.at(0.35 + 0.65 * t),
            Self::White => map.at(0.7 * (1.0 - t)),
        }
    }
}
/// Species colours (paper Fig. 2 style): normal particles bright, superfluid dark blue, walls
/// grey. Their grey levels (ImageJ's (R+G+B)/3: 162, 72, 90) put the normal fluid alone above any
/// automatic threshold, so a species frame can be counted as it is.
pub const NORMAL: [u8; 3] = [255, 190, 40];
pub const SUPERFLUID: [u8; 3] = [30, 70, 115];
pub const WALL: [u8; 3] = [90, 90, 90];

/// Distinct colours for cluster ids (0 = not in a cluster): Oklch hues at golden-angle steps
/// (137.5°), so consecutive ids sit far apart on the hue circle in a perceptual space, with the
/// lightness cycling over three levels so that ids whose hues come close again (8, 13, 21 … steps
/// apart) still differ. All are light (Oklab L ≥ 0.68), well apart from the dark superfluid, and
/// no hue comes within 45° of the amber of the normal particles outside clusters.
pub fn cluster_colour(id: usize) -> [u8; 3] {
    use palette::{FromColor, Oklch, Srgb};
    if id == 0 {
        return SUPERFLUID;
    }
    const GOLDEN_ANGLE: f64 = 137.507_764_050_037_85;
    // the hue circle less ±45° about the unclustered normal fluid's amber, stepped by the golden
    // angle's share of it
    let amber: Oklch<f64> = Oklch::from_color(Srgb::from(NORMAL).into_format::<f64>());
    let step = (id as f64 * GOLDEN_ANGLE / 360.0).fract();
    let hue = amber.hue.into_positive_degrees() + 45.0 + 270.0 * step;
    let lightness = [0.68, 0.78, 0.88][id % 3];
    let c = Srgb::from_color(Oklch::new(lightness, 0.14, hue));
    let byte = |v: f64| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    [byte(c.red), byte(c.green), byte(c.blue)]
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

    /// Consecutive cluster ids differ clearly in Oklab (ΔE > 0.1, a difference seen at a glance),
    /// every cluster colour is lighter than the superfluid's and apart from the unclustered amber.
    #[test]
    fn cluster_colours_are_apart_and_light() {
        use palette::{FromColor, Oklab, Srgb};
        let lab = |c: [u8; 3]| Oklab::from_color(Srgb::new(c[0], c[1], c[2]).into_linear::<f64>());
        for id in 1..300 {
            let (a, b) = (lab(cluster_colour(id)), lab(cluster_colour(id + 1)));
            let d = ((a.l - b.l).powi(2) + (a.a - b.a).powi(2) + (a.b - b.b).powi(2)).sqrt();
            assert!(d > 0.1, "ids {id} and {}: ΔE {d}", id + 1);
            assert!(a.l > lab(SUPERFLUID).l + 0.2, "id {id}");
            let n = lab(NORMAL);
            let dn = ((a.l - n.l).powi(2) + (a.a - n.a).powi(2) + (a.b - n.b).powi(2)).sqrt();
            assert!(dn > 0.08, "id {id}: ΔE {dn} from the unclustered amber");
        }
    }
}
