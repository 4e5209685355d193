//! One frame of one field: the particles of a snapshot turned into splat inputs, drawn on the
//! device, then finished on the host (arrows and marks on the field; title and key in margins
//! around it, `annotate.rs`) and encoded as PNG with its sidecar.

use glam::DVec2;

use crate::analysis::diagnostics::{self, CellGrid, Diagnostics};
use crate::colour::{self, Background, ColourMap};
pub use crate::config::Field;
use crate::config::OutputSection;
use crate::device::{DeviceFrames, DeviceSplat, SplatRequest, SplatValue};
use crate::output::frame_meta::{FrameMeta, Margins, FORMAT, VERSION};
use crate::sph::state::{Kind, Snapshot};

use super::annotate::{self, Annotation, Key, Ramp};
use super::colormap;
use super::draw::{self, Canvas};
use super::splat::{Gpu, GpuParticle, Shade, Splat};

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
    /// Title and key in margins outside the field of view (`output.annotate`).
    pub annotate: bool,
    /// Colour outside the particles and of the margins (`output.background`).
    pub background: Background,
    /// A length bar in the key (`output.scale_bar`; needs `annotate`).
    pub scale_bar: bool,
}

impl From<&OutputSection> for FrameSettings {
    /// The scene's `[output]` frame keys, already typed and range-checked by `config`.
    fn from(o: &OutputSection) -> Self {
        FrameSettings {
            width: o.frame_width as u32,
            fields: o.fields.clone(),
            colormap: o.colormap,
            speed_max: o.speed_max,
            radius_factor: o.frame_radius_factor,
            arrows_across: o.arrows_across as u32,
            cluster_link: o.cluster_link,
            cluster_min: o.cluster_min as usize,
            annotate: o.annotate,
            background: o.background,
            scale_bar: o.scale_bar,
        }
    }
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
            annotate: true,
            background: Background::Black,
            scale_bar: false,
        }
    }
}

/// What a frame is drawn from.
pub struct FrameContext<'a> {
    pub scene: &'a str,
    pub step: u64,
    pub time: f64,
    /// The step's host snapshot (id order), when one was read; fields whose diagnostics the
    /// host computes (clusters, velocity arrows, the rotational force) need it.
    pub snapshot: Option<&'a Snapshot>,
    /// The solver's device, when its state lives there: the particles are then splatted from
    /// its buffers, snapshot or not.
    pub device: Option<&'a dyn DeviceFrames>,
    /// Particles (fluid and wall).
    pub particles: usize,
    /// The solver's clusters and their forces with qκ (scenes with vortex dynamics).
    pub vortices: Option<(&'a crate::vortex::VortexState, f64)>,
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

impl FrameContext<'_> {
    /// What the diagnostics of this context are computed with, clusters as `settings` ask.
    pub fn diagnostics_params(&self, settings: &FrameSettings) -> diagnostics::Params {
        diagnostics::Params {
            dp: self.dp,
            h: self.h,
            spin: self.spin,
            kappa: self.kappa,
            rotational: self.rotational,
            reference_speed: self.reference_speed,
            cluster_link: settings.cluster_link * self.dp,
            cluster_min: settings.cluster_min,
        }
    }
}

