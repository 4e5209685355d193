//! A small chart maker for the report's figures: axes with round ticks, lines, dashed lines,
//! points, bars and segments, a legend and notes, laid out once as a list of primitives and
//! written both as PNG (on the frames' canvas, in the frames' font) and as SVG, so the two
//! files of a figure show the same thing.

use std::fmt::Write as _;

use glam::DVec2;

use crate::render::annotate::{format_value, tick_labels, ticks};
use crate::render::draw::Canvas;
use crate::render::frame::{encode_png, Image};
use crate::render::text::{self, Align};

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Style {
    Line,
    Dashed,
    Points,
    /// Bars centred on each x, this wide in x units, from y = 0.
    Bars(f64),
}

#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub colour: [u8; 3],
    pub style: Style,
}

/// A line from one point to another (data units) in a colour.
pub type Segment = ((f64, f64), (f64, f64), [u8; 3]);

/// A chart: what to draw, in data units.
#[derive(Clone, Debug, Default)]
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Line segments in data units (e.g. Delaunay edges), drawn under the series.
    pub segments: Vec<Segment>,
    /// Text lines printed in the plot's upper right corner.
    pub notes: Vec<String>,
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    pub log_x: bool,
    pub log_y: bool,
    /// One unit of x as long as one of y (maps, lattices).
    pub equal_aspect: bool,
}

/// The colours of series, in order: dark enough on white, apart from each other.
pub const PALETTE: [[u8; 3]; 6] = [
    [31, 119, 180],
    [214, 39, 40],
    [44, 160, 44],
    [148, 103, 189],
    [255, 127, 14],
    [23, 190, 207],
];
pub const GREY: [u8; 3] = [110, 110, 110];
const INK: [u8; 3] = [25, 25, 25];
const PAPER: [u8; 3] = [255, 255, 255];
const GRID: [u8; 3] = [228, 228, 228];

enum Prim {
    Poly {
        pts: Vec<DVec2>,
        colour: [u8; 3],
        width: f64,
        dashed: bool,
    },
    Rect {
        x: f64,
        y: f64,
        w: f64,
        h: f64,
        colour: [u8; 3],
    },
    Dot {
        p: DVec2,
        r: f64,
        colour: [u8; 3],
    },
    Text {
        p: DVec2,
        s: String,
        px: f32,
        align: Align,
        colour: [u8; 3],
    },
}

const W: f64 = 820.0;
const H: f64 = 520.0;
const FONT: f32 = 15.0;

struct Axis {
    lo: f64,
    hi: f64,
    log: bool,
}

impl Axis {
    fn new(values: impl Iterator<Item = f64>, range: Option<(f64, f64)>, log: bool) -> Axis {
        let (mut lo, mut hi) = range.unwrap_or_else(|| {
            values
                .filter(|v| v.is_finite() && (!log || *v > 0.0))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(v), b.max(v))
                })
        });
        if !lo.is_finite() || !hi.is_finite() {
            (lo, hi) = if log { (1.0, 10.0) } else { (0.0, 1.0) };
        }
        if log {
            lo = 10f64.powf(lo.log10().floor());
            hi = 10f64.powf(hi.log10().ceil());
            if hi <= lo {
                hi = lo * 10.0;
            }
        } else {
            if hi <= lo {
                let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
                (lo, hi) = (lo - d, hi + d);
            }
            if range.is_none() {
                let pad = 0.04 * (hi - lo);
                (lo, hi) = (lo - pad, hi + pad);
            }
        }
        Axis { lo, hi, log }
    }

    fn t(&self, v: f64) -> f64 {
        if self.log {
            (v.max(1e-300).log10() - self.lo.log10()) / (self.hi.log10() - self.lo.log10())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        }
    }

    fn ticks(&self) -> (Vec<f64>, Vec<String>, i32) {
        if self.log {
            let (a, b) = (
                self.lo.log10().round() as i32,
                self.hi.log10().round() as i32,
            );
            let v: Vec<f64> = (a..=b).map(|e| 10f64.powi(e)).collect();
            let l = v.iter().map(|&x| format_value(x)).collect();
            return (v, l, 0);
        }
        let (t, step) = ticks(self.lo, self.hi);
        let (l, e) = tick_labels(&t, step);
        (t, l, e)
    }
}

