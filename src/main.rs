use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = he4sph::cli::Cli::parse();
    match he4sph::app::dispatch(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