/// Whether a field's diagnostics are computed on the host from a snapshot (so a frame of it
/// needs one even where the particles are splatted from the solver's device).
pub fn needs_snapshot(field: Field) -> bool {
    matches!(field, Field::Cluster | Field::Velocity | Field::Forces)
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
    /// The bounding box of all particles with a spacing to spare, `width` pixels across.
    pub fn fit(s: &Snapshot, dp: f64, width: u32) -> View {
        let g = CellGrid::fit(s, dp, width as usize);
        View {
            width,
            height: g.ny as u32,
            cm_per_pixel: g.cell,
            origin_x: g.origin.0,
            origin_y: g.origin.1,
        }
    }

    pub fn to_px(&self, x: f64, y: f64) -> DVec2 {
        DVec2::new(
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

impl Frame {
    /// The field of view alone, the annotation margins cut off: the pixels `count` reads.
    pub fn field_of_view(&self) -> Image {
        let (x0, y0, w, h) = self.meta.field_rect();
        match &self.image {
            Image::Rgb(c) => Image::Rgb(c.crop(x0, y0, w, h)),
            Image::Grey16 { width, data, .. } => Image::Grey16 {
                width: w,
                height: h,
                data: (y0..y0 + h)
                    .flat_map(|y| {
                        let at = (y * width + x0) as usize;
                        data[at..at + w as usize].iter().copied()
                    })
                    .collect(),
            },
        }
    }
}

fn map_for(field: Field, settings: &FrameSettings) -> ColourMap {
    settings.colormap.unwrap_or(match field {
        Field::Pressure => ColourMap::Coolwarm,
        Field::Spin => ColourMap::Cividis,
        _ => ColourMap::Viridis,
    })
}

fn lut_of(colours: &[[u8; 3]], bg: [u8; 3]) -> [u32; 256] {
    let mut lut = [colormap::pack(bg); 256];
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

/// How far the species underlay of the arrow fields fades into the background.
const UNDERLAY_FADE: f64 = 0.55;

/// Wall particles in continuous fields: drawn in the wall grey through the categorical slot.
const WALL_SENTINEL: f32 = -3.0e38;

/// Draws one field of `ctx` in `view`, with the diagnostics it needs computed for this frame
/// alone; a run hands every frame of a step the same [`Diagnostics`] through [`draw`] instead.
pub fn render(
    gpu: &Gpu,
    ctx: &FrameContext,
    view: &View,
    settings: &FrameSettings,
    field: Field,
) -> Result<Frame, String> {
    let diag = ctx
        .snapshot
        .map(|s| Diagnostics::new(s, ctx.diagnostics_params(settings)));
    draw(gpu, ctx, diag.as_ref(), view, settings, field)
}

/// A frame's splat inputs: computed on the host from the snapshot, or written on the device.
enum Inputs {
    Host(Vec<GpuParticle>),
    Device(DeviceSplat),
}

impl Inputs {
    fn splat(&self) -> Splat<'_> {
        match self {
            Inputs::Host(p) => Splat::Host(p),
            Inputs::Device(d) => Splat::Device(d),
        }
    }
}

/// The value of particle `k` of `s` in `value` (the host's mirror of shaders/sph/frames.wgsl).
fn host_value(s: &Snapshot, k: usize, value: &SplatValue) -> f32 {
    let kind = s.kind[k];
    if kind == Kind::Wall
        && matches!(
            value,
            SplatValue::Speed | SplatValue::Spin(_) | SplatValue::Pressure
        )
    {
        return WALL_SENTINEL;
    }
    match value {
        SplatValue::Species => species_code(kind),
        SplatValue::Speed => s.vx[k].hypot(s.vy[k]) as f32,
        SplatValue::Spin(w) => {
            if kind == Kind::Superfluid {
                0.0
            } else {
                *w as f32
            }
        }
        SplatValue::Pressure => s.p[k] as f32,
        SplatValue::Circulation(w) => {
            if kind == Kind::Normal {
                (2.0 * w * s.mass[k] / s.rho[k]) as f32
            } else {
                0.0
            }
        }
        SplatValue::Slots(slots) => match kind {
            Kind::Wall => 1.0,
            Kind::Superfluid => 0.0,
            Kind::Normal => slots[k] as f32,
        },
    }
}

/// The splat inputs of `value` in `view`: from the solver's device when it has one, else from
/// the snapshot; with the fluid's smallest and largest value.
fn inputs(
    ctx: &FrameContext,
    view: &View,
    settings: &FrameSettings,
    value: SplatValue,
) -> Result<(Inputs, f64, f64), String> {
    if let Some(dev) = ctx.device {
        let d = dev.splat(&SplatRequest {
            origin: (view.origin_x, view.origin_y),
            cm_per_pixel: view.cm_per_pixel,
            radius_factor: settings.radius_factor,
            value,
            wall_sentinel: WALL_SENTINEL,
        })?;
        let (lo, hi) = (d.lo, d.hi);
        return Ok((Inputs::Device(d), lo, hi));
    }
    let s = ctx
        .snapshot
        .ok_or("a frame needs the particles: neither a snapshot nor a device holding them")?;
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    let parts = (0..s.x.len())
        .map(|k| {
            let DVec2 { x, y } = view.to_px(s.x[k], s.y[k]);
            let v = host_value(s, k, &value);
            if s.kind[k].is_fluid() {
                lo = lo.min(v as f64);
                hi = hi.max(v as f64);
            }
            GpuParticle {
                x: x as f32,
                y: y as f32,
                r: (settings.radius_factor * (s.mass[k] / s.rho[k] / std::f64::consts::PI).sqrt()
                    / view.cm_per_pixel) as f32,
                value: v,
            }
        })
        .collect();
    Ok((Inputs::Host(parts), lo, hi))
}

/// Draws one field of `ctx` in `view`; clusters, velocity arrows and the rotational force are
/// read from `diag`, the diagnostics of the step's snapshot (needed only by those fields, see
/// [`needs_snapshot`]).
pub fn draw(
    gpu: &Gpu,
    ctx: &FrameContext,
    diag: Option<&Diagnostics>,
    view: &View,
    settings: &FrameSettings,
    field: Field,
) -> Result<Frame, String> {
    let n = ctx.particles;
    let need_diag = || {
        diag.ok_or_else(|| {
            format!(
                "the {} frame needs the step's snapshot, which was not read",
                field.name()
            )
        })
    };
    let background = settings.background;
    let fill = background.fill();
    let bg = colormap::pack(fill);
    let species_lut = lut_of(&[colour::NORMAL, colour::SUPERFLUID, colour::WALL], fill);
    let mut overlays = Vec::new();
    let mut units = String::new();
    let mut keys = Vec::new();
    let (vmin, vmax, map_name, scale, offset);
    // the field of view: RGB, or 16-bit values
    let field_image: Image;
    match field {
        Field::Vortex => {
            // member → (colour slot, vortex?) by tracking id; slot 0 superfluid, 1 wall, 255
            // normal particles outside every cluster
            let mut slot = vec![255u32; n];
            if let Some((v, qk)) = ctx.vortices {
                for c in &v.clusters {
                    let code = 2 + (c.id % 126) as u32 * 2 + u32::from(!c.is_vortex(qk));
                    for &id in &c.ids {
                        if (id as usize) < n {
                            slot[id as usize] = code;
                        }
                    }
                }
            }
            let mut colours = vec![colour::SUPERFLUID, colour::WALL];
            for k in 0..126 {
                let full = colour::cluster_colour(k + 1);
                let dim = full.map(|c| ((c as u16 + 2 * colour::SUPERFLUID[0] as u16) / 3) as u8);
                colours.push(full);
                colours.push(dim);
            }
            let (parts, _, _) = inputs(ctx, view, settings, SplatValue::Slots(slot))?;
            let mut lut = lut_of(&colours, fill);
            lut[255] = colormap::pack(colour::NORMAL);
            let words = gpu.draw_from(
                view.width,
                view.height,
                parts.splat(),
                Shade::Categorical,
                &lut,
                bg,
            )?;
            let mut c = canvas_of(view, &words, fill);
            c.fade(fill, 0.7);
            if let Some((v, qk)) = ctx.vortices {
                keys = vortex_marks(&mut c, v, qk, ctx.dp, view, background);
                overlays.push("vortex_centres".to_string());
                overlays.push("magnus_arrows".to_string());
                overlays.push("interaction_arrows".to_string());
            } else {
                keys.push(Key::Note("no vortex detection in this scene".into()));
            }
            (vmin, vmax) = (0.0, 2.0);
            map_name = "vortex-ids";
            field_image = Image::Rgb(c);
            (scale, offset) = (None, None);
        }
        Field::Species | Field::Velocity | Field::Forces | Field::Cluster => {
            let (parts, lut) = if field == Field::Cluster {
                // ids cycle through the 253 colours; unclustered normal particles stay normal
                let slots = need_diag()?
                    .cluster_ids()
                    .iter()
                    .map(|&id| {
                        if id == 0 {
                            255
                        } else {
                            2 + (id as u32 - 1) % 253
                        }
                    })
                    .collect();
                let mut colours = vec![colour::SUPERFLUID, colour::WALL];
                colours.extend((1..=253).map(colour::cluster_colour));
                let mut lut = lut_of(&colours, fill);
                lut[255] = colormap::pack(colour::NORMAL);
                (
                    inputs(ctx, view, settings, SplatValue::Slots(slots))?.0,
                    lut,
                )
            } else {
                (
                    inputs(ctx, view, settings, SplatValue::Species)?.0,
                    species_lut,
                )
            };
            let words = gpu.draw_from(
                view.width,
                view.height,
                parts.splat(),
                Shade::Categorical,
                &lut,
                bg,
            )?;
            let mut c = canvas_of(view, &words, fill);
            match field {
                Field::Velocity => {
                    c.fade(fill, UNDERLAY_FADE);
                    let s = need_diag()?.snapshot;
                    keys.push(velocity_arrows(&mut c, ctx, s, view, settings));
                    keys.push(Key::Note("arrow colour: speed".into()));
                    overlays.push("velocity_arrows".to_string());
                }
                Field::Forces => {
                    c.fade(fill, UNDERLAY_FADE);
                    if ctx.rotational.is_some() {
                        keys = force_arrows(&mut c, need_diag()?, view, background);
                        overlays.push("rotational_force_arrows".to_string());
                    } else {
                        keys.push(Key::Note(
                            "the rotational force is off in this scene".into(),
                        ));
                    }
                }
                Field::Cluster => {
                    keys.push(Key::Note(format!(
                        "{} clusters of ≥ {} particles (link {} dp)",
                        need_diag()?.cluster_count(),
                        settings.cluster_min,
                        annotate::format_value(settings.cluster_link)
                    )));
                    keys.push(Key::Note("colour: cluster id".into()));
                    keys.push(Key::Swatch {
                        colour: colour::NORMAL,
                        label: "not in a cluster".into(),
                    });
                }
                _ => {}
            }
            {
                let swatch = |c: [u8; 3]| match field {
                    Field::Velocity | Field::Forces => draw::faded(c, fill, UNDERLAY_FADE),
                    _ => c,
                };
                if field != Field::Cluster {
                    keys.push(Key::Swatch {
                        colour: swatch(colour::NORMAL),
                        label: "normal fluid".into(),
                    });
                }
                keys.push(Key::Swatch {
                    colour: swatch(colour::SUPERFLUID),
                    label: "superfluid".into(),
                });
                keys.push(Key::Swatch {
                    colour: swatch(colour::WALL),
                    label: "wall".into(),
                });
            }
            (vmin, vmax) = (0.0, 2.0);
            map_name = if field == Field::Cluster {
                "cluster-ids"
            } else {
                "species"
            };
            field_image = Image::Rgb(c);
            (scale, offset) = (None, None);
        }
        Field::Speed | Field::Spin | Field::Pressure => {
            let value = match field {
                Field::Speed => SplatValue::Speed,
                Field::Spin => SplatValue::Spin(ctx.spin),
                _ => SplatValue::Pressure,
            };
            let (parts, flo, fhi) = inputs(ctx, view, settings, value)?;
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
                    if flo < fhi {
                        (flo, fhi)
                    } else {
                        (flo - 1.0, flo + 1.0)
                    }
                }
            };
            let (quantity, unit) = match field {
                Field::Speed => ("speed |v|", "cm/s"),
                Field::Spin => ("spin ω", "rad/s"),
                _ => ("pressure p", "Ba"),
            };
            units = unit.to_string();
            let map = map_for(field, settings);
            let mut lut = [0u32; 256];
            for (k, l) in lut.iter_mut().enumerate() {
                *l = colormap::pack(map.table()[k]);
            }
            let words = gpu.draw_from(
                view.width,
                view.height,
                parts.splat(),
                Shade::Map {
                    vmin: lo as f32,
                    vmax: hi as f32,
                },
                &lut,
                bg,
            )?;
            keys.push(Key::Bar {
                quantity: quantity.into(),
                unit: units.clone(),
                ramp: Ramp::Map(map),
                lo,
                hi,
            });
            (vmin, vmax) = (lo, hi);
            map_name = map.name();
            field_image = Image::Rgb(canvas_of(view, &words, fill));
            (scale, offset) = (None, None);
        }
        Field::Circulation => {
            let pa = view.cm_per_pixel * view.cm_per_pixel;
            let (parts, _, _) = inputs(ctx, view, settings, SplatValue::Circulation(ctx.spin))?;
            let words = gpu.draw_from(
                view.width,
                view.height,
                parts.splat(),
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
            keys.push(Key::Bar {
                quantity: "circulation density".into(),
                unit: units.clone(),
                ramp: Ramp::Grey,
                lo: 0.0,
                hi,
            });
            (vmin, vmax) = (0.0, hi);
            map_name = "linear";
            field_image = Image::Grey16 {
                width: view.width,
                height: view.height,
                data,
            };
            (scale, offset) = (Some(sc), Some(0.0));
        }
    }
    finish(
        ctx,
        view,
        settings,
        field,
        field_image,
        keys,
        overlays,
        FieldScale {
            vmin,
            vmax,
            map_name,
            units,
            scale,
            offset,
        },
    )
}

/// What the sidecar says of a field's values.
struct FieldScale {
    vmin: f64,
    vmax: f64,
    map_name: &'static str,
    units: String,
    scale: Option<f64>,
    offset: Option<f64>,
}

/// Puts the field of view into the annotated image (title above, key on the right, unless
/// `settings.annotate` is off) and writes its sidecar.
#[allow(clippy::too_many_arguments)]
fn finish(
    ctx: &FrameContext,
    view: &View,
    settings: &FrameSettings,
    field: Field,
    field_image: Image,
    keys: Vec<Key>,
    overlays: Vec<String>,
    fs: FieldScale,
) -> Result<Frame, String> {
    let m = if settings.annotate {
        annotate::margins(view.width, view.height)
    } else {
        Margins::default()
    };
    let (w, h) = (
        view.width + m.left + m.right,
        view.height + m.top + m.bottom,
    );
    let note = Annotation {
        title: annotate::title(field.name(), ctx.time, ctx.step, ctx.scene),
        keys,
        scale_bar: settings.scale_bar.then_some(view.cm_per_pixel),
    };
    let image = if m == Margins::default() {
        field_image
    } else {
        // the key, drawn once into the margins; the field of view then goes in as it was drawn
        let mut full = Canvas::new(w, h, settings.background.fill());
        annotate::draw(
            &mut full,
            &m,
            view.width,
            view.height,
            settings.background,
            &note,
        );
        match field_image {
            Image::Rgb(c) => {
                full.blit(&c, m.left, m.top);
                Image::Rgb(full)
            }
            Image::Grey16 { data, .. } => {
                // the key read as grey; the field keeps its 16-bit values
                let mut out: Vec<u16> = full
                    .rgb
                    .chunks_exact(3)
                    .map(|p| ((p[0] as u32 + p[1] as u32 + p[2] as u32) / 3 * 257) as u16)
                    .collect();
                for (y, row) in data.chunks_exact(view.width as usize).enumerate() {
                    let at = (m.top as usize + y) * w as usize + m.left as usize;
                    out[at..at + row.len()].copy_from_slice(row);
                }
                Image::Grey16 {
                    width: w,
                    height: h,
                    data: out,
                }
            }
        }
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
            origin_x_cm: view.origin_x - m.left as f64 * view.cm_per_pixel,
            origin_y_cm: view.origin_y + m.top as f64 * view.cm_per_pixel,
            encoding: if fs.scale.is_some() { "grey16" } else { "rgb8" }.into(),
            colormap: fs.map_name.into(),
            value_min: fs.vmin,
            value_max: fs.vmax,
            units: fs.units,
            scale: fs.scale,
            offset: fs.offset,
            kappa: ctx.kappa,
            radius_factor: settings.radius_factor,
            particles: ctx.particles as u64,
            colour_bar_px: 0,
            margin_px: m,
            background: settings.background.name().into(),
            overlays,
        },
        image,
    })
}

