//! `he4sph analyze RUN_DIR... [-o DIR]`: the figures a paper needs from a run's tables, as PNG
//! and SVG, and a self-contained `report.html` (figures and frames embedded, no network) with a
//! `report.md` beside it. Everything is computed and checked before the first file is written,
//! so bad input leaves nothing behind; a run still being written is reported as far as it goes,
//! and says so.

pub mod chart;
pub mod figures;
pub mod tables;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::output::write_atomic;
use figures::Figure;
use tables::Run;

const TEMPLATE: &str = include_str!("../../output_templates/report.html");

/// What `analyze` wrote.
pub struct Written {
    pub dir: PathBuf,
    pub files: Vec<PathBuf>,
}

/// The output directory: `-o`, or RUN_DIR/report for one run.
fn out_dir(dirs: &[PathBuf], out: Option<&Path>) -> Result<PathBuf> {
    match (out, dirs) {
        (Some(o), _) => Ok(o.to_path_buf()),
        (None, [one]) => Ok(one.join("report")),
        (None, _) => Err(Error::Refused(format!(
            "{} run directories: name where the report goes with -o DIR",
            dirs.len()
        ))),
    }
}

/// Base64 (standard alphabet, padded) for embedding.
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// The first and the last frame of the run's first drawn field (`species` where drawn).
fn frames(run: &Run) -> Vec<(String, PathBuf)> {
    let Ok(rd) = std::fs::read_dir(run.dir.join("frames")) else {
        return Vec::new();
    };
    let mut by_field: std::collections::BTreeMap<String, Vec<(u64, PathBuf)>> = Default::default();
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(stem) = name.strip_suffix(".png") else {
            continue;
        };
        if let Some((field, step)) = stem.rsplit_once('_') {
            if let Ok(s) = step.parse::<u64>() {
                by_field
                    .entry(field.to_string())
                    .or_default()
                    .push((s, e.path()));
            }
        }
    }
    let field = if by_field.contains_key("species") {
        "species".to_string()
    } else if let Some(k) = by_field.keys().next() {
        k.clone()
    } else {
        return Vec::new();
    };
    let mut v = by_field.remove(&field).unwrap_or_default();
    v.sort();
    let mut out = Vec::new();
    if let Some((s, p)) = v.first() {
        out.push((format!("{field}, step {s}"), p.clone()));
    }
    if v.len() > 1 {
        let (s, p) = v.last().expect("two or more");
        out.push((format!("{field}, step {s}"), p.clone()));
    }
    out
}

fn html_escape(s: &str) -> String {
    chart::escape(s)
}

/// Reads the runs, makes every figure and both reports, and writes them into the output
/// directory (created if needed). Refuses (exit 2) before writing anything when a directory is
/// not a run, has no rows, holds unreadable tables, or the runs are of different kinds.
pub fn analyze(dirs: &[PathBuf], out: Option<&Path>) -> Result<Written> {
    if dirs.is_empty() {
        return Err(Error::Refused("name at least one run directory".into()));
    }
    if let Some(d) = dirs.iter().find(|d| !d.is_dir()) {
        return Err(Error::Refused(format!(
            "{}: no such directory; name a run directory (one `he4sph run` or `he4sph sweep` wrote)",
            d.display()
        )));
    }
    let out = out_dir(dirs, out)?;
    if out.exists() && !out.is_dir() {
        return Err(Error::Refused(format!(
            "-o {}: exists and is not a directory",
            out.display()
        )));
    }
    crate::output::require_parent("-o", &out, "create it first")?;
    if let [one] = dirs {
        if one.join("sweep.csv").is_file() && !one.join("manifest.json").is_file() {
            return analyze_sweep(one, &out);
        }
    }
    let runs = dirs
        .iter()
        .map(|d| Run::load(d))
        .collect::<Result<Vec<_>>>()?;
    if let Some(r) = runs.iter().find(|r| r.kind() != runs[0].kind()) {
        return Err(Error::Refused(format!(
            "{} is a {} run and {} a {} run; a report compares runs of one kind",
            runs[0].dir.display(),
            runs[0].kind(),
            r.dir.display(),
            r.kind()
        )));
    }
    let labels = tables::differing_labels(&runs);
    let (figs, nums) = figures::make(&runs, &labels);
    // everything in memory first
    let mut files: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    let mut embedded = Vec::new();
    for f in &figs {
        let png = f.chart.png().map_err(Error::Other)?;
        embedded.push((f, base64(&png)));
        files.push((out.join(format!("{}.png", f.stem)), png));
        files.push((
            out.join(format!("{}.svg", f.stem)),
            f.chart.svg().into_bytes(),
        ));
    }
    let html = html_report(&runs, &labels, &embedded, &nums)?;
    let md = md_report(&runs, &labels, &figs, &nums);
    files.push((out.join("report.html"), html.into_bytes()));
    files.push((out.join("report.md"), md.into_bytes()));
    write_all(out, files)
}

