//! Property-based fuzzing of the counter's input: arbitrary bytes and damaged PNGs never panic
//! (they decode or give an error sentence), and on any decodable image the particles partition
//! the thresholded pixels exactly.

use proptest::prelude::*;

use he4sph::analysis::count::image::decode_png;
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
        let _ = decode_png(std::io::Cursor::new(bytes));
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