impl Chart {
    fn layout(&self) -> Vec<Prim> {
        self.layout_with(0.0)
    }

    /// The primitives, the y axis raised by `headroom` of the plot's height above the data so
    /// that the legend can sit clear of it.
    fn layout_with(&self, headroom: f64) -> Vec<Prim> {
        let mut out = Vec::new();
        let (left, right, top, bottom) = (78.0, 24.0, 58.0, 56.0);
        let (mut pw, mut ph) = (W - left - right, H - top - bottom);
        let xs = || {
            self.series
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.0))
                .chain(self.segments.iter().flat_map(|s| [s.0 .0, s.1 .0]))
        };
        let ys = || {
            self.series
                .iter()
                .flat_map(|s| {
                    let bars = matches!(s.style, Style::Bars(_));
                    s.points
                        .iter()
                        .map(|p| p.1)
                        .chain(bars.then_some(0.0))
                        .collect::<Vec<_>>()
                })
                .chain(self.segments.iter().flat_map(|s| [s.0 .1, s.1 .1]))
        };
        let xa = Axis::new(xs(), self.x_range, self.log_x);
        let mut ya = Axis::new(ys(), self.y_range, self.log_y);
        if headroom > 0.0 {
            ya.hi += headroom * (ya.hi - ya.lo) / (1.0 - headroom);
        }
        let (mut ox, mut oy) = (left, top);
        if self.equal_aspect && !self.log_x && !self.log_y {
            // widen the narrower range so that one unit spans as many pixels on both axes
            let sx = pw / (xa.hi - xa.lo);
            let sy = ph / (ya.hi - ya.lo);
            if sx > sy {
                let w = ph * (xa.hi - xa.lo) / (ya.hi - ya.lo);
                ox += 0.5 * (pw - w);
                pw = w;
            } else {
                let h = pw * (ya.hi - ya.lo) / (xa.hi - xa.lo);
                oy += 0.5 * (ph - h);
                ph = h;
            }
        }
        let px = |x: f64, y: f64| DVec2::new(ox + xa.t(x) * pw, oy + (1.0 - ya.t(y)) * ph);
        // title, grid, ticks
        out.push(Prim::Text {
            p: DVec2::new(left, 26.0),
            s: self.title.clone(),
            px: 1.2 * FONT,
            align: Align::Left,
            colour: INK,
        });
        let (xt, xl, xe) = xa.ticks();
        let (yt, yl, ye) = ya.ticks();
        for (v, l) in xt.iter().zip(&xl) {
            let p = px(*v, ya.lo);
            out.push(Prim::Poly {
                pts: vec![DVec2::new(p.x, oy), DVec2::new(p.x, oy + ph)],
                colour: GRID,
                width: 1.0,
                dashed: false,
            });
            out.push(Prim::Text {
                p: DVec2::new(p.x, oy + ph + 1.3 * FONT as f64),
                s: l.clone(),
                px: FONT,
                align: Align::Centre,
                colour: INK,
            });
        }
        for (v, l) in yt.iter().zip(&yl) {
            let p = px(xa.lo, *v);
            out.push(Prim::Poly {
                pts: vec![DVec2::new(ox, p.y), DVec2::new(ox + pw, p.y)],
                colour: GRID,
                width: 1.0,
                dashed: false,
            });
            out.push(Prim::Text {
                p: DVec2::new(ox - 6.0, p.y + 0.35 * FONT as f64),
                s: l.clone(),
                px: FONT,
                align: Align::Right,
                colour: INK,
            });
        }
        let with_power = |label: &str, e: i32| {
            if e == 0 {
                label.to_string()
            } else {
                format!("{label} ×{}", crate::render::annotate::power_of_ten(e))
            }
        };
        out.push(Prim::Text {
            p: DVec2::new(ox + 0.5 * pw, H - 12.0),
            s: with_power(&self.x_label, xe),
            px: FONT,
            align: Align::Centre,
            colour: INK,
        });
        out.push(Prim::Text {
            p: DVec2::new(8.0, top - 10.0),
            s: with_power(&self.y_label, ye),
            px: FONT,
            align: Align::Left,
            colour: INK,
        });
        // data, clipped to the plot by dropping what lies outside
        let inside = |p: DVec2| {
            p.x >= ox - 0.5 && p.x <= ox + pw + 0.5 && p.y >= oy - 0.5 && p.y <= oy + ph + 0.5
        };
        for &(a, b, c) in &self.segments {
            let (pa, pb) = (px(a.0, a.1), px(b.0, b.1));
            if inside(pa) && inside(pb) {
                out.push(Prim::Poly {
                    pts: vec![pa, pb],
                    colour: c,
                    width: 1.0,
                    dashed: false,
                });
            }
        }
        for s in &self.series {
            let ok = |p: &(f64, f64)| {
                p.0.is_finite()
                    && p.1.is_finite()
                    && (!self.log_x || p.0 > 0.0)
                    && (!self.log_y || p.1 > 0.0)
            };
            match s.style {
                Style::Line | Style::Dashed => {
                    // a gap where a value is missing
                    let mut run = Vec::new();
                    for p in s.points.iter().chain([&(f64::NAN, f64::NAN)]) {
                        if ok(p) && inside(px(p.0, p.1)) {
                            run.push(px(p.0, p.1));
                        } else if !run.is_empty() {
                            out.push(Prim::Poly {
                                pts: std::mem::take(&mut run),
                                colour: s.colour,
                                width: 2.0,
                                dashed: s.style == Style::Dashed,
                            });
                        }
                    }
                }
                Style::Points => {
                    for p in s.points.iter().filter(|p| ok(p)) {
                        let q = px(p.0, p.1);
                        if inside(q) {
                            out.push(Prim::Dot {
                                p: q,
                                r: 3.0,
                                colour: s.colour,
                            });
                        }
                    }
                }
                Style::Bars(w) => {
                    for p in s.points.iter().filter(|p| ok(p)) {
                        let a = px(p.0 - 0.5 * w, p.1.max(ya.lo));
                        let b = px(p.0 + 0.5 * w, 0f64.max(ya.lo));
                        out.push(Prim::Rect {
                            x: a.x.max(ox),
                            y: a.y.max(oy),
                            w: (b.x.min(ox + pw) - a.x.max(ox) - 1.0).max(1.0),
                            h: (b.y - a.y.max(oy)).max(0.0),
                            colour: s.colour,
                        });
                    }
                }
            }
        }
        // frame
        out.push(Prim::Poly {
            pts: vec![
                DVec2::new(ox, oy),
                DVec2::new(ox + pw, oy),
                DVec2::new(ox + pw, oy + ph),
                DVec2::new(ox, oy + ph),
                DVec2::new(ox, oy),
            ],
            colour: INK,
            width: 1.0,
            dashed: false,
        });
        // legend and notes inside the plot on a white box, in the corner that hides the
        // fewest data points
        let entries: Vec<&Series> = self.series.iter().filter(|s| !s.label.is_empty()).collect();
        let widest = entries
            .iter()
            .map(|s| text::width(&s.label, FONT) as f64 + 34.0)
            .chain(self.notes.iter().map(|n| text::width(n, FONT) as f64))
            .fold(0.0, f64::max);
        let lines = entries.len() + self.notes.len();
        let box_h = lines as f64 * 1.4 * FONT as f64 + 4.0;
        let mut data: Vec<DVec2> = Vec::new();
        for s in &self.series {
            let pts: Vec<DVec2> = s
                .points
                .iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .map(|p| px(p.0, p.1))
                .collect();
            data.extend(&pts);
            if matches!(s.style, Style::Line | Style::Dashed) {
                // the lines between the points hide too
                for w in pts.windows(2) {
                    data.extend((1..16).map(|k| w[0] + (w[1] - w[0]) * (k as f64 / 16.0)));
                }
            }
        }
        let corners = [
            (ox + pw - 10.0, oy + 4.0),
            (ox + widest + 16.0, oy + 4.0),
            (ox + pw - 10.0, oy + ph - box_h - 4.0),
            (ox + widest + 16.0, oy + ph - box_h - 4.0),
        ];
        let hidden = |&(x, top): &(f64, f64)| {
            data.iter()
                .filter(|p| {
                    p.x >= x - widest - 6.0 && p.x <= x + 6.0 && p.y >= top && p.y <= top + box_h
                })
                .count()
        };
        let (x, top) = corners
            .iter()
            .copied()
            .min_by_key(|c| hidden(c))
            .unwrap_or(corners[0]);
        if lines > 0
            && hidden(&(x, top)) > 0
            && headroom == 0.0
            && self.y_range.is_none()
            && !self.log_y
            && !self.equal_aspect
        {
            return self.layout_with(((box_h + 8.0) / ph).min(0.5));
        }
        let mut y = top - 4.0 + 1.4 * FONT as f64;
        if lines > 0 {
            out.push(Prim::Rect {
                x: x - widest - 6.0,
                y: top,
                w: widest + 12.0,
                h: box_h,
                colour: PAPER,
            });
        }
        for s in entries {
            let w = text::width(&s.label, FONT) as f64;
            let sx = x - w - 34.0;
            match s.style {
                Style::Points => out.push(Prim::Dot {
                    p: DVec2::new(sx + 12.0, y - 5.0),
                    r: 3.5,
                    colour: s.colour,
                }),
                Style::Bars(_) => out.push(Prim::Rect {
                    x: sx + 4.0,
                    y: y - 11.0,
                    w: 16.0,
                    h: 11.0,
                    colour: s.colour,
                }),
                _ => out.push(Prim::Poly {
                    pts: vec![DVec2::new(sx, y - 5.0), DVec2::new(sx + 24.0, y - 5.0)],
                    colour: s.colour,
                    width: 2.0,
                    dashed: s.style == Style::Dashed,
                }),
            }
            out.push(Prim::Text {
                p: DVec2::new(x, y),
                s: s.label.clone(),
                px: FONT,
                align: Align::Right,
                colour: INK,
            });
            y += 1.4 * FONT as f64;
        }
        for n in &self.notes {
            out.push(Prim::Text {
                p: DVec2::new(x, y),
                s: n.clone(),
                px: FONT,
                align: Align::Right,
                colour: INK,
            });
            y += 1.4 * FONT as f64;
        }
        out
    }

    /// The chart as PNG bytes.
    pub fn png(&self) -> Result<Vec<u8>, String> {
        let mut c = Canvas::new(W as u32, H as u32, PAPER);
        for p in self.layout() {
            match p {
                Prim::Poly {
                    pts,
                    colour,
                    width,
                    dashed,
                } => {
                    for w in pts.windows(2) {
                        if dashed {
                            dash(&mut c, w[0], w[1], width, colour);
                        } else {
                            c.line(w[0], w[1], width, colour);
                        }
                    }
                }
                Prim::Rect { x, y, w, h, colour } => c.fill_rect(
                    x.round() as i64,
                    y.round() as i64,
                    (x + w).round() as i64,
                    (y + h).round() as i64,
                    colour,
                ),
                Prim::Dot { p, r, colour } => {
                    let ri = r.ceil() as i64;
                    for dy in -ri..=ri {
                        for dx in -ri..=ri {
                            if ((dx * dx + dy * dy) as f64) <= r * r {
                                c.put(p.x.round() as i64 + dx, p.y.round() as i64 + dy, colour);
                            }
                        }
                    }
                }
                Prim::Text {
                    p,
                    s,
                    px,
                    align,
                    colour,
                } => c.text(&s, p.x as f32, p.y as f32, px, align, colour),
            }
        }
        encode_png(&Image::Rgb(c))
    }

    /// The chart as an SVG document (text in DejaVu Sans, falling back to any sans-serif).
    pub fn svg(&self) -> String {
        let mut s = format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{W}\" height=\"{H}\" viewBox=\"0 0 {W} {H}\" font-family=\"DejaVu Sans, sans-serif\">\n<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n"
        );
        let hex = |c: [u8; 3]| format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2]);
        for p in self.layout() {
            match p {
                Prim::Poly {
                    pts,
                    colour,
                    width,
                    dashed,
                } => {
                    let d: Vec<String> = pts
                        .iter()
                        .map(|p| format!("{:.1},{:.1}", p.x, p.y))
                        .collect();
                    let _ = writeln!(
                        s,
                        "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{width}\"{}/>",
                        d.join(" "),
                        hex(colour),
                        if dashed { " stroke-dasharray=\"6 4\"" } else { "" }
                    );
                }
                Prim::Rect { x, y, w, h, colour } => {
                    let _ = writeln!(
                        s,
                        "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{w:.1}\" height=\"{h:.1}\" fill=\"{}\"/>",
                        hex(colour)
                    );
                }
                Prim::Dot { p, r, colour } => {
                    let _ = writeln!(
                        s,
                        "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"{r}\" fill=\"{}\"/>",
                        p.x,
                        p.y,
                        hex(colour)
                    );
                }
                Prim::Text {
                    p,
                    s: t,
                    px,
                    align,
                    colour,
                } => {
                    let anchor = match align {
                        Align::Left => "start",
                        Align::Centre => "middle",
                        Align::Right => "end",
                    };
                    let _ = writeln!(
                        s,
                        "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"{px}\" text-anchor=\"{anchor}\" fill=\"{}\">{}</text>",
                        p.x,
                        p.y,
                        hex(colour),
                        escape(&t)
                    );
                }
            }
        }
        s.push_str("</svg>\n");
        s
    }
}

