//! Guessing a log's format: the delimiter, the time and acceleration columns, and the
//! units from a column's name or a units row.

use super::{AccelUnit, TimeUnit};

pub(super) fn split_line(line: &str, delim: Option<u8>) -> Vec<String> {
    match delim {
        None => line.split_whitespace().map(str::to_string).collect(),
        Some(d) => {
            let mut r = csv::ReaderBuilder::new()
                .has_headers(false)
                .delimiter(d)
                .flexible(true)
                .trim(csv::Trim::All)
                .from_reader(line.as_bytes());
            r.records()
                .next()
                .and_then(|x| x.ok())
                .map(|rec| rec.iter().map(str::to_string).collect())
                .unwrap_or_default()
        }
    }
}

pub(super) fn is_number(s: &str) -> bool {
    let s = s.trim();
    s.parse::<f64>().is_ok() || s.eq_ignore_ascii_case("nan") || s.is_empty()
}

/// Picks the delimiter from sample lines: the candidate that splits them into the same
/// number (> 1) of fields most often; else runs of whitespace.
pub(super) fn sniff_delimiter(lines: &[String]) -> Option<u8> {
    let mut best = (None, 0usize);
    for d in [b',', b';', b'\t'] {
        let counts: Vec<usize> = lines.iter().map(|l| split_line(l, Some(d)).len()).collect();
        let mode = counts
            .iter()
            .copied()
            .filter(|&c| c > 1)
            .max_by_key(|c| counts.iter().filter(|x| *x == c).count());
        if let Some(m) = mode {
            let score = counts.iter().filter(|&&c| c == m).count();
            if score > best.1 {
                best = (Some(d), score);
            }
        }
    }
    best.0
}

pub(super) fn lower(s: &str) -> String {
    s.trim().trim_start_matches('#').trim().to_ascii_lowercase()
}

pub(super) fn guess_time_col(h: &[String]) -> Option<usize> {
    let names: Vec<String> = h.iter().map(|s| lower(s)).collect();
    for want in [
        "time",
        "ts",
        "t",
        "timestamp",
        "time_s",
        "timestamp_seconds",
        "time_ms",
        "timestamp_ms",
        "time_us",
        "time_ns",
    ] {
        if let Some(i) = names.iter().position(|n| n == want) {
            return Some(i);
        }
    }
    names
        .iter()
        .position(|n| n.contains("time") || n.contains("timestamp"))
}

pub(super) fn guess_accel_cols(h: &[String]) -> Vec<usize> {
    let names: Vec<String> = h.iter().map(|s| lower(s)).collect();
    for want in [
        "acceleration",
        "accel",
        "acc",
        "deceleration_g",
        "acceleration_g",
    ] {
        if let Some(i) = names.iter().position(|n| n == want) {
            return vec![i];
        }
    }
    // Three axes: names that differ only in x/y/z, mentioning acceleration, not an
    // estimator's output; unrotated sensor axes first.
    let axis_key = |n: &str| -> Option<(String, char)> {
        if !(n.contains("acc") || n.len() == 2 && n.starts_with('a')) || n.starts_with("est") {
            return None;
        }
        let bytes: Vec<char> = n.chars().collect();
        for (i, c) in bytes.iter().enumerate() {
            if matches!(c, 'x' | 'y' | 'z') {
                let before_ok = i == 0 || !bytes[i - 1].is_ascii_alphabetic();
                let after_ok = i + 1 == bytes.len() || !bytes[i + 1].is_ascii_alphabetic();
                let ax_form = n.len() == 2 && i == 1;
                if (before_ok && after_ok) || ax_form {
                    let mut k = bytes.clone();
                    k[i] = '?';
                    return Some((k.into_iter().collect(), *c));
                }
            }
        }
        None
    };
    let mut groups: Vec<(String, [Option<usize>; 3])> = vec![];
    for (i, n) in names.iter().enumerate() {
        if let Some((key, c)) = axis_key(n) {
            let slot = match c {
                'x' => 0,
                'y' => 1,
                _ => 2,
            };
            match groups.iter_mut().find(|g| g.0 == key) {
                Some(g) => g.1[slot] = g.1[slot].or(Some(i)),
                None => {
                    let mut s = [None; 3];
                    s[slot] = Some(i);
                    groups.push((key, s));
                }
            }
        }
    }
    groups.sort_by_key(|g| (g.0.contains("rot"), g.0.len()));
    if let Some(v) = groups.iter().find_map(|g| match g.1 {
        [Some(a), Some(b), Some(c)] => Some(vec![a, b, c]),
        _ => None,
    }) {
        return v;
    }
    // One axis, or one column that names an acceleration.
    names
        .iter()
        .position(|n| (n.contains("acc") || n.starts_with("a_")) && !n.starts_with("est"))
        .map(|i| vec![i])
        .unwrap_or_default()
}

pub(super) fn unit_from_name(n: &str) -> (Option<TimeUnit>, Option<AccelUnit>) {
    let n = lower(n).replace(['(', ')', '[', ']'], "_");
    let t = if n.ends_with("_ms") || n.contains("millis") {
        Some(TimeUnit::Ms)
    } else if n.ends_with("_us") || n.contains("micros") {
        Some(TimeUnit::Us)
    } else if n.ends_with("_ns") || n.contains("nanos") {
        Some(TimeUnit::Ns)
    } else if n.ends_with("_s") || n.ends_with("seconds") {
        Some(TimeUnit::S)
    } else {
        None
    };
    let a = if n.ends_with("_g") || n.ends_with("_gs") || n.ends_with("_g_") {
        Some(AccelUnit::G)
    } else if n.contains("m/s") || n.contains("mps2") || n.ends_with("_ms2") || n.contains("m_s2") {
        Some(AccelUnit::MS2)
    } else if n.contains("ft/s") || n.contains("fps2") {
        Some(AccelUnit::FtS2)
    } else {
        None
    };
    (t, a)
}

pub(super) fn unit_from_cell(s: &str) -> (Option<TimeUnit>, Option<AccelUnit>) {
    let s = s
        .trim()
        .trim_matches(['(', ')', '[', ']'])
        .to_ascii_lowercase();
    let t = match s.as_str() {
        "s" | "sec" | "seconds" => Some(TimeUnit::S),
        "ms" => Some(TimeUnit::Ms),
        "us" | "µs" => Some(TimeUnit::Us),
        "ns" => Some(TimeUnit::Ns),
        _ => None,
    };
    let a = match s.as_str() {
        "g" | "gs" | "gee" => Some(AccelUnit::G),
        "m/s2" | "m/s^2" | "m/s²" | "mps2" => Some(AccelUnit::MS2),
        "ft/s2" | "ft/s^2" | "ft/s²" => Some(AccelUnit::FtS2),
        _ => None,
    };
    (t, a)
}
