//! The image-based vortex counter (SPEC §7): ImageJ's "Analyze Particles" on PNG, TIFF (stacks
//! slice by slice), JPEG, BMP or GIF — grey conversion, automatic or fixed threshold, 8-connected
//! particles with area, centroid, perimeter and circularity, a size and circularity filter, a
//! summary — and, with a frame's sidecar, areas in cm² and circulations integrated over a
//! circulation-density frame.

pub mod image;
pub mod particles;
pub mod threshold;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::output::frame_meta::FrameMeta;
pub use image::{load_image, load_png, GreyImage};
pub use particles::Blob;
pub use threshold::Method;

/// What `count` does with an image.
#[derive(Clone, Debug)]
pub struct CountOptions {
    pub method: Method,
    /// Bright objects on a dark background.
    pub dark: bool,
    /// Size filter (px), inclusive.
    pub min_area: u64,
    pub max_area: u64,
    /// Circularity filter, inclusive.
    pub circularity: (f64, f64),
}

impl Default for CountOptions {
    fn default() -> Self {
        CountOptions {
            method: Method::Default,
            dark: false,
            min_area: 0,
            max_area: u64::MAX,
            circularity: (0.0, 1.0),
        }
    }
}

/// The particles of one image and the level that made them.
#[derive(Clone, Debug)]
pub struct Analysis {
    pub width: usize,
    pub height: usize,
    pub level: u8,
    pub blobs: Vec<Blob>,
}

impl Analysis {
    pub fn total_area(&self) -> u64 {
        self.blobs.iter().map(|b| b.area).sum()
    }
}

/// Thresholds the grey image and measures its particles, keeping those that pass the filters.
pub fn analyze(img: &GreyImage, opts: &CountOptions) -> Analysis {
    let hist = threshold::histogram(&img.grey);
    let level = threshold::level(opts.method, &hist);
    let mask: Vec<bool> = img
        .grey
        .iter()
        .map(|&g| if opts.dark { g > level } else { g <= level })
        .collect();
    let blobs = particles::blobs(&mask, img.width, img.height)
        .into_iter()
        .filter(|b| {
            b.area >= opts.min_area
                && b.area <= opts.max_area
                && b.circularity >= opts.circularity.0
                && b.circularity <= opts.circularity.1
        })
        .collect();
    Analysis {
        width: img.width,
        height: img.height,
        level,
        blobs,
    }
}

/// A circulation-density frame: 16-bit values with their scale, cut to its field of view unless
/// the whole image was asked for.
pub struct CirculationFrame {
    pub raw: Vec<u16>,
    pub width: usize,
    pub height: usize,
    pub meta: FrameMeta,
}

impl CirculationFrame {
    pub fn load(path: &Path, whole: bool) -> Result<Self> {
        let mut slices = load_image(path)?;
        let raw = match (slices.len(), slices.pop().and_then(|s| s.raw16)) {
            (1, Some(raw)) => raw,
            _ => {
                return Err(Error::Refused(format!(
                    "{}: a circulation frame must be one 16-bit grey image, PNG or TIFF (as `circulation_*.png`)",
                    path.display()
                )))
            }
        };
        let meta = FrameMeta::for_image(path)
            .map_err(Error::Refused)?
            .ok_or_else(|| {
                Error::Refused(format!(
                    "{}: no sidecar {} with the frame's scale",
                    path.display(),
                    FrameMeta::path_for(path).display()
                ))
            })?;
        if meta.scale.is_none() || meta.offset.is_none() {
            return Err(Error::Refused(format!(
                "{}: the sidecar has no `scale` and `offset`; it is not a 16-bit field frame",
                FrameMeta::path_for(path).display()
            )));
        }
        let (mut width, mut height) = (meta.width as usize, meta.height as usize);
        if raw.len() != width * height {
            return Err(Error::Refused(format!(
                "{}: {} samples, but its sidecar says {}×{} pixels",
                path.display(),
                raw.len(),
                width,
                height
            )));
        }
        let mut raw = raw;
        if !whole {
            let (x0, y0, w, h) = meta.field_rect();
            raw = crop(&raw, width, (x0, y0, w, h));
            (width, height) = (w as usize, h as usize);
        }
        Ok(CirculationFrame {
            raw,
            width,
            height,
            meta,
        })
    }

    /// Γ of a blob: the density integrated over its pixels (cm²/s).
    pub fn circulation(&self, blob: &Blob) -> f64 {
        let (scale, offset) = (
            self.meta.scale.unwrap_or(0.0),
            self.meta.offset.unwrap_or(0.0),
        );
        let sum: f64 = blob
            .pixels
            .iter()
            .map(|&p| offset + scale * self.raw[p as usize] as f64)
            .sum();
        sum * self.meta.pixel_area()
    }
}

