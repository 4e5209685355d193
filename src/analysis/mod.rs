//! Analysis of run results: SPH interpolation, validation against reference data, fits.

pub mod fit;
pub mod ghia;
pub mod interpolate;
