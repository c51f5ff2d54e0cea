//! `cosim`'s commands, one module each, and what they share: how an error ends the process,
//! and the printing commands' handling of a closed stdout.

pub mod check;
pub mod flags;
pub mod info;
pub mod run;
pub mod single;
pub mod ssp;

use master::error::Error;

/// Prints `e` and gives its exit code.
pub fn fail(e: &Error) -> u8 {
    eprintln!("error: {e}");
    e.exit_code() as u8
}

/// `cosim info x.fmu | head` closes the pipe early: end quietly as other command-line tools
/// do, rather than panic in `println!`. Only for the commands that just print (`info`,
/// `check`); a run must keep going and flush its results.
fn quiet_on_closed_stdout() {
    // SAFETY: restores the default disposition of one signal; no handler is involved.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
}