/// The rectangle (x0, y0, w, h) of a row-major image `width` pixels wide.
fn crop<T: Copy>(data: &[T], width: usize, (x0, y0, w, h): (u32, u32, u32, u32)) -> Vec<T> {
    let (x0, y0, w, h) = (x0 as usize, y0 as usize, w as usize, h as usize);
    (y0..y0 + h)
        .flat_map(|y| data[y * width + x0..y * width + x0 + w].iter().copied())
        .collect()
}

/// The field of view of a he4sph frame (its sidecar's `margin_px` left out), or the image as it
/// is when it has no sidecar, when `whole` is asked, or when the sidecar's size is not the image's.
/// Returns the image counted and the offset of its top-left pixel in the file's image.
pub fn field_of_view(
    img: &GreyImage,
    meta: Option<&FrameMeta>,
    whole: bool,
) -> (GreyImage, (u32, u32)) {
    let Some(m) =
        meta.filter(|m| !whole && (m.width as usize, m.height as usize) == (img.width, img.height))
    else {
        return (img.clone(), (0, 0));
    };
    let r = m.field_rect();
    if (r.2 as usize, r.3 as usize) == (img.width, img.height) {
        return (img.clone(), (0, 0));
    }
    (
        GreyImage {
            width: r.2 as usize,
            height: r.3 as usize,
            grey: crop(&img.grey, img.width, r),
            raw16: img.raw16.as_ref().map(|raw| crop(raw, img.width, r)),
        },
        (r.0, r.1),
    )
}

/// One counted image (or one slice of a stack) with what was found next to it.
pub struct Counted {
    pub label: String,
    /// The slice of a stack (from 1); `None` for an image of one slice.
    pub slice: Option<usize>,
    pub analysis: Analysis,
    pub meta: Option<FrameMeta>,
    pub circulation: Option<Vec<f64>>,
    pub kappa: Option<f64>,
}

/// Counts one image file, each slice of a stack on its own (its own threshold, as ImageJ's
/// "Analyze Particles" slice by slice), reading its sidecar and the circulation frame where given.
/// A he4sph frame is counted within its field of view (its annotation margins left out, the
/// centroids still in the file's pixel coordinates) unless `whole`.
pub fn count_file(
    path: &Path,
    opts: &CountOptions,
    circulation: Option<&CirculationFrame>,
    whole: bool,
) -> Result<Vec<Counted>> {
    let slices = load_image(path)?;
    let meta = FrameMeta::for_image(path).map_err(Error::Refused)?;
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stack = slices.len() > 1;
    slices
        .iter()
        .enumerate()
        .map(|(k, img)| {
            let (img, (dx, dy)) = field_of_view(img, meta.as_ref(), whole);
            let mut analysis = analyze(&img, opts);
            let circ = match circulation {
                Some(c) => {
                    if (c.width, c.height) != (img.width, img.height) {
                        return Err(Error::Refused(format!(
                            "{}: {}×{} pixels counted, but the circulation frame gives {}×{}{}",
                            path.display(),
                            img.width,
                            img.height,
                            c.width,
                            c.height,
                            if whole {
                                ""
                            } else {
                                " (both cut to their field of view; frames of one run match)"
                            }
                        )));
                    }
                    Some(analysis.blobs.iter().map(|b| c.circulation(b)).collect())
                }
                None => None,
            };
            for b in &mut analysis.blobs {
                b.x += dx as f64;
                b.y += dy as f64;
            }
            Ok(Counted {
                label: name.clone(),
                slice: stack.then_some(k + 1),
                kappa: circulation.and_then(|c| c.meta.kappa),
                analysis,
                meta: meta.clone(),
                circulation: circ,
            })
        })
        .collect()
}

/// The results table: ImageJ's columns, then cm² and circulation where known, then the slice
/// where a stack was counted, then the image.
pub fn results_csv(items: &[Counted]) -> String {
    let cm = items.iter().any(|c| c.meta.is_some());
    let stack = items.iter().any(|c| c.slice.is_some());
    let circ = items.iter().any(|c| c.circulation.is_some());
    let mut s = String::from(" ,Area,X,Y,Perim.,Circ.");
    if cm {
        s.push_str(",Area_cm2");
    }
    if circ {
        s.push_str(",Circulation,Circulation_over_kappa");
    }
    if stack {
        s.push_str(",Slice");
    }
    s.push_str(",Label\n");
    let mut n = 0;
    for c in items {
        for (k, b) in c.analysis.blobs.iter().enumerate() {
            n += 1;
            let _ = write!(
                s,
                "{n},{},{:.3},{:.3},{:.3},{:.3}",
                b.area, b.x, b.y, b.perimeter, b.circularity
            );
            if cm {
                match &c.meta {
                    Some(m) => {
                        let _ = write!(s, ",{:.6e}", b.area as f64 * m.pixel_area());
                    }
                    None => s.push(','),
                }
            }
            if circ {
                match &c.circulation {
                    Some(g) => {
                        let _ = write!(s, ",{:.6e}", g[k]);
                        match c.kappa {
                            Some(kappa) if kappa > 0.0 => {
                                let _ = write!(s, ",{:.4}", g[k] / kappa);
                            }
                            _ => s.push(','),
                        }
                    }
                    None => s.push_str(",,"),
                }
            }
            if stack {
                match c.slice {
                    Some(k) => {
                        let _ = write!(s, ",{k}");
                    }
                    None => s.push(','),
                }
            }
            let _ = writeln!(s, ",{}", csv_field(&c.label));
        }
    }
    s
}