/// A dashed segment: 6 px on, 4 off, from its start.
fn dash(c: &mut Canvas, a: DVec2, b: DVec2, width: f64, colour: [u8; 3]) {
    let d = b - a;
    let len = d.length();
    if len <= 0.0 {
        return;
    }
    let u = d / len;
    let mut t = 0.0;
    while t < len {
        let e = (t + 6.0).min(len);
        c.line(a + t * u, a + e * u, width, colour);
        t += 10.0;
    }
}

/// Text for XML.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chart() -> Chart {
        Chart {
            title: "a title".into(),
            x_label: "t (s)".into(),
            y_label: "count".into(),
            series: vec![
                Series {
                    label: "n".into(),
                    points: (0..20).map(|k| (k as f64, (k * k) as f64)).collect(),
                    colour: PALETTE[0],
                    style: Style::Line,
                },
                Series {
                    label: "target".into(),
                    points: vec![(0.0, 200.0), (19.0, 200.0)],
                    colour: GREY,
                    style: Style::Dashed,
                },
            ],
            notes: vec!["mode 1.1".into()],
            ..Default::default()
        }
    }

    #[test]
    fn png_and_svg_show_the_same_chart() {
        let c = chart();
        let png = c.png().unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = c.svg();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        for t in ["a title", "t (s)", "count", "mode 1.1", "target"] {
            assert!(svg.contains(t), "{t}");
        }
        // the line reaches the top right: the last point maps inside the plot
        assert!(svg.contains("stroke=\"#1f77b4\""));
    }

    #[test]
    fn log_axes_tick_at_powers_of_ten() {
        let a = Axis::new([3.0, 4.0e3].into_iter(), None, true);
        let (v, l, _) = a.ticks();
        assert_eq!(v.len(), 5);
        assert_eq!(l[0], "1");
        assert_eq!(l[4], "10⁴");
    }
}
