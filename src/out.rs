//! Standard output for the commands: a reader that goes away (`chutesim runs | head -5`)
//! ends what is printed, not the program. `println!` panics on a closed pipe (Rust
//! ignores SIGPIPE, so the write fails with EPIPE); these macros stop printing instead,
//! the command finishes its work (a recording in progress is completed), and the binary
//! then exits with [`CLOSED_STATUS`], the status a shell reports for a program ended by
//! SIGPIPE. Any other write error is said once on stderr and exits 1.

use std::io::Write;
use std::sync::atomic::{AtomicU8, Ordering};

/// 128 + SIGPIPE: what `set -o pipefail` sees of `git log | head -1`.
pub const CLOSED_STATUS: u8 = 141;

/// 0 open, 1 closed by its reader, 2 failed otherwise.
static STATE: AtomicU8 = AtomicU8::new(0);

/// Writes to stdout unless it was closed; used by [`out!`](crate::out) and
/// [`outln!`](crate::outln).
pub fn write(args: std::fmt::Arguments<'_>) {
    if STATE.load(Ordering::Relaxed) != 0 {
        return;
    }
    let mut o = std::io::stdout().lock();
    if let Err(e) = o.write_fmt(args).and_then(|_| o.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            STATE.store(1, Ordering::Relaxed);
        } else {
            STATE.store(2, Ordering::Relaxed);
            eprintln!("error: cannot write to standard output: {e}");
        }
    }
}

/// A writer on stdout with the same rule, for writers that take `impl Write` (CSV).
pub struct Stdout;

impl Write for Stdout {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if STATE.load(Ordering::Relaxed) == 0 {
            let r = std::io::stdout().lock().write_all(buf);
            if let Err(e) = r {
                if e.kind() == std::io::ErrorKind::BrokenPipe {
                    STATE.store(1, Ordering::Relaxed);
                } else {
                    STATE.store(2, Ordering::Relaxed);
                    eprintln!("error: cannot write to standard output: {e}");
                }
            }
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        if STATE.load(Ordering::Relaxed) == 0 {
            let _ = std::io::stdout().lock().flush();
        }
        Ok(())
    }
}

/// The exit status a finished command should end with given what became of stdout:
/// `code` itself while stdout stayed open.
pub fn status(code: u8) -> u8 {
    match STATE.load(Ordering::Relaxed) {
        1 if code == 0 => CLOSED_STATUS,
        2 if code == 0 => 1,
        _ => code,
    }
}

/// `print!` that survives a closed stdout.
#[macro_export]
macro_rules! out {
    ($($arg:tt)*) => { $crate::out::write(format_args!($($arg)*)) };
}

/// `println!` that survives a closed stdout.
#[macro_export]
macro_rules! outln {
    () => { $crate::out::write(format_args!("\n")) };
    ($($arg:tt)*) => { $crate::out::write(format_args!("{}\n", format_args!($($arg)*))) };
}
