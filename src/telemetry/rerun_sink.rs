//! Streaming to a Rerun viewer or an `.rrd` file (cargo feature `rerun`). Timelines `step`
//! (sequence) and `sim_time` (seconds). Entity paths, documented in the README:
//!
//! - `particles/normal`, `particles/superfluid`, `particles/wall`: Points2D at (x, −y) cm (so the
//!   view is upright like the frames), radius √(V/π), species colours;
//! - `clusters`: Points2D at the mass centres of normal clusters, labelled with Γ/κ;
//! - `forces/rotational`: Arrows2D, the rotational force Σ m a of each cluster (length scaled so
//!   the largest spans 3 dp), coloured by magnitude;
//! - `velocity`: Arrows2D of the coarse-grid mean velocity (1.2 × the reference speed spans one
//!   cell);
//! - `scalars/COLUMN`: every numeric column of metrics.csv, plus `scalars/clusters`, the number
//!   of normal clusters of at least `output.cluster_min` particles;
//! - `frames/FIELD`: the rendered frames (EncodedImage, PNG).
//!
//! Clusters, circulations, forces and velocities are the step's
//! [`Diagnostics`](crate::analysis::diagnostics::Diagnostics), the ones the frames draw.

/// Where to send the recording.
#[derive(Clone, Debug, Default)]
pub struct Target {
    pub save: Option<std::path::PathBuf>,
    pub connect: Option<String>,
}

impl Target {
    pub fn is_some(&self) -> bool {
        self.save.is_some() || self.connect.is_some()
    }

    /// What opening the recording would refuse, checked without writing anything, so that a run
    /// refuses a bad Rerun option before it touches its directory: both targets given, a build
    /// without the `rerun` feature, a recording whose directory is missing or that names a
    /// directory or a file of a run.
    pub fn check(&self) -> Result<(), String> {
        if !self.is_some() {
            return Ok(());
        }
        if self.save.is_some() && self.connect.is_some() {
            return Err("give either --rerun-save or --rerun-connect, not both".into());
        }
        if !cfg!(feature = "rerun") {
            return Err(NO_RERUN.into());
        }
        if let Some(p) = &self.save {
            crate::output::require_parent("--rerun-save", p, "create it first")
                .map_err(|e| e.to_string())?;
            if p.is_dir() {
                return Err(format!(
                    "--rerun-save {}: is a directory; name the recording file, e.g. {}",
                    p.display(),
                    p.join("run.rrd").display()
                ));
            }
            crate::output::lock::refuse_run_file("--rerun-save", p, &[])
                .map_err(|e| e.to_string())?;
        }
        Ok(())
    }
}

/// Why `--rerun-save` and `--rerun-connect` cannot work in this build.
const NO_RERUN: &str = "this he4sph was built without Rerun support; rebuild with `cargo build --release --features rerun` to use --rerun-save or --rerun-connect";

/// `HOST:PORT` becomes `rerun+http://HOST:PORT/proxy`; full URLs pass unchanged.
pub fn connect_url(addr: &str) -> String {
    if addr.contains("://") {
        addr.to_string()
    } else {
        format!("rerun+http://{addr}/proxy")
    }
}

#[cfg(feature = "rerun")]
mod imp {
    use super::*;
    use crate::analysis::diagnostics::{velocity_grid, CellGrid, Diagnostics};
    use crate::colour::{self, ColourMap};
    use crate::sph::state::Kind;

    pub struct Sink {
        rec: rerun::RecordingStream,
    }

    impl Sink {
        pub fn open(target: &Target, name: &str) -> Result<Sink, String> {
            let b = rerun::RecordingStreamBuilder::new("he4sph").recording_name(name);
            let rec = match (&target.save, &target.connect) {
                (Some(p), None) => b.save(p).map_err(|e| {
                    format!("{}: cannot write the Rerun recording ({e})", p.display())
                })?,
                (None, Some(a)) => b
                    .connect_grpc_opts(connect_url(a))
                    .map_err(|e| format!("cannot connect to the Rerun viewer at {a} ({e})"))?,
                _ => return Err("give either --rerun-save or --rerun-connect, not both".into()),
            };
            Ok(Sink { rec })
        }

