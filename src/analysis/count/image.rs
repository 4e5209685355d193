//! Image input for the counter: PNG, TIFF (8-, 16- and 32-bit grey, RGB; every page of a
//! multi-page stack), JPEG, BMP and GIF, each read into 8-bit grey the way ImageJ converts it,
//! with the raw 16-bit samples kept where the file is 16-bit grey (the circulation-density frames).
//!
//! PNG keeps its own decoder (`png`, as before), TIFF is read page by page with `tiff`, the
//! others through `image`. Every decoder is given limits, and the pixel count is checked from
//! the header, so an image bomb is refused before its pixels are allocated.

use std::io::{BufRead, BufReader, Read, Seek};
use std::path::Path;

use crate::error::{Error, Result};

/// The most pixels the counter takes, over all slices of a stack.
pub const MAX_PIXELS: usize = 1 << 28;
/// The most bytes a decoder may allocate for one image (2^28 pixels of 16-bit RGBA).
const MAX_ALLOC: usize = 1 << 31;
/// The most pages of a TIFF stack.
const MAX_PAGES: usize = 1 << 16;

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
    let min = v.iter().copied().min().unwrap_or(0);
    let max = v.iter().copied().max().unwrap_or(0);
    scale16_range(v, min, max)
}

/// ImageJ's 16-bit to 8-bit conversion over a given display range (in a stack, the first
/// slice's min..max): round((v − min)·256/(max − min + 1)), clamped to 0..255.
pub fn scale16_range(v: &[u16], min: u16, max: u16) -> Vec<u8> {
    let (min, max) = (min as f64, max as f64);
    let scale = 256.0 / (max - min + 1.0);
    v.iter()
        .map(|&s| ((s as f64 - min) * scale + 0.5).floor().clamp(0.0, 255.0) as u8)
        .collect()
}

/// ImageJ's 32-bit to 8-bit conversion over a display range: (v − min)·255/(max − min) + 0.5,
/// truncated and clamped to 0..255, in single precision as ImageJ computes it; NaN gives 0.
pub fn scale32_range(v: &[f32], min: f32, max: f32) -> Vec<u8> {
    let scale = if max > min {
        255.0f32 / (max - min)
    } else {
        1.0
    };
    v.iter()
        .map(|&s| {
            let d = (s - min).max(0.0);
            if d.is_nan() {
                0
            } else {
                ((d * scale) + 0.5).min(255.0) as u8
            }
        })
        .collect()
}

/// The image formats the counter reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Png,
    Tiff,
    Jpeg,
    Bmp,
    Gif,
}

impl Format {
    pub fn name(self) -> &'static str {
        match self {
            Format::Png => "PNG",
            Format::Tiff => "TIFF",
            Format::Jpeg => "JPEG",
            Format::Bmp => "BMP",
            Format::Gif => "GIF",
        }
    }

    /// The format a file name claims (`.png`, `.tif`/`.tiff`, `.jpg`/`.jpeg`, `.bmp`, `.gif`).
    pub fn of_extension(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "png" => Format::Png,
            "tif" | "tiff" => Format::Tiff,
            "jpg" | "jpeg" => Format::Jpeg,
            "bmp" => Format::Bmp,
            "gif" => Format::Gif,
            _ => return None,
        })
    }

    /// The format the first bytes of a file show, if any.
    pub fn of_content(head: &[u8]) -> Option<Format> {
        use image::ImageFormat as F;
        Some(match image::guess_format(head).ok()? {
            F::Png => Format::Png,
            F::Tiff => Format::Tiff,
            F::Jpeg => Format::Jpeg,
            F::Bmp => Format::Bmp,
            F::Gif => Format::Gif,
            _ => return None,
        })
    }
}

/// Reads an image file into its slices (one, or every page of a TIFF stack). The file's
/// extension says its format; without a known one its content does. Errors name the file:
/// missing, unreadable, damaged, empty, or too large.
pub fn load_image(path: &Path) -> Result<Vec<GreyImage>> {
    let file =
        std::fs::File::open(path).map_err(|e| bad(path, format!("cannot open the image ({e})")))?;
    let mut r = BufReader::new(file);
    let head = r
        .fill_buf()
        .map_err(|e| bad(path, format!("cannot read the image ({e})")))?;
    let seen = Format::of_content(head);
    let format = Format::of_extension(path).or(seen).ok_or_else(|| {
        bad(
            path,
            "not an image the counter reads (PNG, TIFF, JPEG, BMP or GIF)",
        )
    })?;
    decode(r, format).map_err(|e| match seen {
        Some(f) if f != format => bad(path, format!("{e}; its content looks like {}", f.name())),
        _ => bad(path, e),
    })
}

