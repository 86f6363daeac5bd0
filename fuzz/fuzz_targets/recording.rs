//! A recording's bytes through every reading path: the bounded walk, `inspect`'s report,
//! the reference summary `diff` compares, a diff against itself, and the archive's row
//! (summary and head readers, from a file).
#![no_main]

use chutesim::reading::{describe, Recording};
use libfuzzer_sys::fuzz_target;
use std::io::Write;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(r) = Recording::from_bytes(data) {
        let _ = describe(Path::new("fuzz.mcap"), &r);
        let _ = chutesim::archive::reference::make(&r);
        let _ = chutesim::archive::diff::diff(&r, &r, 1e-9, 0.0);
    }
    let mut f = tempfile::NamedTempFile::new().expect("a scratch file");
    f.write_all(data).expect("written");
    let _ = chutesim::archive::read_row(f.path());
});
