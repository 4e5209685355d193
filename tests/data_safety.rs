//! Issue 32, one regression test a finding: what lost a user's files, what a refused command
//! changed on disk, and what never ended. Each failed on the main of commit fe56c12 and passes
//! now. (The one-line refusals are rows of bad_input.rs's corpus.)

mod common;
use common::*;

use std::path::Path;

/// A Taylor–Green run of 16 across, `steps` steps (0: to its end time), a checkpoint every `every` steps and a row of
/// metrics.csv every step.
fn tg_run(dir: &Path, steps: &str, every: &str, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["--quiet", "--set", "taylor_green.resolution=16"];
    if steps != "0" {
        args.extend(["--steps", steps]);
    }
    args.push("--set");
    let every = format!("output.checkpoint_every={every}");
    args.push(&every);
    args.extend(["--set", "output.interval=1e-4"]);
    args.extend_from_slice(extra);
    run_scene("configs/taylor_green.toml", dir, &args)
}

fn resume(dir: &Path, extra: &[&str]) -> std::process::Output {
    he4sph()
        .arg("resume")
        .arg(dir)
        .arg("--quiet")
        .args(extra)
        .output()
        .expect("start he4sph")
}

fn hash(dir: &Path) -> serde_json::Value {
    json(dir.join("manifest.json"))["final_state_sha256"].clone()
}

fn checkpoint(dir: &Path, step: u64) -> std::path::PathBuf {
    dir.join(format!("checkpoints/checkpoint_{step:012}.bin"))
}

/// With `output.checkpoint_keep = 1` and a corrupt checkpoint at a higher step, `resume` wrote a
/// valid checkpoint and then pruned it by file name, keeping the corrupt one: the next resume
/// found no valid checkpoint. Pruning now counts valid checkpoints only.
#[test]
fn pruning_never_removes_the_only_valid_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    assert_success(&tg_run(
        &a,
        "40",
        "20",
        &["--set", "output.checkpoint_keep=2"],
    ));
    let reference = hash(&a);
    let newest = checkpoint(&a, 40);
    let bytes = std::fs::read(&newest).unwrap();
    std::fs::write(&newest, &bytes[..bytes.len() / 2]).unwrap();
    let text = std::fs::read_to_string(a.join("scene.toml")).unwrap();
    assert!(text.contains("checkpoint_keep = 2"), "{text}");
    std::fs::write(
        a.join("scene.toml"),
        text.replace("checkpoint_keep = 2", "checkpoint_keep = 1"),
    )
    .unwrap();
    // from 20 (40 is corrupt) to 30: the checkpoint at 30 must survive the pruning
    assert_success(&resume(&a, &["--steps", "30"]));
    assert!(
        checkpoint(&a, 30).is_file(),
        "the valid checkpoint was pruned"
    );
    assert!(
        !checkpoint(&a, 20).exists(),
        "keep = 1 keeps only the newest valid"
    );
    assert!(
        newest.is_file(),
        "the corrupt one above is left for resume to report"
    );
    // and the run goes on from it to the hash of the uninterrupted run
    assert_success(&resume(&a, &["--steps", "40"]));
    assert_eq!(hash(&a), reference);
}

/// metrics.csv is appended without fsync and the checkpoint is fsynced, so after a crash the table
/// may end before the newest checkpoint's rows. Resume refused then, though an older checkpoint
/// that the table still covers was there; it now resumes from that one, to the same state and
/// rows as the uninterrupted run.
#[test]
fn resume_falls_back_to_the_newest_checkpoint_the_tables_cover() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    let b = tmp.path().join("b");
    assert_success(&tg_run(&a, "60", "20", &[]));
    assert_success(&tg_run(&b, "60", "20", &[]));
    let reference = std::fs::read_to_string(a.join("metrics.csv")).unwrap();
    // b crashed just after its checkpoint at 60 reached the disk, with two rows of metrics.csv
    // and the end of a third still in the page cache
    let rows: Vec<&str> = reference.lines().collect();
    let cut = rows.len() - 2;
    let mut text = rows[..cut].join("\n");
    text.push('\n');
    text.push_str(&rows[cut][..rows[cut].len() / 2]);
    std::fs::write(b.join("metrics.csv"), text).unwrap();
    std::fs::remove_file(b.join("manifest.json")).unwrap();
    let out = resume(&b, &[]);
    assert_success(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("not resuming from") && err.contains("checkpoint_000000000060"),
        "{err}"
    );
    assert!(err.contains("checkpoint_000000000040"), "{err}");
    assert_eq!(hash(&b), hash(&a));
    assert_eq!(
        std::fs::read_to_string(b.join("metrics.csv")).unwrap(),
        reference
    );
}

