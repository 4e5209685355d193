//! MPI (issue 13): `run` and `resume` under `mpirun` split one scene over the ranks (domain
//! decomposition) and end on one process's state bit for bit, a checkpoint written on 4 ranks
//! resumes on 1 and 2, a killed rank leaves a usable checkpoint; `sweep` under `mpirun` spreads its
//! points over the ranks and writes the same table and the same runs as one process; any use of
//! ranks in a build without the `mpi` feature is refused with exit 2 saying what to do.

mod common;
use common::*;

/// Columns of sweep.csv that do not depend on timing or on the binary's size.
#[cfg(feature = "mpi")]
fn stable_columns(csv: &str) -> Vec<String> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let keep: Vec<usize> = (0..header.len())
        .filter(|&k| {
            !matches!(
                header[k],
                "wall_seconds" | "particle_steps_per_second" | "peak_rss_mib"
            )
        })
        .collect();
    std::iter::once(header.join(","))
        .chain(lines.map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            keep.iter().map(|&k| f[k]).collect::<Vec<_>>().join(",")
        }))
        .collect()
}

/// In a build without MPI, `he4sph run` under a launcher of two ranks (its environment, without
/// mpirun) is refused, and `sweep` too, each naming what to do.
#[test]
fn several_ranks_are_refused_with_what_to_do() {
    if cfg!(feature = "mpi") {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let out = he4sph()
        .env("OMPI_COMM_WORLD_SIZE", "2")
        .arg("run")
        .arg(root("configs/taylor_green.toml"))
        .arg("-o")
        .arg(tmp.path().join("r"))
        .args(["--steps", "5", "--quiet"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("2 MPI ranks") && err.contains("he4sph sweep"),
        "{err}"
    );
    assert!(!tmp.path().join("r").exists());
    let out = he4sph()
        .env("PMI_SIZE", "3")
        .args(["sweep"])
        .arg(root("configs/taylor_green.toml"))
        .args(["--grid", "taylor_green.resolution=16", "--steps", "5", "-o"])
        .arg(tmp.path().join("s"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--features mpi") && err.contains("libopenmpi-dev"),
        "{err}"
    );
    assert!(!tmp.path().join("s").exists());
}

/// `mpirun -np 2` and `-np 4 --oversubscribe` run a sweep's points on the ranks and write the same
/// sweep.csv (timing columns aside) and the same final states as one process.
#[cfg(feature = "mpi")]
#[test]
fn sweep_over_ranks_matches_one_process() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = |dir: &std::path::Path, ranks: Option<u32>| {
        let mut cmd = match ranks {
            Some(n) => mpirun(n, &[]),
            None => he4sph(),
        };
        let out = cmd
            .arg("sweep")
            .arg(root("configs/taylor_green.toml"))
            .args([
                "--grid",
                "taylor_green.resolution=16,20,24",
                "--grid",
                "sph.h_over_dp=1.2,1.5",
                "--steps",
                "40",
                "-o",
            ])
            .arg(dir)
            .output()
            .expect("start the sweep (mpirun on PATH?)");
        assert_success(&out);
        if let Some(n) = ranks {
            let said = String::from_utf8_lossy(&out.stdout);
            assert!(said.contains(&format!("6 points over {n} ranks")), "{said}");
        }
        std::fs::read_to_string(dir.join("sweep.csv")).unwrap()
    };
    let one = sweep(&tmp.path().join("one"), None);
    assert_eq!(one.lines().count(), 7);
    for n in [2, 4] {
        let dir = tmp.path().join(format!("np{n}"));
        let many = sweep(&dir, Some(n));
        assert_eq!(stable_columns(&many), stable_columns(&one), "{n} ranks");
        for k in 0..6 {
            let hash = |d: &std::path::Path| {
                json(d.join(format!("point{k:03}/manifest.json")))["final_state_sha256"].clone()
            };
            assert_eq!(
                hash(&dir),
                hash(&tmp.path().join("one")),
                "point {k}, {n} ranks"
            );
        }
    }
}

/// `calibrate` under `mpirun -np 2` runs its two first values on the two ranks at once and ends
/// as one process does: the same exit code and the same calibration.csv (wall times aside).
#[cfg(feature = "mpi")]
#[test]
fn calibrate_over_ranks_matches_one_process() {
    let tmp = tempfile::tempdir().unwrap();
    let calibrate = |dir: &std::path::Path, ranks: bool| {
        let mut cmd = if ranks { mpirun(2, &[]) } else { he4sph() };
        let out = cmd
            .arg("calibrate")
            .arg(root("configs/vortex_lattice_small.toml"))
            .args(["--c-omega", "0.1,0.3"])
            .args([
                "--set",
                "cylinder.resolution=60",
                "--set",
                "cylinder.initial_state=\"rigid\"",
                "--set",
                "output.interval=0.05",
            ])
            .args([
                "--set",
                "output.frame_every=0",
                "--set",
                "run.end_time=0.5",
                "-o",
            ])
            .arg(dir)
            .output()
            .expect("start calibrate (mpirun on PATH?)");
        let table = std::fs::read_to_string(dir.join("calibration.csv")).unwrap_or_default();
        let rows: Vec<String> = table
            .lines()
            .map(|l| l.rsplit_once(',').map_or(l, |(a, _)| a).to_string())
            .collect();
        (out.status.code(), rows)
    };
    let (code1, rows1) = calibrate(&tmp.path().join("one"), false);
    let (code2, rows2) = calibrate(&tmp.path().join("two"), true);
    // run to its end: the header, the two runs and the third at the extrapolated Cω
    assert_eq!(rows1.len(), 4, "{rows1:?}");
    assert_eq!(rows2, rows1);
    assert_eq!((code1, code2), (Some(0), Some(0)));
    let c1 = json(tmp.path().join("one/calibration.json"))["calibrated_c_omega"].clone();
    let c2 = json(tmp.path().join("two/calibration.json"))["calibrated_c_omega"].clone();
    assert!(c1.as_f64().is_some_and(|c| c > 0.0), "{c1}");
    assert_eq!(c1, c2);
}

/// `mpirun` with `n` ranks (oversubscribed) running he4sph with `args`.
#[cfg(feature = "mpi")]
fn mpirun(n: u32, args: &[&str]) -> std::process::Command {
    let mut c = std::process::Command::new("mpirun");
    c.env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .args(["-np", &n.to_string(), "--oversubscribe"])
        .arg(env!("CARGO_BIN_EXE_he4sph"))
        .args(args);
    c
}

/// `run` of a scene as 1, 2 and 4 ranks: the same final state, bit for bit, and the same
/// metrics.csv and vortices.csv; the small vortex scene (detection, Magnus force), the cavity and
/// the small rotating cylinder (moving walls, two fluids, re-sorts and re-decompositions on the
/// way), in f64 and in f32.
#[cfg(feature = "mpi")]
#[test]
fn run_over_ranks_matches_one_process() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: [(&str, &[&str]); 5] = [
        (
            "configs/vortex_lattice_small.toml",
            &[
                "--set",
                "cylinder.resolution=60",
                "--set",
                "cylinder.initial_state=\"rigid\"",
                "--set",
                "output.interval=0.005",
                "--set",
                "spin.c_omega=1.0",
                "--steps",
                "400",
            ],
        ),
        (
            "configs/cavity_re100.toml",
            &["--set", "cavity.resolution=40", "--steps", "160"],
        ),
        (
            "configs/rotating_cylinder_small.toml",
            &[
                "--set",
                "cylinder.resolution=40",
                "--steps",
                "400",
                "--set",
                "sph.resort_every=1000000",
            ],
        ),
        (
            "configs/rotating_cylinder_small.toml",
            &[
                "--set",
                "cylinder.resolution=40",
                "--steps",
                "200",
                "--precision",
                "f32",
            ],
        ),
        // periodic, at two threads a rank
        (
            "configs/taylor_green.toml",
            &[
                "--set",
                "taylor_green.resolution=40",
                "--steps",
                "200",
                "--threads",
                "2",
            ],
        ),
    ];
    for (k, (scene, extra)) in cases.iter().enumerate() {
        let threads = if extra.contains(&"--threads") {
            &[][..]
        } else {
            &["--threads", "1"][..]
        };
        let mut args: Vec<&str> = vec!["run", "--quiet", "--set", "output.frame_every=0"];
        args.extend_from_slice(threads);
        args.extend_from_slice(extra);
        let one = tmp.path().join(format!("{k}-one"));
        let out = he4sph()
            .args(&args)
            .arg(root(scene))
            .arg("-o")
            .arg(&one)
            .output()
            .unwrap();
        assert_success(&out);
        let reference = json(one.join("manifest.json"))["final_state_sha256"].clone();
        let metrics = std::fs::read_to_string(one.join("metrics.csv")).unwrap();
        let vortices = std::fs::read_to_string(one.join("vortices.csv")).ok();
        if scene.contains("vortex") {
            // the comparison must see clusters and vortices, not two empty tables
            let t = vortices
                .as_deref()
                .expect("the vortex scene writes vortices.csv");
            let mut lines = t.lines();
            let header: Vec<&str> = lines.next().unwrap().split(',').collect();
            let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
            assert!(rows.len() >= 5, "{} cluster rows", rows.len());
            let col = header
                .iter()
                .position(|c| *c == "vortex")
                .expect("vortices.csv has its vortex column");
            assert!(
                rows.iter().any(|r| r[col] == "1" || r[col] == "true"),
                "no vortex among the clusters"
            );
        }
        for n in [2, 4] {
            let dir = tmp.path().join(format!("{k}-np{n}"));
            let out = mpirun(n, &args)
                .arg(root(scene))
                .arg("-o")
                .arg(&dir)
                .output()
                .expect("mpirun on PATH");
            assert_success(&out);
            let m = json(dir.join("manifest.json"));
            assert_eq!(
                m["final_state_sha256"], reference,
                "{scene} {extra:?} on {n} ranks"
            );
            assert_eq!(m["decomposition"]["ranks"], n);
            assert!(
                m["decomposition"]["halo_particles"].as_u64().unwrap() > 0,
                "{m}"
            );
            assert_eq!(
                std::fs::read_to_string(dir.join("metrics.csv")).unwrap(),
                metrics,
                "{scene} on {n} ranks: metrics.csv"
            );
            assert_eq!(
                std::fs::read_to_string(dir.join("vortices.csv")).ok(),
                vortices,
                "{scene} on {n} ranks: vortices.csv"
            );
        }
    }
}

/// A checkpoint written by 4 ranks holds one process's state: resumed on 1 and on 2 ranks, the
/// run ends on the uninterrupted run's state.
#[cfg(feature = "mpi")]
#[test]
fn checkpoint_on_four_ranks_resumes_on_one_and_two() {
    let tmp = tempfile::tempdir().unwrap();
    let scenes: [(&str, &[&str]); 2] = [
        (
            "configs/rotating_cylinder_small.toml",
            &["--set", "cylinder.resolution=40"],
        ),
        (
            "configs/vortex_lattice_small.toml",
            &[
                "--set",
                "cylinder.resolution=60",
                "--set",
                "cylinder.initial_state=\"rigid\"",
            ],
        ),
    ];
    for (k, (scene, extra)) in scenes.iter().enumerate() {
        let a = tmp.path().join(format!("{k}-four"));
        let mut args = vec![
            "run",
            "--quiet",
            "--threads",
            "1",
            "--set",
            "output.frame_every=0",
            "--set",
            "output.checkpoint_every=100",
            "--steps",
            "300",
        ];
        args.extend_from_slice(extra);
        let out = mpirun(4, &args)
            .arg(root(scene))
            .arg("-o")
            .arg(&a)
            .output()
            .unwrap();
        assert_success(&out);
        let reference = json(a.join("manifest.json"))["final_state_sha256"].clone();
        let vortices = std::fs::read_to_string(a.join("vortices.csv")).ok();
        for (name, ranks) in [("one", 1), ("two", 2)] {
            let d = tmp.path().join(format!("{k}-{name}"));
            copy_dir(&a, &d);
            std::fs::remove_file(d.join("checkpoints/checkpoint_000000000300.bin")).unwrap();
            let out = if ranks == 1 {
                he4sph()
                    .arg("resume")
                    .arg(&d)
                    .arg("--quiet")
                    .output()
                    .unwrap()
            } else {
                mpirun(2, &["resume", "--quiet"]).arg(&d).output().unwrap()
            };
            assert_success(&out);
            let m = json(d.join("manifest.json"));
            assert_eq!(m["steps"], 300);
            assert_eq!(
                m["final_state_sha256"], reference,
                "{scene}: resumed on {ranks} ranks"
            );
            assert_eq!(
                std::fs::read_to_string(d.join("vortices.csv")).ok(),
                vortices,
                "{scene}: vortices.csv resumed on {ranks} ranks"
            );
        }
    }
}

#[cfg(feature = "mpi")]
fn copy_dir(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let t = to.join(e.file_name());
        if e.path().is_dir() {
            copy_dir(&e.path(), &t);
        } else {
            std::fs::copy(e.path(), t).unwrap();
        }
    }
}

