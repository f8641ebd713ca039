//! The glossa command line.

// As in the library: `!(x > 0.0)` refuses NaN on purpose.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod cli;

use clap::Parser;

fn main() {
    // Like other Unix tools, end quietly when the reader of our output goes
    // away (Rust ignores SIGPIPE and print! would panic instead).
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to the default before any
    // thread starts has no preconditions.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    quiet_headless_vulkan();
    let args = cli::Cli::parse();
    if let Err(err) = cli::run(args) {
        eprintln!("error: {}", message(&err));
        let status = interrupted_by(&err).map_or(1, cli::stop::exit_status);
        std::process::exit(status);
    }
}

/// The signal that stopped a run (SIGINT, SIGTERM), if that is what ended
/// it: the exit status is then 128 + its number, as for other tools.
fn interrupted_by(err: &anyhow::Error) -> Option<i32> {
    err.chain().find_map(|e| {
        if let Some(glossa::run::RunError::Interrupted { signal, .. }) = e.downcast_ref() {
            return Some(*signal);
        }
        if let Some(glossa::sweep::SweepError::Interrupted { signal, .. }) = e.downcast_ref() {
            return Some(*signal);
        }
        None
    })
}

/// On a machine without a desktop session (no XDG_RUNTIME_DIR: servers, CI),
/// Mesa's Vulkan device-select layer cannot ask the display which GPU it
/// uses, and prints "error: XDG_RUNTIME_DIR is invalid or not set" for
/// every wgpu instance, which reads like one of glossa's errors. There the
/// layer has nothing to choose by, so it is turned off (NODEVICE_SELECT=1)
/// unless the user set that variable; glossa picks its adapter itself.
fn quiet_headless_vulkan() {
    let runtime_dir_ok = std::env::var_os("XDG_RUNTIME_DIR")
        .map(|d| std::path::Path::new(&d).is_dir())
        .unwrap_or(false);
    if !runtime_dir_ok && std::env::var_os("NODEVICE_SELECT").is_none() {
        // Called first thing in main, before any thread exists.
        std::env::set_var("NODEVICE_SELECT", "1");
    }
}

/// The error and its causes, "a: b: c", leaving out a cause that the text
/// before it already says (the library's messages often quote their source,
/// e.g. "FILE: cannot read: No such file or directory").
fn message(err: &anyhow::Error) -> String {
    let mut text = err.to_string();
    for cause in err.chain().skip(1) {
        let cause = cause.to_string();
        if !text.contains(&cause) {
            text.push_str(": ");
            text.push_str(&cause);
        }
    }
    text
}
