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
    let args = cli::Cli::parse();
    if let Err(err) = cli::run(args) {
        eprintln!("error: {}", message(&err));
        std::process::exit(1);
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