/// Creates `out` and writes every file (each atomically).
fn write_all(out: PathBuf, files: Vec<(PathBuf, Vec<u8>)>) -> Result<Written> {
    std::fs::create_dir_all(&out).map_err(Error::io(&out))?;
    for (p, bytes) in &files {
        write_atomic(p, bytes)?;
    }
    Ok(Written {
        dir: out,
        files: files.into_iter().map(|(p, _)| p).collect(),
    })
}

/// A sweep directory (sweep.csv): the error-against-cost figures and the Pareto fronts.
fn analyze_sweep(dir: &Path, out: &Path) -> Result<Written> {
    let path = dir.join("sweep.csv");
    let t = tables::Table::read(&path)?.unwrap_or_default();
    if t.rows.is_empty() {
        return Err(Error::Refused(format!(
            "{}: no sweep points yet",
            path.display()
        )));
    }
    let grid: Vec<String> = t
        .columns
        .iter()
        .skip(1)
        .take_while(|c| *c != "status")
        .cloned()
        .collect();
    let (figs, nums) = figures::sweep(&t, &grid);
    let mut files: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    let mut fig_html = String::new();
    for f in &figs {
        let png = f.chart.png().map_err(Error::Other)?;
        figure_html(&mut fig_html, f, &base64(&png));
        files.push((out.join(format!("{}.png", f.stem)), png));
        files.push((
            out.join(format!("{}.svg", f.stem)),
            f.chart.svg().into_bytes(),
        ));
    }
    let title = format!("he4sph sweep report: {}", dir.display());
    let html = TEMPLATE
        .replace("{{title}}", &html_escape(&title))
        .replace(
            "{{runs}}",
            &html_escape(&format!("swept: {}", grid.join(", "))),
        )
        .replace("{{status}}", "")
        .replace("{{numbers}}", &numbers_html(&nums))
        .replace("{{figures}}", &fig_html)
        .replace(
            "{{frames}}",
            "<p>A sweep has no frames of its own; see each point's run directory.</p>",
        )
        .replace("{{movie}}", "")
        .replace(
            "{{scene}}",
            &html_escape(&std::fs::read_to_string(&path).unwrap_or_default()),
        )
        .replace("{{version}}", env!("CARGO_PKG_VERSION"));
    let mut md = format!("# {title}\n\n| quantity | value | from |\n|---|---|---|\n");
    for n in &nums {
        let _ = writeln!(md, "| {} | {} | {} |", n.what, n.value, n.source);
    }
    files.push((out.join("report.html"), html.into_bytes()));
    files.push((out.join("report.md"), md.into_bytes()));
    write_all(out.to_path_buf(), files)
}

fn numbers_html(nums: &[figures::Number]) -> String {
    let mut numbers = String::new();
    for n in nums {
        let _ = writeln!(
            numbers,
            "<tr><td>{}</td><td class=\"value\">{}</td><td class=\"source\">{}</td></tr>",
            html_escape(&n.what),
            html_escape(&n.value),
            html_escape(&n.source)
        );
    }
    numbers
}

fn figure_html(out: &mut String, f: &Figure, b64: &str) {
    let _ = writeln!(
        out,
        "<figure id=\"fig-{}\"><img alt=\"{}\" src=\"data:image/png;base64,{b64}\"><figcaption>{}</figcaption></figure>",
        f.stem,
        html_escape(&f.chart.title),
        html_escape(&f.caption)
    );
}

