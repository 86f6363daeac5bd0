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

/// An error and its sources, joined by ": " (what the command line prints with `{:#}`),
/// for where an error becomes part of another's message.
pub fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut at = e.source();
    while let Some(c) = at {
        s.push_str(": ");
        s.push_str(&c.to_string());
        at = c.source();
    }
    s
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_chain_is_every_message_from_the_outside_in() {
        #[derive(Debug, thiserror::Error)]
        #[error("outer")]
        struct Outer(#[source] std::io::Error);
        let e = Outer(std::io::Error::other("inner"));
        assert_eq!(super::chain(&e), "outer: inner");
    }
}