/// Decodes the bytes of an image of the given format into its slices; the error is a sentence
/// without the file name.
pub fn decode<R: BufRead + Seek>(
    r: R,
    format: Format,
) -> std::result::Result<Vec<GreyImage>, String> {
    match format {
        Format::Png => decode_png(r).map(|g| vec![g]),
        Format::Tiff => decode_tiff(r),
        f => decode_other(r, f).map(|g| vec![g]),
    }
}

fn check_size(w: usize, h: usize, before: usize) -> std::result::Result<(), String> {
    if w == 0 || h == 0 {
        return Err("the image is empty".into());
    }
    if w.saturating_mul(h).saturating_add(before) > MAX_PIXELS {
        return Err(if before == 0 {
            format!("{w}×{h} pixels is more than the counter takes (2^28)")
        } else {
            "the stack has more pixels than the counter takes (2^28)".into()
        });
    }
    Ok(())
}

/// One page of a TIFF as decoded, before the conversion to 8 bits.
enum Samples {
    U8(Vec<u8>),
    U16(Vec<u16>),
    F32(Vec<f32>),
}

/// The display range an ImageJ TIFF carries in its ImageDescription ("ImageJ=…" with "min=" and
/// "max=" lines), which ImageJ applies when it opens the file.
fn imagej_display_range(description: &str) -> Option<(f64, f64)> {
    if !description.starts_with("ImageJ=") {
        return None;
    }
    let value = |key: &str| {
        description
            .lines()
            .find_map(|l| l.strip_prefix(key))
            .and_then(|v| v.trim().parse::<f64>().ok())
            .filter(|v| v.is_finite())
    };
    let (min, max) = (value("min=")?, value("max=")?);
    (max > min).then_some((min, max))
}

