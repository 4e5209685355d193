//! SPH interpolation of particle fields at arbitrary points (Shepard-normalised).

use crate::sph::kernel::CubicSpline;
use crate::sph::state::Snapshot;

/// Shepard-normalised velocity at (x, y): Σ Vⱼ uⱼ W / Σ Vⱼ W over fluid particles and walls (walls
/// carry their no-slip ghost velocity, so the interpolant meets the wall velocity at the wall).
/// None where no particle is within 2h.
pub fn velocity_at(s: &Snapshot, h: f64, x: f64, y: f64) -> Option<(f64, f64)> {
    let k = CubicSpline::<f64>::new(h);
    let r2max = 4.0 * h * h;
    let (mut su, mut sv, mut sw) = (0.0, 0.0, 0.0);
    for j in 0..s.x.len() {
        let (dx, dy) = (x - s.x[j], y - s.y[j]);
        let r2 = dx * dx + dy * dy;
        if r2 >= r2max {
            continue;
        }
        let vw = s.mass[j] / s.rho[j] * k.w(r2.sqrt());
        su += vw * s.interp_vx[j];
        sv += vw * s.interp_vy[j];
        sw += vw;
    }
    (sw > 0.0).then(|| (su / sw, sv / sw))
}
