//! PNG input for the counter: any PNG (grey, grey+alpha, RGB, RGBA, palette; 8 or 16 bits) read
//! into an 8-bit grey image the way ImageJ converts it, and the raw 16-bit samples where the file
//! is 16-bit grey (the circulation-density frames).

use std::io::BufReader;
use std::path::Path;

use crate::error::{Error, Result};

/// An 8-bit grey image, row-major from the top-left pixel.
#[derive(Clone, Debug)]
pub struct GreyImage {
    pub width: usize,
    pub height: usize,
    pub grey: Vec<u8>,
    /// The 16-bit samples of a 16-bit grey PNG (first channel), else `None`.
    pub raw16: Option<Vec<u16>>,
}

fn bad(path: &Path, what: impl std::fmt::Display) -> Error {
    Error::Refused(format!("{}: {what}", path.display()))
}

/// ImageJ's RGB to 8-bit conversion with equal weights: round((r + g + b) / 3).
pub fn rgb_to_grey(r: u8, g: u8, b: u8) -> u8 {
    ((r as u32 + g as u32 + b as u32 + 1) / 3) as u8
}

/// ImageJ's 16-bit to 8-bit conversion: the range min..max scaled to 0..255.
pub fn scale16(v: &[u16]) -> Vec<u8> {
    let min = v.iter().copied().min().unwrap_or(0) as f64;
    let max = v.iter().copied().max().unwrap_or(0) as f64;
    let scale = 256.0 / (max - min + 1.0);
    v.iter()
        .map(|&s| ((s as f64 - min) * scale + 0.5).floor().clamp(0.0, 255.0) as u8)
        .collect()
}

/// Reads a PNG file. Errors name the file: missing, not a PNG, truncated, or empty.
pub fn load_png(path: &Path) -> Result<GreyImage> {
    let file =
        std::fs::File::open(path).map_err(|e| bad(path, format!("cannot open the image ({e})")))?;
    decode_png(BufReader::new(file)).map_err(|e| bad(path, e))
}

/// Decodes PNG bytes; the error is a sentence without the file name.
pub fn decode_png<R: std::io::BufRead + std::io::Seek>(
    r: R,
) -> std::result::Result<GreyImage, String> {
    let mut dec = png::Decoder::new(r);
    dec.set_transformations(png::Transformations::EXPAND);
    let mut reader = dec
        .read_info()
        .map_err(|e| format!("not a readable PNG ({e})"))?;
    let (w, h) = {
        let info = reader.info();
        (info.width as usize, info.height as usize)
    };
    if w == 0 || h == 0 {
        return Err("the image is empty".into());
    }
    if w.saturating_mul(h) > 1 << 28 {
        return Err(format!(
            "{w}×{h} pixels is more than the counter takes (2^28)"
        ));
    }
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| "the image is too large".to_string())?;
    let mut buf = vec![0u8; size];
    let frame = reader
        .next_frame(&mut buf)
        .map_err(|e| format!("the pixel data cannot be decoded ({e})"))?;
    let (color, depth) = (frame.color_type, frame.bit_depth);
    let channels = color.samples();
    let line = frame.line_size;
    let sixteen = depth == png::BitDepth::Sixteen;
    let bytes_per_sample = if sixteen { 2 } else { 1 };
    let sample = |x: usize, y: usize, c: usize| -> u16 {
        let at = y * line + (x * channels + c) * bytes_per_sample;
        if sixteen {
            u16::from_be_bytes([buf[at], buf[at + 1]])
        } else {
            buf[at] as u16
        }
    };
    let n = w * h;
    use png::ColorType::*;
    let grey_only = matches!(color, Grayscale | GrayscaleAlpha);
    if sixteen {
        let v: Vec<u16> = (0..n)
            .map(|k| {
                let (x, y) = (k % w, k / w);
                if grey_only {
                    sample(x, y, 0)
                } else {
                    let s =
                        sample(x, y, 0) as u32 + sample(x, y, 1) as u32 + sample(x, y, 2) as u32;
                    ((s + 1) / 3) as u16
                }
            })
            .collect();
        let grey = scale16(&v);
        return Ok(GreyImage {
            width: w,
            height: h,
            grey,
            raw16: if grey_only { Some(v) } else { None },
        });
    }
    // EXPAND turns palettes into RGB and low bit depths into 8 bits.
    let grey = (0..n)
        .map(|k| {
            let (x, y) = (k % w, k / w);
            if grey_only {
                sample(x, y, 0) as u8
            } else {
                rgb_to_grey(
                    sample(x, y, 0) as u8,
                    sample(x, y, 1) as u8,
                    sample(x, y, 2) as u8,
                )
            }
        })
        .collect();
    Ok(GreyImage {
        width: w,
        height: h,
        grey,
        raw16: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rgb_rounds_like_imagej() {
        assert_eq!(rgb_to_grey(0, 0, 1), 0);
        assert_eq!(rgb_to_grey(0, 1, 1), 1);
        assert_eq!(rgb_to_grey(255, 255, 255), 255);
        assert_eq!(rgb_to_grey(255, 190, 40), 162);
    }

    #[test]
    fn sixteen_bit_scales_min_to_max() {
        let g = scale16(&[100, 100, 1100, 600]);
        assert_eq!(g, vec![0, 0, 255, 128]);
    }

    #[test]
    fn garbage_is_an_error_not_a_panic() {
        let e = decode_png(std::io::Cursor::new(b"not a png at all".to_vec())).unwrap_err();
        assert!(e.contains("not a readable PNG"), "{e}");
    }
}