        pub fn time(&self, step: u64, t: f64) {
            self.rec.set_time_sequence("step", step as i64);
            self.rec.set_duration_secs("sim_time", t);
        }

        pub fn scalar(&self, name: &str, v: f64) {
            if v.is_finite() {
                let _ = self
                    .rec
                    .log(format!("scalars/{name}"), &rerun::Scalars::new([v]));
            }
        }

        pub fn frame(&self, field: &str, png: Vec<u8>) {
            let _ = self.rec.log(
                format!("frames/{field}"),
                &rerun::EncodedImage::from_file_contents(png).with_media_type("image/png"),
            );
        }

        pub fn state(&self, diag: &Diagnostics) {
            let (s, fc) = (diag.snapshot, &diag.params);
            for (kind, path, col) in [
                (Kind::Normal, "particles/normal", colour::NORMAL),
                (Kind::Superfluid, "particles/superfluid", colour::SUPERFLUID),
                (Kind::Wall, "particles/wall", colour::WALL),
            ] {
                let idx: Vec<usize> = (0..s.x.len()).filter(|&k| s.kind[k] == kind).collect();
                let pts = idx.iter().map(|&k| (s.x[k] as f32, -s.y[k] as f32));
                let radii = idx
                    .iter()
                    .map(|&k| (s.mass[k] / s.rho[k] / std::f64::consts::PI).sqrt() as f32);
                let _ = self.rec.log(
                    path,
                    &rerun::Points2D::new(pts)
                        .with_radii(radii)
                        .with_colors([rerun::Color::from_rgb(col[0], col[1], col[2])]),
                );
            }
            let ids = diag.cluster_ids();
            let n = diag.cluster_count();
            self.scalar("clusters", n as f64);
            if n > 0 && fc.spin > 0.0 {
                let gamma = diag.circulation();
                let acc = diag.rotational_force();
                // per cluster: Σm x, Σm y, Σm, Γ, Σ m ax, Σ m ay
                let mut c = vec![[0.0f64; 6]; n + 1];
                for k in 0..s.x.len() {
                    let e = &mut c[ids[k]];
                    let m = s.mass[k];
                    e[0] += m * s.x[k];
                    e[1] += m * s.y[k];
                    e[2] += m;
                    e[3] += gamma[k];
                    if let Some(a) = acc {
                        e[4] += m * a[k].0;
                        e[5] += m * a[k].1;
                    }
                }
                let c = &c[1..];
                let centres: Vec<(f32, f32)> = c
                    .iter()
                    .map(|e| ((e[0] / e[2]) as f32, (-e[1] / e[2]) as f32))
                    .collect();
                let kappa = fc.kappa.unwrap_or(1.0);
                let labels = c.iter().map(|e| format!("Γ/κ = {:.2}", e[3] / kappa));
                let _ = self.rec.log(
                    "clusters",
                    &rerun::Points2D::new(centres.clone())
                        .with_radii([(0.5 * fc.dp) as f32])
                        .with_labels(labels),
                );
                if acc.is_some() {
                    let fmax = c.iter().map(|e| e[4].hypot(e[5])).fold(0.0, f64::max);
                    if fmax > 0.0 {
                        let span = 3.0 * fc.dp / fmax;
                        let vecs = c
                            .iter()
                            .map(|e| ((e[4] * span) as f32, (-e[5] * span) as f32));
                        let cols = c.iter().map(|e| {
                            let q = ColourMap::Magma.at(0.3 + 0.7 * e[4].hypot(e[5]) / fmax);
                            rerun::Color::from_rgb(q[0], q[1], q[2])
                        });
                        let _ = self.rec.log(
                            "forces/rotational",
                            &rerun::Arrows2D::from_vectors(vecs)
                                .with_origins(centres)
                                .with_colors(cols),
                        );
                    }
                }
            }
            self.vortices(diag);
            self.velocity(diag);
        }