/// A rank killed mid-run ends the job (mpirun names the rank and the signal) and the run's last
/// checkpoint resumes, as one process, to the state of a run that was never interrupted.
#[cfg(feature = "mpi")]
#[test]
fn a_killed_rank_ends_the_job_and_the_checkpoint_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("killed");
    let sets = [
        "--set",
        "cylinder.resolution=40",
        "--set",
        "output.frame_every=0",
        "--set",
        "output.checkpoint_every=50",
    ];
    let mut args = vec!["run", "--quiet", "--threads", "1", "--steps", "100000"];
    args.extend_from_slice(&sets);
    let child = mpirun(2, &args)
        .arg(root("configs/rotating_cylinder_small.toml"))
        .arg("-o")
        .arg(&a)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // rank 1 of this job: the he4sph process with this run's directory on its command line and
    // rank 1 in its environment
    let marker = a.to_string_lossy().to_string();
    let rank1 = || -> Option<u32> {
        std::fs::read_dir("/proc").ok()?.flatten().find_map(|e| {
            let pid: u32 = e.file_name().to_string_lossy().parse().ok()?;
            let cmd = std::fs::read(e.path().join("cmdline")).ok()?;
            let cmd = String::from_utf8_lossy(&cmd);
            let env = std::fs::read(e.path().join("environ")).ok()?;
            let env = String::from_utf8_lossy(&env);
            (cmd.contains(&marker)
                && !cmd.starts_with("mpirun")
                && env.split('\0').any(|v| v == "OMPI_COMM_WORLD_RANK=1"))
            .then_some(pid)
        })
    };
    let t0 = std::time::Instant::now();
    let pid = loop {
        assert!(
            t0.elapsed().as_secs() < 120,
            "no second checkpoint or no rank 1"
        );
        std::thread::sleep(std::time::Duration::from_millis(200));
        let checkpoints = std::fs::read_dir(a.join("checkpoints"))
            .map(|d| d.count())
            .unwrap_or(0);
        if let (true, Some(p)) = (checkpoints >= 2, rank1()) {
            break p;
        }
    };
    let killed = std::process::Command::new("kill")
        .args(["-KILL", &pid.to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    // the killed rank could not remove its scratch directory
    let _ = std::fs::remove_dir_all(std::env::temp_dir().join(format!("he4sph-rank1-{pid}")));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("rank 1") || err.contains("signal 9"), "{err}");
    let m = json(a.join("manifest.json"));
    let last = checkpoint_steps(&a)
        .into_iter()
        .max()
        .expect("a checkpoint");
    assert!(last >= 50, "{m}");
    // resume as one process to a step past the last checkpoint, against a run never interrupted
    let until = (last + 30).to_string();
    let out = he4sph()
        .args(["resume", "--quiet", "--steps", &until])
        .arg(&a)
        .output()
        .unwrap();
    assert_success(&out);
    let b = tmp.path().join("whole");
    let mut args = vec!["run", "--quiet", "--threads", "1", "--steps", &until];
    args.extend_from_slice(&sets);
    let out = he4sph()
        .args(&args)
        .arg(root("configs/rotating_cylinder_small.toml"))
        .arg("-o")
        .arg(&b)
        .output()
        .unwrap();
    assert_success(&out);
    assert_eq!(
        json(a.join("manifest.json"))["final_state_sha256"],
        json(b.join("manifest.json"))["final_state_sha256"]
    );
}

