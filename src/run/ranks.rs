//! MPI ranks, behind the `mpi` cargo feature (rsmpi over the system's MPI library). What uses them
//! today: `sweep` under `mpirun` spreads its points over the ranks (point k on rank k mod size,
//! each as its own `run` process) and rank 0 writes the same `sweep.csv` as one process does;
//! `calibrate` runs its two first values on ranks 0 and 1 at once, then goes on on rank 0.
//! One scene split over ranks (domain decomposition) is not built: `run` under a launcher with more
//! than one rank is refused with exit 2, as is any use of ranks in a build without the feature.

use crate::error::{Error, Result};

/// The job size a launcher announced in the environment (OpenMPI, MPICH/Hydra, PMIx), without
/// initialising MPI: None outside a launcher.
pub fn launcher_size() -> Option<u32> {
    ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE"]
        .iter()
        .find_map(|k| std::env::var(k).ok().and_then(|v| v.trim().parse().ok()))
}

/// Removes the launcher's variables from a child's environment, so that a `run` started by a
/// rank is an ordinary single process.
pub fn strip_launcher_env(cmd: &mut std::process::Command) {
    for (k, _) in std::env::vars_os() {
        let k = k.to_string_lossy().to_string();
        if ["OMPI_", "PMI_", "PMIX_", "MPI_LOCALNRANKS", "HYDRA_"]
            .iter()
            .any(|p| k.starts_with(p))
        {
            cmd.env_remove(&k);
        }
    }
}

/// Refuses `he4sph run` (and `resume`) started as several ranks (exit 2).
pub fn refuse_multi_rank_run() -> Result<()> {
    match launcher_size() {
        Some(n) if n > 1 => Err(Error::Refused(format!(
            "he4sph run was started as {n} MPI ranks, but one scene over several ranks (domain decomposition) is not built yet; run it as one process (its threads: --threads), or spread the points of a sweep over ranks with `mpirun -np {n} he4sph sweep ...`{}",
            if cfg!(feature = "mpi") {
                ""
            } else {
                " (that needs a build with MPI: `cargo build --release --features mpi`, with libopenmpi-dev, openmpi-bin and libclang-dev installed)"
            }
        ))),
        _ => Ok(()),
    }
}

/// This process's place in the job: rank and size (0 and 1 outside a launcher).
pub struct Ranks {
    pub rank: usize,
    pub size: usize,
    #[cfg(feature = "mpi")]
    universe: Option<mpi::environment::Universe>,
}

impl Ranks {
    /// Joins the MPI job when started by a launcher with more than one rank; refuses (exit 2)
    /// when this build has no MPI.
    pub fn init() -> Result<Ranks> {
        let size = launcher_size().unwrap_or(1);
        if size <= 1 {
            return Ok(Ranks {
                rank: 0,
                size: 1,
                #[cfg(feature = "mpi")]
                universe: None,
            });
        }
        #[cfg(feature = "mpi")]
        {
            use mpi::topology::Communicator;
            let universe = mpi::initialize()
                .ok_or_else(|| Error::Other("MPI was initialised twice in this process".into()))?;
            let world = universe.world();
            Ok(Ranks {
                rank: world.rank() as usize,
                size: world.size() as usize,
                universe: Some(universe),
            })
        }
        #[cfg(not(feature = "mpi"))]
        Err(Error::Refused(format!(
            "started as {size} MPI ranks, but this build has no MPI; rebuild with `cargo build --release --features mpi` (Debian/Ubuntu: apt-get install -y libopenmpi-dev openmpi-bin libclang-dev), or run as one process"
        )))
    }

    /// Waits for every rank.
    pub fn barrier(&self) {
        #[cfg(feature = "mpi")]
        if let Some(u) = &self.universe {
            use mpi::collective::CommunicatorCollectives;
            u.world().barrier();
        }
    }

    /// Each rank's `mine` (one value a point, i32::MIN where the point is another rank's) merged
    /// on rank 0 (None on the others).
    pub fn merge_at_root(&self, mine: &[i32]) -> Option<Vec<i32>> {
        #[cfg(feature = "mpi")]
        if let Some(u) = &self.universe {
            use mpi::collective::Root;
            use mpi::topology::Communicator;
            let world = u.world();
            let root = world.process_at_rank(0);
            if self.rank == 0 {
                let mut all = vec![i32::MIN; mine.len() * self.size];
                root.gather_into_root(mine, &mut all[..]);
                let mut merged = vec![i32::MIN; mine.len()];
                for part in all.chunks(mine.len().max(1)) {
                    for (m, &v) in merged.iter_mut().zip(part) {
                        *m = (*m).max(v);
                    }
                }
                return Some(merged);
            }
            root.gather_into(mine);
            return None;
        }
        Some(mine.to_vec())
    }
}
