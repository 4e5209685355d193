//! The SPH machinery shared by every scene and backend: kernel, neighbour grid, particle state, the
//! physics terms (one file each) and the solver parameters.

pub mod grid;
pub mod kernel;
pub mod params;
pub mod passes;
pub mod real;
pub mod rng;
pub mod state;
pub mod terms;
