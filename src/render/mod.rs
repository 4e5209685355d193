//! Offscreen frames through wgpu: particle colour maps and arrow overlays every
//! `output.frame_every` steps, written as `frames/FIELD_STEP.png` with a `FIELD_STEP.json`
//! sidecar; and movies of them (`video`).

pub mod annotate;
pub mod colormap;
pub mod draw;
pub mod frame;
pub mod splat;
pub mod text;
pub mod video;

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::analysis::diagnostics::Diagnostics;
use crate::error::Result;
use crate::output::frame_meta::FrameMeta;
use crate::output::write_atomic;
pub use frame::{Field, FrameContext, FrameSettings, View};
pub use splat::Gpu;

/// Renders the frames of a run into `dir/frames`.
pub struct Renderer {
    gpu: Gpu,
    pub settings: FrameSettings,
    view: Option<View>,
    /// Seconds spent drawing and writing frames, and frames written.
    pub seconds: f64,
    pub frames: u64,
}

/// A frame as written: its field, its file and the PNG bytes in it.
pub struct Written {
    pub field: Field,
    pub path: PathBuf,
    pub png: Vec<u8>,
}

/// File stem of a frame: `FIELD_STEP` with the step zero-padded to 8 digits.
pub fn stem(field: Field, step: u64) -> String {
    format!("{}_{step:08}", field.name())
}

impl Renderer {
    /// Opens a device; the error explains how to get one.
    pub fn new(settings: FrameSettings) -> std::result::Result<Renderer, String> {
        Self::on(settings, None)
    }

    /// On `device` when given (the GPU solver's own), else on a device of its own.
    pub fn on(
        settings: FrameSettings,
        device: Option<crate::device::Device>,
    ) -> std::result::Result<Renderer, String> {
        Ok(Renderer {
            gpu: match device {
                Some(d) => Gpu::on(d),
                None => Gpu::new()?,
            },
            settings,
            view: None,
            seconds: 0.0,
            frames: 0,
        })
    }

    pub fn adapter(&self) -> &str {
        &self.gpu.adapter
    }

    /// Fixes the field of view (from the first frame's particles unless set here).
    pub fn set_view(&mut self, view: View) {
        self.view = Some(view);
    }

    /// Draws every listed field of `ctx`, its diagnostics read from `diag` (the fields that
    /// need them, `frame::needs_snapshot`), and writes PNG +
    /// sidecar atomically. A device failure is returned as `Ok(Err(message))` so the caller can go
    /// on without frames; a write failure is an error.
    pub fn write_all(
        &mut self,
        ctx: &FrameContext,
        diag: Option<&Diagnostics>,
        dir: &Path,
    ) -> Result<std::result::Result<Vec<Written>, String>> {
        let t0 = Instant::now();
        let view = match (self.view, ctx.snapshot) {
            (Some(v), _) => v,
            (None, Some(s)) => *self.view.insert(View::fit(s, ctx.dp, self.settings.width)),
            (None, None) => {
                return Ok(Err(
                    "the first frame needs a snapshot or a fixed view".to_string()
                ))
            }
        };
        let frames_dir = dir.join("frames");
        std::fs::create_dir_all(&frames_dir).map_err(crate::error::Error::io(&frames_dir))?;
        let mut written = Vec::new();
        for &field in &self.settings.fields {
            let f = match frame::draw(&self.gpu, ctx, diag, &view, &self.settings, field) {
                Ok(f) => f,
                Err(e) => return Ok(Err(e)),
            };
            let png = match frame::encode_png(&f.image) {
                Ok(p) => p,
                Err(e) => return Ok(Err(format!("encoding the {} frame: {e}", field.name()))),
            };
            let path = frames_dir.join(format!("{}.png", stem(field, ctx.step)));
            write_atomic(&path, &png)?;
            let mut json = serde_json::to_string_pretty(&f.meta)
                .map_err(|e| crate::error::Error::Other(e.to_string()))?;
            json.push('\n');
            write_atomic(&FrameMeta::path_for(&path), json.as_bytes())?;
            written.push(Written { field, path, png });
            self.frames += 1;
        }
        self.seconds += t0.elapsed().as_secs_f64();
        Ok(Ok(written))
    }
}

/// Removes the frames (PNG and sidecar) whose step `keep` refuses; the caller's schedule says which
/// a resumed run keeps.
pub fn retain_frames(dir: &Path, keep: impl Fn(u64) -> bool) -> Result<()> {
    let frames = dir.join("frames");
    let Ok(rd) = std::fs::read_dir(&frames) else {
        return Ok(());
    };
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(stem) = name
            .strip_suffix(".png")
            .or_else(|| name.strip_suffix(".json"))
        else {
            continue;
        };
        let Some((_, s)) = stem.rsplit_once('_') else {
            continue;
        };
        if s.parse::<u64>().is_ok_and(|s| !keep(s)) {
            std::fs::remove_file(e.path()).map_err(crate::error::Error::io(e.path()))?;
        }
    }
    Ok(())
}
