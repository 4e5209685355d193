//! What a frame says about itself, drawn in margins outside the field of view so that the field's
//! pixels (and so `count`) are untouched: a title line above (field, time, step, scene) and a key
//! on the right (a colour bar with its quantity, unit and round ticks; swatches; legend arrows
//! with their value and unit; a scale bar). The sizes follow the frame's, so a 256-pixel test
//! frame and a 2048-pixel figure read alike.

use glam::DVec2;

use crate::colour::{Background, ColourMap};
use crate::output::frame_meta::Margins;

use super::draw::Canvas;
use super::text::{self, Align};

/// Font size (px) of the title of a field of view `w` × `h` px; the key's is 0.85 of it.
pub fn font_px(w: u32, h: u32) -> f32 {
    (w.min(h) as f32 / 44.0).clamp(11.0, 24.0)
}

/// The margins of an annotated frame: a title line above, the key on the right.
pub fn margins(w: u32, h: u32) -> Margins {
    let px = font_px(w, h);
    Margins {
        left: 0,
        top: (2.0 * px).ceil() as u32,
        right: (8.5 * px).ceil() as u32,
        bottom: 0,
    }
}

/// How a colour bar maps values to colours.
#[derive(Clone, Copy, Debug)]
pub enum Ramp {
    Map(ColourMap),
    /// Grey from black to white: the 16-bit frames, whose pixel is the value.
    Grey,
}

/// One entry of a frame's key, top to bottom in the right margin.
#[derive(Clone, Debug)]
pub enum Key {
    /// A colour bar over [lo, hi] with 3–6 round ticks; takes the height the others leave.
    Bar {
        quantity: String,
        unit: String,
        ramp: Ramp,
        lo: f64,
        hi: f64,
    },
    /// A filled square and what it is.
    Swatch { colour: [u8; 3], label: String },
    /// An arrow as long (px) as the field draws the value `value` (with its unit), under a caption.
    Arrow {
        caption: String,
        colour: [u8; 3],
        thick: f64,
        len: f64,
        value: String,
    },
    /// A cross as the vortex field marks a centre, and what it marks.
    Cross {
        colour: [u8; 3],
        thick: f64,
        label: String,
    },
    /// A line of text (wrapped to the margin).
    Note(String),
}

/// Everything drawn around one frame.
pub struct Annotation {
    pub title: String,
    pub keys: Vec<Key>,
    /// Draw a length bar of the frame's scale (cm per pixel).
    pub scale_bar: Option<f64>,
}

/// The title of a frame: field, time, step, scene.
pub fn title(field: &str, time: f64, step: u64, scene: &str) -> String {
    format!(
        "{field}  ·  t = {} s  ·  step {step}  ·  {scene}",
        format_time(time)
    )
}

/// Simulated time to four significant digits (0.1623, 6.000, 12.50).
pub fn format_time(t: f64) -> String {
    if t == 0.0 {
        return "0".into();
    }
    if !(1e-3..1e5).contains(&t.abs()) {
        return format_value(t);
    }
    let decimals = (3 - t.abs().log10().floor() as i32).max(0) as usize;
    format!("{t:.decimals$}")
}

/// The largest of 1, 2, 2.5, 5 × 10ᵏ not above `v` (> 0): the value of a legend arrow.
pub fn nice_below(v: f64) -> f64 {
    if !(v > 0.0 && v.is_finite()) {
        return 0.0;
    }
    let mag = 10f64.powf(v.log10().floor());
    let m = v / mag;
    let f = [5.0, 2.5, 2.0, 1.0]
        .into_iter()
        .find(|&f| f <= m * (1.0 + 1e-12))
        .unwrap_or(1.0);
    f * mag
}

/// The value of 1, 2, 2.5, 5 × 10ᵏ nearest to `v` (> 0) in ratio, not above `top`.
pub fn nice_near(v: f64, top: f64) -> f64 {
    if !(v > 0.0 && v.is_finite()) {
        return 0.0;
    }
    let e = v.log10().floor();
    let mut best = nice_below(top.min(v));
    for k in [e - 1.0, e, e + 1.0] {
        for f in [1.0, 2.0, 2.5, 5.0] {
            let c = f * 10f64.powf(k);
            if c <= top * (1.0 + 1e-12) && (c / v).ln().abs() < (best / v).ln().abs() {
                best = c;
            }
        }
    }
    best
}

