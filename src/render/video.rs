//! `he4sph video`: a run's frames of one field, in step order, encoded with ffmpeg (libx264,
//! yuv420p) into an mp4. The movie is written under a temporary name and renamed when complete.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::error::{Error, Result};
use crate::output::lock::RunLock;

/// The frames of `field` in `dir/frames`, sorted by step.
pub fn frames_of(dir: &Path, field: &str) -> Result<Vec<(u64, PathBuf)>> {
    let frames = dir.join("frames");
    let rd = std::fs::read_dir(&frames).map_err(|e| {
        Error::Refused(format!(
            "{}: no frames directory ({e}); run the scene with `output.frame_every` > 0",
            frames.display()
        ))
    })?;
    let prefix = format!("{field}_");
    let mut v: Vec<(u64, PathBuf)> = rd
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let step = name
                .strip_prefix(&prefix)?
                .strip_suffix(".png")?
                .parse()
                .ok()?;
            Some((step, e.path()))
        })
        .collect();
    v.sort();
    Ok(v)
}

fn ffmpeg_missing(e: std::io::Error) -> Error {
    Error::Refused(format!(
        "cannot start ffmpeg ({e}); install it (Debian/Ubuntu: `apt-get install -y ffmpeg`) and retry"
    ))
}

/// The frames of `field`, refused (exit 2) when there are none.
fn some_frames_of(dir: &Path, field: &str) -> Result<Vec<(u64, PathBuf)>> {
    let frames = frames_of(dir, field)?;
    if frames.is_empty() {
        return Err(Error::Refused(format!(
            "{}: no `{field}_STEP.png` frames; fields are named as in `output.fields`",
            dir.join("frames").display()
        )));
    }
    Ok(frames)
}

/// Encodes the frames into `out` (default `dir/FIELD.mp4`); returns the path and frame count.
/// The run directory is locked for the encoding (a run or `render` writing it is refused), after
/// the checks that write nothing.
pub fn encode(dir: &Path, field: &str, fps: u32, out: Option<&Path>) -> Result<(PathBuf, usize)> {
    if fps == 0 || fps > 240 {
        return Err(Error::Refused(format!("--fps {fps}: allowed 1 to 240")));
    }
    some_frames_of(dir, field)?;
    let out = out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| dir.join(format!("{field}.mp4")));
    // ffmpeg reads a numbered sequence: link the frames as 000000.png, 000001.png, ... in a
    // scratch directory beside the output.
    crate::output::require_parent("-o", &out, "create it first or choose another -o")?;
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if out.is_dir() {
        return Err(Error::Refused(format!(
            "-o {}: is a directory; name the movie file, e.g. {}",
            out.display(),
            out.join(format!("{field}.mp4")).display()
        )));
    }
    let _lock = RunLock::acquire(dir)?;
    // a movie written into another run takes that run's lock too
    let _out_lock = crate::output::lock::lock_outputs(&[("-o", &out)], &[], Some(dir))?;
    // listed again under the lock: a run that held it may have cut frames back
    let frames = some_frames_of(dir, field)?;
    let scratch = tempdir_in(parent)?;
    for (k, (_, p)) in frames.iter().enumerate() {
        let link = scratch.join(format!("{k:06}.png"));
        let target = std::fs::canonicalize(p).map_err(Error::io(p))?;
        std::os::unix::fs::symlink(&target, &link).map_err(Error::io(&link))?;
    }
    let tmp = out.with_extension("partial.mp4");
    let status = Command::new("ffmpeg")
        .args(["-hide_banner", "-loglevel", "error", "-y", "-framerate"])
        .arg(fps.to_string())
        .arg("-i")
        .arg(scratch.join("%06d.png"))
        .args([
            "-vf",
            "pad=ceil(iw/2)*2:ceil(ih/2)*2",
            "-c:v",
            "libx264",
            "-pix_fmt",
            "yuv420p",
            "-movflags",
            "+faststart",
        ])
        .arg(&tmp)
        // ffmpeg reads commands from its standard input: in a shell loop it would swallow the
        // rest of the loop's input
        .stdin(std::process::Stdio::null())
        .status();
    let _ = std::fs::remove_dir_all(&scratch);
    let status = status.map_err(ffmpeg_missing)?;
    if !status.success() {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::Other(format!(
            "ffmpeg failed ({status}) encoding {} frames of `{field}` into {}",
            frames.len(),
            out.display()
        )));
    }
    std::fs::rename(&tmp, &out).map_err(Error::io(&out))?;
    println!(
        "{}: {} frames of `{field}` at {fps} fps",
        out.display(),
        frames.len()
    );
    Ok((out, frames.len()))
}

fn tempdir_in(parent: &Path) -> Result<PathBuf> {
    let d = parent.join(format!(".he4sph-video-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).map_err(Error::io(&d))?;
    Ok(d)
}
