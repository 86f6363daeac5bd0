//! A `runs --where` expression through the parser, the column check and the evaluation
//! on a row of every kind of value.
#![no_main]

use chutesim::archive::filter::{check, eval, parse, Value};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(e) = parse(text) else {
        return;
    };
    let row = vec![
        ("status".to_string(), Value::Text("complete".into())),
        ("snatch_peak_load_n".to_string(), Value::Num(1234.5)),
        ("input".to_string(), Value::Text("configs/23ft-ribbon.toml".into())),
        ("utc".to_string(), Value::Text("2026-12-14T04:14:01Z".into())),
        ("end_time_s".to_string(), Value::Num(f64::NAN)),
    ];
    let known: Vec<String> = row.iter().map(|(k, _)| k.clone()).collect();
    if let Ok(e) = check(&e, &row, &known) {
        let _ = eval(&e, &row);
    }
});
