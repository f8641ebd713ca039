//! SIGINT and SIGTERM ask a run to stop between steps, so that it writes
//! its frames and its summary (`interrupted`) and exits 130 or 143 as
//! other tools do; a second one ends the process at once. Only the
//! commands that run simulations into a folder (simulate, sweep) install
//! this: elsewhere the signals keep their default action.

use glossa::run::StopRequest;
use std::sync::atomic::Ordering;

/// What the handler sets: the signal's number.
static STOP: StopRequest = StopRequest::new(0);

extern "C" fn ask_to_stop(signal: libc::c_int) {
    // Only an atomic store: async-signal-safe.
    STOP.store(signal, Ordering::SeqCst);
}

/// Installs the handler for SIGINT and SIGTERM (once only: SA_RESETHAND
/// gives the next one its default action back) and returns the request it
/// sets.
pub fn on_interrupt_stop() -> &'static StopRequest {
    #[cfg(unix)]
    for signal in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: a zeroed sigaction with an empty mask and a handler that
        // only stores to an atomic is a valid disposition.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = ask_to_stop as extern "C" fn(libc::c_int) as usize;
            action.sa_flags = libc::SA_RESETHAND | libc::SA_RESTART;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(signal, &action, std::ptr::null_mut());
        }
    }
    &STOP
}

/// The conventional exit status of a process stopped by `signal`: 128 +
/// its number (130 for SIGINT, 143 for SIGTERM).
pub fn exit_status(signal: i32) -> i32 {
    128 + signal
}
