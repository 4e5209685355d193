//! The counter against ImageJ itself (Debian's `imagej`, run headless under xvfb): on generated
//! images of known discs, clean and anti-aliased with noise, grey and RGB, and on frames the tool
//! rendered, the same threshold level, the same particles in the same order, areas within 1 px
//! and centroids within 0.5 px, for the Default, Otsu and IsoData thresholds. Skipped with a message
//! where ImageJ is not installed, unless CI is set (CI installs it).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use he4sph::analysis::count::{analyze, load_png, CountOptions, Method};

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

/// Runs tests/imagej/analyze.ijm; returns ImageJ's particles and its (lower, upper) threshold.
fn imagej(jar: &Path, image: &Path, method: &str, dark: bool) -> (Vec<IjParticle>, (f64, f64)) {
    let csv = image.with_extension(format!("{method}{}.csv", if dark { "-dark" } else { "" }));
    let macro_path = common::root("tests/imagej/analyze.ijm");
    let out = Command::new("xvfb-run")
        .args(["-a", "java", "-Djava.awt.headless=false", "-jar"])
        .arg(jar)
        .arg("-batch")
        .arg(&macro_path)
        .arg(format!(
            "{} {} {method} {}",
            image.display(),
            csv.display(),
            if dark { 1 } else { 0 }
        ))
        .output()
        .expect("start ImageJ");
    assert!(
        csv.is_file(),
        "ImageJ wrote no results: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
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

/// Compares the counter with ImageJ on one image; returns the number of particles.
fn compare(jar: &Path, image: &Path, method: Method, dark: bool) -> usize {
    let name = match method {
        Method::Default => "Default",
        Method::Otsu => "Otsu",
        Method::IsoData => "IsoData",
        Method::Level(_) => unreachable!(),
    };
    let (ij, (lower, upper)) = imagej(jar, image, name, dark);
    let img = load_png(image).unwrap();
    let ours = analyze(
        &img,
        &CountOptions {
            method,
            dark,
            ..Default::default()
        },
    );
    let what = format!(
        "{} {name}{}",
        image.display(),
        if dark { " dark" } else { "" }
    );
    if dark {
        assert_eq!(ours.level as f64 + 1.0, lower, "{what}: threshold");
        assert_eq!(upper, 255.0, "{what}");
    } else {
        assert_eq!(ours.level as f64, upper, "{what}: threshold");
    }
    assert_eq!(ours.blobs.len(), ij.len(), "{what}: particle count");
    for (k, (a, b)) in ours.blobs.iter().zip(&ij).enumerate() {
        assert!(
            (a.area as f64 - b.area).abs() <= 1.0,
            "{what} #{}: area {} vs {}",
            k + 1,
            a.area,
            b.area
        );
        assert!(
            (a.x - b.x).abs() <= 0.5 && (a.y - b.y).abs() <= 0.5,
            "{what} #{}: centroid",
            k + 1
        );
        assert!(
            (a.perimeter - b.perim).abs() <= 1e-3 * b.perim.max(1.0),
            "{what} #{}: perimeter {} vs {}",
            k + 1,
            a.perimeter,
            b.perim
        );
    }
    ours.blobs.len()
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

/// Writes a w×h image of 40 random discs.
fn discs(path: &Path, w: u32, h: u32, look: &Look) {
    let Look {
        seed,
        aa,
        noise,
        rgb,
        bright,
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
    let f = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(f), w, h);
    enc.set_depth(png::BitDepth::Eight);
    if rgb {
        enc.set_color(png::ColorType::Rgb);
        let data: Vec<u8> = grey
            .iter()
            .flat_map(|&g| {
                let g = g.clamp(0.0, 255.0);
                // a tinted grey: channels differ, the mean is g
                [(g * 1.1).min(255.0) as u8, g as u8, (g * 0.9) as u8]
            })
            .collect();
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
