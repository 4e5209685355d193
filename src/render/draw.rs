//! Host-side drawing on a read-back frame: lines, arrows and crosses (text is `text.rs`, the key
//! `annotate.rs`). Only a few hundred primitives per frame, so the CPU draws them.

use glam::DVec2;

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

    /// Copies `src` into this canvas with its top-left at (x0, y0); `src` must fit.
    pub fn blit(&mut self, src: &Canvas, x0: u32, y0: u32) {
        assert!(x0 + src.width <= self.width && y0 + src.height <= self.height);
        let (w, sw) = (self.width as usize * 3, src.width as usize * 3);
        for y in 0..src.height as usize {
            let at = (y0 as usize + y) * w + x0 as usize * 3;
            self.rgb[at..at + sw].copy_from_slice(&src.rgb[y * sw..(y + 1) * sw]);
        }
    }

    /// The rectangle of `w` × `h` pixels at (x0, y0), which must lie inside.
    pub fn crop(&self, x0: u32, y0: u32, w: u32, h: u32) -> Canvas {
        assert!(x0 + w <= self.width && y0 + h <= self.height);
        let mut rgb = Vec::with_capacity(w as usize * h as usize * 3);
        for y in y0..y0 + h {
            let at = (y as usize * self.width as usize + x0 as usize) * 3;
            rgb.extend_from_slice(&self.rgb[at..at + w as usize * 3]);
        }
        Canvas {
            width: w,
            height: h,
            rgb,
        }
    }

    /// Moves every pixel towards `towards` by `f` (0 = unchanged), to set arrows off: towards
    /// the background, so the particles fade into it on black and on white alike.
    pub fn fade(&mut self, towards: [u8; 3], f: f64) {
        for px in self.rgb.chunks_exact_mut(3) {
            let c = faded([px[0], px[1], px[2]], towards, f);
            px.copy_from_slice(&c);
        }
    }

    /// Fills the pixels [x0, x1) × [y0, y1) (clipped to the canvas).
    pub fn fill_rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: [u8; 3]) {
        for y in y0..y1 {
            for x in x0..x1 {
                self.put(x, y, c);
            }
        }
    }

    /// A plus sign centred on `p` with arms `arm` px long.
    pub fn cross(&mut self, p: DVec2, arm: f64, thick: f64, c: [u8; 3]) {
        self.line(p - DVec2::new(arm, 0.0), p + DVec2::new(arm, 0.0), thick, c);
        self.line(p - DVec2::new(0.0, arm), p + DVec2::new(0.0, arm), thick, c);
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
}

/// `c` moved towards `towards` by `f` (0 = unchanged, 1 = `towards`).
pub fn faded(c: [u8; 3], towards: [u8; 3], f: f64) -> [u8; 3] {
    [0, 1, 2].map(|i| (c[i] as f64 + (towards[i] as f64 - c[i] as f64) * f) as u8)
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
}
