//! The SPH machinery shared by every scene and backend: kernel, neighbour grid, particle state, the
//! physics terms (one file each) and the solver parameters.

pub mod grid;
pub mod kernel;
pub mod params;
pub mod passes;
pub mod real;
pub mod rng;
pub mod rotation;
pub mod share;
pub mod state;
pub mod terms;

/// The smallest share of `n` particles that one rayon task takes in a per-particle map: at most
/// 1024, and small enough that each thread gets about eight (with few particles, a few large
/// shares leave one thread idle while the other finishes: at 3 136 particles, shares of 1024 gave
/// the two threads 2 : 1).
pub fn task_grain(n: usize) -> usize {
    (n / (8 * rayon::current_num_threads())).clamp(64, 1024)
}