/// A resume refused because timing.csv is short had already rewritten scene.toml and cut
/// metrics.csv. Now every check comes first: the refusal leaves every file as it was.
#[test]
fn a_refused_resume_changes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    assert_success(&tg_run(&a, "40", "20", &[]));
    std::fs::write(a.join("timing.csv"), "step\n").unwrap();
    let before = tree(&a);
    let out = resume(&a, &["--until", "1.0", "--steps", "100"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("timing.csv"), "{err}");
    assert_eq!(tree(&a), before, "the refused resume changed the run");
}

/// `resume --steps 1` on a run of 40 steps "completed" at once and stored `max_steps = 1`, so that
/// a later `resume --until` never advanced. It is refused now (nothing changed), and a later
/// extension works.
#[test]
fn resume_steps_below_the_run_is_refused_and_extension_still_works() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    assert_success(&tg_run(&a, "40", "20", &[]));
    let before = tree(&a);
    let out = resume(&a, &["--steps", "1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("at step 40 already"));
    assert_eq!(tree(&a), before);
    let out = resume(&a, &["--steps", "50"]);
    assert_success(&out);
    assert_eq!(json(a.join("manifest.json"))["steps"], 50);
}

/// `--force` emptied a directory that held no run (a folder holding only thesis.tex lost it),
/// and emptied an existing run before a later check refused the command.
#[test]
fn force_deletes_only_runs_and_only_after_every_check() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::create_dir(d.join("thesis")).unwrap();
    std::fs::write(d.join("thesis/thesis.tex"), "years of work").unwrap();
    let out = tg_run(&d.join("thesis"), "10", "0", &["--force"]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        std::fs::read_to_string(d.join("thesis/thesis.tex")).unwrap(),
        "years of work"
    );
    let run = d.join("run");
    assert_success(&tg_run(&run, "10", "0", &[]));
    let before = tree(&run);
    // a check after the directory's (the Rerun recording's) refuses: the run is kept whole
    let out = tg_run(
        &run,
        "10",
        "0",
        &[
            "--force",
            "--rerun-save",
            run.join("metrics.csv").to_str().unwrap(),
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(tree(&run), before);
    // and a run is replaced by --force
    assert_success(&tg_run(&run, "20", "0", &["--force"]));
    assert_eq!(json(run.join("manifest.json"))["steps"], 20);
}

/// `count --results` inside a run wrote without the run's lock: a run writing the directory
/// now refuses it, naming the holder, and the table is written once the lock is free.
#[test]
fn count_into_a_run_takes_its_lock() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    assert_success(&tg_run(&run, "10", "0", &[]));
    let png = tmp.path().join("blob.png");
    let mut px = vec![0u8; 16 * 16 * 3];
    for y in 4..9 {
        for x in 4..9 {
            px[(y * 16 + x) * 3..][..3].copy_from_slice(&[255, 255, 255]);
        }
    }
    write_rgb(&png, 16, 16, &px);
    let table = run.join("counts.csv");
    let count = || {
        he4sph()
            .args(["count", "--dark", "--results"])
            .arg(&table)
            .arg(&png)
            .output()
            .unwrap()
    };
    let lock = he4sph::output::lock::RunLock::acquire(&run).unwrap();
    let out = count();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("being written by"), "{err}");
    assert!(!table.exists());
    drop(lock);
    assert_success(&count());
    assert!(std::fs::read_to_string(&table).unwrap().lines().count() == 2);
}

