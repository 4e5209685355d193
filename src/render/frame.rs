//! One frame of one field: the particles of a snapshot turned into splat inputs, drawn on the
//! device, then finished on the host (colour bar, arrows) and encoded as PNG with its sidecar.

use crate::analysis::clustering::{components, sizes};
use crate::sph::kernel::CubicSpline;
use crate::sph::state::{Kind, Snapshot};
use crate::sph::terms::rotational_viscosity_tsuzuki2021::curl_pair;

use super::colormap::{self, ColourMap};
use super::draw::{self, Canvas};
use super::meta::{FrameMeta, FORMAT, VERSION};
use super::splat::{Gpu, GpuParticle, Shade};

/// The fields a scene can list in `output.fields`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Field {
    /// Normal, superfluid and wall particles in three colours.
    Species,
    /// |v| (cm/s).
    Speed,
    /// Particle spin ω (rad/s).
    Spin,
    /// Pressure (dyn/cm²).
    Pressure,
    /// Groups of linked normal particles, one colour each.
    Cluster,
    /// Circulation density 2ωm/ρ per particle area, 16-bit grey with its scale (1/s).
    Circulation,
    /// Species underlay with velocity arrows on a coarse grid.
    Velocity,
    /// Species underlay with one arrow per cluster: the rotational force.
    Forces,
}

impl Field {
    pub const NAMES: &'static [&'static str] = &[
        "species",
        "speed",
        "spin",
        "pressure",
        "cluster",
        "circulation",
        "velocity",
        "forces",
    ];

    pub fn parse(s: &str) -> Option<Field> {
        Some(match s {
            "species" => Field::Species,
            "speed" => Field::Speed,
            "spin" => Field::Spin,
            "pressure" => Field::Pressure,
            "cluster" => Field::Cluster,
            "circulation" => Field::Circulation,
            "velocity" => Field::Velocity,
            "forces" => Field::Forces,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// Fields that only mean something with two species.
    pub fn needs_two_fluid(self) -> bool {
        matches!(
            self,
            Field::Spin | Field::Cluster | Field::Circulation | Field::Forces
        )
    }
}

/// Frame settings resolved from `[output]`.
#[derive(Clone, Debug)]
pub struct FrameSettings {
    /// Width of the field of view (px); the height follows the domain's aspect ratio.
    pub width: u32,
    pub fields: Vec<Field>,
    /// Overrides the per-field colour map.
    pub colormap: Option<ColourMap>,
    /// Top of the speed scale (cm/s); 0 = 1.2 × the scene's reference speed.
    pub speed_max: f64,
    /// Disc radius over √(V/π).
    pub radius_factor: f64,
    /// Velocity arrows across the view.
    pub arrows_across: u32,
    /// Normal particles closer than this (in dp) belong to one cluster.
    pub cluster_link: f64,
    /// Smallest cluster (particles) that gets an id colour and a force arrow.
    pub cluster_min: usize,
}

impl Default for FrameSettings {
    fn default() -> Self {
        FrameSettings {
            width: 1024,
            fields: vec![Field::Species],
            colormap: None,
            speed_max: 0.0,
            radius_factor: 1.0,
            arrows_across: 24,
            cluster_link: 1.2,
            cluster_min: 5,
        }
    }
}

/// What a frame is drawn from.
pub struct FrameContext<'a> {
    pub scene: &'a str,
    pub step: u64,
    pub time: f64,
    pub snapshot: &'a Snapshot,
    /// Particle spacing and smoothing length (cm).
    pub dp: f64,
    pub h: f64,
    /// Spin ω0 of normal and wall particles (rad/s); 0 without two-fluid physics.
    pub spin: f64,
    pub kappa: Option<f64>,
    /// Speed that sets the speed scale and the arrow length (cm/s).
    pub reference_speed: f64,
    /// 2ηr/ρn of the rotational force, when that term is on.
    pub rotational: Option<f64>,
}

/// Where the field of view lies: fixed at the first frame, so a movie does not jump.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    pub width: u32,
    pub height: u32,
    pub cm_per_pixel: f64,
    pub origin_x: f64,
    pub origin_y: f64,
}

