//! What kind of failure an error is. Library errors say their kind; the command line
//! alone turns a kind into an exit code (`cli::exit_code`, the one table).

/// The kinds of failure a command can end with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Bad input: a file, field, flag or log column (the error names it).
    Input,
    /// A run that failed part-way (what it recorded is kept), or a file that could not be
    /// read or written.
    Failed,
    /// A check the command was asked to make did not pass: a calibration anchor outside
    /// its tolerance, a `--fail-above` / `--fail-below` bound crossed, two runs that differ
    /// beyond the tolerances.
    Check,
    /// A fit that did not converge (its best point is still reported and written).
    NotConverged,
}

/// An error that knows its kind.
pub trait HasKind {
    fn kind(&self) -> Kind;
}