/// ffmpeg was started with the terminal's standard input: in a shell loop
/// (`while read ...; do he4sph video ...; done < list`) it swallowed the rest of the list.
#[test]
fn video_leaves_standard_input_alone() {
    if std::process::Command::new("ffmpeg")
        .arg("-version")
        .output()
        .is_err()
    {
        assert!(std::env::var_os("CI").is_none(), "CI needs ffmpeg");
        eprintln!("skipped: no ffmpeg");
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    assert_success(&tg_run(&run, "10", "0", &[]));
    std::fs::create_dir(run.join("frames")).unwrap();
    for k in 0..3u64 {
        let px: Vec<u8> = (0..16 * 16 * 3)
            .map(|i| (i as u64 * (k + 1) % 251) as u8)
            .collect();
        write_rgb(&run.join(format!("frames/species_{k:08}.png")), 16, 16, &px);
    }
    let script = format!(
        "while read name; do {} video {} -o {}/$name.mp4 >/dev/null || exit 1; done",
        env!("CARGO_BIN_EXE_he4sph"),
        run.display(),
        tmp.path().display()
    );
    let mut child = std::process::Command::new("bash")
        .args(["-c", &script])
        .stdin(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    use std::io::Write;
    child
        .stdin
        .take()
        .unwrap()
        .write_all(b"one\ntwo\nthree\n")
        .unwrap();
    assert!(child.wait().unwrap().success());
    for name in ["one", "two", "three"] {
        assert!(
            tmp.path().join(format!("{name}.mp4")).is_file(),
            "{name}.mp4: the loop's input was swallowed"
        );
    }
}

/// `output.interval = 1e-300`: the row loop never ended and SIGTERM did not stop it. Refused
/// before anything is written now (`output.row_limit`); a scene of 1e13 steps likewise
/// (`run.step_limit`), and raising the limit lets a long run start.
#[test]
fn endless_runs_are_refused_and_the_limits_can_be_raised() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tg_run(
        &tmp.path().join("rows"),
        "10",
        "0",
        &["--set", "output.interval=1e-300"],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(!tmp.path().join("rows").exists());
    let out = tg_run(
        &tmp.path().join("safe"),
        "0",
        "0",
        &["--set", "run.safety=1e-9"],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("run.step_limit"), "{err}");
    // --steps bounds the run, so the estimate no longer refuses it
    let out = tg_run(
        &tmp.path().join("bounded"),
        "5",
        "0",
        &["--set", "run.safety=1e-9"],
    );
    assert_success(&out);
    // the limit is a key: about 60 steps are refused under a limit of 10 and run under 100
    let short = ["--set", "run.end_time=0.01", "--set", "run.safety=0.1"];
    let limited = [&short[..], &["--set", "run.step_limit=10"]].concat();
    let out = tg_run(&tmp.path().join("limited"), "0", "0", &limited);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("`run.step_limit` is 1e1"), "{err}");
    let raised = [&short[..], &["--set", "run.step_limit=100"]].concat();
    assert_success(&tg_run(&tmp.path().join("raised"), "0", "0", &raised));
}

/// SIGTERM to a `sweep` killed the sweep and left its running point going on alone, and with a
/// signal handler it would have started the next point. It is now passed on to the running
/// point, which checkpoints and stops as a run does; the sweep writes its row and stops with
/// exit 143, starting no other point.
#[test]
fn sigterm_stops_a_sweep_and_its_running_point() {
    let tmp = tempfile::tempdir().unwrap();
    let sw = tmp.path().join("sw");
    let mut child = he4sph()
        .arg("sweep")
        .arg(root("configs/taylor_green.toml"))
        .args([
            "--grid",
            "taylor_green.resolution=40,41,42",
            "--set",
            "run.end_time=100",
            "--set",
            "output.interval=1",
            "-o",
        ])
        .arg(&sw)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while !sw.join("point000/metrics.csv").is_file() {
        assert!(t0.elapsed().as_secs() < 60, "the first point never started");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(500));
    // SAFETY: kill(2) on the child this test started
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGTERM);
    }
    let (status, err) = wait_within(&mut child, 30, "the sweep ignored SIGTERM");
    assert_eq!(status.code(), Some(143), "{err}");
    assert!(err.contains("stopped by SIGTERM"), "{err}");
    assert_eq!(
        json(sw.join("point000/manifest.json"))["status"],
        "interrupted"
    );
    assert!(
        !sw.join("point001").exists(),
        "a point started after SIGTERM"
    );
    let csv = std::fs::read_to_string(sw.join("sweep.csv")).unwrap();
    assert!(
        csv.lines().nth(1).is_some_and(|l| l.contains("exit-143")),
        "{csv}"
    );
}