impl View {
    /// The bounding box of all particles with half a spacing to spare, `width` pixels across.
    pub fn fit(s: &Snapshot, dp: f64, width: u32) -> View {
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for k in 0..s.x.len() {
            x0 = x0.min(s.x[k]);
            x1 = x1.max(s.x[k]);
            y0 = y0.min(s.y[k]);
            y1 = y1.max(s.y[k]);
        }
        if s.x.is_empty() {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        let pad = dp;
        let (x0, x1, y0, y1) = (x0 - pad, x1 + pad, y0 - pad, y1 + pad);
        let cm_per_pixel = (x1 - x0) / width as f64;
        let height = ((y1 - y0) / cm_per_pixel).ceil().max(1.0) as u32;
        View {
            width,
            height,
            cm_per_pixel,
            origin_x: x0,
            origin_y: y1,
        }
    }

    pub fn to_px(&self, x: f64, y: f64) -> (f64, f64) {
        (
            (x - self.origin_x) / self.cm_per_pixel,
            (self.origin_y - y) / self.cm_per_pixel,
        )
    }
}

/// A finished frame.
pub enum Image {
    Rgb(Canvas),
    Grey16 {
        width: u32,
        height: u32,
        data: Vec<u16>,
    },
}

/// A frame with its sidecar.
pub struct Frame {
    pub field: Field,
    pub image: Image,
    pub meta: FrameMeta,
}

/// Normal-particle clusters: an id per particle (0 = none) for groups of at least `min`
/// particles linked within `link`, numbered from 1 in order of their first particle.
pub fn cluster_ids(s: &Snapshot, link: f64, min: usize) -> Vec<usize> {
    let idx: Vec<usize> = (0..s.x.len())
        .filter(|&k| s.kind[k] == Kind::Normal)
        .collect();
    let pts: Vec<(f64, f64)> = idx.iter().map(|&k| (s.x[k], s.y[k])).collect();
    let comp = components(&pts, link);
    let size = sizes(&comp);
    let mut renumber = vec![0usize; size.len()];
    let mut next = 0;
    for &c in &comp {
        if size[c as usize] >= min && renumber[c as usize] == 0 {
            next += 1;
            renumber[c as usize] = next;
        }
    }
    let mut ids = vec![0usize; s.x.len()];
    for (j, &k) in idx.iter().enumerate() {
        ids[k] = renumber[comp[j] as usize];
    }
    ids
}

/// Circulation 2ωm/ρ of each particle (cm²/s): ω0 on normal particles, 0 elsewhere.
pub fn particle_circulation(s: &Snapshot, spin: f64) -> Vec<f64> {
    (0..s.x.len())
        .map(|k| {
            if s.kind[k] == Kind::Normal {
                2.0 * spin * s.mass[k] / s.rho[k]
            } else {
                0.0
            }
        })
        .collect()
}

/// The rotational force 2ηr/ρn ∇×ω on every normal particle (cm/s²), the same pair term the
/// solver uses, over a cell grid of the snapshot.
pub fn rotational_acceleration(s: &Snapshot, h: f64, spin: f64, coef: f64) -> Vec<(f64, f64)> {
    let k = CubicSpline::<f64>::new(h);
    let cell = 2.0 * h;
    let key = |x: f64, y: f64| ((x / cell).floor() as i64, (y / cell).floor() as i64);
    let mut grid: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
    for j in 0..s.x.len() {
        grid.entry(key(s.x[j], s.y[j])).or_default().push(j);
    }
    let spin_of = |kind: Kind| if kind == Kind::Superfluid { 0.0 } else { spin };
    (0..s.x.len())
        .map(|i| {
            if s.kind[i] != Kind::Normal {
                return (0.0, 0.0);
            }
            let (cx, cy) = key(s.x[i], s.y[i]);
            let (mut ax, mut ay) = (0.0, 0.0);
            for oy in -1..=1 {
                for ox in -1..=1 {
                    for &j in grid
                        .get(&(cx + ox, cy + oy))
                        .map(Vec::as_slice)
                        .unwrap_or(&[])
                    {
                        let (dx, dy) = (s.x[i] - s.x[j], s.y[i] - s.y[j]);
                        let r = dx.hypot(dy);
                        if j == i || r >= 2.0 * h {
                            continue;
                        }
                        let vol = s.mass[j] / s.rho[j];
                        let (a, b) =
                            curl_pair(vol, k.grad_factor(r), dx, dy, spin + spin_of(s.kind[j]));
                        ax += a;
                        ay += b;
                    }
                }
            }
            (coef * ax, coef * ay)
        })
        .collect()
}

fn map_for(field: Field, settings: &FrameSettings) -> ColourMap {
    settings.colormap.unwrap_or(match field {
        Field::Pressure => ColourMap::Coolwarm,
        Field::Spin => ColourMap::Cividis,
        _ => ColourMap::Viridis,
    })
}

fn lut_of(colours: &[[u8; 3]]) -> [u32; 256] {
    let mut lut = [colormap::pack(colormap::BACKGROUND); 256];
    for (k, c) in colours.iter().take(256).enumerate() {
        lut[k] = colormap::pack(*c);
    }
    lut
}

fn species_code(k: Kind) -> f32 {
    match k {
        Kind::Normal => 0.0,
        Kind::Superfluid => 1.0,
        Kind::Wall => 2.0,
    }
}

/// Wall particles in continuous fields: drawn in the wall grey through the categorical slot.
const WALL_SENTINEL: f32 = -3.0e38;

/// Draws one field of `ctx` in `view`.
pub fn render(
    gpu: &Gpu,
    ctx: &FrameContext,
    view: &View,
    settings: &FrameSettings,
    field: Field,
) -> Result<Frame, String> {
    let s = ctx.snapshot;
    let n = s.x.len();
    let radius = |k: usize| {
        settings.radius_factor * (s.mass[k] / s.rho[k] / std::f64::consts::PI).sqrt()
            / view.cm_per_pixel
    };
    let make = |value: &dyn Fn(usize) -> f32| -> Vec<GpuParticle> {
        (0..n)
            .map(|k| {
                let (x, y) = view.to_px(s.x[k], s.y[k]);
                GpuParticle {
                    x: x as f32,
                    y: y as f32,
                    r: radius(k) as f32,
                    value: value(k),
                }
            })
            .collect()
    };
    let bg = colormap::pack(colormap::BACKGROUND);
    let species_lut = lut_of(&[colormap::NORMAL, colormap::SUPERFLUID, colormap::WALL]);
    let mut overlays = Vec::new();
    let mut units = String::new();
    let (vmin, vmax, map_name, image, scale, offset);
    match field {
        Field::Species | Field::Velocity | Field::Forces | Field::Cluster => {
            let (parts, lut) = if field == Field::Cluster {
                let ids = cluster_ids(s, settings.cluster_link * ctx.dp, settings.cluster_min);
                let mut colours = vec![colormap::SUPERFLUID, colormap::WALL];
                colours.extend((1..=253).map(colormap::cluster_colour));
                let parts = make(&|k| match s.kind[k] {
                    Kind::Wall => 1.0,
                    Kind::Superfluid => 0.0,
                    // ids cycle through the 253 colours; unclustered normal particles stay normal
                    Kind::Normal if ids[k] == 0 => 255.0,
                    Kind::Normal => (2 + (ids[k] - 1) % 253) as f32,
                });
                let mut lut = lut_of(&colours);
                lut[255] = colormap::pack(colormap::NORMAL);
                (parts, lut)
            } else {
                (make(&|k| species_code(s.kind[k])), species_lut)
            };
            let words = gpu.draw(
                view.width,
                view.height,
                &parts,
                Shade::Categorical,
                &lut,
                bg,
            )?;
            let mut c = canvas_of(view, &words, 0);
            match field {
                Field::Velocity => {
                    c.dim(0.55);
                    velocity_arrows(&mut c, ctx, view, settings);
                    overlays.push("velocity_arrows".to_string());
                }
                Field::Forces => {
                    c.dim(0.55);
                    if let Some(coef) = ctx.rotational {
                        force_arrows(&mut c, ctx, view, settings, coef);
                        overlays.push("rotational_force_arrows".to_string());
                    }
                }
                _ => {}
            }
            (vmin, vmax) = (0.0, 2.0);
            map_name = if field == Field::Cluster {
                "cluster-ids"
            } else {
                "species"
            };
            image = Image::Rgb(c);
            (scale, offset) = (None, None);
        }
        Field::Speed | Field::Spin | Field::Pressure => {
            let value: Vec<f64> = (0..n)
                .map(|k| match field {
                    Field::Speed => s.vx[k].hypot(s.vy[k]),
                    Field::Spin => {
                        if s.kind[k] == Kind::Superfluid {
                            0.0
                        } else {
                            ctx.spin
                        }
                    }
                    _ => s.p[k],
                })
                .collect();
            let fluid = || (0..n).filter(|&k| s.kind[k].is_fluid()).map(|k| value[k]);
            let (lo, hi) = match field {
                Field::Speed => (
                    0.0,
                    if settings.speed_max > 0.0 {
                        settings.speed_max
                    } else {
                        1.2 * ctx.reference_speed.max(1e-30)
                    },
                ),
                Field::Spin => (0.0, ctx.spin.max(1e-30)),
                _ => {
                    let lo = fluid().fold(f64::MAX, f64::min);
                    let hi = fluid().fold(f64::MIN, f64::max);
                    if lo < hi {
                        (lo, hi)
                    } else {
                        (lo - 1.0, lo + 1.0)
                    }
                }
            };
            units = match field {
                Field::Speed => "cm/s",
                Field::Spin => "rad/s",
                _ => "dyn/cm^2",
            }
            .into();
            let map = map_for(field, settings);
            let mut lut = [0u32; 256];
            for (k, l) in lut.iter_mut().enumerate() {
                *l = colormap::pack(map.table()[k]);
            }
            let parts = make(&|k| {
                if s.kind[k] == Kind::Wall {
                    WALL_SENTINEL
                } else {
                    value[k] as f32
                }
            });
            let words = gpu.draw(
                view.width,
                view.height,
                &parts,
                Shade::Map {
                    vmin: lo as f32,
                    vmax: hi as f32,
                },
                &lut,
                bg,
            )?;
            let bar = draw::bar_width(view.height);
            let mut c = canvas_of(view, &words, bar);
            draw::colour_bar(&mut c, view.width, map, lo, hi);
            (vmin, vmax) = (lo, hi);
            map_name = map.name();
            image = Image::Rgb(c);
            (scale, offset) = (None, None);
        }
        Field::Circulation => {
            let g = particle_circulation(s, ctx.spin);
            let pa = view.cm_per_pixel * view.cm_per_pixel;
            let parts = make(&|k| g[k] as f32);
            let words = gpu.draw(
                view.width,
                view.height,
                &parts,
                Shade::Density {
                    pixel_area: pa as f32,
                },
                &[0; 256],
                0,
            )?;
            let dens: Vec<f64> = words.iter().map(|&w| f32::from_bits(w) as f64).collect();
            let hi = dens.iter().copied().fold(0.0, f64::max);
            let sc = if hi > 0.0 { hi / 65535.0 } else { 1.0 };
            let data = dens
                .iter()
                .map(|&d| (d.max(0.0) / sc).round().min(65535.0) as u16)
                .collect();
            units = "1/s".into();
            (vmin, vmax) = (0.0, hi);
            map_name = "linear";
            image = Image::Grey16 {
                width: view.width,
                height: view.height,
                data,
            };
            (scale, offset) = (Some(sc), Some(0.0));
        }
    }
    let (w, h) = match &image {
        Image::Rgb(c) => (c.width, c.height),
        Image::Grey16 { width, height, .. } => (*width, *height),
    };
    Ok(Frame {
        field,
        meta: FrameMeta {
            format: FORMAT.into(),
            version: VERSION,
            scene: ctx.scene.into(),
            step: ctx.step,
            time: ctx.time,
            field: field.name().into(),
            width: w,
            height: h,
            cm_per_pixel: view.cm_per_pixel,
            origin_x_cm: view.origin_x,
            origin_y_cm: view.origin_y,
            encoding: if scale.is_some() { "grey16" } else { "rgb8" }.into(),
            colormap: map_name.into(),
            value_min: vmin,
            value_max: vmax,
            units,
            scale,
            offset,
            kappa: ctx.kappa,
            radius_factor: settings.radius_factor,
            particles: n as u64,
            colour_bar_px: w - view.width,
            overlays,
        },
        image,
    })
}

fn canvas_of(view: &View, words: &[u32], bar: u32) -> Canvas {
    let w = (view.width + bar) as usize;
    let mut c = Canvas::new(view.width + bar, view.height, colormap::BACKGROUND);
    for (y, row) in words.chunks_exact(view.width as usize).enumerate() {
        let out = &mut c.rgb[y * w * 3..(y * w + view.width as usize) * 3];
        for (px, &word) in out.chunks_exact_mut(3).zip(row) {
            px.copy_from_slice(&colormap::unpack(word));
        }
    }
    c
}

/// Mean velocity of the fluid particles in each cell of an `nx`×`ny` grid of `cell`-cm cells
/// whose top-left corner is (x0, y_top); cells with fewer than 3 particles are left out. Returns
/// (centre x, centre y, vx, vy) in cm and cm/s.
pub fn velocity_grid(
    s: &Snapshot,
    (x0, y_top): (f64, f64),
    cell: f64,
    (nx, ny): (usize, usize),
) -> Vec<(f64, f64, f64, f64)> {
    let mut acc = vec![(0.0, 0.0, 0u32); nx * ny];
    for k in 0..s.x.len() {
        if !s.kind[k].is_fluid() {
            continue;
        }
        let (i, j) = ((s.x[k] - x0) / cell, (y_top - s.y[k]) / cell);
        if i < 0.0 || j < 0.0 || i >= nx as f64 || j >= ny as f64 {
            continue;
        }
        let a = &mut acc[j as usize * nx + i as usize];
        a.0 += s.vx[k];
        a.1 += s.vy[k];
        a.2 += 1;
    }
    let mut out = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let (sx, sy, m) = acc[j * nx + i];
            if m >= 3 {
                let centre = (
                    x0 + (i as f64 + 0.5) * cell,
                    y_top - (j as f64 + 0.5) * cell,
                );
                out.push((centre.0, centre.1, sx / m as f64, sy / m as f64));
            }
        }
    }
    out
}

