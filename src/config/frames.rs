//! The names a scene's `[output]` gives its frames: the fields it draws. Resolved here once, so the
//! driver and the renderer read typed values and never parse a name again.

use std::fmt;

use serde::Serialize;

/// The fields a scene can list in `output.fields`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Field {
    /// Normal, superfluid and wall particles in three colours.
    Species,
    /// |v| (cm/s).
    Speed,
    /// Particle spin ω (rad/s).
    Spin,
    /// Pressure (dyn/cm²).
    Pressure,
    /// Groups of linked normal particles, one colour each.
    Cluster,
    /// Circulation density 2ωm/ρ per particle area, 16-bit grey with its scale (1/s).
    Circulation,
    /// Species underlay with velocity arrows on a coarse grid.
    Velocity,
    /// Species underlay with one arrow per cluster: the rotational force.
    Forces,
    /// The detected clusters (vortex dynamics): each vortex in its own colour by tracking id,
    /// sub-quantum clusters dimmed, centres marked, the Magnus force and the repulsion as two
    /// arrows per cluster.
    Vortex,
}

impl Field {
    /// The names, in the order of the variants.
    pub const NAMES: &'static [&'static str] = &[
        "species",
        "speed",
        "spin",
        "pressure",
        "cluster",
        "circulation",
        "velocity",
        "forces",
        "vortex",
    ];

    pub fn parse(s: &str) -> Option<Field> {
        Some(match s {
            "species" => Field::Species,
            "speed" => Field::Speed,
            "spin" => Field::Spin,
            "pressure" => Field::Pressure,
            "cluster" => Field::Cluster,
            "circulation" => Field::Circulation,
            "velocity" => Field::Velocity,
            "forces" => Field::Forces,
            "vortex" => Field::Vortex,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// Fields that only mean something with two species.
    pub fn needs_two_fluid(self) -> bool {
        matches!(
            self,
            Field::Spin | Field::Cluster | Field::Circulation | Field::Forces | Field::Vortex
        )
    }
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_follow_the_variants() {
        for name in Field::NAMES {
            let f = Field::parse(name).expect("a listed name parses");
            assert_eq!(f.name(), *name);
            assert_eq!(serde_json::to_string(&f).unwrap(), format!("\"{name}\""));
        }
        assert_eq!(Field::parse("vorticity"), None);
    }
}
