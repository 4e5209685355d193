//! MPI (issue 13, first part): `sweep` under `mpirun` spreads its points over the ranks and writes
//! the same table and the same runs as one process; `run` started as several ranks, and any use of
//! ranks in a build without the `mpi` feature, are refused with exit 2 saying what to do.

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

/// `he4sph run` under a launcher of two ranks (its environment, without mpirun) is refused, and
/// `sweep` too in a build without MPI, each naming what to do.
#[test]
fn several_ranks_are_refused_with_what_to_do() {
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
    if !cfg!(feature = "mpi") {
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
}

/// `mpirun -np 2` and `-np 4 --oversubscribe` run a sweep's points on the ranks and write the same
/// sweep.csv (timing columns aside) and the same final states as one process.
#[cfg(feature = "mpi")]
#[test]
fn sweep_over_ranks_matches_one_process() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = |dir: &std::path::Path, ranks: Option<u32>| {
        let mut cmd = match ranks {
            Some(n) => {
                let mut c = std::process::Command::new("mpirun");
                c.env("OMPI_ALLOW_RUN_AS_ROOT", "1")
                    .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
                    .args(["-np", &n.to_string(), "--oversubscribe"])
                    .arg(env!("CARGO_BIN_EXE_he4sph"));
                c
            }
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
        let mut cmd = if ranks {
            let mut c = std::process::Command::new("mpirun");
            c.env("OMPI_ALLOW_RUN_AS_ROOT", "1")
                .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
                .args(["-np", "2", "--oversubscribe"])
                .arg(env!("CARGO_BIN_EXE_he4sph"));
            c
        } else {
            he4sph()
        };
        let out = cmd
            .arg("calibrate")
            .arg(root("configs/vortex_lattice_small.toml"))
            .args(["--c-omega", "0.05,0.1"])
            .args([
                "--set",
                "cylinder.resolution=40",
                "--set",
                "output.interval=0.05",
            ])
            .args([
                "--set",
                "output.frame_every=0",
                "--set",
                "run.end_time=0.3",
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
    assert_eq!(rows1.len(), 3, "{rows1:?}");
    assert_eq!(rows2, rows1);
    // the one-process exit code (2 when the two plateaus are equal), or mpirun's report of it
    assert_eq!(code1 == Some(0), code2 == Some(0), "{code1:?} {code2:?}");
}