#[cfg(feature = "mpi")]
fn checkpoint_steps(dir: &std::path::Path) -> Vec<u64> {
    std::fs::read_dir(dir.join("checkpoints"))
        .unwrap()
        .flatten()
        .filter_map(|e| {
            e.file_name()
                .to_string_lossy()
                .strip_prefix("checkpoint_")
                .and_then(|s| s.strip_suffix(".bin"))
                .and_then(|s| s.parse().ok())
        })
        .collect()
}

/// Over ranks, what is not built or cannot be split is refused with exit 2 before the run
/// directory is made: the `contour` reading of Γ, the vortices' mobility, the GPU backend, more
/// ranks than the domain has cells across.
#[cfg(feature = "mpi")]
#[test]
fn what_cannot_be_split_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: [(&str, &[&str], &str); 4] = [
        (
            "configs/vortex_lattice_small.toml",
            &[
                "--set",
                "cylinder.resolution=40",
                "--set",
                "vortex.circulation=\"contour\"",
            ],
            "contour",
        ),
        (
            "configs/vortex_lattice_small.toml",
            &[
                "--set",
                "cylinder.resolution=40",
                "--set",
                "vortex.mobility=1",
            ],
            "vortex.mobility",
        ),
        (
            "configs/cavity_re100.toml",
            &["--set", "cavity.resolution=20", "--backend", "gpu"],
            "--backend gpu",
        ),
        (
            "configs/cavity_re100.toml",
            &["--set", "cavity.resolution=8"],
            "at most",
        ),
    ];
    for (k, (scene, extra, says)) in cases.iter().enumerate() {
        let dir = tmp.path().join(format!("r{k}"));
        let mut args = vec!["run", "--quiet", "--steps", "5"];
        args.extend_from_slice(extra);
        let n = if k == 3 { 8 } else { 2 };
        let out = mpirun(n, &args)
            .arg(root(scene))
            .arg("-o")
            .arg(&dir)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{scene}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{scene}: {err}");
        assert!(!dir.exists(), "{scene}: made the run directory");
    }
}

