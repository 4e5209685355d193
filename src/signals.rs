//! SIGINT and SIGTERM as flags: registered once per process, polled by the step loop between
//! steps, so a signal stops a run after a whole step and with a checkpoint.

use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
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

/// Ranks of one scene must stop at the same step: in collective mode `take` reports only the
/// signal the ranks agreed on (`agree`), not what reached this process.
static COLLECTIVE: AtomicBool = AtomicBool::new(false);
static AGREED: AtomicU8 = AtomicU8::new(0);

/// Turns collective mode on (a scene over several MPI ranks).
pub fn set_collective() {
    COLLECTIVE.store(true, Ordering::SeqCst);
}

/// The signal that reached this process and is not yet agreed on: 0 none, 1 SIGINT, 2 SIGTERM.
pub fn pending() -> u8 {
    let (int, term) = flags();
    if int.load(Ordering::SeqCst) {
        1
    } else if term.load(Ordering::SeqCst) {
        2
    } else {
        0
    }
}

/// The ranks agreed on `code` (the largest of their `pending`): it is what the next `take`
/// reports, on every rank at the same step.
pub fn agree(code: u8) {
    if code > 0 {
        let (int, term) = flags();
        int.store(false, Ordering::SeqCst);
        term.store(false, Ordering::SeqCst);
        AGREED.store(code, Ordering::SeqCst);
    }
}

/// The signal that arrived since the last call, if any (SIGINT before SIGTERM).
pub fn take() -> Option<&'static str> {
    if COLLECTIVE.load(Ordering::SeqCst) {
        return match AGREED.swap(0, Ordering::SeqCst) {
            1 => Some("SIGINT"),
            2 => Some("SIGTERM"),
            _ => None,
        };
    }
    let (int, term) = flags();
    if int.swap(false, Ordering::SeqCst) {
        Some("SIGINT")
    } else if term.swap(false, Ordering::SeqCst) {
        Some("SIGTERM")
    } else {
        None
    }
}
