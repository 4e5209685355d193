//! Analysis of run results: SPH interpolation, validation against reference data, fits.

pub mod clustering;
pub mod count;
pub mod fit;
pub mod ghia;
pub mod interpolate;
pub mod rotation;