fn canvas_of(view: &View, words: &[u32], fill: [u8; 3]) -> Canvas {
    let mut c = Canvas::new(view.width, view.height, fill);
    for (px, &word) in c.rgb.chunks_exact_mut(3).zip(words) {
        px.copy_from_slice(&colormap::unpack(word));
    }
    c
}

/// An arrow `len` px long from `from` (pixels) along the physical vector `v` (y up, so the
/// image's y is flipped); a zero vector draws a dot.
fn arrow_along(c: &mut Canvas, from: DVec2, v: (f64, f64), len: f64, thick: f64, colour: [u8; 3]) {
    let m = v.0.hypot(v.1).max(1e-300);
    c.arrow(
        from,
        from + len * DVec2::new(v.0 / m, -v.1 / m),
        thick,
        colour,
    );
}

/// A legend arrow for arrows that draw `reference` as `ref_len` px: the round value nearest to
/// `reference` whose arrow fits in `room` px, and that arrow's length.
fn legend(reference: f64, ref_len: f64, room: f64) -> (f64, f64) {
    let top = reference * (room / ref_len).min(1.5);
    let v = annotate::nice_near(reference, top);
    (v, ref_len * v / reference)
}

/// Room (px) for a legend arrow in the key of a frame of `view`.
fn legend_room(view: &View) -> f64 {
    let m = annotate::margins(view.width, view.height);
    m.right as f64 - annotate::font_px(view.width, view.height) as f64
}