/// Every page of a TIFF. 16- and 32-bit grey pages are scaled to 8 bits over one display range
/// for every page, as ImageJ (1.53t) does when it opens the file and converts it with "8-bit"
/// (pixels outside the range clamp to 0 or 255): the range an ImageJ TIFF records in its
/// description (`min=`, `max=`), else the first page's min..max (a single image: its own).
pub fn decode_tiff<R: Read + Seek>(r: R) -> std::result::Result<Vec<GreyImage>, String> {
    use tiff::decoder::{Decoder, DecodingResult, Limits};
    use tiff::ColorType as C;
    let mut limits = Limits::default();
    limits.decoding_buffer_size = MAX_ALLOC;
    let mut dec = Decoder::new(r)
        .map_err(|e| format!("not a readable TIFF ({e})"))?
        .with_limits(limits);
    let recorded = dec
        .get_tag_ascii_string(tiff::tags::Tag::ImageDescription)
        .ok()
        .and_then(|d| imagej_display_range(&d));
    let mut pages: Vec<(usize, usize, usize, Samples)> = Vec::new();
    let mut pixels = 0usize;
    loop {
        let k = pages.len() + 1;
        if k > MAX_PAGES {
            return Err(format!("a TIFF of more than {MAX_PAGES} pages"));
        }
        let (w, h) = dec
            .dimensions()
            .map_err(|e| format!("TIFF page {k} is not readable ({e})"))?;
        let (w, h) = (w as usize, h as usize);
        check_size(w, h, pixels)?;
        pixels += w * h;
        let ct = dec
            .colortype()
            .map_err(|e| format!("TIFF page {k} is not readable ({e})"))?;
        let (channels, depth) = match ct {
            C::Gray(d) => (1, d),
            C::GrayA(d) => (2, d),
            C::RGB(d) => (3, d),
            C::RGBA(d) => (4, d),
            other => {
                return Err(format!(
                    "TIFF page {k}: {other:?} pixels are not read (grey or RGB)"
                ))
            }
        };
        if channels >= 3 && depth != 8 {
            return Err(format!(
                "TIFF page {k}: {depth}-bit RGB is not read (8-bit RGB)"
            ));
        }
        let data = dec
            .read_image()
            .map_err(|e| format!("the pixel data of TIFF page {k} cannot be decoded ({e})"))?;
        let n = w * h;
        let pick = |len: usize| -> std::result::Result<(), String> {
            if len < n * channels {
                Err(format!("TIFF page {k} holds fewer samples than its size"))
            } else {
                Ok(())
            }
        };
        let samples = match data {
            DecodingResult::U8(v) if depth == 8 => {
                pick(v.len())?;
                Samples::U8(
                    (0..n)
                        .map(|p| match channels {
                            1 | 2 => v[p * channels],
                            _ => rgb_to_grey(
                                v[p * channels],
                                v[p * channels + 1],
                                v[p * channels + 2],
                            ),
                        })
                        .collect(),
                )
            }
            DecodingResult::U16(v) => {
                pick(v.len())?;
                Samples::U16((0..n).map(|p| v[p * channels]).collect())
            }
            DecodingResult::F32(v) => {
                pick(v.len())?;
                Samples::F32((0..n).map(|p| v[p * channels]).collect())
            }
            _ => {
                return Err(format!(
                "TIFF page {k}: {depth}-bit samples of this kind are not read (8, 16 or 32-bit float)"
            ))
            }
        };
        pages.push((w, h, channels, samples));
        if !dec.more_images() {
            break;
        }
        dec.next_image()
            .map_err(|e| format!("TIFF page {} is not readable ({e})", k + 1))?;
    }
    let mut min16 = u16::MAX;
    let mut max16 = 0u16;
    let mut min32 = f32::INFINITY;
    let mut max32 = f32::NEG_INFINITY;
    if let Some((_, _, _, s)) = pages.first() {
        match s {
            Samples::U16(v) => {
                for &x in v {
                    min16 = min16.min(x);
                    max16 = max16.max(x);
                }
            }
            Samples::F32(v) => {
                for &x in v.iter().filter(|x| x.is_finite()) {
                    min32 = min32.min(x);
                    max32 = max32.max(x);
                }
            }
            Samples::U8(_) => {}
        }
    }
    if min32 > max32 {
        (min32, max32) = (0.0, 0.0);
    }
    if let Some((lo, hi)) = recorded {
        (min16, max16) = (
            lo.round().clamp(0.0, 65535.0) as u16,
            hi.round().clamp(0.0, 65535.0) as u16,
        );
        (min32, max32) = (lo as f32, hi as f32);
    }
    Ok(pages
        .into_iter()
        .map(|(width, height, channels, s)| match s {
            Samples::U8(grey) => GreyImage {
                width,
                height,
                grey,
                raw16: None,
            },
            Samples::U16(v) => GreyImage {
                width,
                height,
                grey: scale16_range(&v, min16, max16),
                raw16: (channels == 1).then_some(v),
            },
            Samples::F32(v) => GreyImage {
                width,
                height,
                grey: scale32_range(&v, min32, max32),
                raw16: None,
            },
        })
        .collect())
}

