//! The counter against ImageJ itself (Debian's `imagej`, run headless under xvfb): on generated
//! images of known discs (PNG clean and anti-aliased with noise, grey and RGB; a 16-bit and a
//! 32-bit TIFF, a 3-slice 16-bit TIFF stack slice by slice, a grey JPEG and an RGB BMP, written
//! by the `tiff` and `image` encoders) and on frames the tool rendered, the same threshold level, the same particles in the same order, the same areas
//! and centroids within 2e-6 px (ImageJ's six decimals), for the Default, Otsu and IsoData
//! thresholds, and for a fixed threshold with size and circularity filters. Skipped with a message
//! where ImageJ is not installed, unless CI is set (CI installs it).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use he4sph::analysis::count::{analyze, load_image, CountOptions, Method};

/// ImageJ's jar: `HE4SPH_IJ_JAR`, else where Debian's libij-java puts it.
fn imagej_jar() -> Option<PathBuf> {
    let p = std::env::var_os("HE4SPH_IJ_JAR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/share/java/ij.jar"));
    let ok = p.is_file()
        && Command::new("xvfb-run").arg("--help").output().is_ok()
        && Command::new("java").arg("-version").output().is_ok();
    common::peer(ok, "ImageJ (apt-get install -y imagej xvfb)").then_some(p)
}

struct IjParticle {
    area: f64,
    x: f64,
    y: f64,
    perim: f64,
}

/// Reads ImageJ's results table and threshold for one image or slice.
fn read_ij(csv: &Path) -> (Vec<IjParticle>, (f64, f64)) {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (ca, cx, cy, cp) = (col("Area"), col("X"), col("Y"), col("Perim."));
    let parts = lines
        .map(|l| {
            let f: Vec<f64> = l
                .split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect();
            IjParticle {
                area: f[ca],
                x: f[cx],
                y: f[cy],
                perim: f[cp],
            }
        })
        .collect();
    let th = std::fs::read_to_string(csv.with_extension("csv.threshold")).unwrap();
    let v: Vec<f64> = th.split_whitespace().map(|s| s.parse().unwrap()).collect();
    (parts, (v[0], v[1]))
}