/// An error on one rank alone (here a full disk on rank 0, which writes the run: an MPMD launch
/// gives it alone the injected write budget) ended that rank and left the other blocked in the
/// step's next collective, for ever. It now ends the whole job within seconds (MPI_Abort), with
/// the error printed once, naming the rank and the file.
#[cfg(feature = "mpi")]
#[test]
fn an_error_on_one_rank_ends_every_rank() {
    let tmp = tempfile::tempdir().unwrap();
    let out_dir = tmp.path().join("full");
    let bin = env!("CARGO_BIN_EXE_he4sph");
    let scene = root("configs/rotating_cylinder_small.toml");
    let run_args = |v: &mut Vec<String>| {
        v.extend(
            [
                bin,
                "run",
                scene.to_str().unwrap(),
                "-o",
                out_dir.to_str().unwrap(),
                "--quiet",
                "--threads",
                "1",
                "--steps",
                "100000",
                "--set",
                "cylinder.resolution=40",
                "--set",
                "output.frame_every=0",
                "--set",
                "output.interval=1e-4",
            ]
            .map(String::from),
        )
    };
    let mut args: Vec<String> = [
        "--oversubscribe",
        "-np",
        "1",
        "env",
        "HE4SPH_FAIL_WRITES_AFTER_BYTES=60000",
    ]
    .map(String::from)
    .to_vec();
    run_args(&mut args);
    args.extend([":", "-np", "1"].map(String::from));
    run_args(&mut args);
    let mut child = std::process::Command::new("mpirun")
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env_remove("HE4SPH_FAIL_WRITES_AFTER_BYTES")
        .args(&args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let (status, err) = wait_within(
        &mut child,
        120,
        "the job did not end after one rank's error: a rank hangs",
    );
    assert!(!status.success(), "{err}");
    assert!(err.contains("error (rank 0 of 2)"), "{err}");
    assert_eq!(err.matches("error (rank").count(), 1, "printed once: {err}");
    assert!(
        err.contains("No space left") || err.contains("os error 28"),
        "{err}"
    );
}
