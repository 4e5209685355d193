//! ParaView output: one VTK XML UnstructuredGrid (`.vtu`, ASCII) per snapshot under `vtk/`, with
//! every particle a vertex cell, and a `particles.pvd` collection that orders them in time.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::write_atomic;
use crate::error::Result;
use crate::sph::state::Snapshot;

/// Directory of the snapshots.
pub fn dir(run: &Path) -> PathBuf {
    run.join("vtk")
}

fn file_name(step: u64) -> String {
    format!("particles_{step:012}.vtu")
}

fn data_array(
    out: &mut String,
    name: &str,
    ty: &str,
    comps: usize,
    values: impl Iterator<Item = String>,
) {
    let _ = writeln!(
        out,
        r#"        <DataArray type="{ty}" Name="{name}" NumberOfComponents="{comps}" format="ascii">"#
    );
    out.push_str("          ");
    for (k, v) in values.enumerate() {
        if k > 0 {
            out.push(' ');
        }
        out.push_str(&v);
    }
    out.push_str("\n        </DataArray>\n");
}

/// The `.vtu` text of a snapshot (positions, velocity, pressure, density, kind, id).
pub fn vtu(s: &Snapshot) -> String {
    let n = s.x.len();
    let mut out = String::with_capacity(n * 120);
    out.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <UnstructuredGrid>\n");
    let _ = writeln!(
        out,
        r#"    <Piece NumberOfPoints="{n}" NumberOfCells="{n}">"#
    );
    out.push_str("      <PointData Scalars=\"pressure\" Vectors=\"velocity\">\n");
    data_array(
        &mut out,
        "velocity",
        "Float64",
        3,
        (0..n).map(|k| format!("{:e} {:e} 0", s.vx[k], s.vy[k])),
    );
    data_array(
        &mut out,
        "pressure",
        "Float64",
        1,
        s.p.iter().map(|v| format!("{v:e}")),
    );
    data_array(
        &mut out,
        "density",
        "Float64",
        1,
        s.rho.iter().map(|v| format!("{v:e}")),
    );
    data_array(
        &mut out,
        "kind",
        "Int32",
        1,
        s.kind.iter().map(|k| (*k as u8).to_string()),
    );
    data_array(&mut out, "id", "Int32", 1, (0..n).map(|k| k.to_string()));
    out.push_str("      </PointData>\n      <Points>\n");
    data_array(
        &mut out,
        "Points",
        "Float64",
        3,
        (0..n).map(|k| format!("{:e} {:e} 0", s.x[k], s.y[k])),
    );
    out.push_str("      </Points>\n      <Cells>\n");
    data_array(
        &mut out,
        "connectivity",
        "Int64",
        1,
        (0..n).map(|k| k.to_string()),
    );
    data_array(
        &mut out,
        "offsets",
        "Int64",
        1,
        (1..=n).map(|k| k.to_string()),
    );
    data_array(
        &mut out,
        "types",
        "UInt8",
        1,
        (0..n).map(|_| "1".to_string()),
    );
    out.push_str("      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
    out
}

/// The snapshots of a run and their times, from `particles.pvd` (empty when absent).
fn read_collection(run: &Path) -> Vec<(u64, f64)> {
    let Ok(text) = std::fs::read_to_string(run.join("particles.pvd")) else {
        return vec![];
    };
    text.lines()
        .filter_map(|l| {
            let t = l
                .split("timestep=\"")
                .nth(1)?
                .split('"')
                .next()?
                .parse()
                .ok()?;
            let f = l
                .split("file=\"vtk/particles_")
                .nth(1)?
                .split('.')
                .next()?
                .parse()
                .ok()?;
            Some((f, t))
        })
        .collect()
}

fn write_collection(run: &Path, entries: &[(u64, f64)]) -> Result<()> {
    let mut out = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n  <Collection>\n",
    );
    for (step, t) in entries {
        let _ = writeln!(
            out,
            r#"    <DataSet timestep="{t:e}" part="0" file="vtk/{}"/>"#,
            file_name(*step)
        );
    }
    out.push_str("  </Collection>\n</VTKFile>\n");
    write_atomic(&run.join("particles.pvd"), out.as_bytes())
}

/// Writes the snapshot of `step` and adds it to the collection.
pub fn write(run: &Path, step: u64, time: f64, s: &Snapshot) -> Result<()> {
    let d = dir(run);
    std::fs::create_dir_all(&d).map_err(crate::error::Error::io(&d))?;
    write_atomic(&d.join(file_name(step)), vtu(s).as_bytes())?;
    let mut entries = read_collection(run);
    entries.retain(|(s, _)| *s != step);
    entries.push((step, time));
    write_collection(run, &entries)
}

/// Drops the snapshots whose step `keep` refuses, files and collection entries both; the
/// caller's schedule says which a resumed run keeps.
pub fn retain(run: &Path, keep: impl Fn(u64) -> bool) -> Result<()> {
    let entries = read_collection(run);
    if entries.is_empty() {
        return Ok(());
    }
    for (s, _) in entries.iter().filter(|(s, _)| !keep(*s)) {
        let _ = std::fs::remove_file(dir(run).join(file_name(*s)));
    }
    let kept: Vec<(u64, f64)> = entries.into_iter().filter(|(s, _)| keep(*s)).collect();
    write_collection(run, &kept)
}