/// Runs tests/imagej/analyze.ijm; returns ImageJ's particles and its (lower, upper) threshold,
/// one entry per slice (one for an image that is not a stack).
fn imagej(
    jar: &Path,
    image: &Path,
    method: &str,
    dark: bool,
    crop: Option<(u32, u32, u32, u32)>,
) -> Vec<(Vec<IjParticle>, (f64, f64))> {
    let csv = image.with_extension(format!("{method}{}.csv", if dark { "-dark" } else { "" }));
    let macro_path = common::root("tests/imagej/analyze.ijm");
    let out = Command::new("xvfb-run")
        .args(["-a", "java", "-Djava.awt.headless=false", "-jar"])
        .arg(jar)
        .arg("-batch")
        .arg(&macro_path)
        .arg(format!(
            "{} {} {method} {}{}",
            image.display(),
            csv.display(),
            if dark { 1 } else { 0 },
            crop.map(|(x, y, w, h)| format!(" {x} {y} {w} {h}"))
                .unwrap_or_default()
        ))
        .output()
        .expect("start ImageJ");
    let slice = |k: usize| {
        let s = csv.display().to_string();
        PathBuf::from(format!("{}_s{k}.csv", &s[..s.len() - 4]))
    };
    if csv.is_file() {
        return vec![read_ij(&csv)];
    }
    assert!(
        slice(1).is_file(),
        "ImageJ wrote no results: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (1..)
        .map(slice)
        .take_while(|p| p.is_file())
        .map(|p| read_ij(&p))
        .collect()
}

/// What one comparison found: per slice, (our level, ImageJ's level, particles, largest area
/// difference, largest centroid difference).
type Agreement = Vec<(f64, f64, usize, f64, f64)>;

/// Compares the counter with ImageJ on one image, slice by slice; returns the number of
/// particles (all slices).
fn compare(jar: &Path, image: &Path, method: Method, dark: bool) -> usize {
    compare_slices(jar, image, method, dark)
        .iter()
        .map(|s| s.2)
        .sum()
}

fn compare_slices(jar: &Path, image: &Path, method: Method, dark: bool) -> Agreement {
    let name = match method {
        Method::Default => "Default",
        Method::Otsu => "Otsu",
        Method::IsoData => "IsoData",
        Method::Level(_) => unreachable!(),
    };
    // a he4sph frame is counted within its field of view, as `count` does: ImageJ crops the
    // rectangle its sidecar gives
    let meta = he4sph::output::frame_meta::FrameMeta::for_image(image).unwrap();
    let crop = meta.as_ref().map(|m| m.field_rect());
    let ij_slices = imagej(jar, image, name, dark, crop);
    let slices: Vec<_> = load_image(image)
        .unwrap()
        .iter()
        .map(|img| he4sph::analysis::count::field_of_view(img, meta.as_ref(), false).0)
        .collect();
    assert_eq!(slices.len(), ij_slices.len(), "{}: slices", image.display());
    let mut agreement = Vec::new();
    for (s, (img, (ij, (lower, upper)))) in slices.iter().zip(ij_slices).enumerate() {
        let ours = analyze(
            img,
            &CountOptions {
                method,
                dark,
                ..Default::default()
            },
        );
        let what = format!(
            "{} slice {} {name}{}",
            image.display(),
            s + 1,
            if dark { " dark" } else { "" }
        );
        let theirs = if dark {
            assert_eq!(upper, 255.0, "{what}");
            lower - 1.0
        } else {
            upper
        };
        assert_eq!(ours.level as f64, theirs, "{what}: threshold");
        assert_eq!(ours.blobs.len(), ij.len(), "{what}: particle count");
        let (mut da, mut dc) = (0.0f64, 0.0f64);
        for (k, (a, b)) in ours.blobs.iter().zip(&ij).enumerate() {
            da = da.max((a.area as f64 - b.area).abs());
            dc = dc.max((a.x - b.x).abs().max((a.y - b.y).abs()));
            // exact where ImageJ is exact: areas are pixel counts, centroids are written with
            // six decimals
            assert_eq!(a.area as f64, b.area, "{what} #{}: area", k + 1);
            assert!(
                (a.x - b.x).abs() <= 2e-6 && (a.y - b.y).abs() <= 2e-6,
                "{what} #{}: centroid ({}, {}) vs ({}, {})",
                k + 1,
                a.x,
                a.y,
                b.x,
                b.y
            );
            assert!(
                (a.perimeter - b.perim).abs() <= 1e-3 * b.perim.max(1.0),
                "{what} #{}: perimeter {} vs {}",
                k + 1,
                a.perimeter,
                b.perim
            );
        }
        agreement.push((ours.level as f64, theirs, ours.blobs.len(), da, dc));
    }
    agreement
}

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.next().max(1e-12), self.next());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// How a test image of discs is drawn.
struct Look {
    seed: u64,
    /// Anti-aliased edges (4×4 supersampled coverage).
    aa: bool,
    /// Standard deviation of the Gaussian noise (grey levels).
    noise: f64,
    /// Tinted RGB instead of grey.
    rgb: bool,
    /// Bright discs on a dark background (else dark on bright).
    bright: bool,
}

/// The grey levels (0..255, unclamped) of a w×h image of 40 random discs.
fn disc_grey(w: u32, h: u32, look: &Look) -> Vec<f64> {
    let Look {
        seed,
        aa,
        noise,
        bright,
        ..
    } = *look;
    let mut rng = Lcg(seed);
    let discs: Vec<(f64, f64, f64)> = (0..40)
        .map(|_| {
            (
                rng.next() * w as f64,
                rng.next() * h as f64,
                1.5 + rng.next() * 12.0,
            )
        })
        .collect();
    let ss = if aa { 4 } else { 1 };
    let mut grey = vec![0.0f64; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let mut cover = 0.0;
            for sy in 0..ss {
                for sx in 0..ss {
                    let px = x as f64 + (sx as f64 + 0.5) / ss as f64;
                    let py = y as f64 + (sy as f64 + 0.5) / ss as f64;
                    if discs
                        .iter()
                        .any(|&(cx, cy, r)| (px - cx).powi(2) + (py - cy).powi(2) < r * r)
                    {
                        cover += 1.0;
                    }
                }
            }
            cover /= (ss * ss) as f64;
            let v = 25.0 + 190.0 * cover + noise * rng.normal();
            grey[(y * w + x) as usize] = if bright { v } else { 255.0 - v };
        }
    }
    grey
}

/// A tinted grey: the channels differ, their mean is g.
fn tint(g: f64) -> [u8; 3] {
    let g = g.clamp(0.0, 255.0);
    [(g * 1.1).min(255.0) as u8, g as u8, (g * 0.9) as u8]
}

/// Writes a w×h PNG of 40 random discs.
fn discs(path: &Path, w: u32, h: u32, look: &Look) {
    let grey = disc_grey(w, h, look);
    let f = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(f), w, h);
    enc.set_depth(png::BitDepth::Eight);
    if look.rgb {
        enc.set_color(png::ColorType::Rgb);
        let data: Vec<u8> = grey.iter().flat_map(|&g| tint(g)).collect();
        enc.write_header().unwrap().write_image_data(&data).unwrap();
    } else {
        enc.set_color(png::ColorType::Grayscale);
        let data: Vec<u8> = grey
            .iter()
            .map(|&g| g.clamp(0.0, 255.0).round() as u8)
            .collect();
        enc.write_header().unwrap().write_image_data(&data).unwrap();
    }
}

