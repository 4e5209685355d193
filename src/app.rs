//! Command dispatch: resolves flags and runs `run`, `scenes` and `sweep`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::cli::{Cli, Command, RunArgs, SweepArgs};
use crate::config::{ConfigError, Scene};
use crate::error::{Error, Result};
use crate::run::{default_dir, prepare_dir, resume, run, ResumeOptions, RunOptions, RunSummary};

/// Runs a parsed command line.
pub fn dispatch(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Run(a) => cmd_run(a),
        Command::Resume(a) => {
            let s = resume(&ResumeOptions {
                dir: a.dir,
                until: a.until,
                steps: a.steps,
                threads: a.threads,
                quiet: a.quiet,
                rerun: rerun_target(&a.rerun),
            })?;
            report(&s);
            Ok(ExitCode::SUCCESS)
        }
        Command::Scenes { dir } => cmd_scenes(&dir),
        Command::Bench(a) => cmd_bench(a),
        Command::Lattice(a) => cmd_lattice(&a),
        Command::Sweep(a) => cmd_sweep(a),
        Command::Calibrate(a) => {
            crate::run::calibrate::calibrate(&crate::run::calibrate::CalibrateOptions {
                scene: a.scene,
                c_omega: a.c_omega,
                until: None,
                sets: a.overrides.assignments(),
                out: a.out,
                force: a.overrides.force,
            })?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Analyze(a) => {
            let w = crate::report::analyze(&a.dirs, a.out.as_deref())?;
            println!(
                "wrote {} files into {} (open report.html)",
                w.files.len(),
                w.dir.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Count(a) => {
            if let Some(max) = a.max_area {
                if max < a.min_area {
                    return Err(Error::Refused(format!(
                        "--max-area {max} is below --min-area {}",
                        a.min_area
                    )));
                }
            }
            crate::analysis::count::run_count(&crate::analysis::count::CountArgs {
                images: a.images,
                opts: crate::analysis::count::CountOptions {
                    method: a.threshold,
                    dark: a.dark,
                    min_area: a.min_area,
                    max_area: a.max_area.unwrap_or(u64::MAX),
                    circularity: a.circularity.unwrap_or((0.0, 1.0)),
                },
                results: a.results,
                summary: a.summary,
                circulation: a.circulation,
                whole: a.whole_image,
            })?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Render(a) => {
            for p in crate::run::render_checkpoint(&a.dir, &a.fields, a.width, &a.sets)? {
                println!("{}", p.display());
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Video(a) => {
            crate::render::video::encode(&a.dir, &a.field, a.fps, a.out.as_deref())?;
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn cmd_run(a: RunArgs) -> Result<ExitCode> {
    let opts = RunOptions {
        scene: a.scene,
        out: a.out,
        sets: a.overrides.assignments(),
        force: a.overrides.force,
        quiet: a.overrides.quiet,
        rerun: rerun_target(&a.rerun),
        from: a.from,
    };
    let s = run(&opts)?;
    report(&s);
    Ok(ExitCode::SUCCESS)
}

fn rerun_target(a: &crate::cli::RerunArgs) -> crate::telemetry::rerun_sink::Target {
    crate::telemetry::rerun_sink::Target {
        save: a.rerun_save.clone(),
        connect: a.rerun_connect.clone(),
    }
}

/// Prints the one-line summary of a finished run and its validation numbers (rank 0 alone over
/// several MPI ranks).
fn report(s: &RunSummary) {
    if !crate::ranks::is_root() {
        return;
    }
    println!(
        "{}: {} after {} steps, t = {:.4} s, {:.1} s wall, {:.3e} particle-steps/s ({} particles)",
        s.dir.display(),
        s.status,
        s.steps,
        s.time,
        s.wall_seconds,
        s.particle_steps_per_second,
        s.particles
    );
    if let Some(v) = &s.validation {
        let keys = [
            "u_rms",
            "v_rms",
            "fitted_decay_rate",
            "analytic_decay_rate",
            "decay_rate_rel_error",
        ];
        let parts: Vec<String> = keys
            .iter()
            .filter_map(|k| {
                v.get(*k)
                    .and_then(|x| x.as_f64())
                    .map(|x| format!("{k} = {x:.5}"))
            })
            .collect();
        if !parts.is_empty() {
            println!("validation: {}", parts.join(", "));
        }
    }
}

/// `he4sph lattice`: [`crate::analysis::relaxation`] on one run directory.
fn cmd_lattice(a: &crate::cli::LatticeArgs) -> Result<ExitCode> {
    use crate::sph::params::WallMotion;
    if !(a.window.is_finite() && a.window >= 0.0) {
        return Err(Error::Refused(format!(
            "--window {}: give a time span of zero or more seconds",
            a.window
        )));
    }
    if a.steps == 0 || a.steps > 1_000_000 {
        return Err(Error::Refused(format!(
            "--steps {}: give 1 to 1000000 relaxation steps",
            a.steps
        )));
    }
    let scene_file = a.dir.join("scene.toml");
    if !scene_file.is_file() {
        return Err(Error::Refused(format!(
            "{}: not a run directory (no scene.toml); name a directory `he4sph run` wrote",
            a.dir.display()
        )));
    }
    let scene = Scene::load(&scene_file, &[])?;
    let params = crate::scenes::build::<f64>(&scene).params;
    let (Some(vp), WallMotion::Rotating { omega, .. }) = (params.vortex, params.wall_motion) else {
        return Err(Error::Refused(format!(
            "{}: the scene has no vortex dynamics in a rotating vessel; `he4sph lattice` reads those",
            scene_file.display()
        )));
    };
    let path = a.dir.join("vortices.csv");
    let shown = path.display().to_string();
    let table = crate::output::table::Table::read(&path)?.ok_or_else(|| {
        Error::Refused(format!(
            "{shown}: no such table; the run has written no vortex rows"
        ))
    })?;
    let law = crate::analysis::relaxation::Law {
        q_kappa: vp.q_kappa(),
        omega,
        rho_s: vp.rho_s,
        xi_h: vp.xi_h,
        min_gap: vp.dp,
    };
    let r = crate::analysis::relaxation::relax_row(&table, &shown, a.time, a.window, law, a.steps)?;
    print!("{}", r.text(&a.dir.display().to_string(), &law, a.steps));
    Ok(ExitCode::SUCCESS)
}

fn cmd_scenes(dir: &Path) -> Result<ExitCode> {
    let rd = std::fs::read_dir(dir)
        .map_err(|e| Error::Refused(format!("cannot list scenes in {}: {e}", dir.display())))?;
    let mut files: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    let mut invalid = 0;
    for f in &files {
        match Scene::load(f, &[]) {
            Ok(s) => println!("{:<28} {}", f.display(), s.description),
            Err(e) => {
                invalid += 1;
                println!("{:<28} (invalid: {e})", f.display());
            }
        }
    }
    if invalid > 0 {
        return Err(Error::Refused(format!(
            "{invalid} of the {} scene files in {} are invalid (listed above)",
            files.len(),
            dir.display()
        )));
    }
    Ok(ExitCode::SUCCESS)
}

/// One value list of a `--grid KEY=V1,V2` flag.
fn parse_grid(file: &str, g: &str) -> Result<(String, Vec<String>)> {
    let Some((k, vs)) = g.split_once('=') else {
        return Err(ConfigError::new(
            file,
            g,
            format!("--grid `{g}` must have the form KEY=V1,V2,..."),
        )
        .into());
    };
    let vals: Vec<String> = vs
        .split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect();
    if vals.is_empty() {
        return Err(ConfigError::new(file, k, format!("--grid `{g}` lists no values")).into());
    }
    Ok((k.trim().to_string(), vals))
}

/// Most worker threads a command accepts (as `run.threads`).
const MAX_THREADS: u64 = 1024;

fn cmd_bench(a: crate::cli::BenchArgs) -> Result<ExitCode> {
    let mut backends = vec![];
    for b in a
        .backend
        .split(',')
        .map(str::trim)
        .filter(|b| !b.is_empty())
    {
        backends.push(match b {
            "cpu" => crate::config::BackendKind::Cpu,
            "gpu" => crate::config::BackendKind::Gpu,
            other => {
                return Err(Error::Refused(format!(
                    "--backend {other}: not a backend; choose from cpu, gpu"
                )))
            }
        });
    }
    let mut sizes = vec![];
    for s in a.sizes.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        match s.parse::<usize>() {
            Ok(n) if (100..=50_000_000).contains(&n) => sizes.push(n),
            _ => {
                return Err(Error::Refused(format!(
                    "--sizes {s}: expected a particle count from 100 to 50000000"
                )))
            }
        }
    }
    if backends.is_empty() || (sizes.is_empty() && a.scene.is_none()) {
        return Err(Error::Refused(
            "--backend and --sizes need at least one value each".into(),
        ));
    }
    if !(a.seconds > 0.0 && a.seconds <= 600.0) {
        return Err(Error::Refused(format!(
            "--seconds {}: expected more than 0 and at most 600",
            a.seconds
        )));
    }
    if a.threads > MAX_THREADS {
        return Err(Error::Refused(format!(
            "--threads {}: allowed 0 (one per core) to {MAX_THREADS}",
            a.threads
        )));
    }
    crate::run::bench::bench(&crate::run::bench::BenchOptions {
        backends,
        sizes,
        scene: a.scene,
        seconds: a.seconds,
        threads: a.threads,
        out: a.out,
        sets: a.sets,
    })?;
    Ok(ExitCode::SUCCESS)
}

fn cmd_sweep(a: SweepArgs) -> Result<ExitCode> {
    let file = a.scene.display().to_string();
    let base_sets = a.overrides.assignments();
    let grid: Vec<(String, Vec<String>)> = a
        .grid
        .iter()
        .map(|g| parse_grid(&file, g))
        .collect::<Result<_>>()?;
    let points = grid.iter().fold(1f64, |n, (_, vals)| n * vals.len() as f64);
    if points > a.max_points as f64 && !a.yes {
        return Err(Error::Refused(format!(
            "the grid has {points:.0} points (every combination of {}), more than --max-points {}; pass --yes to run them all, or raise --max-points",
            grid.iter()
                .map(|(k, v)| format!("{} values of {k}", v.len()))
                .collect::<Vec<_>>()
                .join(" × "),
            a.max_points
        )));
    }
    // every combination, validated before any run starts
    let mut combos: Vec<Vec<(String, String)>> = vec![vec![]];
    for (k, vals) in &grid {
        combos = combos
            .into_iter()
            .flat_map(|c| {
                vals.iter().map(move |v| {
                    let mut c = c.clone();
                    c.push((k.clone(), v.clone()));
                    c
                })
            })
            .collect();
    }
    let mut scenes = vec![];
    for c in &combos {
        let mut sets = base_sets.clone();
        sets.extend(c.iter().map(|(k, v)| format!("{k}={v}")));
        let s = Scene::load(&a.scene, &sets)?;
        crate::run::check_memory(&s)?;
        crate::run::check_duration(&s)?;
        scenes.push((sets, s));
    }
    let name = scenes
        .first()
        .map(|(_, s)| s.name.clone())
        .unwrap_or_default();
    let dir = match a.out {
        Some(d) => d,
        None => default_dir(&format!("sweep-{name}"))?,
    };
    // under mpirun (feature `mpi`) point k runs on rank k mod size; rank 0 writes sweep.csv
    let ranks = crate::ranks::Ranks::init()?;
    // the sweep directory is rank 0's until it ends; each point's `run` locks its own
    let _lock = ranks.agree_at_root(|| prepare_dir(&dir, a.overrides.force), "the sweep")?;
    let exe = std::env::current_exe()
        .map_err(|e| Error::Other(format!("cannot find own executable: {e}")))?;
    let error_keys = [
        "u_rms",
        "v_rms",
        "u_max",
        "v_max",
        "decay_rate_rel_error",
        "omega_fit_superfluid_rel_error",
        "omega_fit_normal_rel_error",
        "clustering_over_shuffled",
        "clustering_over_rings",
    ];
    let mut header: Vec<String> = vec!["point".into()];
    header.extend(grid.iter().map(|(k, _)| k.clone()));
    header.extend(
        [
            "status",
            "particles",
            "steps",
            "sim_time",
            "wall_seconds",
            "particle_steps_per_second",
            "peak_rss_mib",
        ]
        .map(String::from),
    );
    header.extend(error_keys.map(String::from));
    let mut csv = header.join(",") + "\n";
    let point_dir = |k: usize| dir.join(format!("point{k:03}"));
    // point k's row of sweep.csv from its run directory and the run's exit code
    let row = |k: usize, code: i32| -> Vec<String> {
        let read = |f: &str| -> serde_json::Value {
            std::fs::read_to_string(point_dir(k).join(f))
                .ok()
                .and_then(|t| serde_json::from_str(&t).ok())
                .unwrap_or(serde_json::Value::Null)
        };
        let m = read("manifest.json");
        let v = read("validation.json");
        let num =
            |x: &serde_json::Value| x.as_f64().map(|f| format!("{f:.6e}")).unwrap_or_default();
        let mut row: Vec<String> = vec![k.to_string()];
        row.extend(combos[k].iter().map(|(_, v)| v.clone()));
        row.push(if code == 0 {
            "ok".to_string()
        } else {
            format!("exit-{code}")
        });
        row.push(m["particles"].to_string());
        row.push(m["steps"].to_string());
        row.push(num(&m["sim_time"]));
        row.push(num(&m["wall_seconds"]));
        row.push(num(&m["particle_steps_per_second"]));
        row.push(
            m["peak_rss_bytes"]
                .as_f64()
                .map(|b| format!("{:.1}", b / 1048576.0))
                .unwrap_or_default(),
        );
        row.extend(error_keys.iter().map(|e| num(&v[*e])));
        row
    };
    let alone = ranks.size == 1;
    if alone {
        println!("{}", header.join("\t"));
    }
    let mut codes = vec![i32::MIN; scenes.len()];
    for (k, (sets, _)) in scenes.iter().enumerate() {
        if k % ranks.size != ranks.rank {
            continue;
        }
        let mut cmd = std::process::Command::new(&exe);
        cmd.arg("run")
            .arg(&a.scene)
            .arg("-o")
            .arg(point_dir(k))
            .arg("--quiet")
            .arg("--force");
        for s in sets {
            cmd.arg("--set").arg(s);
        }
        crate::ranks::strip_launcher_env(&mut cmd);
        let (status, stderr, signal) = crate::run::run_child(&mut cmd, true)?;
        if !status.success() {
            eprintln!("point {k}: {}", stderr.trim());
        }
        codes[k] = status.code().unwrap_or(-1);
        if alone {
            let r = row(k, codes[k]);
            println!("{}", r.join("\t"));
            csv.push_str(&(r.join(",") + "\n"));
            crate::output::write_atomic(&dir.join("sweep.csv"), csv.as_bytes())?;
        }
        if let Some(signal) = signal {
            return Err(Error::Stopped {
                signal,
                what: format!(
                    "sweep {} after point {k} of {} (its run checkpointed; `he4sph resume {}` continues it)",
                    dir.display(),
                    scenes.len(),
                    point_dir(k).display()
                ),
            });
        }
    }
    if !alone {
        // every point's exit code to rank 0, which writes the table from the run directories
        if let Some(codes) = ranks.merge_at_root(&codes) {
            println!("{}", header.join("\t"));
            for (k, &code) in codes.iter().enumerate() {
                let r = row(k, code);
                println!("{}", r.join("\t"));
                csv.push_str(&(r.join(",") + "\n"));
            }
            crate::output::write_atomic(&dir.join("sweep.csv"), csv.as_bytes())?;
            println!("{} points over {} ranks", codes.len(), ranks.size);
        } else {
            return Ok(ExitCode::SUCCESS);
        }
    }
    println!("wrote {}", dir.join("sweep.csv").display());
    Ok(ExitCode::SUCCESS)
}