/// Round ticks in [lo, hi]: multiples of 1, 2, 2.5 or 5 × 10ᵏ, 3 to 6 of them (two, the ends, for
/// a range too narrow to hold three round values). Returns the ticks and their step.
pub fn ticks(lo: f64, hi: f64) -> (Vec<f64>, f64) {
    if hi <= lo || !lo.is_finite() || !hi.is_finite() {
        return (vec![lo], 0.0);
    }
    let span = hi - lo;
    let mut best: Option<(Vec<f64>, f64)> = None;
    let base = 10f64.powf((span / 5.0).log10().floor() - 1.0);
    for e in 0..4 {
        for f in [1.0, 2.0, 2.5, 5.0] {
            let step = f * base * 10f64.powi(e);
            let k0 = (lo / step - 1e-9).ceil() as i64;
            let k1 = (hi / step + 1e-9).floor() as i64;
            let n = k1 - k0 + 1;
            if (3..=6).contains(&n) {
                let t: Vec<f64> = (k0..=k1)
                    .map(|k| {
                        let v = k as f64 * step;
                        if v.abs() < 1e-12 * step {
                            0.0
                        } else {
                            v
                        }
                    })
                    .collect();
                // the count nearest five; of two as near, the finer step (met first)
                let better = match &best {
                    None => true,
                    Some((b, _)) => (n - 5).abs() < (b.len() as i64 - 5).abs(),
                };
                if better {
                    best = Some((t, step));
                }
            }
        }
    }
    best.unwrap_or((vec![lo, hi], span))
}

const SUPERSCRIPT: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];

/// 10 to the power `e` in superscript digits: "10⁻³".
pub fn power_of_ten(e: i32) -> String {
    let mut s = String::from("10");
    if e < 0 {
        s.push('⁻');
    }
    for d in e.unsigned_abs().to_string().bytes() {
        s.push(SUPERSCRIPT[(d - b'0') as usize]);
    }
    s
}

/// A number as a figure prints it: plain when 0.01 ≤ |v| < 10⁴ (trailing zeros cut), else
/// "2.5×10⁻³"; a true minus sign.
pub fn format_value(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return if v == 0.0 { "0".into() } else { format!("{v}") };
    }
    let s = if (1e-2..1e4).contains(&v.abs()) {
        let s = format!("{:.4}", v);
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        let e = v.abs().log10().floor() as i32;
        let m = v / 10f64.powi(e);
        let m = format!("{m:.2}");
        let m = m.trim_end_matches('0').trim_end_matches('.');
        if m == "1" || m == "-1" {
            format!("{}{}", if v < 0.0 { "-" } else { "" }, power_of_ten(e))
        } else {
            format!("{m}×{}", power_of_ten(e))
        }
    };
    s.replace('-', "−")
}

/// Labels for `ticks` spaced `step`, with a common power of ten taken out when the values are
/// very large or small: the labels and that power (the unit then reads "×10ᵉ unit").
pub fn tick_labels(ticks: &[f64], step: f64) -> (Vec<String>, i32) {
    let top = ticks.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let e = if top > 0.0 {
        top.log10().floor() as i32
    } else {
        0
    };
    let e = if (-2..4).contains(&e) { 0 } else { e };
    let scale = 10f64.powi(-e);
    let s = step * scale;
    let decimals = if s > 0.0 {
        let d = (-(s.log10().floor()) as i32).max(0);
        // 2.5 × 10ᵏ needs one digit more than its power
        let mant = s / 10f64.powf(s.log10().floor());
        (d + i32::from((mant - 2.5).abs() < 1e-6 && s < 9.99)) as usize
    } else {
        2
    };
    let labels = ticks
        .iter()
        .map(|&v| format!("{:.decimals$}", v * scale).replace('-', "−"))
        .map(|s| if s == "−0" { "0".to_string() } else { s })
        .collect();
    (labels, e)
}

/// Splits `s` into lines no wider than `max` px at size `px` (words longer than a line are cut).
pub fn wrap(s: &str, px: f32, max: f32) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in s.split_whitespace() {
        let candidate = if line.is_empty() {
            word.to_string()
        } else {
            format!("{line} {word}")
        };
        if text::width(&candidate, px) <= max || line.is_empty() {
            line = candidate;
        } else {
            lines.push(std::mem::take(&mut line));
            line = word.to_string();
        }
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines.into_iter().map(|l| text::fit(&l, px, max)).collect()
}

