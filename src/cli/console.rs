//! What the command line prints: tables on stdout, warnings on stderr. A write error never
//! panics: a closed, full or broken stdout is remembered and the job goes on (its report files
//! are committed all the same); at the end a broken pipe (`| head -1`) ends the program
//! quietly, as a reader that has seen enough asks, and any other stdout error is the run's
//! error. A closed stderr leaves only the exit status.

use std::io::{ErrorKind, Write};
use std::sync::Mutex;

/// The first error writing to stdout, if any.
static STDOUT_ERROR: Mutex<Option<ErrorKind>> = Mutex::new(None);

/// Prints to stdout, unless stdout already failed.
pub(crate) fn out(args: std::fmt::Arguments) {
    let mut error = STDOUT_ERROR.lock().unwrap_or_else(|e| e.into_inner());
    if error.is_some() {
        return;
    }
    if let Err(e) = std::io::stdout().lock().write_fmt(args) {
        *error = Some(e.kind());
    }
}

/// Prints a warning to stderr (nothing if stderr is closed).
pub(crate) fn warn(args: std::fmt::Arguments) {
    let _ = writeln!(std::io::stderr(), "warning: {args}");
}

/// Prints a note to stderr (nothing if stderr is closed).
pub(crate) fn note(args: std::fmt::Arguments) {
    let _ = writeln!(std::io::stderr(), "{args}");
}

/// Flushes stdout; the stdout error that should fail the run, if any (a broken pipe does
/// not).
pub(crate) fn finish() -> Option<std::io::Error> {
    let mut error = STDOUT_ERROR.lock().unwrap_or_else(|e| e.into_inner());
    if error.is_none()
        && let Err(e) = std::io::stdout().lock().flush()
    {
        *error = Some(e.kind());
    }
    match *error {
        None | Some(ErrorKind::BrokenPipe) => None,
        Some(kind) => Some(std::io::Error::from(kind)),
    }
}

/// `print!` that never panics (see the module's doc).
macro_rules! say {
    ($($arg:tt)*) => { $crate::cli::console::out(format_args!($($arg)*)) };
}

/// `println!` that never panics (see the module's doc).
macro_rules! sayln {
    () => { $crate::cli::console::out(format_args!("\n")) };
    ($($arg:tt)*) => {{
        $crate::cli::console::out(format_args!($($arg)*));
        $crate::cli::console::out(format_args!("\n"));
    }};
}

/// A warning on stderr that never panics.
macro_rules! warn {
    ($($arg:tt)*) => { $crate::cli::console::warn(format_args!($($arg)*)) };
}

/// A note on stderr that never panics.
macro_rules! note {
    ($($arg:tt)*) => { $crate::cli::console::note(format_args!($($arg)*)) };
}
