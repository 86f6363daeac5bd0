//! `replay`: check recordings against flight data.
//!
//! Exit codes: 0 success; 1 an output that could not be written; 2 bad input (file,
//! column, flag); 3 a `--fail-above` / `--fail-below` bound crossed.

use chutesim::compare::log::{AccelUnit, TimeUnit};
use chutesim::compare::report::{self, CompareOptions, PolarityChoice};
use chutesim::compare::AlignMethod;
use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "replay",
    version,
    about = "Compare chutesim recordings with flight accelerometer logs"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Clone, Copy, ValueEnum)]
enum TimeUnitArg {
    S,
    Ms,
    Us,
    Ns,
}

#[derive(Clone, Copy, ValueEnum)]
enum AccelUnitArg {
    G,
    #[value(name = "m/s2")]
    Ms2,
    #[value(name = "ft/s2")]
    Fts2,
}

#[derive(Clone, Copy, ValueEnum)]
enum GravityArg {
    /// The log reads 1 g at rest (specific force, like the recorded signal): used as is.
    Keep,
    /// The log reads 0 at rest (the logger subtracted gravity): the component of
    /// gravity along the recorded flight path, g0 sin(gamma(t)), is added back at each
    /// sample's recording time. Exact for a single axis along the path; for a three-axis
    /// magnitude it takes the acceleration as lying along the path (the normal
    /// component g0 cos(gamma) is not part of the axial reading either way).
    Remove,
}

#[derive(Clone, Copy, ValueEnum)]
enum AlignArg {
    Auto,
    Xcorr,
    Event,
    None,
}

#[derive(Subcommand)]
enum Cmd {
    /// Align a recording with an accelerometer log and report error metrics.
    Compare {
        /// The recording (MCAP, from `chutesim simulate`).
        recording: PathBuf,
        /// The log (CSV with a header).
        log: PathBuf,
        /// Recorded signal TOPIC.FIELD (default: the forebody accelerometer, deceleration in g).
        #[arg(long)]
        signal: Option<String>,
        /// Time column of the log (name or 0-based index).
        #[arg(long)]
        time_col: Option<String>,
        /// Acceleration column(s); three give the magnitude (repeatable).
        #[arg(long = "accel-col")]
        accel_cols: Vec<String>,
        #[arg(long, value_enum)]
        time_unit: Option<TimeUnitArg>,
        #[arg(long, value_enum)]
        accel_unit: Option<AccelUnitArg>,
        /// Whether the log includes gravity (1 g at rest) or had it removed (0 at rest).
        #[arg(long, value_enum, default_value = "keep")]
        gravity: GravityArg,
        /// Use the log's signal with its sign flipped (default: both signs are aligned and
        /// the better correlation wins).
        #[arg(long, conflicts_with = "no_invert")]
        invert: bool,
        /// Use the log's signal with its sign as logged (no automatic choice).
        #[arg(long)]
        no_invert: bool,
        #[arg(long, value_enum, default_value = "auto")]
        align: AlignArg,
        /// Offset added to the log's time (overrides the search).
        #[arg(long, allow_hyphen_values = true)]
        offset: Option<f64>,
        /// Half-width of the correlation search around the event seed, s.
        #[arg(long, default_value_t = 0.5)]
        search: f64,
        /// Comparison window in recording time, T0:T1 (s).
        #[arg(long, allow_hyphen_values = true)]
        window: Option<String>,
        /// Rate of the common grid (default: the log's median rate).
        #[arg(long)]
        rate: Option<f64>,
        /// CFC filter class (60, 180, 600, 1000), applied to both signals (SAE J211).
        #[arg(long)]
        cfc: Option<u32>,
        /// With --cfc: filter only the log, not the simulated signal.
        #[arg(long, requires = "cfc")]
        cfc_log_only: bool,
        /// Write every figure as JSON.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Plot both curves and the residual (.svg or .png).
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Write the aligned series and residual as MCAP.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Exit 3 when METRIC exceeds VALUE (e.g. nrmse=0.2; repeatable).
        #[arg(long = "fail-above", value_name = "METRIC=VALUE")]
        fail_above: Vec<String>,
        /// Exit 3 when METRIC falls below VALUE (e.g. iso18571.R=0.8; repeatable).
        #[arg(long = "fail-below", value_name = "METRIC=VALUE")]
        fail_below: Vec<String>,
    },
}

fn bad(m: impl std::fmt::Display) -> (u8, String) {
    (2, m.to_string())
}

fn parse_bound(s: &str, flag: &str) -> Result<(String, f64), (u8, String)> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| bad(format!("{flag} {s}: expected METRIC=VALUE")))?;
    let v: f64 = v
        .trim()
        .parse()
        .map_err(|_| bad(format!("{flag} {s}: '{v}' is not a number")))?;
    Ok((k.trim().to_string(), v))
}