#[test]
fn counter_matches_imagej_on_generated_discs() {
    let Some(jar) = imagej_jar() else { return };
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("clean.png", 11, false, 0.0, false, true),
        ("aa_noise.png", 12, true, 12.0, false, true),
        ("aa_noise_rgb.png", 13, true, 8.0, true, true),
        ("dark_objects.png", 14, true, 6.0, false, false),
    ];
    for (name, seed, aa, noise, rgb, bright) in cases {
        let p = dir.path().join(name);
        discs(
            &p,
            320,
            240,
            &Look {
                seed,
                aa,
                noise,
                rgb,
                bright,
            },
        );
        for method in [Method::Default, Method::Otsu, Method::IsoData] {
            let n = compare(&jar, &p, method, bright);
            assert!(n >= 10, "{name}: only {n} particles");
        }
    }
}

#[test]
fn counter_matches_imagej_on_rendered_frames() {
    let Some(jar) = imagej_jar() else { return };
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    if !common::run_with_frames(&run, 400, 400, 600, &["species", "speed"], &[]) {
        return;
    }
    for f in [
        "species_00000000.png",
        "species_00000400.png",
        "speed_00000400.png",
    ] {
        let p = run.join("frames").join(f);
        for method in [Method::Default, Method::Otsu, Method::IsoData] {
            compare(&jar, &p, method, true);
        }
    }
}

/// Writes TIFF pages (16-bit or 32-bit float grey) with the `tiff` encoder: no ImageJ metadata,
/// so ImageJ sets the display range itself.
fn write_tiff16(path: &Path, w: u32, h: u32, pages: &[Vec<u16>]) {
    use tiff::encoder::{colortype, TiffEncoder};
    let f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut enc = TiffEncoder::new(f).unwrap();
    for p in pages {
        enc.write_image::<colortype::Gray16>(w, h, p).unwrap();
    }
}

fn write_tiff32(path: &Path, w: u32, h: u32, page: &[f32]) {
    use tiff::encoder::{colortype, TiffEncoder};
    let f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut enc = TiffEncoder::new(f).unwrap();
    enc.write_image::<colortype::Gray32Float>(w, h, page)
        .unwrap();
}

#[test]
fn counter_matches_imagej_on_tiff_stacks_jpeg_and_bmp() {
    let Some(jar) = imagej_jar() else { return };
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (320u32, 240u32);
    let look = |seed, rgb, noise| Look {
        seed,
        aa: true,
        noise,
        rgb,
        bright: true,
    };
    let to16 = |g: &[f64], offset: f64, scale: f64| -> Vec<u16> {
        g.iter()
            .map(|&v| (offset + scale * v).round().clamp(0.0, 65535.0) as u16)
            .collect()
    };
    // a 16-bit TIFF, a 32-bit float TIFF, a 3-slice 16-bit stack whose slices span different
    // ranges (ImageJ converts them all over the first slice's), a grey JPEG and an RGB BMP
    let t16 = dir.path().join("discs16.tif");
    write_tiff16(
        &t16,
        w,
        h,
        &[to16(&disc_grey(w, h, &look(21, false, 8.0)), 1000.0, 50.0)],
    );
    let t32 = dir.path().join("discs32.tif");
    let g32: Vec<f32> = disc_grey(w, h, &look(22, false, 8.0))
        .iter()
        .map(|&v| (v / 255.0 * 3.0 - 1.0) as f32)
        .collect();
    write_tiff32(&t32, w, h, &g32);
    let stack = dir.path().join("stack.tif");
    let pages: Vec<Vec<u16>> = (0..3)
        .map(|k| {
            let g = disc_grey(w, h, &look(23 + k as u64, false, 8.0));
            to16(&g, 1000.0 + 150.0 * k as f64, 50.0 + 4.0 * k as f64)
        })
        .collect();
    write_tiff16(&stack, w, h, &pages);
    // the later slices are converted over the first slice's range, not their own
    let slices = load_image(&stack).unwrap();
    assert_ne!(
        slices[2].grey,
        he4sph::analysis::count::image::scale16(&pages[2])
    );
    let jpeg = dir.path().join("discs.jpg");
    let grey: Vec<u8> = disc_grey(w, h, &look(26, false, 6.0))
        .iter()
        .map(|&g| g.clamp(0.0, 255.0).round() as u8)
        .collect();
    image::codecs::jpeg::JpegEncoder::new_with_quality(std::fs::File::create(&jpeg).unwrap(), 95)
        .encode(&grey, w, h, image::ExtendedColorType::L8)
        .unwrap();
    let bmp = dir.path().join("discs.bmp");
    let rgb: Vec<u8> = disc_grey(w, h, &look(27, true, 8.0))
        .iter()
        .flat_map(|&g| tint(g))
        .collect();
    image::codecs::bmp::BmpEncoder::new(&mut std::fs::File::create(&bmp).unwrap())
        .encode(&rgb, w, h, image::ExtendedColorType::Rgb8)
        .unwrap();
    for p in [&t16, &t32, &stack, &jpeg, &bmp] {
        for method in [Method::Default, Method::Otsu, Method::IsoData] {
            let a = compare_slices(&jar, p, method, true);
            for (k, (ours, theirs, n, da, dc)) in a.iter().enumerate() {
                eprintln!(
                    "{} slice {} {method:?}: level {ours} (ImageJ {theirs}), {n} particles, \
                     areas within {da} px, centroids within {dc:.2e} px",
                    p.file_name().unwrap().to_string_lossy(),
                    k + 1
                );
                assert!(*n >= 10, "{}: only {n} particles", p.display());
            }
            if p == &stack {
                assert_eq!(a.len(), 3);
            }
        }
    }
}

