//! Text on a frame: the bundled DejaVu Sans (`data/fonts`, Bitstream Vera licence) rasterised by
//! `fontdue`, blended onto a [`Canvas`] with its coverage as alpha. The font is parsed once per
//! process; a frame draws a few dozen glyphs, so they are rasterised as they are met.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use super::draw::Canvas;

const FONT_BYTES: &[u8] = include_bytes!("../../data/fonts/DejaVuSans.ttf");

fn font() -> &'static fontdue::Font {
    static FONT: OnceLock<fontdue::Font> = OnceLock::new();
    FONT.get_or_init(|| {
        fontdue::Font::from_bytes(FONT_BYTES, fontdue::FontSettings::default())
            .expect("the bundled font data/fonts/DejaVuSans.ttf parses")
    })
}

/// A rasterised glyph: its metrics and coverage bitmap.
type Glyph = Arc<(fontdue::Metrics, Vec<u8>)>;

/// The glyph of `ch` at `px`, rasterised once per process: every frame of a run draws the same
/// characters at the same size.
fn glyph(ch: char, px: f32) -> Glyph {
    static CACHE: OnceLock<Mutex<HashMap<(char, u32), Glyph>>> = OnceLock::new();
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    let key = (ch, px.to_bits());
    if let Some(g) = cache.lock().ok().and_then(|c| c.get(&key).cloned()) {
        return g;
    }
    let g: Glyph = Arc::new(font().rasterize(ch, px));
    if let Ok(mut c) = cache.lock() {
        // a bound, should a long session draw at many sizes
        if c.len() > 4096 {
            c.clear();
        }
        c.insert(key, g.clone());
    }
    g
}

/// Where a string's anchor sits relative to the text.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Align {
    Left,
    Centre,
    Right,
}

/// Ascent and descent (px, both positive) of the font at `px`.
pub fn line_metrics(px: f32) -> (f32, f32) {
    match font().horizontal_line_metrics(px) {
        Some(m) => (m.ascent, -m.descent),
        None => (0.8 * px, 0.2 * px),
    }
}

/// Width (px) of `s` at size `px`, kerning included.
pub fn width(s: &str, px: f32) -> f32 {
    let f = font();
    let mut w = 0.0;
    let mut prev = None;
    for ch in s.chars() {
        if let Some(p) = prev {
            w += f.horizontal_kern(p, ch, px).unwrap_or(0.0);
        }
        w += f.metrics(ch, px).advance_width;
        prev = Some(ch);
    }
    w
}

/// `s` cut with an ellipsis so that it fits in `max` px.
pub fn fit(s: &str, px: f32, max: f32) -> String {
    if width(s, px) <= max {
        return s.to_string();
    }
    let mut chars: Vec<char> = s.chars().collect();
    while !chars.is_empty() {
        chars.pop();
        let t: String = chars.iter().collect::<String>() + "…";
        if width(&t, px) <= max {
            return t;
        }
    }
    String::new()
}

impl Canvas {
    /// Draws `s` at size `px` with its baseline at `baseline` and its anchor at `x` (aligned as
    /// `align` says), in colour `c` blended by the glyphs' coverage.
    pub fn text(&mut self, s: &str, x: f32, baseline: f32, px: f32, align: Align, c: [u8; 3]) {
        let f = font();
        let w = width(s, px);
        let mut pen = match align {
            Align::Left => x,
            Align::Centre => x - 0.5 * w,
            Align::Right => x - w,
        };
        let mut prev = None;
        for ch in s.chars() {
            if let Some(p) = prev {
                pen += f.horizontal_kern(p, ch, px).unwrap_or(0.0);
            }
            let g = glyph(ch, px);
            let (m, bitmap) = (&g.0, &g.1);
            let x0 = pen.round() as i64 + m.xmin as i64;
            let y0 = baseline.round() as i64 - m.height as i64 - m.ymin as i64;
            for gy in 0..m.height {
                for gx in 0..m.width {
                    let a = bitmap[gy * m.width + gx];
                    if a > 0 {
                        self.blend(x0 + gx as i64, y0 + gy as i64, c, a);
                    }
                }
            }
            pen += m.advance_width;
            prev = Some(ch);
        }
    }

    /// Mixes `c` into the pixel at (x, y) with weight `a`/255.
    pub fn blend(&mut self, x: i64, y: i64, c: [u8; 3], a: u8) {
        if x < 0 || y < 0 || x as u32 >= self.width || y as u32 >= self.height {
            return;
        }
        let k = (y as usize * self.width as usize + x as usize) * 3;
        let a = a as u32;
        for (v, &ci) in self.rgb[k..k + 3].iter_mut().zip(&c) {
            *v = ((*v as u32 * (255 - a) + ci as u32 * a + 127) / 255) as u8;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bundled_font_has_the_glyphs_frames_use() {
        for ch in "0123456789.−+×⁰¹²³⁴⁵⁶⁷⁸⁹⁻ abcxyz ABC ΓκωΩµ ·–…/²".chars()
        {
            assert!(
                ch == ' ' || font().lookup_glyph_index(ch) != 0,
                "no glyph for {ch:?} in data/fonts/DejaVuSans.ttf"
            );
        }
    }

    #[test]
    fn text_marks_pixels_where_it_is_drawn_and_nowhere_else() {
        let mut c = Canvas::new(200, 40, [0, 0, 0]);
        c.text("t = 1.5 s", 10.0, 28.0, 18.0, Align::Left, [255, 255, 255]);
        let lit: Vec<(u32, u32)> = (0..40)
            .flat_map(|y| (0..200).map(move |x| (x, y)))
            .filter(|&(x, y)| c.get(x, y)[0] > 128)
            .collect();
        assert!(lit.len() > 40, "{} pixels lit", lit.len());
        let w = width("t = 1.5 s", 18.0);
        assert!(lit
            .iter()
            .all(|&(x, y)| x >= 9 && (x as f32) <= 11.0 + w && (8..=32).contains(&y)));
        // right-aligned text ends at its anchor
        let mut r = Canvas::new(200, 40, [0, 0, 0]);
        r.text("42", 150.0, 28.0, 18.0, Align::Right, [255, 255, 255]);
        let right = (0..200u32)
            .filter(|&x| (0..40).any(|y| r.get(x, y)[0] > 60))
            .max()
            .unwrap();
        assert!((147..=151).contains(&right), "{right}");
    }

    #[test]
    fn long_strings_are_cut_to_fit() {
        let s = "a long title that does not fit in a small frame";
        let t = fit(s, 12.0, 100.0);
        assert!(t.ends_with('…') && width(&t, 12.0) <= 100.0, "{t}");
        assert_eq!(fit("short", 12.0, 100.0), "short");
    }
}
