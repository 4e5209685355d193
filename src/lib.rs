//! he4sph: smoothed-particle hydrodynamics of rotating superfluid helium-4.
//!
//! The solver is organised as passes over a structure-of-arrays particle state behind the
//! [`backend::Backend`] trait; each physics term lives in its own file under [`sph::terms`].
//! See ARCHITECTURE.md for the map.

pub mod analysis;
pub mod app;
// rust-version 1.89 (for `File::try_lock`, the run-directory lock) makes clippy ask for
// `is_multiple_of` (1.87) in place of `% n == 0`; the backend's one such test is left to the
// solver's owner, and this allow goes when it is converted.
#[allow(clippy::manual_is_multiple_of)]
pub mod backend;
pub mod cli;
pub mod colour;
pub mod config;
pub mod error;
pub mod output;
pub mod physics;
pub mod render;
pub mod run;
pub mod scenes;
pub mod sph;
pub mod telemetry;
pub mod validation;

pub use error::{Error, Result};
