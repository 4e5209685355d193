//! SIGINT and SIGTERM as flags: registered once per process, polled by the step loop between
//! steps, so a signal stops a run after a whole step and with a checkpoint.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

fn flags() -> &'static (Arc<AtomicBool>, Arc<AtomicBool>) {
    static FLAGS: OnceLock<(Arc<AtomicBool>, Arc<AtomicBool>)> = OnceLock::new();
    FLAGS.get_or_init(|| {
        let int = Arc::new(AtomicBool::new(false));
        let term = Arc::new(AtomicBool::new(false));
        let _ = signal_hook::flag::register(signal_hook::consts::SIGINT, int.clone());
        let _ = signal_hook::flag::register(signal_hook::consts::SIGTERM, term.clone());
        (int, term)
    })
}

/// Registers the handlers; later calls do nothing.
pub fn register() {
    flags();
}

/// The signal that arrived since the last call, if any (SIGINT before SIGTERM).
pub fn take() -> Option<&'static str> {
    let (int, term) = flags();
    if int.swap(false, Ordering::SeqCst) {
        Some("SIGINT")
    } else if term.swap(false, Ordering::SeqCst) {
        Some("SIGTERM")
    } else {
        None
    }
}