fn status_line(runs: &[Run]) -> Option<String> {
    let going: Vec<String> = runs
        .iter()
        .filter_map(|r| {
            let status = r.manifest["status"].as_str().unwrap_or("");
            match (&r.in_progress, status) {
                (Some(h), _) => Some(format!(
                    "{} is still being written ({h}): this report shows the rows written so far, up to t = {} s",
                    r.dir.display(),
                    figures::fmt(r.metrics().last("time").unwrap_or(f64::NAN))
                )),
                (None, "completed" | "steady") => None,
                (None, s) => Some(format!(
                    "{} ended with status `{s}`: this report shows the rows it wrote",
                    r.dir.display()
                )),
            }
        })
        .collect();
    (!going.is_empty()).then(|| going.join("; "))
}

fn html_report(
    runs: &[Run],
    labels: &[String],
    figs: &[(&Figure, String)],
    nums: &[figures::Number],
) -> Result<String> {
    let first = &runs[0];
    let numbers = numbers_html(nums);
    let mut fig_html = String::new();
    for (f, b64) in figs {
        figure_html(&mut fig_html, f, b64);
    }
    let mut frame_html = String::new();
    for (what, p) in frames(first) {
        let bytes = std::fs::read(&p).map_err(Error::io(&p))?;
        let _ = writeln!(
            frame_html,
            "<figure><img alt=\"{0}\" src=\"data:image/png;base64,{1}\"><figcaption>{0} ({2})</figcaption></figure>",
            html_escape(&what),
            base64(&bytes),
            html_escape(&p.file_name().unwrap_or_default().to_string_lossy())
        );
    }
    if frame_html.is_empty() {
        frame_html = "<p>No frames in this run (set <code>output.frame_every</code>).</p>".into();
    }
    let movie = std::fs::read_dir(&first.dir)
        .ok()
        .and_then(|rd| {
            rd.flatten()
                .map(|e| e.path())
                .find(|p| p.extension().is_some_and(|x| x == "mp4"))
        })
        .map(|p| {
            format!(
                "<p>Movie: <a href=\"{0}\">{0}</a> (linked, not embedded).</p>",
                html_escape(&p.display().to_string())
            )
        })
        .unwrap_or_default();
    let scene = std::fs::read_to_string(first.dir.join("scene.toml")).unwrap_or_else(|_| {
        serde_json::to_string_pretty(&first.manifest["scene"]).unwrap_or_default()
    });
    let runs_line = runs
        .iter()
        .zip(labels)
        .map(|(r, l)| {
            format!(
                "{} ({})",
                html_escape(&r.dir.display().to_string()),
                html_escape(l)
            )
        })
        .collect::<Vec<_>>()
        .join("; ");
    let status = status_line(runs)
        .map(|s| format!("<p class=\"status\" id=\"status\">{}</p>", html_escape(&s)))
        .unwrap_or_default();
    Ok(TEMPLATE
        .replace(
            "{{title}}",
            &html_escape(&format!("he4sph report: {}", first.name())),
        )
        .replace("{{runs}}", &runs_line)
        .replace("{{status}}", &status)
        .replace("{{numbers}}", &numbers)
        .replace("{{figures}}", &fig_html)
        .replace("{{frames}}", &frame_html)
        .replace("{{movie}}", &movie)
        .replace("{{scene}}", &html_escape(&scene))
        .replace("{{version}}", env!("CARGO_PKG_VERSION")))
}

fn md_report(runs: &[Run], labels: &[String], figs: &[Figure], nums: &[figures::Number]) -> String {
    let mut s = format!("# he4sph report: {}\n\n", runs[0].name());
    for (r, l) in runs.iter().zip(labels) {
        let _ = writeln!(s, "- run `{}` ({l})", r.dir.display());
    }
    if let Some(st) = status_line(runs) {
        let _ = writeln!(s, "\n**{st}**");
    }
    s.push_str("\n| quantity | value | from |\n|---|---|---|\n");
    for n in nums {
        let _ = writeln!(s, "| {} | {} | {} |", n.what, n.value, n.source);
    }
    s.push_str("\n## Figures\n\n");
    for f in figs {
        let _ = writeln!(s, "- `{0}.png`, `{0}.svg`: {1}", f.stem, f.caption);
    }
    s
}
