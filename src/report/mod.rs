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
use chart::escape as html_escape;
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
    let mut names = crate::config::Field::NAMES.to_vec();
    names.sort_unstable_by_key(|n| (*n != "species", *n));
    let Some((field, v)) = names.into_iter().find_map(|f| {
        crate::render::video::frames_of(&run.dir, f)
            .ok()
            .filter(|v| !v.is_empty())
            .map(|v| (f, v))
    }) else {
        return Vec::new();
    };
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
    // a report is written into a run (its own `report/` or elsewhere in it) under the run's lock
    let _lock =
        crate::output::lock::lock_outputs(&[("-o", &out.join("report.html"))], &["report"], None)?;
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
    let page = run_page(&runs, &labels)?;
    let files = report_files(&out, &page, &figs, &nums)?;
    write_all(out, files)
}

/// What a report page holds besides its figures and numbers: plain text (escaped where it is
/// put into HTML) but for the frames and movie, which are HTML already.
struct Page {
    title: String,
    /// The runs (or the sweep) the page is about, one line each.
    runs: Vec<String>,
    status: Option<String>,
    frames_html: String,
    movie_html: String,
    scene: String,
}

/// Every figure as PNG and SVG, and `report.html` (figures embedded) and `report.md`, in memory.
fn report_files(
    out: &Path,
    page: &Page,
    figs: &[Figure],
    nums: &[figures::Number],
) -> Result<Vec<(PathBuf, Vec<u8>)>> {
    let mut files: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    let mut fig_html = String::new();
    for f in figs {
        let png = f.chart.png().map_err(Error::Other)?;
        let _ = writeln!(
            fig_html,
            "<figure id=\"fig-{}\"><img alt=\"{}\" src=\"data:image/png;base64,{}\"><figcaption>{}</figcaption></figure>",
            f.stem,
            html_escape(&f.chart.title),
            base64(&png),
            html_escape(&f.caption)
        );
        files.push((out.join(format!("{}.png", f.stem)), png));
        files.push((
            out.join(format!("{}.svg", f.stem)),
            f.chart.svg().into_bytes(),
        ));
    }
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
    let status = page
        .status
        .as_ref()
        .map(|s| format!("<p class=\"status\" id=\"status\">{}</p>", html_escape(s)))
        .unwrap_or_default();
    let html = TEMPLATE
        .replace("{{title}}", &html_escape(&page.title))
        .replace("{{runs}}", &html_escape(&page.runs.join("; ")))
        .replace("{{status}}", &status)
        .replace("{{numbers}}", &numbers)
        .replace("{{figures}}", &fig_html)
        .replace("{{frames}}", &page.frames_html)
        .replace("{{movie}}", &page.movie_html)
        .replace("{{scene}}", &html_escape(&page.scene))
        .replace("{{version}}", env!("CARGO_PKG_VERSION"));
    let mut md = format!("# {}\n\n", page.title);
    for r in &page.runs {
        let _ = writeln!(md, "- {r}");
    }
    if let Some(st) = &page.status {
        let _ = writeln!(md, "\n**{st}**");
    }
    md.push_str("\n| quantity | value | from |\n|---|---|---|\n");
    for n in nums {
        let _ = writeln!(md, "| {} | {} | {} |", n.what, n.value, n.source);
    }
    md.push_str("\n## Figures\n\n");
    for f in figs {
        let _ = writeln!(md, "- `{0}.png`, `{0}.svg`: {1}", f.stem, f.caption);
    }
    files.push((out.join("report.html"), html.into_bytes()));
    files.push((out.join("report.md"), md.into_bytes()));
    Ok(files)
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
    let page = Page {
        title: format!("he4sph sweep report: {}", dir.display()),
        runs: vec![format!("swept: {}", grid.join(", "))],
        status: None,
        frames_html: "<p>A sweep has no frames of its own; see each point's run directory.</p>"
            .into(),
        movie_html: String::new(),
        scene: std::fs::read_to_string(&path).unwrap_or_default(),
    };
    let files = report_files(out, &page, &figs, &nums)?;
    write_all(out.to_path_buf(), files)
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

/// The page of a set of runs: the first run's frames, movie and scene as run.
fn run_page(runs: &[Run], labels: &[String]) -> Result<Page> {
    let first = &runs[0];
    let mut frames_html = String::new();
    for (what, p) in frames(first) {
        let bytes = std::fs::read(&p).map_err(Error::io(&p))?;
        let _ = writeln!(
            frames_html,
            "<figure><img alt=\"{0}\" src=\"data:image/png;base64,{1}\"><figcaption>{0} ({2})</figcaption></figure>",
            html_escape(&what),
            base64(&bytes),
            html_escape(&p.file_name().unwrap_or_default().to_string_lossy())
        );
    }
    if frames_html.is_empty() {
        frames_html = "<p>No frames in this run (set <code>output.frame_every</code>).</p>".into();
    }
    let movie_html = std::fs::read_dir(&first.dir)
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
    Ok(Page {
        title: format!("he4sph report: {}", first.name()),
        runs: runs
            .iter()
            .zip(labels)
            .map(|(r, l)| format!("run {} ({l})", r.dir.display()))
            .collect(),
        status: status_line(runs),
        frames_html,
        movie_html,
        scene,
    })
}
