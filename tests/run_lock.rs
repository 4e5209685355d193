//! One writer per run directory (issue 15): while one he4sph process writes a run directory,
//! every other writing command (`run`, `run --force`, `resume`, `render`, `video`, `sweep`) exits 2
//! naming the directory and the holder, and changes nothing; a lock held by a process killed with
//! SIGKILL is free at once; a kill at each point of a checkpoint write (fault injection) leaves the
//! previous checkpoint valid, and the resumed run reaches the uninterrupted run's state hash.

mod common;
use common::*;

use std::path::Path;
use std::process::{Child, Command};
use std::time::{Duration, Instant};

const LOCK: &str = "he4sph.lock";

/// The tiny cavity every test here runs (one thread, to leave the machine's cores alone).
const TINY: &[&str] = &[
    "--quiet",
    "--threads",
    "1",
    "--set",
    "cavity.resolution=10",
    "--set",
    "cavity.steady_tolerance=0",
];

fn tiny(extra: &[&str]) -> Vec<String> {
    TINY.iter().chain(extra).map(|s| s.to_string()).collect()
}

fn signal(pid: u32, sig: &str) {
    let ok = Command::new("kill")
        .args([&format!("-{sig}"), &pid.to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill -{sig} {pid}");
}

/// A background he4sph process, continued and killed if the test fails while it is stopped.
struct Holder(Child);

impl Holder {
    fn start(dir: &Path, args: &[String]) -> Holder {
        Holder(
            he4sph()
                .current_dir(dir)
                .args(args)
                .stdout(std::process::Stdio::null())
                .spawn()
                .unwrap(),
        )
    }

    fn pid(&self) -> u32 {
        self.0.id()
    }

    /// Waits until the lock file of `run` names this process (it holds the lock).
    fn wait_for_lock(&mut self, run: &Path) {
        let t0 = Instant::now();
        let me = format!("{}\n", self.pid());
        loop {
            let text = std::fs::read_to_string(run.join(LOCK)).unwrap_or_default();
            if text.starts_with(&me) {
                return;
            }
            assert!(
                self.0.try_wait().unwrap().is_none(),
                "the holder ended before it was seen holding the lock"
            );
            assert!(t0.elapsed() < Duration::from_secs(60), "no lock after 60 s");
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// SIGSTOP, and waits until the process is stopped.
    fn stop(&self) {
        signal(self.pid(), "STOP");
        let stat = format!("/proc/{}/stat", self.pid());
        let t0 = Instant::now();
        loop {
            let s = std::fs::read_to_string(&stat).unwrap_or_default();
            // state is the field after the parenthesised command name
            if s.rsplit_once(") ").is_some_and(|(_, r)| r.starts_with('T')) {
                return;
            }
            assert!(t0.elapsed() < Duration::from_secs(10), "not stopped: {s}");
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

impl Drop for Holder {
    fn drop(&mut self) {
        if self.0.try_wait().ok().flatten().is_none() {
            let _ = Command::new("kill")
                .args(["-CONT", &self.pid().to_string()])
                .status();
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

fn manifest(dir: &Path) -> serde_json::Value {
    json(dir.join("manifest.json"))
}

/// The step of metrics.csv's last row.
fn last_row_step(dir: &Path) -> u64 {
    let m = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    m.lines()
        .last()
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

/// The case, for every writing command: one process resumes R (stopped with SIGSTOP so
/// that it holds the lock for as long as the test needs); each second writer exits 2 naming R and
/// the holder's id and command, and R is byte for byte what it was; continued, the holder ends
/// with a manifest and metrics.csv that agree (the longer run's rows are all there).
#[test]
fn a_second_writer_exits_2_and_changes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::copy(root("configs/cavity_re100.toml"), dir.join("scene.toml")).unwrap();
    let run = dir.join("R");
    let mut args = vec![
        "run".to_string(),
        "scene.toml".into(),
        "-o".into(),
        "R".into(),
    ];
    args.extend(tiny(&["--steps", "200"]));
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    assert_success(&run_in(dir, &a));
    // a frame file for `video` to find (it is refused before ffmpeg would read it)
    std::fs::create_dir(run.join("frames")).unwrap();
    std::fs::write(run.join("frames/species_00000000.png"), b"frame").unwrap();

    let target = 20_000u64;
    let mut holder = Holder::start(
        dir,
        &[
            "resume".into(),
            "R".into(),
            "--quiet".into(),
            "--threads".into(),
            "1".into(),
            "--until".into(),
            "1000".into(),
            "--steps".into(),
            target.to_string(),
        ],
    );
    holder.wait_for_lock(&run);
    holder.stop();
    let pid = holder.pid();
    let before = tree(&run);
    let mut run_force = vec!["run", "scene.toml", "-o", "R", "--force"];
    run_force.extend(TINY);
    let mut run_plain = vec!["run", "scene.toml", "-o", "R"];
    run_plain.extend(TINY);
    let seconds: Vec<(&str, Vec<&str>)> = vec![
        ("run", run_plain),
        ("run --force", run_force),
        ("resume", vec!["resume", "R", "--quiet", "--steps", "300"]),
        ("render", vec!["render", "R", "--field", "speed"]),
        ("video", vec!["video", "R", "--field", "species"]),
        (
            "sweep --force",
            vec![
                "sweep",
                "scene.toml",
                "--grid",
                "cavity.resolution=8",
                "--steps",
                "5",
                "-o",
                "R",
                "--force",
            ],
        ),
    ];
    let mut failures = vec![];
    for (name, args) in &seconds {
        let out = run_in(dir, args);
        let err = String::from_utf8_lossy(&out.stderr);
        let mut wrong = vec![];
        if out.status.code() != Some(2) {
            wrong.push(format!("exit {:?}", out.status.code()));
        }
        for want in [
            format!("R is being written by process {pid}"),
            format!("resume R --quiet --threads 1 --until 1000 --steps {target}"),
        ] {
            if !err.contains(&want) {
                wrong.push(format!("no `{want}`"));
            }
        }
        if tree(&run) != before {
            wrong.push("changed the run directory".into());
        }
        if !wrong.is_empty() {
            failures.push(format!("{name}: {}: {}", wrong.join("; "), err.trim()));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(!dir.join("R/speed.mp4").exists() && !dir.join("R/species.mp4").exists());

    signal(pid, "CONT");
    let status = holder.0.wait().unwrap();
    assert!(status.success(), "the holder: {status}");
    let m = manifest(&run);
    assert_eq!(m["status"], "completed");
    assert_eq!(m["steps"], target);
    assert_eq!(
        last_row_step(&run),
        target,
        "metrics.csv ends where the run ended"
    );
    // released: empty lock file, and a writer gets in
    assert_eq!(std::fs::read(run.join(LOCK)).unwrap(), b"");
    assert_success(&run_in(
        dir,
        &[
            "resume",
            "R",
            "--quiet",
            "--steps",
            &(target + 10).to_string(),
        ],
    ));
    assert_eq!(manifest(&run)["steps"], target + 10);
}

/// A run killed with SIGKILL leaves its id in the lock file, but the lock went with the process:
/// `resume` gets it at once and continues from the last checkpoint to the state of a run that
/// was never killed.
#[test]
fn a_lock_held_by_a_killed_process_is_free_at_once() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let run = dir.join("K");
    let mut args = vec![
        "run".to_string(),
        root("configs/cavity_re100.toml").display().to_string(),
        "-o".into(),
        "K".into(),
    ];
    args.extend(tiny(&[
        "--steps",
        "100000000",
        "--set",
        "output.checkpoint_every=50",
    ]));
    let mut holder = Holder::start(dir, &args);
    holder.wait_for_lock(&run);
    // until its first checkpoint
    let t0 = Instant::now();
    while !run.join("checkpoints/checkpoint_000000000050.bin").exists() {
        assert!(t0.elapsed() < Duration::from_secs(60));
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(holder.0.try_wait().unwrap().is_none(), "still running");
    signal(holder.pid(), "KILL");
    let status = holder.0.wait().unwrap();
    assert!(!status.success());
    let stale = std::fs::read_to_string(run.join(LOCK)).unwrap();
    assert!(
        stale.starts_with(&format!("{}\n", holder.pid())),
        "the dead holder's id stays in the file: {stale:?}"
    );
    let newest = std::fs::read_dir(run.join("checkpoints"))
        .unwrap()
        .filter_map(|e| {
            let n = e.unwrap().file_name().to_string_lossy().into_owned();
            n.strip_prefix("checkpoint_")?
                .strip_suffix(".bin")?
                .parse::<u64>()
                .ok()
        })
        .max()
        .unwrap();
    let end = (newest + 40).to_string();
    let t = Instant::now();
    let out = he4sph()
        .current_dir(dir)
        .args(["resume", "K", "--quiet", "--steps", &end])
        .output()
        .unwrap();
    assert_success(&out);
    assert!(t.elapsed() < Duration::from_secs(30));
    assert_eq!(manifest(&run)["steps"].as_u64(), Some(newest + 40));
    let whole = dir.join("W");
    let mut w = vec!["--steps", &end, "--set", "output.checkpoint_every=50"];
    w.extend(TINY);
    assert_success(&run_scene("configs/cavity_re100.toml", &whole, &w));
    assert_eq!(
        manifest(&run)["final_state_sha256"],
        manifest(&whole)["final_state_sha256"]
    );
    assert_eq!(
        std::fs::read_to_string(run.join("metrics.csv")).unwrap(),
        std::fs::read_to_string(whole.join("metrics.csv")).unwrap()
    );
}

/// The run aborts (fault injection) at `stage` of writing its checkpoint at step 200; the
/// checkpoint at step 100 (or, once renamed, the one at 200) is valid and `resume` takes it,
/// skipping none; resumed to the end, the run has the uninterrupted run's state hash and metrics.
fn killed_during_checkpoint_write(stage: &str) {
    let tmp = tempfile::tempdir().unwrap();
    let flags = tiny(&["--steps", "300", "--set", "output.checkpoint_every=100"]);
    let flags: Vec<&str> = flags.iter().map(String::as_str).collect();
    let whole = tmp.path().join("whole");
    assert_success(&run_scene("configs/cavity_re100.toml", &whole, &flags));

    let run = tmp.path().join("killed");
    let out = he4sph()
        .arg("run")
        .arg(root("configs/cavity_re100.toml"))
        .arg("-o")
        .arg(&run)
        .args(&flags)
        .env("HE4SPH_ABORT_IN_CHECKPOINT", format!("{stage}@200"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        None,
        "{stage}: killed by a signal: {err}"
    );
    assert!(err.contains(&format!("aborting at `{stage}`")), "{err}");
    let ck = run.join("checkpoints");
    let c100 = ck.join("checkpoint_000000000100.bin");
    let c200 = ck.join("checkpoint_000000000200.bin");
    let tmp200 = ck.join("checkpoint_000000000200.bin.tmp");
    assert!(he4sph::output::checkpoint::read(&c100).is_ok(), "{stage}");
    let from = if stage == "renamed" {
        assert!(c200.exists() && !tmp200.exists(), "{stage}");
        200
    } else {
        assert!(!c200.exists() && tmp200.exists(), "{stage}");
        let full = std::fs::metadata(&c100).unwrap().len();
        let part = std::fs::metadata(&tmp200).unwrap().len();
        assert_eq!(
            part < full,
            stage == "partial",
            "{stage}: {part} of {full} bytes"
        );
        100
    };
    assert_eq!(manifest(&run)["status"], "running");

    let out = he4sph()
        .arg("resume")
        .arg(&run)
        .arg("--quiet")
        .output()
        .unwrap();
    assert_success(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("checkpoint_{from:012}.bin (step {from}")),
        "{stage}: {err}"
    );
    assert!(!err.contains("skipping"), "{stage}: {err}");
    assert!(!tmp200.exists(), "{stage}: the leftover is removed");
    assert_eq!(manifest(&run)["status"], "completed");
    assert_eq!(
        manifest(&run)["final_state_sha256"],
        manifest(&whole)["final_state_sha256"],
        "{stage}"
    );
    assert_eq!(
        std::fs::read_to_string(run.join("metrics.csv")).unwrap(),
        std::fs::read_to_string(whole.join("metrics.csv")).unwrap(),
        "{stage}"
    );
}

#[test]
fn killed_with_the_checkpoint_half_written() {
    killed_during_checkpoint_write("partial");
}

#[test]
fn killed_with_the_checkpoint_written_not_fsynced() {
    killed_during_checkpoint_write("written");
}

#[test]
fn killed_with_the_checkpoint_fsynced_not_renamed() {
    killed_during_checkpoint_write("synced");
}

#[test]
fn killed_with_the_checkpoint_renamed_not_pruned() {
    killed_during_checkpoint_write("renamed");
}