/// `count --threshold N` with `--min-area`, `--max-area` and `--circularity` against ImageJ with
/// the same fixed threshold and the same "size" and "circularity" ranges of Analyze Particles, on
/// grey and tinted RGB discs, bright on dark and dark on bright: the same particles, in the same
/// order, with the same areas and centroids.
#[test]
fn counter_filters_match_imagej() {
    let Some(jar) = imagej_jar() else { return };
    let dir = tempfile::tempdir().unwrap();
    let macro_path = common::root("tests/imagej/analyze_options.ijm");
    // (image, rgb, bright, level, min area, max area, circularity range)
    let cases = [
        ("grey.png", false, true, 120u8, 20u64, 300u64, (0.0, 1.0)),
        ("grey_round.png", false, true, 90, 1, u64::MAX, (0.8, 1.0)),
        ("rgb.png", true, true, 140, 10, 200, (0.5, 1.0)),
        ("rgb_dark.png", true, false, 130, 5, 500, (0.3, 0.9)),
    ];
    for (k, (name, rgb, bright, level, min_area, max_area, circ)) in cases.into_iter().enumerate() {
        let p = dir.path().join(name);
        let look = Look {
            seed: 40 + k as u64,
            aa: true,
            noise: 6.0,
            rgb,
            bright,
        };
        discs(&p, 320, 240, &look);
        // bright objects (`--dark`) are the pixels above the level, dark ones at or below it
        let (lower, upper) = if bright {
            (level as u32 + 1, 255)
        } else {
            (0, level as u32)
        };
        let csv = p.with_extension("csv");
        let max = if max_area == u64::MAX {
            "Infinity".to_string()
        } else {
            max_area.to_string()
        };
        let out = Command::new("xvfb-run")
            .args(["-a", "java", "-Djava.awt.headless=false", "-jar"])
            .arg(&jar)
            .arg("-batch")
            .arg(&macro_path)
            .arg(format!(
                "{} {} {lower} {upper} {min_area} {max} {} {}",
                p.display(),
                csv.display(),
                circ.0,
                circ.1
            ))
            .output()
            .expect("start ImageJ");
        assert!(
            csv.is_file(),
            "ImageJ wrote no results: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = std::fs::read_to_string(&csv).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
        let (ca, cx, cy) = (col("Area"), col("X"), col("Y"));
        let ij: Vec<Vec<f64>> = lines
            .map(|l| {
                l.split(',')
                    .map(|v| v.parse().unwrap_or(f64::NAN))
                    .collect()
            })
            .collect();
        let img = &load_image(&p).unwrap()[0];
        let ours = analyze(
            img,
            &CountOptions {
                method: Method::Level(level),
                dark: bright,
                min_area,
                max_area,
                circularity: circ,
            },
        );
        assert_eq!(ours.level, level, "{name}: the fixed level");
        assert_eq!(ours.blobs.len(), ij.len(), "{name}: particle count");
        assert!(!ij.is_empty(), "{name}: no particle passes the filters");
        for (j, (a, b)) in ours.blobs.iter().zip(&ij).enumerate() {
            assert_eq!(a.area as f64, b[ca], "{name} #{}: area", j + 1);
            assert!(
                (a.x - b[cx]).abs() <= 2e-6 && (a.y - b[cy]).abs() <= 2e-6,
                "{name} #{}: centroid",
                j + 1
            );
        }
    }
}