/// The velocity grid as arrows, scaled so that the top of the speed scale spans 0.9 of a cell;
/// colour by speed. Returns the legend arrow.
fn velocity_arrows(
    c: &mut Canvas,
    ctx: &FrameContext,
    s: &Snapshot,
    view: &View,
    settings: &FrameSettings,
) -> Key {
    let nx = settings.arrows_across.max(1) as usize;
    let cell_px = view.width as f64 / nx as f64;
    let ny = (view.height as f64 / cell_px).ceil() as usize;
    let grid = diagnostics::velocity_grid(
        s,
        &CellGrid {
            origin: (view.origin_x, view.origin_y),
            cell: cell_px * view.cm_per_pixel,
            nx,
            ny,
        },
    );
    let vref = if settings.speed_max > 0.0 {
        settings.speed_max
    } else {
        1.2 * ctx.reference_speed.max(1e-30)
    };
    let thick = (view.width as f64 / 600.0).max(1.0).round();
    let bg = settings.background;
    for (x, y, vx, vy) in grid {
        let speed = vx.hypot(vy);
        let centre = view.to_px(x, y);
        let len = cell_px * 0.9 * (speed / vref).min(1.5);
        let u = if speed > 0.0 {
            DVec2::new(vx / speed, -vy / speed)
        } else {
            DVec2::ZERO
        };
        let tail = centre - 0.5 * len * u;
        let head = centre + 0.5 * len * u;
        c.arrow(tail, head, thick, bg.arrow(ColourMap::Magma, speed / vref));
    }
    let (v, len) = legend(vref, cell_px * 0.9, legend_room(view));
    Key::Arrow {
        caption: "velocity".into(),
        colour: bg.arrow(ColourMap::Magma, v / vref),
        thick,
        len,
        value: format!("{} cm/s", annotate::format_value(v)),
    }
}

