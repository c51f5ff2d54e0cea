//! Name the FMU call a crash happened in. An FMU that aborts or faults takes the master's process
//! with it; on the way down a signal handler writes to stderr which instance's `fmi2DoStep` was
//! running and at what time. The stepping thread records that in a thread-local slot (two stores
//! per step); the handler only reads it and calls write(2), which is async-signal-safe.

use std::cell::Cell;
use std::os::raw::c_int;

thread_local! {
    /// (instance name pointer, its length, communication point) of the call in progress.
    static CURRENT: Cell<(*const u8, usize, f64)> = const { Cell::new((std::ptr::null(), 0, 0.0)) };
}

/// Marks an FMU step in progress on this thread until dropped. `name` must outlive the guard.
pub(crate) struct StepGuard(());

pub(crate) fn entering_step(name: &str, t: f64) -> StepGuard {
    CURRENT.with(|c| c.set((name.as_ptr(), name.len(), t)));
    StepGuard(())
}

impl Drop for StepGuard {
    fn drop(&mut self) {
        CURRENT.with(|c| c.set((std::ptr::null(), 0, 0.0)));
    }
}

fn put(bytes: &[u8]) {
    // SAFETY: writing a valid buffer to fd 2; the result is ignored (nothing to do on failure).
    unsafe { libc::write(2, bytes.as_ptr().cast(), bytes.len()) };
}

/// Decimal digits of `v` into the end of `buf`; returns where they start.
fn digits(mut v: u64, buf: &mut [u8; 24]) -> usize {
    let mut i = buf.len();
    loop {
        i -= 1;
        buf[i] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            return i;
        }
    }
}

/// `t` with six decimals, without allocating (the handler may not).
fn put_time(t: f64) {
    if !t.is_finite() {
        put(b"?");
        return;
    }
    if t < 0.0 {
        put(b"-");
    }
    let micro = (t.abs() * 1e6).round().min(u64::MAX as f64) as u64;
    let mut buf = [0u8; 24];
    let i = digits(micro / 1_000_000, &mut buf);
    put(&buf[i..]);
    put(b".");
    let i = digits(1_000_000 + micro % 1_000_000, &mut buf);
    put(&buf[i + 1..]);
}

/// How the handler's line starts (the parent of an isolated case looks for it).
pub(crate) const PREFIX: &str = "cosim: killed by signal ";

extern "C" fn on_fatal_signal(sig: c_int) {
    let (p, n, t) = CURRENT.with(|c| c.get());
    let mut buf = [0u8; 24];
    put(PREFIX.as_bytes());
    let i = digits(sig as u64, &mut buf);
    put(&buf[i..]);
    if !p.is_null() {
        put(b" during fmi2DoStep of instance `");
        // SAFETY: the pointer and length come from a live &str (see entering_step).
        put(unsafe { std::slice::from_raw_parts(p, n) });
        put(b"` at t = ");
        put_time(t);
        put(b"; rows recorded before the last flush are in the CSV");
    }
    put(b"\n");
    // SA_RESETHAND restored the default action: re-raise so the exit status shows the signal.
    // SAFETY: raise is async-signal-safe.
    unsafe { libc::raise(sig) };
}

/// Install the handler for the signals a crashing FMU raises (the command line does this).
pub fn install() {
    for sig in [libc::SIGABRT, libc::SIGSEGV, libc::SIGBUS, libc::SIGFPE, libc::SIGILL] {
        // SAFETY: a zeroed sigaction with a plain handler and SA_RESETHAND is a valid argument.
        unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_fatal_signal as *const () as usize;
            // On the alternate stack where there is one (Rust's for stack overflows).
            sa.sa_flags = libc::SA_RESETHAND | libc::SA_ONSTACK;
            libc::sigemptyset(&mut sa.sa_mask);
            libc::sigaction(sig, &sa, std::ptr::null_mut());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn digits_are_decimal() {
        let mut b = [0u8; 24];
        let i = digits(1234567, &mut b);
        assert_eq!(&b[i..], b"1234567");
        let i = digits(0, &mut b);
        assert_eq!(&b[i..], b"0");
    }

    #[test]
    fn the_slot_is_set_during_a_step_only() {
        {
            let _g = entering_step("rotor", 0.5);
            assert_eq!(CURRENT.with(|c| c.get()).1, 5);
        }
        assert!(CURRENT.with(|c| c.get()).0.is_null());
    }
}