/// The velocity grid as arrows, scaled so that the top of the speed scale spans 0.9 of a cell;
/// colour by speed.
fn velocity_arrows(c: &mut Canvas, ctx: &FrameContext, view: &View, settings: &FrameSettings) {
    let nx = settings.arrows_across.max(1) as usize;
    let cell_px = view.width as f64 / nx as f64;
    let ny = (view.height as f64 / cell_px).ceil() as usize;
    let grid = velocity_grid(
        ctx.snapshot,
        (view.origin_x, view.origin_y),
        cell_px * view.cm_per_pixel,
        (nx, ny),
    );
    let vref = if settings.speed_max > 0.0 {
        settings.speed_max
    } else {
        1.2 * ctx.reference_speed.max(1e-30)
    };
    let thick = (view.width as f64 / 600.0).max(1.0).round();
    for (x, y, vx, vy) in grid {
        let speed = vx.hypot(vy);
        let centre = view.to_px(x, y);
        let len = cell_px * 0.9 * (speed / vref).min(1.5);
        let (ux, uy) = if speed > 0.0 {
            (vx / speed, -vy / speed)
        } else {
            (0.0, 0.0)
        };
        let tail = (centre.0 - 0.5 * len * ux, centre.1 - 0.5 * len * uy);
        let head = (centre.0 + 0.5 * len * ux, centre.1 + 0.5 * len * uy);
        c.arrow(
            tail,
            head,
            thick,
            ColourMap::Magma.at(0.35 + 0.65 * (speed / vref).min(1.0)),
        );
    }
}