/// The rotational force on clusters: a thin arrow on each clustered normal particle (its
/// acceleration; the 95th percentile spans 1.5 dp), which shows the torque the force exerts along
/// the cluster's edge, and one thick arrow per cluster at its mass centre for the net force
/// Σ m a (the largest spans 4 dp); colour by magnitude within each set. Returns the legend.
fn force_arrows(c: &mut Canvas, diag: &Diagnostics, view: &View, bg: Background) -> Vec<Key> {
    let s = diag.snapshot;
    let ids = diag.cluster_ids();
    let nclusters = diag.cluster_count();
    let mut keys = Vec::new();
    let none = |why: &str| vec![Key::Note(why.into())];
    if nclusters == 0 {
        return none("no clusters, so no rotational force");
    }
    let Some(acc) = diag.rotational_force() else {
        return none("the rotational force is off in this scene");
    };
    let room = legend_room(view);
    let px_per_dp = diag.params.dp / view.cm_per_pixel;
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
            let centre = view.to_px(s.x[k], s.y[k]);
            arrow_along(
                c,
                centre,
                (ax, ay),
                len,
                thin,
                bg.arrow(ColourMap::Magma, a / p95),
            );
        }
        let (v, len) = legend(p95, 1.5 * px_per_dp, room);
        keys.push(Key::Arrow {
            caption: "rotational force per unit mass".into(),
            colour: bg.arrow(ColourMap::Magma, v / p95),
            thick: thin,
            len,
            value: format!("{} cm/s²", annotate::format_value(v)),
        });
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
        return keys;
    }
    let thick = (px_per_dp / 3.0).clamp(2.0, 6.0).round();
    for e in &sum[1..] {
        let centre = view.to_px(e.0 / e.2, e.1 / e.2);
        let f = e.3.hypot(e.4);
        let len = 4.0 * px_per_dp * f / fmax;
        let colour = bg.arrow(ColourMap::Viridis, f / fmax);
        arrow_along(c, centre, (e.3, e.4), len, thick, colour);
    }
    let (v, len) = legend(fmax, 4.0 * px_per_dp, room);
    keys.push(Key::Arrow {
        caption: "net rotational force on a cluster".into(),
        colour: bg.arrow(ColourMap::Viridis, v / fmax),
        thick,
        len,
        value: format!("{} dyn/cm", annotate::format_value(v)),
    });
    keys
}