/// JPEG, BMP and GIF (its first frame) through `image`, with its decoder limits.
fn decode_other<R: BufRead + Seek>(r: R, format: Format) -> std::result::Result<GreyImage, String> {
    use image::{DynamicImage as D, ImageDecoder};
    let fmt = match format {
        Format::Jpeg => image::ImageFormat::Jpeg,
        Format::Bmp => image::ImageFormat::Bmp,
        Format::Gif => image::ImageFormat::Gif,
        Format::Png => image::ImageFormat::Png,
        Format::Tiff => image::ImageFormat::Tiff,
    };
    let name = format.name();
    let mut reader = image::ImageReader::with_format(r, fmt);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(1 << 20);
    limits.max_image_height = Some(1 << 20);
    limits.max_alloc = Some(MAX_ALLOC as u64);
    reader.limits(limits);
    let dec = reader
        .into_decoder()
        .map_err(|e| format!("not a readable {name} ({e})"))?;
    let (w, h) = dec.dimensions();
    let (w, h) = (w as usize, h as usize);
    check_size(w, h, 0)?;
    let img =
        D::from_decoder(dec).map_err(|e| format!("the pixel data cannot be decoded ({e})"))?;
    let n = w * h;
    let (grey, raw16) = match img {
        D::ImageLuma8(b) => (b.into_raw(), None),
        D::ImageLumaA8(b) => (b.into_raw().chunks_exact(2).map(|c| c[0]).collect(), None),
        D::ImageLuma16(b) => {
            let v = b.into_raw();
            (scale16(&v), Some(v))
        }
        D::ImageLumaA16(b) => {
            let v: Vec<u16> = b.into_raw().chunks_exact(2).map(|c| c[0]).collect();
            (scale16(&v), Some(v))
        }
        D::ImageRgb16(_) | D::ImageRgba16(_) => {
            let c = img.to_rgb16().into_raw();
            let v: Vec<u16> = c
                .chunks_exact(3)
                .map(|p| ((p[0] as u32 + p[1] as u32 + p[2] as u32 + 1) / 3) as u16)
                .collect();
            (scale16(&v), None)
        }
        other => (
            other
                .to_rgb8()
                .into_raw()
                .chunks_exact(3)
                .map(|p| rgb_to_grey(p[0], p[1], p[2]))
                .collect(),
            None,
        ),
    };
    if grey.len() != n {
        return Err("the decoded pixels do not match the image's size".into());
    }
    Ok(GreyImage {
        width: w,
        height: h,
        grey,
        raw16,
    })
}

/// Reads a PNG file. Errors name the file: missing, not a PNG, truncated, or empty.
pub fn load_png(path: &Path) -> Result<GreyImage> {
    let file =
        std::fs::File::open(path).map_err(|e| bad(path, format!("cannot open the image ({e})")))?;
    decode_png(BufReader::new(file)).map_err(|e| bad(path, e))
}

