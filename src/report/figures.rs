//! The figures a run's tables make (issue 12), each as a [`Chart`], and the key numbers beside
//! them, every one read from the run's tables (metrics.csv, vortices.csv, profile.csv,
//! centrelines.csv, validation.json, manifest.json).

use super::chart::{Chart, Series, Style, GREY, PALETTE};
use super::tables::{Run, Table};
use crate::vortex::lattice;
use crate::vortex::report as plateau;

/// A figure: its file stem, what it shows, and the chart.
pub struct Figure {
    pub stem: String,
    pub caption: String,
    pub chart: Chart,
}

/// A key number of the report, with where it comes from.
#[derive(Clone, Debug)]
pub struct Number {
    pub what: String,
    pub value: String,
    pub source: String,
}

fn num(what: &str, value: String, source: &str) -> Number {
    Number {
        what: what.into(),
        value,
        source: source.into(),
    }
}

/// Six significant digits: the report's numbers match the tables to their printed precision.
pub fn fmt(v: f64) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e6) {
        format!("{v:.5e}")
    } else {
        let s = format!("{v:.6}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    }
}

fn line(label: &str, points: Vec<(f64, f64)>, k: usize, style: Style) -> Series {
    Series {
        label: label.into(),
        points,
        colour: PALETTE[k % PALETTE.len()],
        style,
    }
}

/// The rows of the plateau: the last quarter of the run's time, as `calibrate` takes it.
pub fn plateau_start(m: &Table) -> f64 {
    plateau::PLATEAU_FROM * m.last("time").unwrap_or(0.0)
}

/// The mean of `col` over the plateau rows (`calibrate`'s definition).
pub fn plateau_mean(m: &Table, col: &str) -> Option<f64> {
    plateau::plateau_mean(m.xy("time", col).into_iter(), m.last("time").unwrap_or(0.0))
}

/// Γ/κ and areas (µm²) of the vortices (Γ ≥ qκ) in the plateau rows of vortices.csv.
fn plateau_vortices(m: &Table, v: &Table) -> (Vec<f64>, Vec<f64>) {
    let t0 = plateau_start(m);
    let (t, g, a, is) = (
        v.col("time"),
        v.col("gamma_over_kappa"),
        v.col("area"),
        v.col("vortex"),
    );
    let mut gammas = Vec::new();
    let mut areas = Vec::new();
    for k in 0..t.len() {
        if t[k] >= t0 && is[k] == 1.0 {
            gammas.push(g[k]);
            areas.push(a[k] * 1e8);
        }
    }
    (gammas, areas)
}

/// A histogram of `values` in bins of `width` from 0: (bin centre, count).
fn histogram(values: &[f64], width: f64) -> Vec<(f64, f64)> {
    let Some(max) = values
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .reduce(f64::max)
    else {
        return Vec::new();
    };
    let n = ((max / width).floor() as usize + 1).min(10_000);
    let mut c = vec![0.0; n];
    for &v in values.iter().filter(|v| v.is_finite() && **v >= 0.0) {
        c[((v / width) as usize).min(n - 1)] += 1.0;
    }
    c.iter()
        .enumerate()
        .map(|(k, &n)| ((k as f64 + 0.5) * width, n))
        .collect()
}

/// The mode bin [lo, hi) of Γ/κ in bins of 0.1 and the fraction at Γ/κ ≥ 2.
pub fn gamma_mode(gammas: &[f64]) -> Option<((f64, f64), f64)> {
    let h = histogram(gammas, 0.1);
    let best = h
        .iter()
        .enumerate()
        .max_by(|a, b| a.1 .1.total_cmp(&b.1 .1).then(b.0.cmp(&a.0)))?;
    let lo = best.0 as f64 * 0.1;
    let tail = gammas.iter().filter(|&&g| g >= 2.0).count() as f64 / gammas.len() as f64;
    Some(((lo, lo + 0.1), tail))
}

/// The figures and numbers of a set of runs (the first one's kind decides; runs of other kinds
/// are refused by the caller).
pub fn make(runs: &[Run], labels: &[String]) -> (Vec<Figure>, Vec<Number>) {
    let mut figs = Vec::new();
    let mut nums = Vec::new();
    let first = &runs[0];
    let m = first.metrics();
    let steps = first.manifest["steps"].as_f64().unwrap_or(0.0);
    let stage: f64 = first.manifest["stage_seconds"]
        .as_object()
        .map(|o| o.values().filter_map(|v| v.as_f64()).sum())
        .unwrap_or(f64::NAN);
    match first.kind() {
        "rotating_cylinder" => rotating(runs, labels, &mut figs, &mut nums),
        "cavity" => cavity(first, &mut figs, &mut nums),
        "taylor_green" => taylor_green(first, &mut figs, &mut nums),
        _ => {}
    }
    // kinetic energy against time, every kind
    if first.kind() != "rotating_cylinder" {
        let mut c = Chart {
            title: "Kinetic energy".into(),
            x_label: "t (s)".into(),
            y_label: "E (erg/cm)".into(),
            ..Default::default()
        };
        for (k, (r, l)) in runs.iter().zip(labels).enumerate() {
            c.series.push(line(
                l,
                r.metrics().xy("time", "kinetic_energy"),
                k,
                Style::Line,
            ));
        }
        figs.push(Figure {
            stem: "kinetic_energy".into(),
            caption: "Kinetic energy against time (metrics.csv `kinetic_energy`).".into(),
            chart: c,
        });
    }
    nums.push(num(
        "particles",
        fmt(first.manifest["particles"].as_f64().unwrap_or(f64::NAN)),
        "manifest.json `particles`",
    ));
    nums.push(num("steps", fmt(steps), "manifest.json `steps`"));
    nums.push(num(
        "simulated time (s)",
        fmt(m.last("time").unwrap_or(f64::NAN)),
        "metrics.csv `time`, last row",
    ));
    nums.push(num(
        "cost per step (ms)",
        fmt(1e3 * stage / steps),
        "manifest.json Σ `stage_seconds` / `steps`",
    ));
    nums.push(num(
        "wall time (s)",
        fmt(first.manifest["wall_seconds"].as_f64().unwrap_or(f64::NAN)),
        "manifest.json `wall_seconds`",
    ));
    nums.push(num(
        "particle-steps per second",
        fmt(first.manifest["particle_steps_per_second"]
            .as_f64()
            .unwrap_or(f64::NAN)),
        "manifest.json `particle_steps_per_second`",
    ));
    (figs, nums)
}

fn rotating(runs: &[Run], labels: &[String], figs: &mut Vec<Figure>, nums: &mut Vec<Number>) {
    let first = &runs[0];
    let m = first.metrics();
    let omega = first.scene_f64("cylinder.omega").unwrap_or(f64::NAN);
    let kappa = first.scene_f64("cylinder.kappa").unwrap_or(f64::NAN);
    let vortex = m.has("n_vortices");
    if vortex {
        let mut c = Chart {
            title: "Vortex count (the paper's Fig. 6a)".into(),
            x_label: "t (s)".into(),
            y_label: "vortices".into(),
            ..Default::default()
        };
        for (k, (r, l)) in runs.iter().zip(labels).enumerate() {
            c.series.push(line(
                l,
                r.metrics().xy("time", "n_vortices"),
                k,
                Style::Line,
            ));
        }
        let t_end = runs
            .iter()
            .filter_map(|r| r.metrics().last("time"))
            .fold(0.0, f64::max);
        // a reference count as a dashed line over the whole run
        let mut reference = |column: &str, name: &str, colour: [u8; 3]| {
            if let Some(f) = m.last(column) {
                c.series.push(Series {
                    label: format!(
                        "{name} {}",
                        crate::render::annotate::format_value((f * 10.0).round() / 10.0)
                    ),
                    points: vec![(0.0, f), (t_end, f)],
                    colour,
                    style: Style::Dashed,
                });
            }
        };
        reference("feynman_target", "Feynman", GREY);
        reference("feynman_finite", "finite container", [175, 175, 175]);
        figs.push(Figure {
            stem: "vortex_count".into(),
            caption: "Vortices (clusters with Γ ≥ qκ) against time, with Feynman's count 2Ω/κ × the fluid area, and that count less a vortex-free annulus one Wigner–Seitz radius wide along the wall, N_F (1 − 2 r_v/R) (metrics.csv `n_vortices`, `feynman_target`, `feynman_finite`).".into(),
            chart: c,
        });
        if runs.len() > 1 {
            for (r, l) in runs.iter().zip(labels) {
                nums.push(num(
                    &format!("plateau vortex count, {l}"),
                    fmt(plateau_mean(r.metrics(), "n_vortices").unwrap_or(f64::NAN)),
                    "metrics.csv `n_vortices` of that run, rows with t ≥ 0.75 t_end",
                ));
            }
        }
        let plateau = plateau_mean(m, "n_vortices");
        let feynman = m.last("feynman_target");
        nums.push(num(
            "plateau vortex count (mean over the last quarter)",
            fmt(plateau.unwrap_or(f64::NAN)),
            "metrics.csv `n_vortices`, rows with t ≥ 0.75 t_end",
        ));
        nums.push(num(
            "Feynman's count",
            fmt(feynman.unwrap_or(f64::NAN)),
            "metrics.csv `feynman_target`, last row",
        ));
        if let (Some(p), Some(f)) = (plateau, feynman) {
            nums.push(num(
                "plateau / Feynman",
                fmt(p / f),
                "the two numbers above",
            ));
        }
        if let (Some(p), Some(f)) = (plateau, m.last("feynman_finite")) {
            nums.push(num(
                "Feynman's count in a finite container, N_F (1 − 2 r_v/R)",
                fmt(f),
                "metrics.csv `feynman_finite`, last row",
            ));
            nums.push(num(
                "plateau / finite-container count",
                fmt(p / f),
                "the plateau and the number above",
            ));
        }
        nums.push(num(
            "circulation budget ΣΓ/κ",
            fmt(m.last("circulation_budget").unwrap_or(f64::NAN)),
            "metrics.csv `circulation_budget`, last row",
        ));
        // lattice order against time
        let mut p6 = Chart {
            title: "Lattice order ψ6".into(),
            x_label: "t (s)".into(),
            y_label: "ψ6".into(),
            y_range: Some((0.0, 1.0)),
            ..Default::default()
        };
        p6.series
            .push(line("ψ6", m.xy("time", "psi6"), 0, Style::Line));
        p6.series.push(Series {
            label: "random points".into(),
            points: m.xy("time", "psi6_random"),
            colour: GREY,
            style: Style::Dashed,
        });
        if m.has("psi6_equilibrium") {
            p6.series.push(Series {
                label: "point-vortex equilibrium".into(),
                points: m.xy("time", "psi6_equilibrium"),
                colour: [120, 120, 120],
                style: Style::Line,
            });
        }
        figs.push(Figure {
            stem: "psi6".into(),
            caption: "Hexatic order of the vortex centres against time, beside uniformly random points of the same number and the relaxed point-vortex equilibrium of the same number at the scene's κ, Ω and ξh (metrics.csv `psi6`, `psi6_random`, `psi6_equilibrium`).".into(),
            chart: p6,
        });
        if m.has("births") {
            vortex_dynamics(m, figs, nums);
        }
        let mut dc = Chart {
            title: "Lattice defects and spacing".into(),
            x_label: "t (s)".into(),
            y_label: "defects; spacing (10⁻³ cm)".into(),
            ..Default::default()
        };
        dc.series.push(line(
            "defects",
            m.xy("time", "lattice_defects"),
            1,
            Style::Line,
        ));
        dc.series.push(line(
            "spacing (10⁻³ cm)",
            m.xy("time", "lattice_spacing")
                .into_iter()
                .map(|(t, s)| (t, s * 1e3))
                .collect(),
            0,
            Style::Line,
        ));
        let b = lattice::triangular_spacing(omega, kappa);
        if b.is_finite() {
            let t_end = m.last("time").unwrap_or(0.0);
            dc.series.push(Series {
                label: format!("triangular b = {} cm", fmt(b)),
                points: vec![(0.0, b * 1e3), (t_end, b * 1e3)],
                colour: GREY,
                style: Style::Dashed,
            });
        }
        figs.push(Figure {
            stem: "lattice_over_time".into(),
            caption: "Interior vortices with a coordination other than six, and the mean nearest-neighbour spacing against the triangular lattice's at Feynman's density (metrics.csv `lattice_defects`, `lattice_spacing`).".into(),
            chart: dc,
        });
        for (what, col) in [
            ("ψ6 at the end", "psi6"),
            ("ψ6 of random points", "psi6_random"),
            ("lattice defects at the end", "lattice_defects"),
            ("lattice spacing at the end (cm)", "lattice_spacing"),
        ] {
            nums.push(num(
                what,
                fmt(m.last(col).unwrap_or(f64::NAN)),
                &format!("metrics.csv `{col}`, last row"),
            ));
        }
        if let Some(v) = &first.vortices {
            vortex_tables(first, m, v, figs, nums);
        }
    }
    // speed against radius
    if let Some(p) = &first.profile {
        let mut c = Chart {
            title: "Speed against radius (the paper's Fig. 6b)".into(),
            x_label: "r (cm)".into(),
            y_label: "speed (cm/s)".into(),
            ..Default::default()
        };
        let rmax = p.col("r_outer_cm").into_iter().fold(0.0, f64::max);
        for (k, (sp, key, name)) in [
            ("speed_superfluid", "omega_fit_superfluid", "superfluid"),
            ("speed_normal", "omega_fit_normal", "normal"),
        ]
        .into_iter()
        .enumerate()
        {
            c.series
                .push(line(name, p.xy("r_mid_cm", sp), k, Style::Points));
            if let Some(w) = first.validation_f64(key) {
                c.series.push(line(
                    &format!("fit {name}: {:.3} r", w),
                    vec![(0.0, 0.0), (rmax, w * rmax)],
                    k,
                    Style::Line,
                ));
                nums.push(num(
                    &format!("rigid-rotation slope, {name} (rad/s)"),
                    fmt(w),
                    &format!("validation.json `{key}`"),
                ));
                if let Some(e) = first.validation_f64(&format!("{key}_rel_error")) {
                    nums.push(num(
                        &format!("its error against Ω, {name}"),
                        fmt(e),
                        &format!("validation.json `{key}_rel_error`"),
                    ));
                }
            }
        }
        c.series.push(Series {
            label: format!("Ωr, Ω = {}", fmt(omega)),
            points: p.xy("r_mid_cm", "speed_rigid"),
            colour: GREY,
            style: Style::Dashed,
        });
        figs.push(Figure {
            stem: "speed_radius".into(),
            caption: "Mean speed in rings against radius per species, with the least-squares lines through the origin and rigid rotation Ωr (profile.csv; slopes from validation.json).".into(),
            chart: c,
        });
    }
    // energy and angular momentum per species
    let mut e = Chart {
        title: "Kinetic energy per species".into(),
        x_label: "t (s)".into(),
        y_label: "E (erg/cm)".into(),
        ..Default::default()
    };
    e.series.push(line(
        "superfluid",
        m.xy("time", "kinetic_energy_superfluid"),
        0,
        Style::Line,
    ));
    e.series.push(line(
        "normal",
        m.xy("time", "kinetic_energy_normal"),
        1,
        Style::Line,
    ));
    figs.push(Figure {
        stem: "kinetic_energy".into(),
        caption: "Kinetic energy of each species against time (metrics.csv `kinetic_energy_superfluid`, `kinetic_energy_normal`).".into(),
        chart: e,
    });
    let mut l = Chart {
        title: "Angular momentum".into(),
        x_label: "t (s)".into(),
        y_label: "L (g cm/s per cm)".into(),
        ..Default::default()
    };
    l.series.push(line(
        "fluid",
        m.xy("time", "angular_momentum"),
        2,
        Style::Line,
    ));
    for (k, (name, col)) in [
        ("superfluid", "angular_momentum_superfluid"),
        ("normal", "angular_momentum_normal"),
    ]
    .into_iter()
    .enumerate()
    {
        if m.has(col) {
            l.series
                .push(line(name, m.xy("time", col), k, Style::Dashed));
        }
    }
    figs.push(Figure {
        stem: "angular_momentum".into(),
        caption: "Angular momentum about the axis against time, of the fluid and of each species (metrics.csv `angular_momentum`, `angular_momentum_superfluid`, `angular_momentum_normal`).".into(),
        chart: l,
    });
    if m.has("cluster_size") {
        let mut c = Chart {
            title: "Clustering of the normal fluid".into(),
            x_label: "t (s)".into(),
            y_label: "mean cluster size (particles)".into(),
            ..Default::default()
        };
        c.series.push(line(
            "measured",
            m.xy("time", "cluster_size"),
            1,
            Style::Line,
        ));
        c.series.push(Series {
            label: "shuffled species".into(),
            points: m.xy("time", "cluster_size_shuffled"),
            colour: GREY,
            style: Style::Dashed,
        });
        c.series.push(line(
            "shuffled within rings",
            m.xy("time", "cluster_size_rings"),
            0,
            Style::Dashed,
        ));
        figs.push(Figure {
            stem: "clustering".into(),
            caption: "The clustering measure against its two baselines (metrics.csv `cluster_size`, `cluster_size_shuffled`, `cluster_size_rings`).".into(),
            chart: c,
        });
        if let Some(v) = first.validation_f64("clustering_over_shuffled") {
            nums.push(num(
                "clustering over shuffled",
                fmt(v),
                "validation.json `clustering_over_shuffled`",
            ));
        }
    }
}

/// The tracking events, the vortices' motion about the fitted rotation and their circulation
/// against Stokes' (metrics.csv `births` … `psi6_equilibrium`).
fn vortex_dynamics(m: &Table, figs: &mut Vec<Figure>, nums: &mut Vec<Number>) {
    let mut ev = Chart {
        title: "Tracking events".into(),
        x_label: "t (s)".into(),
        y_label: "events per second".into(),
        ..Default::default()
    };
    for (k, col) in ["births", "deaths", "mergers", "splits"]
        .into_iter()
        .enumerate()
    {
        ev.series.push(line(col, m.xy("time", col), k, Style::Line));
    }
    figs.push(Figure {
        stem: "tracking_events".into(),
        caption: "Cluster births, deaths, mergers and splits per second between metrics rows, from the members two detections share (metrics.csv `births`, `deaths`, `mergers`, `splits`; src/vortex/track.rs).".into(),
        chart: ev,
    });
    let mut nz = Chart {
        title: "Vortex motion about the fitted rotation".into(),
        x_label: "t (s)".into(),
        y_label: "rms velocity (cm/s)".into(),
        ..Default::default()
    };
    nz.series.push(line(
        "vortex noise",
        m.xy("time", "vortex_noise"),
        3,
        Style::Line,
    ));
    figs.push(Figure {
        stem: "vortex_noise".into(),
        caption: "The rms velocity of the vortices about the rigid rotation fitted to their own motion: the temperature of the vortex gas, which orders only when cold (SPEC §4) (metrics.csv `vortex_noise`, `vortex_rotation`).".into(),
        chart: nz,
    });
    let mut st = Chart {
        title: "Circulation of the vortices over 2ΩA".into(),
        x_label: "t (s)".into(),
        y_label: "ΣΓ / 2ΩA".into(),
        ..Default::default()
    };
    st.series.push(line(
        "vortices",
        m.xy("time", "stokes_ratio"),
        0,
        Style::Line,
    ));
    let t_end = m.last("time").unwrap_or(0.0);
    st.series.push(Series {
        label: "Stokes (Eq. 15)".into(),
        points: vec![(0.0, 1.0), (t_end, 1.0)],
        colour: GREY,
        style: Style::Dashed,
    });
    figs.push(Figure {
        stem: "stokes_ratio".into(),
        caption: "ΣΓ of the vortices over 2Ω × the fluid area, which rigid rotation asks of them (metrics.csv `stokes_ratio`).".into(),
        chart: st,
    });
    for (what, col) in [
        ("births per second (plateau mean)", "births"),
        ("deaths per second (plateau mean)", "deaths"),
        ("mergers per second (plateau mean)", "mergers"),
        ("splits per second (plateau mean)", "splits"),
        ("vortex noise, cm/s (plateau mean)", "vortex_noise"),
        (
            "fitted vortex rotation, rad/s (plateau mean)",
            "vortex_rotation",
        ),
        ("ΣΓ of the vortices / 2ΩA (plateau mean)", "stokes_ratio"),
        (
            "ψ6 of the point-vortex equilibrium (plateau mean)",
            "psi6_equilibrium",
        ),
    ] {
        nums.push(num(
            what,
            fmt(plateau_mean(m, col).unwrap_or(f64::NAN)),
            &format!("metrics.csv `{col}`, rows with t ≥ 0.75 t_end"),
        ));
    }
    // the trend of the noise: the plateau's first and second halves
    let t_end = m.last("time").unwrap_or(0.0);
    let half = |lo: f64, hi: f64| {
        let v: Vec<f64> = m
            .xy("time", "vortex_noise")
            .into_iter()
            .filter(|&(t, _)| t >= lo * t_end && t <= hi * t_end)
            .map(|(_, v)| v)
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    nums.push(num(
        "vortex noise trend: t in [0.5, 0.75] t_end, then [0.75, 1] t_end (cm/s)",
        format!("{} → {}", fmt(half(0.5, 0.75)), fmt(half(0.75, 1.0))),
        "metrics.csv `vortex_noise`, means over those rows",
    ));
}

/// Γ/κ at birth of every tracked vortex, once per id (vortices.csv `gamma_at_birth`).
fn births(v: &Table) -> Vec<f64> {
    let (id, g) = (v.col("id"), v.col("gamma_at_birth"));
    let mut seen = std::collections::HashSet::new();
    id.iter()
        .zip(g)
        .filter(|(_, g)| g.is_finite())
        .filter(|(i, _)| seen.insert(i.to_bits()))
        .map(|(_, g)| g)
        .collect()
}

fn vortex_tables(
    first: &Run,
    m: &Table,
    v: &Table,
    figs: &mut Vec<Figure>,
    nums: &mut Vec<Number>,
) {
    let (gammas, areas) = plateau_vortices(m, v);
    if !gammas.is_empty() {
        let mut c = Chart {
            title: "Circulation of the vortices (the paper's Fig. 7)".into(),
            x_label: "Γ/κ".into(),
            y_label: "vortices (plateau rows)".into(),
            ..Default::default()
        };
        c.series
            .push(line("", histogram(&gammas, 0.1), 0, Style::Bars(0.1)));
        if let Some(((lo, hi), tail)) = gamma_mode(&gammas) {
            c.notes.push(format!("mode [{lo:.1}, {hi:.1})"));
            c.notes.push(format!("{:.1} % at Γ/κ ≥ 2", 100.0 * tail));
            c.notes.push("paper: mode 1.048, 2.5 % ≥ 2".into());
            nums.push(num(
                "Γ/κ mode",
                format!("[{lo:.1}, {hi:.1})"),
                "vortices.csv `gamma_over_kappa`, vortices of the plateau rows, bins of 0.1",
            ));
            nums.push(num(
                "fraction at Γ/κ ≥ 2",
                fmt(tail),
                "vortices.csv, the same rows",
            ));
        }
        figs.push(Figure {
            stem: "gamma_histogram".into(),
            caption: "Histogram of Γ/κ over the vortices of every vortices.csv row in the plateau (t ≥ 0.75 t_end).".into(),
            chart: c,
        });
        let width = {
            let max = areas.iter().copied().fold(0.0, f64::max);
            let raw = (max / 20.0).max(1e-12);
            crate::render::annotate::nice_below(raw * 1.5)
        };
        let mut a = Chart {
            title: "Vortex areas (the paper's Fig. 7)".into(),
            x_label: "area (µm²)".into(),
            y_label: "vortices (plateau rows)".into(),
            ..Default::default()
        };
        a.series
            .push(line("", histogram(&areas, width), 2, Style::Bars(width)));
        figs.push(Figure {
            stem: "area_histogram".into(),
            caption: "Histogram of the vortices' areas (members × their particle area) over the same rows (vortices.csv `area`).".into(),
            chart: a,
        });
    }
    let born = births(v);
    if !born.is_empty() {
        let mut c = Chart {
            title: "Circulation of the vortices at birth".into(),
            x_label: "Γ/κ".into(),
            y_label: "vortices".into(),
            ..Default::default()
        };
        c.series
            .push(line("", histogram(&born, 0.05), 1, Style::Bars(0.05)));
        let near = born.iter().filter(|&&g| g < 1.15).count() as f64 / born.len() as f64;
        c.notes.push(format!("{} vortices", born.len()));
        c.notes.push(format!("{:.0} % below 1.15", 100.0 * near));
        figs.push(Figure {
            stem: "gamma_at_birth".into(),
            caption: "Γ/κ of each tracked vortex at the first detection at which it had Γ ≥ qκ: near 1 when clusters grow into a quantum, above it when they are born by mergers (vortices.csv `gamma_at_birth`, once per id).".into(),
            chart: c,
        });
        nums.push(num(
            "vortices born below 1.15 κ",
            fmt(near),
            "vortices.csv `gamma_at_birth`, once per id",
        ));
        let mut sorted = born.clone();
        sorted.sort_by(f64::total_cmp);
        nums.push(num(
            "median Γ/κ at birth",
            fmt(sorted[sorted.len() / 2]),
            "vortices.csv `gamma_at_birth`, once per id",
        ));
    }
    // the last detection's lattice
    let t = v.col("time");
    if let Some(&t_last) = t.last() {
        let (x, y, is) = (v.col("x"), v.col("y"), v.col("vortex"));
        let pts: Vec<(f64, f64)> = (0..t.len())
            .filter(|&k| t[k] == t_last && is[k] == 1.0)
            .map(|k| (x[k], y[k]))
            .collect();
        let (nb, hull) = lattice::delaunay_neighbours(&pts);
        let mut c = Chart {
            title: format!(
                "Vortex lattice at t = {} s",
                crate::render::annotate::format_time(t_last)
            ),
            x_label: "x (cm)".into(),
            y_label: "y (cm)".into(),
            equal_aspect: true,
            ..Default::default()
        };
        for (i, l) in nb.iter().enumerate() {
            for &j in l.iter().filter(|&&j| j > i) {
                c.segments.push((pts[i], pts[j], [170, 170, 200]));
            }
        }
        if let Some(d) = first.scene_f64("cylinder.diameter") {
            let r = 0.5 * d;
            let ring: Vec<(f64, f64)> = (0..=120)
                .map(|k| {
                    let a = k as f64 / 120.0 * std::f64::consts::TAU;
                    (r * a.cos(), r * a.sin())
                })
                .collect();
            c.series.push(Series {
                label: "wall".into(),
                points: ring,
                colour: GREY,
                style: Style::Line,
            });
        }
        let defect = |i: usize| !hull[i] && !nb[i].is_empty() && nb[i].len() != 6;
        c.series.push(line(
            "vortex",
            (0..pts.len())
                .filter(|&i| !defect(i))
                .map(|i| pts[i])
                .collect(),
            0,
            Style::Points,
        ));
        c.series.push(line(
            "defect (coordination ≠ 6)",
            (0..pts.len())
                .filter(|&i| defect(i))
                .map(|i| pts[i])
                .collect(),
            1,
            Style::Points,
        ));
        figs.push(Figure {
            stem: "lattice".into(),
            caption: "The vortex centres of the last vortices.csv row set with their Delaunay edges; interior vortices with a coordination other than six are marked.".into(),
            chart: c,
        });
    }
}

fn cavity(r: &Run, figs: &mut Vec<Figure>, nums: &mut Vec<Number>) {
    let Some(c) = &r.centrelines else { return };
    let (line_name, coord, vel, kind) = (
        c.text("line"),
        c.col("coord"),
        c.col("velocity"),
        c.text("kind"),
    );
    let pick = |l: &str, k: &str| -> Vec<(f64, f64)> {
        (0..coord.len())
            .filter(|&i| line_name[i] == l && kind[i] == k)
            .map(|i| (coord[i], vel[i]))
            .collect()
    };
    for (l, stem, title, xl, yl, swap) in [
        (
            "u_vertical_centreline",
            "centreline_u",
            "u on the vertical centreline",
            "u / lid speed",
            "y",
            true,
        ),
        (
            "v_horizontal_centreline",
            "centreline_v",
            "v on the horizontal centreline",
            "x",
            "v / lid speed",
            false,
        ),
    ] {
        let flip = |v: Vec<(f64, f64)>| -> Vec<(f64, f64)> {
            if swap {
                v.into_iter().map(|(a, b)| (b, a)).collect()
            } else {
                v
            }
        };
        let mut ch = Chart {
            title: title.into(),
            x_label: xl.into(),
            y_label: yl.into(),
            ..Default::default()
        };
        ch.series
            .push(line("he4sph", flip(pick(l, "uniform")), 0, Style::Line));
        // the reference values shipped with the tool (data/ghia1982_centrelines.csv), at the
        // run's Reynolds number; none for other Reynolds numbers
        let re = r.validation_f64("reynolds").unwrap_or(f64::NAN);
        let reference: Vec<(f64, f64)> = crate::analysis::ghia::reference()
            .iter()
            .filter(|g| g.line == l)
            .filter_map(|g| crate::analysis::ghia::reference_value(g, re).map(|v| (g.coord, v)))
            .collect();
        if !reference.is_empty() {
            ch.series.push(line(
                &format!("Ghia et al. 1982, Re = {}", fmt(re)),
                flip(reference),
                1,
                Style::Points,
            ));
        }
        figs.push(Figure {
            stem: stem.into(),
            caption: format!("{title} against Ghia, Ghia & Shin (1982) (centrelines.csv)."),
            chart: ch,
        });
    }
    for key in ["u_rms", "v_rms", "u_max", "v_max", "reynolds"] {
        if let Some(v) = r.validation_f64(key) {
            nums.push(num(key, fmt(v), &format!("validation.json `{key}`")));
        }
    }
}

fn taylor_green(r: &Run, figs: &mut Vec<Figure>, nums: &mut Vec<Number>) {
    let e = r.metrics().xy("time", "kinetic_energy");
    let Some(&(t0, e0)) = e.first() else { return };
    let mut c = Chart {
        title: "Taylor–Green: ln E against time".into(),
        x_label: "t (s)".into(),
        y_label: "ln E".into(),
        ..Default::default()
    };
    c.series.push(line(
        "he4sph",
        e.iter()
            .filter(|p| p.1 > 0.0)
            .map(|&(t, v)| (t, v.ln()))
            .collect(),
        0,
        Style::Line,
    ));
    if let Some(rate) = r.validation_f64("analytic_decay_rate") {
        let t1 = e.last().map(|p| p.0).unwrap_or(t0);
        c.series.push(Series {
            label: format!("analytic, rate {}", fmt(rate)),
            points: vec![(t0, e0.ln()), (t1, e0.ln() - rate * (t1 - t0))],
            colour: GREY,
            style: Style::Dashed,
        });
        nums.push(num(
            "analytic decay rate (1/s)",
            fmt(rate),
            "validation.json `analytic_decay_rate`",
        ));
    }
    for key in ["fitted_decay_rate", "decay_rate_rel_error"] {
        if let Some(v) = r.validation_f64(key) {
            nums.push(num(key, fmt(v), &format!("validation.json `{key}`")));
        }
    }
    figs.push(Figure {
        stem: "taylor_green_decay".into(),
        caption: "ln of the kinetic energy against time beside the analytic decay E0 exp(−16π²νt/L²) (metrics.csv, validation.json).".into(),
        chart: c,
    });
}

/// The error keys of sweep.csv a figure is made for, with what they measure.
const SWEEP_ERRORS: [(&str, &str); 9] = [
    ("u_rms", "RMS error of u (Ghia)"),
    ("v_rms", "RMS error of v (Ghia)"),
    ("u_max", "largest error of u (Ghia)"),
    ("v_max", "largest error of v (Ghia)"),
    ("decay_rate_rel_error", "relative error of the decay rate"),
    (
        "omega_fit_superfluid_rel_error",
        "rigid-rotation error, superfluid",
    ),
    ("omega_fit_normal_rel_error", "rigid-rotation error, normal"),
    ("clustering_over_shuffled", "clustering over shuffled"),
    ("clustering_over_rings", "clustering over rings"),
];

/// The points of (cost, error) no other point beats on both: sorted by cost, each with a lower
/// error than every cheaper one. Returns their indices.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len())
        .filter(|&k| points[k].0.is_finite() && points[k].1.is_finite())
        .collect();
    order.sort_by(|&a, &b| {
        points[a]
            .0
            .total_cmp(&points[b].0)
            .then(points[a].1.total_cmp(&points[b].1))
    });
    let mut best = f64::INFINITY;
    let mut front = Vec::new();
    for k in order {
        if points[k].1 < best {
            best = points[k].1;
            front.push(k);
        }
    }
    front
}

/// A sweep directory's figures: each error against the wall time, log–log, the Pareto front
/// marked; and the front's points as numbers.
pub fn sweep(t: &Table, grid: &[String]) -> (Vec<Figure>, Vec<Number>) {
    let mut figs = Vec::new();
    let mut nums = Vec::new();
    let label = |k: usize| -> String {
        grid.iter()
            .map(|g| format!("{g}={}", t.text(g).get(k).copied().unwrap_or("")))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let cost = t.col("wall_seconds");
    nums.push(num(
        "sweep points",
        t.rows.len().to_string(),
        "sweep.csv, rows",
    ));
    for (key, what) in SWEEP_ERRORS {
        let err = t.col(key);
        if err.is_empty() {
            continue;
        }
        let pts: Vec<(f64, f64)> = cost.iter().copied().zip(err.iter().copied()).collect();
        let finite = pts
            .iter()
            .filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite())
            .count();
        if finite < 2 {
            continue;
        }
        let front = pareto_front(&pts);
        let mut c = Chart {
            title: format!("{what} against cost"),
            x_label: "wall time (s)".into(),
            y_label: key.into(),
            log_x: true,
            log_y: true,
            ..Default::default()
        };
        c.series
            .push(line("sweep points", pts.clone(), 0, Style::Points));
        let on_front: Vec<(f64, f64)> = front.iter().map(|&k| pts[k]).collect();
        c.series.push(line("", on_front.clone(), 1, Style::Line));
        c.series
            .push(line("Pareto front", on_front, 1, Style::Points));
        for &k in &front {
            nums.push(num(
                &format!("front of {key}: {}", label(k)),
                format!("{} s, {}", fmt(pts[k].0), fmt(pts[k].1)),
                "sweep.csv `wall_seconds`, the error column",
            ));
        }
        figs.push(Figure {
            stem: format!("sweep_{key}"),
            caption: format!(
                "{what} against the wall time of each sweep point, log–log; the line joins the points no other beats on both (sweep.csv `wall_seconds`, `{key}`)."
            ),
            chart: c,
        });
    }
    (figs, nums)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pareto_front_keeps_what_nothing_beats() {
        let p = [(1.0, 5.0), (2.0, 3.0), (3.0, 4.0), (4.0, 1.0), (0.5, 9.0)];
        assert_eq!(pareto_front(&p), vec![4, 0, 1, 3]);
    }

    #[test]
    fn the_gamma_mode_and_tail() {
        let g = [1.02, 1.04, 1.06, 1.15, 2.3, 1.01];
        let ((lo, hi), tail) = gamma_mode(&g).unwrap();
        assert!((lo - 1.0).abs() < 1e-9 && (hi - 1.1).abs() < 1e-9);
        assert!((tail - 1.0 / 6.0).abs() < 1e-12);
    }
}
