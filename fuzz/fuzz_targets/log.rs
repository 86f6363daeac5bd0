//! An accelerometer log's bytes through the log reader, with its guesses and with the
//! columns named; a log it accepts must be usable (sorted distinct times, finite values
//! within an accelerometer's range, a grid it can hold).
#![no_main]

use chutesim::compare::log::{read, LogOptions, MAX_ABS_G, MAX_GRID_SAMPLES};
use libfuzzer_sys::fuzz_target;
use std::io::Write;

fuzz_target!(|data: &[u8]| {
    let mut f = tempfile::NamedTempFile::new().expect("a scratch file");
    f.write_all(data).expect("written");
    for opts in [
        LogOptions {
            to_g: true,
            ..LogOptions::default()
        },
        LogOptions {
            time_col: Some("0".into()),
            accel_cols: vec!["1".into()],
            to_g: true,
            ..LogOptions::default()
        },
        LogOptions::default(),
    ] {
        if let Ok(l) = read(f.path(), &opts) {
            assert!(l.t.len() >= 10 && l.t.len() == l.v.len());
            assert!(l.t.windows(2).all(|w| w[1] > w[0]));
            if opts.to_g {
                assert!(l.v.iter().all(|v| v.is_finite() && v.abs() <= MAX_ABS_G));
            }
            assert!((l.t[l.t.len() - 1] - l.t[0]) / l.median_dt_s <= MAX_GRID_SAMPLES);
        }
    }
});