fn run(cli: Cli) -> Result<u8, (u8, String)> {
    let Cmd::Compare {
        recording,
        log,
        signal,
        time_col,
        accel_cols,
        time_unit,
        accel_unit,
        gravity,
        invert,
        no_invert,
        align,
        offset,
        search,
        window,
        rate,
        cfc,
        cfc_log_only,
        json,
        plot,
        out,
        fail_above,
        fail_below,
    } = cli.cmd;
    let window = match window {
        None => None,
        Some(w) => {
            let (a, b) = w
                .split_once(':')
                .ok_or_else(|| bad(format!("--window {w}: expected T0:T1 in seconds")))?;
            let p = |x: &str| {
                x.trim()
                    .parse::<f64>()
                    .map_err(|_| bad(format!("--window {w}: '{x}' is not a number")))
            };
            Some((p(a)?, p(b)?))
        }
    };
    let above: Vec<_> = fail_above
        .iter()
        .map(|s| parse_bound(s, "--fail-above"))
        .collect::<Result<_, _>>()?;
    let below: Vec<_> = fail_below
        .iter()
        .map(|s| parse_bound(s, "--fail-below"))
        .collect::<Result<_, _>>()?;
    if search.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Err(bad("--search: expected a positive half-width in seconds"));
    }
    let opts = CompareOptions {
        recording,
        log,
        signal,
        time_col,
        accel_cols,
        time_unit: time_unit.map(|u| match u {
            TimeUnitArg::S => TimeUnit::S,
            TimeUnitArg::Ms => TimeUnit::Ms,
            TimeUnitArg::Us => TimeUnit::Us,
            TimeUnitArg::Ns => TimeUnit::Ns,
        }),
        accel_unit: accel_unit.map(|u| match u {
            AccelUnitArg::G => AccelUnit::G,
            AccelUnitArg::Ms2 => AccelUnit::MS2,
            AccelUnitArg::Fts2 => AccelUnit::FtS2,
        }),
        gravity_removed: matches!(gravity, GravityArg::Remove),
        polarity: match (invert, no_invert) {
            (true, _) => PolarityChoice::Inverted,
            (_, true) => PolarityChoice::AsLogged,
            _ => PolarityChoice::Auto,
        },
        align: match align {
            AlignArg::Auto => AlignMethod::Auto,
            AlignArg::Xcorr => AlignMethod::Xcorr,
            AlignArg::Event => AlignMethod::Event,
            AlignArg::None => AlignMethod::None,
        },
        offset_s: offset,
        search_s: search,
        window,
        rate_hz: rate,
        cfc,
        cfc_simulated: !cfc_log_only,
    };
    let r = report::compare(&opts).map_err(bad)?;
    for (k, _) in above.iter().chain(&below) {
        if report::metric(&r, k).is_none() {
            return Err(bad(format!(
                "unknown metric '{k}' (e.g. rmse, mae, nrmse, max_abs_error, correlation, sprague_geers.C, russell.RC, iso18571.R)"
            )));
        }
    }
    print!("{}", report::text(&r));
    if let Some(a) = &r.alignment.advice {
        eprintln!("warning: {a}");
    }
    if let Some(p) = json {
        let text = serde_json::to_string_pretty(&r).map_err(|e| (1, e.to_string()))?;
        std::fs::write(&p, text).map_err(|e| (1, format!("--json {}: {e}", p.display())))?;
    }
    if let Some(p) = plot {
        report::plot(&r, &p).map_err(|e| {
            (
                if e.message.contains("expected a .svg") {
                    2
                } else {
                    1
                },
                e.to_string(),
            )
        })?;
    }
    if let Some(p) = out {
        report::write_mcap(&r, &p).map_err(|e| (1, e.to_string()))?;
    }
    let mut crossed = vec![];
    for (k, v) in &above {
        let m = report::metric(&r, k).unwrap_or(f64::NAN);
        if m.is_nan() || m > *v {
            crossed.push(format!("{k} = {m:.6} is above {v}"));
        }
    }
    for (k, v) in &below {
        let m = report::metric(&r, k).unwrap_or(f64::NAN);
        if m.is_nan() || m < *v {
            crossed.push(format!("{k} = {m:.6} is below {v}"));
        }
    }
    if !crossed.is_empty() {
        for c in &crossed {
            eprintln!("fail: {c}");
        }
        return Ok(3);
    }
    Ok(0)
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(c) => ExitCode::from(c),
        Err((code, m)) => {
            eprintln!("error: {m}");
            ExitCode::from(code)
        }
    }
}
