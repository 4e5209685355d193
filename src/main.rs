use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    private_runtime_dir();
    let cli = he4sph::cli::Cli::parse();
    let code = match he4sph::app::dispatch(cli) {
        Ok(code) => code,
        Err(e) => {
            // over MPI ranks an interruption or a blow-up is agreed by every rank (rank 0
            // reports it); any other error may be one rank's alone, with the others waiting in a
            // collective: it ends the whole job (MPI_Abort). Rank 0 reports at once; another rank
            // waits a moment first, so that an error of every rank is printed once, by rank 0.
            let collective = matches!(
                e,
                he4sph::Error::Interrupted { .. } | he4sph::Error::BlowUp(_)
            );
            match he4sph::ranks::scene_ranks() {
                Some(r) if collective => {
                    if r.rank == 0 {
                        eprintln!("error: {e}");
                    }
                }
                Some(r) => {
                    if r.rank > 0 {
                        std::thread::sleep(std::time::Duration::from_millis(500));
                        eprintln!("error (rank {} of {}): {e}", r.rank, r.size);
                    } else {
                        eprintln!("error (rank 0 of {}): {e}", r.size);
                    }
                    he4sph::ranks::abort(e.exit_code());
                }
                None => eprintln!("error: {e}"),
            }
            ExitCode::from(e.exit_code())
        }
    };
    he4sph::ranks::finish();
    code
}

/// Mesa's Vulkan and GL drivers print "XDG_RUNTIME_DIR is invalid or not set" on headless
/// machines, which reads as a failure. Where the variable is unset, point it at a private
/// directory of this user (mode 0700, as the XDG specification asks) before any thread or adapter
/// exists; where that cannot be made, leave the environment as it is (the message is harmless).
fn private_runtime_dir() {
    #[cfg(unix)]
    {
        use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
        if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
            return;
        }
        let Ok(uid) = std::fs::metadata("/proc/self").map(|m| m.uid()) else {
            return;
        };
        let dir = std::env::temp_dir().join(format!("he4sph-runtime-{uid}"));
        let _ = std::fs::DirBuilder::new().mode(0o700).create(&dir);
        let ours = std::fs::symlink_metadata(&dir)
            .is_ok_and(|m| m.is_dir() && m.uid() == uid && m.permissions().mode() & 0o777 == 0o700);
        if ours {
            // single-threaded here: nothing else reads the environment yet
            std::env::set_var("XDG_RUNTIME_DIR", &dir);
        }
    }
}