        /// The solver's clusters: centres labelled with id and Γ/κ (vortices white, sub-quantum
        /// clusters grey), and the Magnus force and the repulsion as arrows from the centres,
        /// both scaled so that the largest force of either kind spans 6 dp.
        fn vortices(&self, diag: &Diagnostics) {
            let Some((v, qk)) = diag.vortices else {
                return;
            };
            let fc = &diag.params;
            let kappa = fc.kappa.unwrap_or(1.0);
            let centres: Vec<(f32, f32)> = v
                .clusters
                .iter()
                .map(|c| (c.centre.0 as f32, -c.centre.1 as f32))
                .collect();
            let labels = v
                .clusters
                .iter()
                .map(|c| format!("{}: Γ/κ = {:.2}", c.id, c.gamma / kappa));
            let cols = v.clusters.iter().map(|c| {
                if c.is_vortex(qk) {
                    rerun::Color::from_rgb(255, 255, 255)
                } else {
                    rerun::Color::from_rgb(150, 150, 150)
                }
            });
            let _ = self.rec.log(
                "vortices/centres",
                &rerun::Points2D::new(centres.clone())
                    .with_radii([(0.8 * fc.dp) as f32])
                    .with_labels(labels)
                    .with_colors(cols),
            );
            let fmax = v.largest_force();
            if fmax > 0.0 {
                let span = 6.0 * fc.dp / fmax;
                for (path, pick, col) in [
                    ("vortices/magnus", 0, rerun::Color::from_rgb(255, 150, 40)),
                    (
                        "vortices/interaction",
                        1,
                        rerun::Color::from_rgb(60, 220, 255),
                    ),
                ] {
                    let vecs = v.clusters.iter().map(|c| {
                        let f = if pick == 0 { c.magnus } else { c.interaction };
                        ((f.0 * span) as f32, (-f.1 * span) as f32)
                    });
                    let _ = self.rec.log(
                        path,
                        &rerun::Arrows2D::from_vectors(vecs)
                            .with_origins(centres.clone())
                            .with_colors([col]),
                    );
                }
            }
        }

        fn velocity(&self, diag: &Diagnostics) {
            let (s, fc) = (diag.snapshot, &diag.params);
            // 24 cells across the particles' box, padded by dp as the frames' view is
            let g = CellGrid::fit(s, fc.dp, 24);
            let grid = velocity_grid(s, &g);
            let scale = g.cell / (1.2 * fc.reference_speed.max(1e-30));
            let origins = grid.iter().map(|g| (g.0 as f32, -g.1 as f32));
            let vecs = grid
                .iter()
                .map(|g| ((g.2 * scale) as f32, (-g.3 * scale) as f32));
            let _ = self.rec.log(
                "velocity",
                &rerun::Arrows2D::from_vectors(vecs).with_origins(origins),
            );
        }

        pub fn flush(&self) {
            let _ = self.rec.flush_blocking();
        }
    }
}

#[cfg(not(feature = "rerun"))]
mod imp {
    use super::*;
    use crate::analysis::diagnostics::Diagnostics;

    /// Stands in where the `rerun` feature is off: it cannot be opened.
    pub enum Sink {}

    impl Sink {
        pub fn open(_: &Target, _: &str) -> Result<Sink, String> {
            Err(NO_RERUN.into())
        }
        pub fn time(&self, _: u64, _: f64) {
            match *self {}
        }
        pub fn scalar(&self, _: &str, _: f64) {
            match *self {}
        }
        pub fn frame(&self, _: &str, _: Vec<u8>) {
            match *self {}
        }
        pub fn state(&self, _: &Diagnostics) {
            match *self {}
        }
        pub fn flush(&self) {
            match *self {}
        }
    }
}

pub use imp::Sink;