/// Decodes PNG bytes; the error is a sentence without the file name.
pub fn decode_png<R: BufRead + Seek>(r: R) -> std::result::Result<GreyImage, String> {
    let mut dec = png::Decoder::new(r);
    dec.set_transformations(png::Transformations::EXPAND);
    let mut reader = dec
        .read_info()
        .map_err(|e| format!("not a readable PNG ({e})"))?;
    let (w, h) = {
        let info = reader.info();
        (info.width as usize, info.height as usize)
    };
    check_size(w, h, 0)?;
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

    fn tiff_bytes(w: u32, h: u32, pages: &[Vec<u8>]) -> Vec<u8> {
        use tiff::encoder::{colortype, TiffEncoder};
        let mut out = std::io::Cursor::new(Vec::new());
        let mut enc = TiffEncoder::new(&mut out).unwrap();
        for p in pages {
            enc.write_image::<colortype::Gray8>(w, h, p).unwrap();
        }
        out.into_inner()
    }

    /// Sets the first IFD's ImageWidth and ImageLength to 65535 (a little-endian TIFF).
    fn inflate_tiff(bytes: &mut [u8]) {
        let at = u32::from_le_bytes(bytes[4..8].try_into().unwrap()) as usize;
        let n = u16::from_le_bytes([bytes[at], bytes[at + 1]]) as usize;
        for e in 0..n {
            let t = at + 2 + 12 * e;
            let tag = u16::from_le_bytes([bytes[t], bytes[t + 1]]);
            if tag == 256 || tag == 257 {
                bytes[t + 8..t + 12].copy_from_slice(&[0xff, 0xff, 0, 0]);
            }
        }
    }

    #[test]
    fn a_tiff_stack_gives_one_image_per_page() {
        let pages: Vec<Vec<u8>> = (0..3u8).map(|k| vec![k * 10; 12]).collect();
        let s = decode(std::io::Cursor::new(tiff_bytes(4, 3, &pages)), Format::Tiff).unwrap();
        assert_eq!(s.len(), 3);
        for (k, img) in s.iter().enumerate() {
            assert_eq!((img.width, img.height), (4, 3));
            assert_eq!(img.grey, pages[k]);
        }
    }

    /// An ImageJ TIFF's recorded display range (its description's min= and max=) is the range
    /// of the 8-bit conversion, as ImageJ applies it; without it, the image's own min..max.
    #[test]
    fn an_imagej_tiff_converts_over_its_recorded_display_range() {
        use tiff::encoder::{colortype, TiffEncoder};
        let tiff16 = |description: Option<&str>| {
            let mut out = std::io::Cursor::new(Vec::new());
            let mut enc = TiffEncoder::new(&mut out).unwrap();
            let mut img = enc.new_image::<colortype::Gray16>(3, 1).unwrap();
            if let Some(d) = description {
                img.encoder()
                    .write_tag(tiff::tags::Tag::ImageDescription, d)
                    .unwrap();
            }
            img.write_data(&[1000u16, 2000, 3000]).unwrap();
            out.into_inner()
        };
        let grey = |bytes: Vec<u8>| {
            decode(std::io::Cursor::new(bytes), Format::Tiff).unwrap()[0]
                .grey
                .clone()
        };
        let imagej = "ImageJ=1.53t\nimages=1\nmin=0.0\nmax=65535.0\n";
        assert_eq!(grey(tiff16(Some(imagej))), vec![4, 8, 12]);
        assert_eq!(grey(tiff16(None)), vec![0, 128, 255]);
        assert_eq!(
            grey(tiff16(Some("made by hand\nmin=0\nmax=65535"))),
            vec![0, 128, 255]
        );
        assert_eq!(imagej_display_range("ImageJ=1.53t\nmin=5\nmax=5\n"), None);
    }

    #[test]
    fn sixteen_bit_stacks_scale_over_the_first_slice() {
        assert_eq!(
            scale16_range(&[400, 1100, 2000], 100, 1100),
            vec![77, 255, 255]
        );
        assert_eq!(scale16_range(&[50], 100, 1100), vec![0]);
        assert_eq!(
            scale32_range(&[0.5, 1.0, 2.0, 3.0, f32::NAN], 0.5, 2.0),
            vec![0, 85, 255, 255, 0]
        );
    }

    #[test]
    fn image_bombs_are_refused_before_decoding() {
        let mut t = tiff_bytes(2, 2, &[vec![0; 4]]);
        inflate_tiff(&mut t);
        let e = decode(std::io::Cursor::new(t), Format::Tiff).unwrap_err();
        assert!(e.contains("more than the counter takes"), "{e}");
        let mut j = Vec::new();
        image::codecs::jpeg::JpegEncoder::new(&mut j)
            .encode(&[0u8; 64], 8, 8, image::ExtendedColorType::L8)
            .unwrap();
        let sof = j.windows(2).position(|w| w == [0xff, 0xc0]).unwrap();
        j[sof + 5..sof + 9].copy_from_slice(&[0xff, 0xff, 0xff, 0xff]);
        let e = decode(std::io::Cursor::new(j), Format::Jpeg).unwrap_err();
        assert!(
            e.contains("more than the counter takes") || e.contains("limit"),
            "{e}"
        );
    }

    #[test]
    fn formats_come_from_the_extension_else_the_content() {
        assert_eq!(
            Format::of_extension(Path::new("a/b.TIF")),
            Some(Format::Tiff)
        );
        assert_eq!(
            Format::of_extension(Path::new("b.jpeg")),
            Some(Format::Jpeg)
        );
        assert_eq!(Format::of_extension(Path::new("b.txt")), None);
        assert_eq!(Format::of_content(b"GIF89a......"), Some(Format::Gif));
        assert_eq!(Format::of_content(b"BM\0\0\0\0"), Some(Format::Bmp));
    }

    #[test]
    fn bmp_and_gif_decode_to_imagej_grey() {
        let rgb =
            image::RgbImage::from_fn(5, 3, |x, y| image::Rgb([40 * x as u8, 90, 60 * y as u8]));
        let want: Vec<u8> = rgb
            .pixels()
            .map(|p| rgb_to_grey(p[0], p[1], p[2]))
            .collect();
        for (format, f) in [
            (Format::Bmp, image::ImageFormat::Bmp),
            (Format::Gif, image::ImageFormat::Gif),
        ] {
            let mut bytes = std::io::Cursor::new(Vec::new());
            image::DynamicImage::ImageRgb8(rgb.clone())
                .write_to(&mut bytes, f)
                .unwrap();
            let s = decode(std::io::Cursor::new(bytes.into_inner()), format).unwrap();
            assert_eq!((s.len(), s[0].width, s[0].height), (1, 5, 3));
            assert_eq!(s[0].grey, want, "{format:?}");
        }
    }
}
