//! manifest.json: what ran (scene, seed, backend, precision, threads), how far and how fast, the
//! final state's hash, how it ended, and what the scene kind and the observers add.

use serde_json::json;

use crate::backend::Backend;
use crate::config::Scene;
use crate::telemetry::peak_rss;
use crate::validation::Validation;

/// The manifest of a run at a moment: `status` is running, completed, steady, interrupted,
/// blow-up or failed, with `message` saying why where it is not one of the first three.
pub fn manifest(
    scene: &Scene,
    validation: &dyn Validation,
    b: &dyn Backend,
    threads: usize,
    wall: f64,
    status: &str,
    message: Option<&str>,
) -> serde_json::Value {
    let psps = b.len() as f64 * b.steps() as f64 / wall.max(1e-12);
    json!({
        "he4sph_version": env!("CARGO_PKG_VERSION"),
        "status": status,
        "message": message,
        "scene": scene,
        "seed": scene.seed,
        "backend": b.name(),
        "adapter": b.adapter(),
        "precision": b.precision(),
        "simd": b.simd(),
        // reads of the whole state from the device (GPU backend): rows, VTK, checkpoints,
        // detections and the hash; frames are splatted on the device (`frames_from`)
        "device_state_reads": b.state_reads(),
        "device_memory_bytes": b.device_bytes(),
        "decomposition": b.decomposition(),
        "frames_from": if b.frames().is_some() { "device" } else { "host" },
        "threads": threads,
        "particles": b.len(),
        "fluid_particles": b.fluid_len(),
        "steps": b.steps(),
        "sim_time": b.time(),
        "wall_seconds": wall,
        "particle_steps_per_second": psps,
        "peak_rss_bytes": peak_rss(),
        // the steps' stages; the backend's work before the first step apart
        "stage_seconds": b.timers().seconds(),
        "setup_seconds": b.timers().setup.as_secs_f64(),
        "terms": b.terms(),
        "final_state_sha256": b.state_hash(),
        "two_fluid": validation.two_fluid_constants(scene),
        "particles_per_quantum": particles_per_quantum(b),
    })
}

/// Normal particles that carry one quantum qκ under Eq. 18 (each carries 2ω0 m/ρ = 2ω0 dp²):
/// qκ/(2ω0 dp²), for scenes with vortex dynamics (SPEC §6's scaling; the paper's scene has ≈ 312
/// at Cω = 0.004). None without vortex dynamics or spin.
fn particles_per_quantum(b: &dyn Backend) -> Option<f64> {
    let v = b.params().vortex.as_ref()?;
    let n = v.q_kappa() / (2.0 * v.spin * v.dp * v.dp);
    n.is_finite().then_some(n)
}

/// The manifest of a run whose backend could not be built.
pub fn failed_to_start(scene: &Scene, message: &str) -> serde_json::Value {
    json!({"status": "failed", "message": message, "scene": scene})
}