/// Vortex centres (a cross in the ink colour on vortices, faint on sub-quantum clusters) and per
/// cluster two arrows from the centre: the Magnus force (orange) and the repulsion (cyan), both
/// scaled so that the largest force of either kind spans 6 dp. Returns the legend.
fn vortex_marks(
    c: &mut Canvas,
    v: &crate::vortex::VortexState,
    qk: f64,
    dp: f64,
    view: &View,
    bg: Background,
) -> Vec<Key> {
    const MAGNUS: [u8; 3] = [255, 150, 40];
    const REPULSION: [u8; 3] = [60, 220, 255];
    let px = dp / view.cm_per_pixel;
    let fmax = v.largest_force();
    let thick = (px / 4.0).clamp(1.5, 5.0).round();
    for cl in &v.clusters {
        let p = view.to_px(cl.centre.0, cl.centre.1);
        if fmax > 0.0 {
            for (f, colour) in [(cl.magnus, MAGNUS), (cl.interaction, REPULSION)] {
                let m = f.0.hypot(f.1);
                if m > 0.0 {
                    arrow_along(c, p, f, 6.0 * px * (m / fmax), thick, colour);
                }
            }
        }
        let arm = (1.2 * px).max(3.0);
        let colour = if cl.is_vortex(qk) {
            bg.ink()
        } else {
            bg.faint()
        };
        c.cross(p, arm, thick, colour);
    }
    let vortices = v.clusters.iter().filter(|c| c.is_vortex(qk)).count();
    let mut keys = vec![
        Key::Note(format!(
            "{vortices} vortices among {} clusters",
            v.clusters.len()
        )),
        Key::Cross {
            colour: bg.ink(),
            thick,
            label: "vortex, Γ ≥ qκ".into(),
        },
        Key::Cross {
            colour: bg.faint(),
            thick,
            label: "cluster, Γ < qκ".into(),
        },
    ];
    if fmax > 0.0 {
        let (f, len) = legend(fmax, 6.0 * px, legend_room(view));
        let value = format!("{} dyn/cm", annotate::format_value(f));
        keys.push(Key::Arrow {
            caption: "Magnus force".into(),
            colour: MAGNUS,
            thick,
            len,
            value: value.clone(),
        });
        keys.push(Key::Arrow {
            caption: "repulsion".into(),
            colour: REPULSION,
            thick,
            len,
            value,
        });
    }
    keys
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
