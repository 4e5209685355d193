//! MPI ranks, behind the `mpi` cargo feature (rsmpi over the system's MPI library). What uses them
//! today: `sweep` under `mpirun` spreads its points over the ranks (point k on rank k mod size,
//! each as its own `run` process) and rank 0 writes the same `sweep.csv` as one process does;
//! `calibrate` runs its two first values on ranks 0 and 1 at once, then goes on on rank 0.
//! `run` and `resume` under a launcher split one scene over the ranks (`backend::domain`); any use of
//! ranks in a build without the feature is refused with exit 2.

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

/// The ranks one scene runs over (`run` and `resume` under a launcher): joined once per process.
static SCENE: std::sync::OnceLock<&'static Ranks> = std::sync::OnceLock::new();

/// Joins the job when `run` or `resume` was started as several ranks: the scene is then split
/// over them (`backend::domain`). None for one process; refused (exit 2) in a build without MPI.
pub fn for_scene() -> Result<Option<&'static Ranks>> {
    match launcher_size() {
        Some(n) if n > 1 => {
            if !cfg!(feature = "mpi") {
                return Err(Error::Refused(format!(
                    "he4sph run was started as {n} MPI ranks, but this build has no MPI: rebuild with `cargo build --release --features mpi` (with libopenmpi-dev, openmpi-bin and libclang-dev installed) to split the scene over the ranks, or run it as one process (its threads: --threads); `mpirun -np {n} he4sph sweep ...` spreads a sweep's points"
                )));
            }
            if let Some(r) = SCENE.get() {
                return Ok(Some(*r));
            }
            let r: &'static Ranks = Box::leak(Box::new(Ranks::init()?));
            let r = *SCENE.get_or_init(|| r);
            Ok((r.size > 1).then_some(r))
        }
        _ => Ok(None),
    }
}

/// Ends this process's part of a scene's MPI job (MPI_Finalize), once its command is done; does
/// nothing outside one.
pub fn finish() {
    #[cfg(feature = "mpi")]
    if SCENE.get().is_some() {
        // the scene's ranks live to the end of the process, so their universe is never dropped
        // (which would finalize): finalize here, after the last collective
        unsafe {
            mpi::ffi::MPI_Finalize();
        }
    }
}

/// Ends every rank of this process's scene job at once (MPI_Abort) with exit `code`, so that an
/// error on one rank never leaves the others blocked in a collective; outside a job it only
/// exits.
pub fn abort(code: u8) -> ! {
    #[cfg(feature = "mpi")]
    if let Some(u) = SCENE.get().and_then(|r| r.universe.as_ref()) {
        use mpi::topology::Communicator;
        u.world().abort(code as i32);
    }
    std::process::exit(code as i32)
}

/// Whether this process writes a scene's outputs: one process, or rank 0 of a scene's ranks.
pub fn is_root() -> bool {
    scene_ranks().is_none_or(|r| r.rank == 0)
}

/// The ranks this process's scene is split over, once `for_scene` joined them.
pub fn scene_ranks() -> Option<&'static Ranks> {
    SCENE.get().copied().filter(|r| r.size > 1)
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
            // serialised: the collectives run on a worker of the rayon pool, one at a time
            let (universe, _) = mpi::initialize_with_threading(mpi::Threading::Serialized)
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

    /// Runs `f` on rank 0 alone and lets every rank know how it went, in place of a barrier: an
    /// error on rank 0 is returned there, and the other ranks stop too (instead of waiting for
    /// rank 0 in the next collective). Returns rank 0's value (None elsewhere).
    pub fn agree_at_root<T>(&self, f: impl FnOnce() -> Result<T>, what: &str) -> Result<Option<T>> {
        let mine = (self.rank == 0).then(f);
        let mut failed = [if matches!(mine, Some(Err(_))) {
            1.0
        } else {
            0.0
        }];
        self.max_f64(&mut failed);
        match mine {
            Some(r) => r.map(Some),
            None if failed[0] > 0.0 => Err(Error::Refused(format!(
                "rank 0 could not start {what} (its message says why)"
            ))),
            None => Ok(None),
        }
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

    /// Every rank's `mine`, concatenated in rank order, on every rank (an all-gather of
    /// varying counts).
    pub fn all_gather_f64(&self, mine: &[f64]) -> Vec<f64> {
        #[cfg(feature = "mpi")]
        if let Some(u) = &self.universe {
            use mpi::collective::CommunicatorCollectives;
            let world = u.world();
            let count = mine.len() as mpi::Count;
            let mut counts = vec![0 as mpi::Count; self.size];
            world.all_gather_into(&count, &mut counts[..]);
            let displs: Vec<mpi::Count> = counts
                .iter()
                .scan(0, |acc, &c| {
                    let d = *acc;
                    *acc += c;
                    Some(d)
                })
                .collect();
            let total: mpi::Count = counts.iter().sum();
            let mut all = vec![0.0f64; total as usize];
            {
                let mut part =
                    mpi::datatype::PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
                world.all_gather_varcount_into(mine, &mut part);
            }
            return all;
        }
        mine.to_vec()
    }

    /// The element-wise sum of every rank's `values`, on every rank.
    pub fn sum_f64(&self, values: &mut [f64]) {
        self.all_reduce_f64(values, false);
    }

    /// The element-wise maximum of every rank's `values`, on every rank.
    pub fn max_f64(&self, values: &mut [f64]) {
        self.all_reduce_f64(values, true);
    }

    /// The element-wise sum (or maximum) of every rank's `values`, on every rank; unchanged in
    /// one process.
    fn all_reduce_f64(&self, values: &mut [f64], max: bool) {
        #[cfg(feature = "mpi")]
        if let Some(u) = &self.universe {
            use mpi::collective::{CommunicatorCollectives, SystemOperation};
            let local = values.to_vec();
            let op = if max {
                SystemOperation::max()
            } else {
                SystemOperation::sum()
            };
            u.world().all_reduce_into(&local[..], values, op);
        }
        let _ = (values, max);
    }
}
