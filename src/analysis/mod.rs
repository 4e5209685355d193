//! Analysis of run results: SPH interpolation, validation against reference data, fits, and the
//! diagnostics of a snapshot that frames, Rerun and metrics read; a run's vortex lattice relaxed
//! in place (`he4sph lattice`).

pub mod clustering;
pub mod count;
pub mod diagnostics;
pub mod fit;
pub mod ghia;
pub mod interpolate;
pub mod relaxation;
pub mod rotation;
