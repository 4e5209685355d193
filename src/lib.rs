//! he4sph: smoothed-particle hydrodynamics of rotating superfluid helium-4.
//!
//! The solver is organised as passes over a structure-of-arrays particle state behind the
//! [`backend::Backend`] trait; each physics term lives in its own file under [`sph::terms`].
//! See ARCHITECTURE.md for the map.

pub mod analysis;
pub mod app;
pub mod backend;
pub mod cli;
pub mod colour;
pub mod config;
pub mod device;
pub mod error;
pub mod output;
pub mod physics;
pub mod ranks;
pub mod render;
pub mod report;
pub mod run;
pub mod scenes;
pub(crate) mod signals;
pub mod sph;
pub mod telemetry;
pub mod validation;
pub mod vortex;

pub use error::{Error, Result};