/// The rotational force on clusters: a thin arrow on each clustered normal particle (its
/// acceleration; the 95th percentile spans 1.5 dp), which shows the torque the force exerts along
/// the cluster's edge, and one thick arrow per cluster at its mass centre for the net force
/// Σ m a (the largest spans 4 dp); colour by magnitude within each set.
fn force_arrows(
    c: &mut Canvas,
    ctx: &FrameContext,
    view: &View,
    settings: &FrameSettings,
    coef: f64,
) {
    let s = ctx.snapshot;
    let ids = cluster_ids(s, settings.cluster_link * ctx.dp, settings.cluster_min);
    let nclusters = ids.iter().copied().max().unwrap_or(0);
    if nclusters == 0 {
        return;
    }
    let acc = rotational_acceleration(s, ctx.h, ctx.spin, coef);
    let px_per_dp = ctx.dp / view.cm_per_pixel;
    let mut mags: Vec<f64> = (0..s.x.len())
        .filter(|&k| ids[k] > 0)
        .map(|k| acc[k].0.hypot(acc[k].1))
        .collect();
    mags.sort_by(f64::total_cmp);
    let p95 = mags.get(mags.len() * 95 / 100).copied().unwrap_or(0.0);
    if p95 > 0.0 {
        let thin = (px_per_dp / 8.0).clamp(1.0, 3.0).round();
        for k in (0..s.x.len()).filter(|&k| ids[k] > 0) {
            let (ax, ay) = acc[k];
            let a = ax.hypot(ay);
            let len = 1.5 * px_per_dp * (a / p95).min(1.5);
            let (cx, cy) = view.to_px(s.x[k], s.y[k]);
            let (ux, uy) = (ax / a.max(1e-300), -ay / a.max(1e-300));
            c.arrow(
                (cx, cy),
                (cx + len * ux, cy + len * uy),
                thin,
                ColourMap::Magma.at(0.3 + 0.7 * (a / p95).min(1.0)),
            );
        }
    }
    let mut sum = vec![(0.0, 0.0, 0.0, 0.0, 0.0); nclusters + 1];
    for k in 0..s.x.len() {
        if ids[k] == 0 {
            continue;
        }
        let e = &mut sum[ids[k]];
        let m = s.mass[k];
        e.0 += m * s.x[k];
        e.1 += m * s.y[k];
        e.2 += m;
        e.3 += m * acc[k].0;
        e.4 += m * acc[k].1;
    }
    let fmax = sum[1..].iter().map(|e| e.3.hypot(e.4)).fold(0.0, f64::max);
    if fmax <= 0.0 {
        return;
    }
    let thick = (px_per_dp / 3.0).clamp(2.0, 6.0).round();
    for e in &sum[1..] {
        let (cx, cy) = view.to_px(e.0 / e.2, e.1 / e.2);
        let f = e.3.hypot(e.4);
        let len = 4.0 * px_per_dp * f / fmax;
        let (ux, uy) = (e.3 / f.max(1e-300), -e.4 / f.max(1e-300));
        let colour = ColourMap::Viridis.at(0.4 + 0.6 * f / fmax);
        c.arrow((cx, cy), (cx + len * ux, cy + len * uy), thick, colour);
    }
}

/// PNG bytes of a frame (RGB8 or 16-bit grey), fast compression.
pub fn encode_png(image: &Image) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    {
        let (w, h, color, depth) = match image {
            Image::Rgb(c) => (c.width, c.height, png::ColorType::Rgb, png::BitDepth::Eight),
            Image::Grey16 { width, height, .. } => (
                *width,
                *height,
                png::ColorType::Grayscale,
                png::BitDepth::Sixteen,
            ),
        };
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(color);
        enc.set_depth(depth);
        enc.set_compression(png::Compression::Fast);
        let mut wr = enc.write_header().map_err(|e| e.to_string())?;
        match image {
            Image::Rgb(c) => wr.write_image_data(&c.rgb),
            Image::Grey16 { data, .. } => {
                let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_be_bytes()).collect();
                wr.write_image_data(&bytes)
            }
        }
        .map_err(|e| e.to_string())?;
    }
    Ok(out)
}
