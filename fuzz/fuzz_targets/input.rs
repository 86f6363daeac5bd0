//! An input file's text through the reader and the parameters' build, with an override;
//! an input it accepts is checked as `chutesim check` does.
#![no_main]

use chutesim::config::{build, Source};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(mut src) = Source::from_text("fuzz.toml", text.to_string()) else {
        return;
    };
    let _ = chutesim::calibrate::check_anchors(&src);
    let _ = chutesim::sweep::draws(&src);
    if let Ok(p) = build(&src) {
        let _ = chutesim::check::warnings(&p);
        let _ = chutesim::check::full_open_shape(&p);
    }
    if src.set("lines.load_strain*=1.1").is_ok() {
        let _ = build(&src);
    }
});
