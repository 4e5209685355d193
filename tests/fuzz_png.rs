//! Property-based fuzzing of the counter's input: arbitrary bytes and damaged PNGs, TIFFs (stacks
//! included) and JPEGs never panic (they decode or give an error sentence), damaged files given
//! to `he4sph count` exit 2 naming the file, and on any decodable image the particles partition
//! the thresholded pixels exactly.

mod common;

use proptest::prelude::*;

use he4sph::analysis::count::image::{decode, decode_png, Format};
use he4sph::analysis::count::{analyze, CountOptions, Method};

fn png_bytes(w: u32, h: u32, color: png::ColorType, depth: png::BitDepth, data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(color);
        enc.set_depth(depth);
        let mut wr = enc.write_header().unwrap();
        wr.write_image_data(data).unwrap();
    }
    out
}

/// A TIFF of `pages` pages of one colour type.
fn tiff_bytes(w: u32, h: u32, kind: u8, pages: usize, seed: u64) -> Vec<u8> {
    use tiff::encoder::{colortype, TiffEncoder};
    let n = (w * h) as usize;
    let byte = |k: usize| (seed.wrapping_mul(k as u64 + 1) >> 13) as u8;
    let mut out = std::io::Cursor::new(Vec::new());
    let mut enc = TiffEncoder::new(&mut out).unwrap();
    for p in 0..pages {
        let r = match kind % 4 {
            0 => enc.write_image::<colortype::Gray8>(
                w,
                h,
                &(0..n).map(|k| byte(k + p)).collect::<Vec<_>>(),
            ),
            1 => enc.write_image::<colortype::Gray16>(
                w,
                h,
                &(0..n).map(|k| byte(k + p) as u16 * 257).collect::<Vec<_>>(),
            ),
            2 => enc.write_image::<colortype::Gray32Float>(
                w,
                h,
                &(0..n).map(|k| byte(k + p) as f32 / 7.0).collect::<Vec<_>>(),
            ),
            _ => enc.write_image::<colortype::RGB8>(
                w,
                h,
                &(0..3 * n).map(|k| byte(k + p)).collect::<Vec<_>>(),
            ),
        };
        r.unwrap();
    }
    out.into_inner()
}

fn jpeg_bytes(w: u32, h: u32, rgb: bool, seed: u64) -> Vec<u8> {
    let c = if rgb { 3 } else { 1 };
    let data: Vec<u8> = (0..(w * h * c) as u64)
        .map(|k| (seed.wrapping_mul(k + 1) >> 13) as u8)
        .collect();
    let mut out = Vec::new();
    let color = if rgb {
        image::ExtendedColorType::Rgb8
    } else {
        image::ExtendedColorType::L8
    };
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 80)
        .encode(&data, w, h, color)
        .unwrap();
    out
}

/// Flips bytes and cuts the file short: the damaged whole and the cut copy.
fn damage(mut bytes: Vec<u8>, flips: &[(usize, u8)], cut: f64) -> (Vec<u8>, Vec<u8>) {
    for &(at, v) in flips {
        let at = at % bytes.len();
        bytes[at] ^= v;
    }
    let keep = ((bytes.len() as f64) * cut) as usize;
    let short = bytes[..keep].to_vec();
    (bytes, short)
}