/// The summary table: one row per image, or per slice of a stack (labelled `FILE:SLICE`).
pub fn summary_csv(items: &[Counted], method: Method, dark: bool) -> String {
    let mut s =
        String::from("Slice,Count,Total Area,Average Size,%Area,Threshold,Level,Total_Area_cm2,Total_Circulation\n");
    for c in items {
        let a = &c.analysis;
        let total = a.total_area();
        let n = a.blobs.len();
        let avg = if n > 0 { total as f64 / n as f64 } else { 0.0 };
        let pct = 100.0 * total as f64 / (a.width * a.height) as f64;
        let cm2 = c
            .meta
            .as_ref()
            .map(|m| format!("{:.6e}", total as f64 * m.pixel_area()))
            .unwrap_or_default();
        let g = c
            .circulation
            .as_ref()
            .map(|g| format!("{:.6e}", g.iter().sum::<f64>()))
            .unwrap_or_default();
        let label = match c.slice {
            Some(k) => format!("{}:{k}", c.label),
            None => c.label.clone(),
        };
        let _ = writeln!(
            s,
            "{},{n},{total},{avg:.3},{pct:.3},{}{},{},{cm2},{g}",
            csv_field(&label),
            method.name(),
            if dark { " dark" } else { "" },
            a.level
        );
    }
    s
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The `count` command's resolved arguments.
pub struct CountArgs {
    pub images: Vec<PathBuf>,
    pub opts: CountOptions,
    pub results: Option<PathBuf>,
    pub summary: Option<PathBuf>,
    pub circulation: Option<PathBuf>,
    /// Count the whole image, annotation margins included.
    pub whole: bool,
}

/// Refuses (exit 2) a table file that cannot be written: its directory missing, or a directory
/// itself. Checked before any image is read, so that a bad flag never leaves one table written
/// and the other not.
fn check_output(flag: &str, path: &Path) -> Result<()> {
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if path.is_dir() {
        return Err(Error::Refused(format!(
            "{flag} {}: is a directory; name a file, e.g. {}",
            path.display(),
            path.join("table.csv").display()
        )));
    }
    if !parent.is_dir() {
        return Err(Error::Refused(format!(
            "{flag} {}: the directory {} does not exist; create it first",
            path.display(),
            parent.display()
        )));
    }
    Ok(())
}

/// Counts every image and writes (or prints) the tables.
pub fn run_count(a: &CountArgs) -> Result<()> {
    if let Some(p) = &a.results {
        check_output("--results", p)?;
    }
    if let Some(p) = &a.summary {
        check_output("--summary", p)?;
    }
    let outputs: Vec<(&str, &Path)> = [("--results", &a.results), ("--summary", &a.summary)]
        .into_iter()
        .filter_map(|(f, p)| p.as_deref().map(|p| (f, p)))
        .collect();
    for (flag, out) in &outputs {
        // (an output that does not exist yet is no input; one that does is compared canonically)
        let out_c = std::fs::canonicalize(out).ok();
        let same =
            |p: &Path| p == *out || out_c.is_some() && std::fs::canonicalize(p).ok() == out_c;
        if let Some(img) = a
            .images
            .iter()
            .chain(a.circulation.as_ref())
            .find(|p| same(p))
        {
            return Err(Error::Refused(format!(
                "{flag} {}: is one of the images counted ({}); write the table elsewhere",
                out.display(),
                img.display()
            )));
        }
    }
    if let (Some(r), Some(s)) = (&a.results, &a.summary) {
        if r == s {
            return Err(Error::Refused(format!(
                "--results and --summary both name {}; give each table its own file",
                r.display()
            )));
        }
    }
    let _locks = crate::output::lock::lock_outputs(&outputs, &[], None)?;
    let circ = a
        .circulation
        .as_deref()
        .map(|p| CirculationFrame::load(p, a.whole))
        .transpose()?;
    let items = a
        .images
        .iter()
        .map(|p| count_file(p, &a.opts, circ.as_ref(), a.whole))
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .flatten()
        .collect::<Vec<_>>();
    let results = results_csv(&items);
    let summary = summary_csv(&items, a.opts.method, a.opts.dark);
    match &a.results {
        Some(p) => crate::output::write_atomic(p, results.as_bytes())?,
        None => print!("{results}"),
    }
    match &a.summary {
        Some(p) => crate::output::write_atomic(p, summary.as_bytes())?,
        None if a.results.is_some() => print!("{summary}"),
        None => eprint!("{summary}"),
    }
    Ok(())
}
