//! Host-side drawing on a read-back frame: arrows, the colour bar and its labels (a 3×5 pixel
//! font, scaled). Only a few hundred primitives per frame, so the CPU draws them.

use glam::DVec2;

use crate::colour::ColourMap;

/// An RGB image, row-major from the top-left.
#[derive(Clone, Debug)]
pub struct Canvas {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

impl Canvas {
    pub fn new(width: u32, height: u32, fill: [u8; 3]) -> Self {
        let mut rgb = Vec::with_capacity(width as usize * height as usize * 3);
        for _ in 0..width as usize * height as usize {
            rgb.extend_from_slice(&fill);
        }
        Canvas { width, height, rgb }
    }

    pub fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as u32) < self.width && (y as u32) < self.height {
            let k = (y as usize * self.width as usize + x as usize) * 3;
            self.rgb[k..k + 3].copy_from_slice(&c);
        }
    }

    pub fn get(&self, x: u32, y: u32) -> [u8; 3] {
        let k = (y as usize * self.width as usize + x as usize) * 3;
        [self.rgb[k], self.rgb[k + 1], self.rgb[k + 2]]
    }

    /// Copies `src` into this canvas with its top-left at (x0, y0).
    pub fn blit(&mut self, src: &Canvas, x0: u32, y0: u32) {
        for y in 0..src.height {
            for x in 0..src.width {
                self.put((x0 + x) as i64, (y0 + y) as i64, src.get(x, y));
            }
        }
    }

    /// Darkens every pixel towards black by `f` (0 = unchanged), to set arrows off.
    pub fn dim(&mut self, f: f64) {
        for v in &mut self.rgb {
            *v = (*v as f64 * (1.0 - f)) as u8;
        }
    }

    fn dot(&mut self, x: f64, y: f64, half: f64, c: [u8; 3]) {
        let (x0, x1) = ((x - half).round() as i64, (x + half).round() as i64);
        let (y0, y1) = ((y - half).round() as i64, (y + half).round() as i64);
        for yy in y0..=y1 {
            for xx in x0..=x1 {
                self.put(xx, yy, c);
            }
        }
    }

    /// A straight line of the given thickness (px) from `a` to `b` (pixel coordinates).
    pub fn line(&mut self, a: DVec2, b: DVec2, thick: f64, c: [u8; 3]) {
        let d = b - a;
        let len = d.x.hypot(d.y);
        let n = (len * 2.0).ceil().max(1.0) as usize;
        let half = ((thick - 1.0) / 2.0).max(0.0);
        for k in 0..=n {
            let p = a + k as f64 / n as f64 * d;
            self.dot(p.x, p.y, half, c);
        }
    }

    /// An arrow from `tail` to `head` with a two-stroke head.
    pub fn arrow(&mut self, tail: DVec2, head: DVec2, thick: f64, c: [u8; 3]) {
        let d = head - tail;
        let len = d.x.hypot(d.y);
        if len < 0.5 {
            self.dot(tail.x, tail.y, thick / 2.0, c);
            return;
        }
        self.line(tail, head, thick, c);
        let hl = (0.35 * len).clamp(2.0 + thick, 12.0 * thick);
        let u = d / len;
        for s in [-1.0, 1.0] {
            let (ca, sa) = (0.906_307_787, 0.422_618_262 * s); // ±25°
            let back = -DVec2::new(u.x * ca - u.y * sa, u.x * sa + u.y * ca);
            self.line(head, head + hl * back, thick, c);
        }
    }

    /// Text in a 3×5 font scaled by `scale`; supports digits, `.`, `-`, `+`, `e` and space.
    pub fn text(&mut self, s: &str, x: i64, y: i64, scale: i64, c: [u8; 3]) {
        let mut cx = x;
        for ch in s.chars() {
            let rows = glyph(ch);
            for (r, bits) in rows.iter().enumerate() {
                for col in 0..3 {
                    if bits & (0b100 >> col) != 0 {
                        for sy in 0..scale {
                            for sx in 0..scale {
                                self.put(cx + col * scale + sx, y + r as i64 * scale + sy, c);
                            }
                        }
                    }
                }
            }
            cx += 4 * scale;
        }
    }
}

fn glyph(c: char) -> [u8; 5] {
    match c {
        '0' => [0b111, 0b101, 0b101, 0b101, 0b111],
        '1' => [0b010, 0b110, 0b010, 0b010, 0b111],
        '2' => [0b111, 0b001, 0b111, 0b100, 0b111],
        '3' => [0b111, 0b001, 0b011, 0b001, 0b111],
        '4' => [0b101, 0b101, 0b111, 0b001, 0b001],
        '5' => [0b111, 0b100, 0b111, 0b001, 0b111],
        '6' => [0b111, 0b100, 0b111, 0b101, 0b111],
        '7' => [0b111, 0b001, 0b010, 0b010, 0b010],
        '8' => [0b111, 0b101, 0b111, 0b101, 0b111],
        '9' => [0b111, 0b101, 0b111, 0b001, 0b111],
        '.' => [0b000, 0b000, 0b000, 0b000, 0b010],
        '-' => [0b000, 0b000, 0b111, 0b000, 0b000],
        '+' => [0b000, 0b010, 0b111, 0b010, 0b000],
        'e' => [0b000, 0b111, 0b111, 0b100, 0b111],
        _ => [0; 5],
    }
}

/// A compact number for a colour-bar label.
pub fn label(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if (1e-2..1e4).contains(&v.abs()) {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.2e}")
    }
}

/// Width (px) of the colour-bar strip for a frame of height `h`.
pub fn bar_width(h: u32) -> u32 {
    (h / 8).clamp(40, 160)
}

/// Draws a vertical colour bar in the strip at x ≥ x0: the map from `vmin` (bottom) to `vmax`
/// (top), with both ends labelled.
pub fn colour_bar(c: &mut Canvas, x0: u32, map: ColourMap, vmin: f64, vmax: f64) {
    let h = c.height as i64;
    let strip = c.width - x0;
    let scale = (h / 200).clamp(1, 4);
    let margin = 8 * scale;
    let bw = (strip as i64 / 4).max(4);
    let (top, bottom) = (margin + 7 * scale, h - margin - 7 * scale);
    if bottom <= top {
        return;
    }
    let bx = x0 as i64 + (strip as i64 - bw) / 2;
    for y in top..bottom {
        let t = (bottom - 1 - y) as f64 / (bottom - 1 - top).max(1) as f64;
        let col = map.at(t);
        for x in bx..bx + bw {
            c.put(x, y, col);
        }
    }
    let white = [230, 230, 230];
    let lx = x0 as i64 + 2 * scale;
    c.text(&label(vmax), lx, top - 6 * scale, scale, white);
    c.text(&label(vmin), lx, bottom + scale, scale, white);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrow_marks_pixels_along_its_shaft() {
        let mut c = Canvas::new(40, 40, [0, 0, 0]);
        c.arrow(
            DVec2::new(5.0, 20.0),
            DVec2::new(35.0, 20.0),
            1.0,
            [255, 0, 0],
        );
        assert_eq!(c.get(20, 20), [255, 0, 0]);
        assert_eq!(c.get(20, 5), [0, 0, 0]);
    }

    #[test]
    fn labels_are_short() {
        assert_eq!(label(0.5), "0.5");
        assert_eq!(label(12.0), "12");
        assert_eq!(label(1.5e-5), "1.50e-5");
    }
}