fn kinds() -> impl Strategy<Value = (png::ColorType, png::BitDepth, usize)> {
    prop_oneof![
        Just((png::ColorType::Grayscale, png::BitDepth::Eight, 1)),
        Just((png::ColorType::Grayscale, png::BitDepth::Sixteen, 2)),
        Just((png::ColorType::GrayscaleAlpha, png::BitDepth::Eight, 2)),
        Just((png::ColorType::Rgb, png::BitDepth::Eight, 3)),
        Just((png::ColorType::Rgba, png::BitDepth::Eight, 4)),
        Just((png::ColorType::Rgb, png::BitDepth::Sixteen, 6)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        let _ = decode_png(std::io::Cursor::new(bytes.clone()));
        for format in [Format::Tiff, Format::Jpeg, Format::Bmp, Format::Gif] {
            let _ = decode(std::io::Cursor::new(bytes.clone()), format);
        }
    }

    #[test]
    fn damaged_pngs_never_panic(
        (w, h) in (1u32..24, 1u32..24),
        kind in kinds(),
        seed in any::<u64>(),
        cut in 0.0f64..1.0,
        flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..6),
    ) {
        let (color, depth, bpp) = kind;
        let n = (w * h) as usize * bpp;
        let data: Vec<u8> = (0..n).map(|k| (seed.wrapping_mul(k as u64 + 1) >> 13) as u8).collect();
        let mut bytes = png_bytes(w, h, color, depth, &data);
        for (at, v) in flips {
            let at = at % bytes.len();
            bytes[at] ^= v;
        }
        let keep = ((bytes.len() as f64) * cut) as usize;
        let whole = decode_png(std::io::Cursor::new(bytes.clone()));
        let _ = decode_png(std::io::Cursor::new(bytes[..keep].to_vec()));
        if let Ok(img) = whole {
            prop_assert_eq!(img.grey.len(), img.width * img.height);
        }
    }

    #[test]
    fn damaged_tiffs_and_jpegs_never_panic(
        (w, h) in (1u32..24, 1u32..24),
        kind in any::<u8>(),
        pages in 1usize..4,
        seed in any::<u64>(),
        cut in 0.0f64..1.0,
        flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..6),
    ) {
        let (tiff, tiff_cut) = damage(tiff_bytes(w, h, kind, pages, seed), &flips, cut);
        let (jpeg, jpeg_cut) = damage(jpeg_bytes(w, h, kind % 2 == 0, seed), &flips, cut);
        for (bytes, format) in [(tiff, Format::Tiff), (tiff_cut, Format::Tiff), (jpeg, Format::Jpeg), (jpeg_cut, Format::Jpeg)] {
            if let Ok(slices) = decode(std::io::Cursor::new(bytes), format) {
                prop_assert!(!slices.is_empty());
                for img in slices {
                    prop_assert_eq!(img.grey.len(), img.width * img.height);
                }
            }
        }
    }

    #[test]
    fn particles_partition_the_thresholded_pixels(
        (w, h) in (1u32..40, 1u32..40),
        seed in any::<u64>(),
        level in any::<u8>(),
        dark in any::<bool>(),
    ) {
        let data: Vec<u8> = (0..(w * h) as u64)
            .map(|k| if (seed.rotate_left((k % 64) as u32) ^ k.wrapping_mul(0x9E37_79B9)) % 3 == 0 { 220 } else { 30 })
            .collect();
        let img = decode_png(std::io::Cursor::new(png_bytes(w, h, png::ColorType::Grayscale, png::BitDepth::Eight, &data))).unwrap();
        let method = if level % 2 == 0 { Method::Level(level) } else { Method::Default };
        let a = analyze(&img, &CountOptions { method, dark, ..Default::default() });
        let inside = img.grey.iter().filter(|&&g| if dark { g > a.level } else { g <= a.level }).count() as u64;
        prop_assert_eq!(a.total_area(), inside);
        let mut seen = vec![false; img.grey.len()];
        for b in &a.blobs {
            prop_assert!(b.circularity >= 0.0 && b.circularity <= 1.0);
            prop_assert!(b.perimeter >= 0.0);
            for &p in &b.pixels {
                prop_assert!(!seen[p as usize]);
                seen[p as usize] = true;
            }
        }
    }
}

/// Damaged TIFFs and JPEGs given to `he4sph count`: each decodes or exits 2 naming the file,
/// never a panic (exit 101) or another code; the cut ones (a header with no pixels) all exit 2.
#[test]
fn count_exits_2_on_damaged_tiff_and_jpeg_files() {
    let dir = tempfile::tempdir().unwrap();
    let mut files = Vec::new();
    for k in 0..12u64 {
        let seed = 0x9E37_79B9_7F4A_7C15u64.wrapping_mul(k + 1);
        let flips: Vec<(usize, u8)> = (0..3).map(|j| ((seed >> (8 * j)) as usize, 0x5a)).collect();
        let (tiff, tiff_cut) = damage(
            tiff_bytes(16, 12, k as u8, 1 + k as usize % 3, seed),
            &flips,
            0.4,
        );
        let (jpeg, jpeg_cut) = damage(jpeg_bytes(16, 12, k % 2 == 0, seed), &flips, 0.4);
        for (name, bytes, cut) in [
            (format!("t{k}.tif"), tiff, false),
            (format!("t{k}_cut.tif"), tiff_cut, true),
            (format!("j{k}.jpg"), jpeg, false),
            (format!("j{k}_cut.jpg"), jpeg_cut, true),
        ] {
            let p = dir.path().join(&name);
            std::fs::write(&p, bytes).unwrap();
            files.push((p, name, cut));
        }
    }
    for (p, name, cut) in files {
        let out = common::he4sph().arg("count").arg(&p).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        let code = out.status.code();
        if cut || code != Some(0) {
            assert_eq!(code, Some(2), "{name}: {err}");
            assert!(err.contains(&name), "{name}: {err}");
        }
    }
}
