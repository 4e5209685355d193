//! The sidecar of a frame (`FIELD_STEP.json`): what it shows and how its pixels map to physical
//! units, so that any image can be measured in cm and its 16-bit values read back as densities.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// Sidecar format name and version.
pub const FORMAT: &str = "he4sph-frame";
/// Version 2 added the annotation margins (`margin_px`) and `background`; version 1 sidecars
/// still read, their colour bar (`colour_bar_px`) taken as the right margin.
pub const VERSION: u32 = 2;

/// The annotation margins of a frame (px): the title above the field of view, the colour bar,
/// legends and scale bar on its right. All zero with `output.annotate = false`.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
pub struct Margins {
    pub left: u32,
    pub top: u32,
    pub right: u32,
    pub bottom: u32,
}

/// Everything needed to measure a frame.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct FrameMeta {
    pub format: String,
    pub version: u32,
    pub scene: String,
    pub step: u64,
    /// Simulated time (s).
    pub time: f64,
    pub field: String,
    pub width: u32,
    pub height: u32,
    /// Edge of one pixel (cm).
    pub cm_per_pixel: f64,
    /// Physical position (cm) of the image's top-left corner (of the whole image, margins
    /// included); x grows to the right, y upward, so pixel (i, j) covers
    /// x ∈ origin_x + [i, i+1]·cm_per_pixel, y ∈ origin_y − [j, j+1]·cm_per_pixel.
    pub origin_x_cm: f64,
    pub origin_y_cm: f64,
    /// `rgb8` (colour map, with colour bar and overlays) or `grey16` (raw scaled values).
    pub encoding: String,
    /// Colour map name (`rgb8`), or `linear` (`grey16`).
    pub colormap: String,
    /// Range the colour map spans (units of the field).
    pub value_min: f64,
    pub value_max: f64,
    pub units: String,
    /// For `grey16`: value = offset + scale · pixel.
    pub scale: Option<f64>,
    pub offset: Option<f64>,
    /// Quantum of circulation κ (cm²/s) of the scene, for Γ/κ.
    pub kappa: Option<f64>,
    /// Disc radius drawn for a particle of volume V: r = radius_factor · √(V/π).
    pub radius_factor: f64,
    pub particles: u64,
    /// Version 1 only: pixels of the colour bar on the right (now part of `margin_px`).
    #[serde(default, skip_serializing)]
    pub colour_bar_px: u32,
    /// The annotation margins around the field of view; `count` leaves them out by default.
    #[serde(default)]
    pub margin_px: Margins,
    /// `black` or `white` (`output.background`).
    #[serde(default = "black")]
    pub background: String,
    /// Overlays drawn on top (e.g. `velocity_arrows`, `rotational_force_arrows`).
    pub overlays: Vec<String>,
}

impl FrameMeta {
    /// The sidecar path of an image: same stem, `.json`.
    pub fn path_for(image: &Path) -> PathBuf {
        image.with_extension("json")
    }

    /// Reads the sidecar of `image` if there is one; an unreadable or foreign one is an error.
    pub fn for_image(image: &Path) -> Result<Option<FrameMeta>, String> {
        let p = Self::path_for(image);
        let text = match std::fs::read_to_string(&p) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(format!("{}: {e}", p.display())),
        };
        let v: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| format!("{}: not JSON ({e})", p.display()))?;
        if v.get("format").and_then(|f| f.as_str()) != Some(FORMAT) {
            return Ok(None);
        }
        serde_json::from_value(v)
            .map(Some)
            .map_err(|e| format!("{}: not a he4sph frame sidecar ({e})", p.display()))
    }

    /// The field of view inside the image: (left, top, width, height) in px, the margins left
    /// out. For a version 1 sidecar, the image less its colour bar.
    pub fn field_rect(&self) -> (u32, u32, u32, u32) {
        let m = if self.version < 2 {
            Margins {
                right: self.colour_bar_px,
                ..Margins::default()
            }
        } else {
            self.margin_px
        };
        (
            m.left.min(self.width),
            m.top.min(self.height),
            self.width.saturating_sub(m.left + m.right),
            self.height.saturating_sub(m.top + m.bottom),
        )
    }

    /// Area of one pixel (cm²).
    pub fn pixel_area(&self) -> f64 {
        self.cm_per_pixel * self.cm_per_pixel
    }
}

fn black() -> String {
    "black".into()
}