/// A scale bar's length: the roundest length (1, 2, 5 × 10ᵏ cm) at most `max_px` long, and
/// its label in µm below 1 mm, else in mm.
pub fn scale_length(cm_per_px: f64, max_px: f64) -> (f64, String) {
    let max_cm = max_px * cm_per_px;
    let mag = 10f64.powf(max_cm.log10().floor());
    let f = [5.0, 2.0, 1.0]
        .into_iter()
        .find(|&f| f * mag <= max_cm * (1.0 + 1e-12))
        .unwrap_or(1.0);
    let cm = f * mag;
    let label = if cm < 0.1 {
        format!("{} µm", format_value(cm * 1e4))
    } else {
        format!("{} mm", format_value(cm * 10.0))
    };
    (cm, label)
}

/// Draws `a` in the margins `m` of canvas `c`, whose field of view is `view_w` × `view_h` px.
pub fn draw(c: &mut Canvas, m: &Margins, view_w: u32, view_h: u32, bg: Background, a: &Annotation) {
    let px = font_px(view_w, view_h);
    let kp = (0.85 * px).max(10.0);
    let ink = bg.ink();
    let (asc, _) = text::line_metrics(px);
    // title, centred on the top margin's height, left of the key's column
    let tx = m.left as f32 + 0.4 * px;
    let title = text::fit(&a.title, px, c.width as f32 - tx - 0.4 * px);
    let baseline = (m.top as f32 + asc * 0.72) / 2.0 + 0.5 * asc * 0.72;
    c.text(
        &title,
        tx,
        baseline.min(m.top as f32 - 0.2 * px),
        px,
        Align::Left,
        ink,
    );
    if m.right == 0 {
        return;
    }
    let x0 = (m.left + view_w) as f32;
    let pad = 0.5 * kp;
    let inner = m.right as f32 - 2.0 * pad;
    let (kasc, kdesc) = text::line_metrics(kp);
    let line = 1.25 * kp;
    let mut y = m.top as f32 + 0.4 * kp;
    let bottom_all = (m.top + view_h) as f32 - 0.4 * kp;
    let scale_room = if a.scale_bar.is_some() { 2.6 * kp } else { 0.0 };
    let bottom = bottom_all - scale_room;
    for key in &a.keys {
        match key {
            Key::Note(s) => {
                for l in wrap(s, kp, inner) {
                    y += line;
                    c.text(&l, x0 + pad, y - kdesc, kp, Align::Left, ink);
                }
                y += 0.3 * kp;
            }
            Key::Swatch { colour, label } => {
                y += line;
                let side = (0.8 * kp).round() as i64;
                let sx = (x0 + pad).round() as i64;
                let sy = (y - kdesc - kasc * 0.8).round() as i64;
                c.fill_rect(sx, sy, sx + side, sy + side, *colour);
                let l = text::fit(label, kp, inner - 1.3 * kp);
                c.text(&l, x0 + pad + 1.3 * kp, y - kdesc, kp, Align::Left, ink);
            }
            Key::Cross {
                colour,
                thick,
                label,
            } => {
                y += line;
                let arm = 0.45 * kp as f64;
                let p = DVec2::new((x0 + pad) as f64 + arm, (y - kdesc - 0.35 * kasc) as f64);
                c.cross(p, arm, *thick, *colour);
                let l = text::fit(label, kp, inner - 1.3 * kp);
                c.text(&l, x0 + pad + 1.3 * kp, y - kdesc, kp, Align::Left, ink);
            }
            Key::Arrow {
                caption,
                colour,
                thick,
                len,
                value,
            } => {
                for l in wrap(caption, kp, inner) {
                    y += line;
                    c.text(&l, x0 + pad, y - kdesc, kp, Align::Left, ink);
                }
                y += 0.5 * kp + *thick as f32;
                let tail = DVec2::new((x0 + pad) as f64, y as f64);
                let len = len.min(inner as f64).max(1.0);
                c.arrow(tail, tail + DVec2::new(len, 0.0), *thick, *colour);
                y += 0.2 * kp + *thick as f32;
                y += line;
                c.text(value, x0 + pad, y - kdesc, kp, Align::Left, ink);
                y += 0.4 * kp;
            }
            Key::Bar {
                quantity,
                unit,
                ramp,
                lo,
                hi,
            } => {
                for l in wrap(quantity, kp, inner) {
                    y += line;
                    c.text(&l, x0 + pad, y - kdesc, kp, Align::Left, ink);
                }
                let (tk, step) = ticks(*lo, *hi);
                let (labels, e) = tick_labels(&tk, step);
                let unit = match (e, unit.is_empty()) {
                    (0, true) => String::new(),
                    (0, false) => format!("({unit})"),
                    (e, true) => format!("(×{})", power_of_ten(e)),
                    (e, false) => format!("(×{} {unit})", power_of_ten(e)),
                };
                if !unit.is_empty() {
                    y += line;
                    let u = text::fit(&unit, kp, inner);
                    c.text(&u, x0 + pad, y - kdesc, kp, Align::Left, ink);
                }
                let top = y + 0.9 * kp;
                let bot = bottom - 0.6 * kp;
                if bot - top < 2.0 * kp {
                    continue;
                }
                let bw = kp.round().max(4.0) as i64;
                let bx = (x0 + pad).round() as i64;
                let (t0, t1) = (top.round() as i64, bot.round() as i64);
                for yy in t0..=t1 {
                    let t = (t1 - yy) as f64 / (t1 - t0).max(1) as f64;
                    let col = match ramp {
                        Ramp::Map(map) => map.at(t),
                        Ramp::Grey => {
                            let g = (t * 255.0).round() as u8;
                            [g, g, g]
                        }
                    };
                    c.fill_rect(bx, yy, bx + bw, yy + 1, col);
                }
                // a thin frame round the bar so its ends show on either background
                let faint = bg.faint();
                for yy in t0 - 1..=t1 + 1 {
                    c.put(bx - 1, yy, faint);
                    c.put(bx + bw, yy, faint);
                }
                for xx in bx - 1..=bx + bw {
                    c.put(xx, t0 - 1, faint);
                    c.put(xx, t1 + 1, faint);
                }
                let tick_len = (0.35 * kp).round() as i64;
                for (v, l) in tk.iter().zip(&labels) {
                    let f = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
                    let ty = t1 as f64 - f * (t1 - t0) as f64;
                    let tyi = ty.round() as i64;
                    for xx in bx + bw..bx + bw + tick_len {
                        c.put(xx, tyi, ink);
                    }
                    let lx = (bx + bw + tick_len) as f32 + 0.25 * kp;
                    c.text(l, lx, ty as f32 + 0.36 * kasc, kp, Align::Left, ink);
                }
                y = bot;
            }
        }
    }
    if let Some(cmpp) = a.scale_bar {
        let (cm, label) = scale_length(cmpp, inner as f64);
        let len = cm / cmpp;
        let yb = bottom_all - 0.3 * kp;
        let thick = (0.25 * kp).round().max(2.0) as f64;
        let x = (x0 + pad) as f64;
        c.line(
            DVec2::new(x, yb as f64),
            DVec2::new(x + len, yb as f64),
            thick,
            ink,
        );
        c.text(
            &label,
            (x + 0.5 * len) as f32,
            yb - thick as f32 - 0.4 * kp,
            kp,
            Align::Centre,
            ink,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_three_to_six() {
        for (lo, hi) in [
            (0.0, 0.6),
            (0.0, 1.2),
            (0.0, 7.3),
            (-13.7, 241.0),
            (0.0, 3.1e-5),
            (99.5, 100.5),
            (0.0, 5.0),
            (1e5, 3e5),
        ] {
            let (t, step) = ticks(lo, hi);
            assert!((3..=6).contains(&t.len()), "{lo}..{hi}: {t:?}");
            assert!(t
                .iter()
                .all(|&v| v >= lo - 1e-9 * step && v <= hi + 1e-9 * step));
            let mant = step / 10f64.powf(step.log10().floor());
            assert!(
                [1.0, 2.0, 2.5, 5.0].iter().any(|m| (m - mant).abs() < 1e-9),
                "{lo}..{hi}: step {step}"
            );
        }
        let (t, _) = ticks(0.0, 0.6);
        assert_eq!(t.len(), 4);
        assert!(
            (t[1] - 0.2).abs() < 1e-12 && (t[3] - 0.6).abs() < 1e-12,
            "{t:?}"
        );
    }

    #[test]
    fn tick_labels_take_out_a_power_of_ten() {
        let (t, s) = ticks(0.0, 3.1e-5);
        let (l, e) = tick_labels(&t, s);
        assert_eq!(e, -5);
        assert_eq!(l.first().map(String::as_str), Some("0.0"));
        let (l, e) = tick_labels(&[0.0, 0.25, 0.5], 0.25);
        assert_eq!(
            (l, e),
            (vec!["0.00".into(), "0.25".into(), "0.50".into()], 0)
        );
        let (l, _) = tick_labels(&[-10.0, 0.0, 10.0], 10.0);
        assert_eq!(l, vec!["−10", "0", "10"]);
        let (l, _) = tick_labels(&[0.0, 25.0, 50.0], 25.0);
        assert_eq!(l, vec!["0", "25", "50"]);
        let (l, _) = tick_labels(&[0.0, 2.5, 5.0], 2.5);
        assert_eq!(l, vec!["0.0", "2.5", "5.0"]);
    }

    #[test]
    fn values_read_as_a_figure_prints_them() {
        assert_eq!(format_value(0.5), "0.5");
        assert_eq!(format_value(12.0), "12");
        assert_eq!(format_value(2.5e-3), "2.5×10⁻³");
        assert_eq!(format_value(1e-6), "10⁻⁶");
        assert_eq!(format_value(-0.25), "−0.25");
        assert_eq!(nice_below(0.72), 0.5);
        assert_eq!(nice_below(3.0e-4), 2.5e-4);
        assert_eq!(nice_below(1.0), 1.0);
        assert_eq!(nice_near(2.3, 10.0), 2.5);
        assert_eq!(nice_near(2.3, 2.2), 2.0);
        assert_eq!(nice_near(0.72, 1.0), 1.0);
        assert_eq!(nice_near(0.72, 0.9), 0.5);
        assert_eq!(format_time(0.16234), "0.1623");
        assert_eq!(format_time(6.0), "6.000");
        assert_eq!(format_time(12.5), "12.50");
    }

    #[test]
    fn scale_bars_are_round_lengths_in_sensible_units() {
        // 1 µm per pixel, 100 px of room: 100 µm
        let (cm, l) = scale_length(1e-4, 100.0);
        assert!((cm - 1e-2).abs() < 1e-12 && l == "100 µm", "{cm} {l}");
        // 20 µm per pixel, 90 px of room: 1.8 mm → 1 mm
        let (cm, l) = scale_length(2e-3, 90.0);
        assert!((cm - 0.1).abs() < 1e-12 && l == "1 mm", "{cm} {l}");
    }

    #[test]
    fn the_key_stays_in_the_margins() {
        let (vw, vh) = (256u32, 256u32);
        let m = margins(vw, vh);
        let fill = [0, 0, 0];
        let mut c = Canvas::new(vw + m.right, vh + m.top, fill);
        let a = Annotation {
            title: title("speed", 0.1623, 1200, "a scene with a long name"),
            keys: vec![
                Key::Bar {
                    quantity: "speed |v|".into(),
                    unit: "cm/s".into(),
                    ramp: Ramp::Map(ColourMap::Viridis),
                    lo: 0.0,
                    hi: 0.72,
                },
                Key::Note("a note".into()),
            ],
            scale_bar: Some(1e-3),
        };
        draw(&mut c, &m, vw, vh, Background::Black, &a);
        let field_lit = (m.top..m.top + vh)
            .flat_map(|y| (0..vw).map(move |x| (x, y)))
            .filter(|&(x, y)| c.get(x, y) != fill)
            .count();
        assert_eq!(field_lit, 0, "annotations drew on the field of view");
        let title_lit = (0..m.top)
            .flat_map(|y| (0..vw).map(move |x| (x, y)))
            .filter(|&(x, y)| c.get(x, y) != fill)
            .count();
        let key_lit = (m.top..m.top + vh)
            .flat_map(|y| (vw..vw + m.right).map(move |x| (x, y)))
            .filter(|&(x, y)| c.get(x, y) != fill)
            .count();
        assert!(title_lit > 100 && key_lit > 1000, "{title_lit} {key_lit}");
    }
}
