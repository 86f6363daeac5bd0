//! `chutesim sweep`: factorial or Monte Carlo cases in parallel, one row each
//! (`figures`: the statistics and the plot).

mod figures;

use super::{CompressionArgs, Failure, Input, Parallel};
use crate::config::{self, ConfigErrorKind};
use crate::error::Kind;
use clap::Args;
use std::path::PathBuf;

/// Arguments of `sweep`.
#[derive(Args)]
pub struct SweepArgs {
    #[command(flatten)]
    input: Input,
    /// A varied input: PATH=v1,v2,... or PATH=START..STOP:N, values with units (repeatable).
    #[arg(long = "vary", value_name = "PATH=VALUES")]
    vary: Vec<String>,
    /// N random cases from the [[sweep.random]] distributions of the input file.
    #[arg(long, value_name = "N", conflicts_with = "vary")]
    monte_carlo: Option<usize>,
    /// A file of [[sweep.random]] and [[sweep.copula]] blocks drawn besides the input
    /// file's own (e.g. a campaign's dispersions.toml; repeatable). Its draw of an input
    /// replaces an earlier one of the same input.
    #[arg(long = "random", value_name = "FILE", requires = "monte_carlo")]
    random: Vec<PathBuf>,
    /// Seed of the Monte Carlo cases.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Result table, one row per case (.csv or .json).
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    output: PathBuf,
    /// Keep each case's recording in this folder (case-NNNNNN.mcap, NNNNNN the case).
    #[arg(long, value_name = "DIR")]
    record: Option<PathBuf>,
    /// How the recordings are compressed (with --record).
    #[command(flatten)]
    compression: CompressionArgs,
    /// Plot a result column against the first varied input, one curve per value of the second (.svg or .png).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Result column to plot (repeatable: one curve per column, and per value of the
    /// second varied input).
    #[arg(long, default_values_t = ["snatch_deceleration_g".to_string()])]
    plot_y: Vec<String>,
    /// The plot's x axis: a result column (e.g. q_line_stretch_pa) instead of the first
    /// varied input.
    #[arg(long, value_name = "COLUMN")]
    plot_x: Option<String>,
    /// The unit --plot-x's column is shown in (e.g. psf; default that of --units).
    #[arg(long, value_name = "UNIT", requires = "plot_x")]
    plot_x_unit: Option<String>,
    /// The unit the --plot-y columns are shown in (e.g. kN; default that of --units).
    #[arg(long, value_name = "UNIT", requires = "plot")]
    plot_y_unit: Option<String>,
    #[command(flatten)]
    units: super::Units,
    /// With --monte-carlo: the statistics (mean, sd, percentiles with their intervals)
    /// of every figure of the run table, as JSON.
    #[arg(long, value_name = "FILE.json", requires = "monte_carlo")]
    stats: Option<PathBuf>,
    /// With --monte-carlo: a figure whose statistics are printed (repeatable; default
    /// the snatch, each stage's and the full-open peak loads) and the only ones in
    /// --stats.
    #[arg(long = "stats-figure", value_name = "NAME", requires = "monte_carlo")]
    stats_figure: Vec<String>,
    #[command(flatten)]
    parallel: Parallel,
}

pub fn sweep(args: SweepArgs) -> Result<u8, Failure> {
    let SweepArgs {
        input,
        vary,
        monte_carlo,
        random,
        seed,
        output,
        record,
        compression,
        plot,
        plot_y,
        plot_x,
        plot_x_unit,
        plot_y_unit,
        units,
        stats,
        stats_figure,
        parallel,
    } = args;
    use crate::sweep::{self as sw, Cases, Sink};
    let (src, p) = config::load(&input.config, &input.set.sets)?;
    let cases = match monte_carlo {
        Some(n) => {
            let d = monte_carlo_draws(&src, &input.config, &random)?;
            Cases::monte_carlo_draws(n, seed, d)
        }
        None => {
            if vary.is_empty() {
                return Err(Failure::input(
                    "give --vary PATH=VALUES (repeatable) or --monte-carlo N",
                ));
            }
            let axes = vary
                .iter()
                .map(|v| sw::parse_axis(v))
                .collect::<Result<Vec<_>, _>>()
                .map_err(Failure::of)?;
            check_axes(&src, &axes)?;
            // The plot's x axis is the first varied input, unless a result column: it must
            // be a number.
            if plot.is_some() && plot_x.is_none() {
                let first = &axes[0];
                if let Some(v) = first.values.iter().find(|v| !num_prefix(v).is_finite()) {
                    return Err(Failure::input(format!(
                        "--plot: the first --vary axis ({}) is its x axis and must be numeric; \
                         got '{v}' (put a table-valued input second: it labels the curves)",
                        first.path
                    )));
                }
            }
            Cases::factorial(axes)
        }
    };
    let range = match parallel.shard()? {
        None => 0..cases.count,
        Some((i, n)) => cases.shard(i, n),
    };
    parallel.start_threads()?;
    if record.is_none() && compression.given() {
        return Err(Failure::input(
            "--compression and --compression-level apply to the cases' recordings: give --record DIR",
        ));
    }
    let (compression, level) = compression.choice()?;
    let record = record.map(|dir| sw::CaseRecording {
        options: crate::recording::RecordOptions {
            compression,
            level,
            ..Default::default()
        },
        dir,
    });
    if let Some(d) = record.as_ref().map(|r| &r.dir) {
        std::fs::create_dir_all(d)
            .map_err(|e| Failure::failed(format!("{}: cannot create: {e}", d.display())))?;
    }
    let stages = p.stages.len() + 1;
    let header = sw::header(&cases, stages);
    // The table as written and shown: in the reader's units (a column may be named in
    // either system).
    let shown = sw::Columns::new(&header, cases.columns.len(), units.units);
    let monte = cases.seed().is_some();
    let mut stats = match monte {
        true => Some(figures::Stats::new(
            &header,
            &shown,
            &stats_figure,
            stages,
            stats,
        )?),
        false => None,
    };
    let mut plot = match plot {
        Some(path) => Some(figures::Plot::new(
            figures::PlotArgs {
                path,
                y: &plot_y,
                x: plot_x.as_deref(),
                x_unit: plot_x_unit.as_deref(),
                y_unit: plot_y_unit.as_deref(),
            },
            &header,
            &shown,
            &cases,
        )?),
        None => {
            // The plotted columns are checked without a plot too (a typo says so).
            for y in &plot_y {
                figures::column(&header, &shown, "--plot-y", y)?;
            }
            None
        }
    };
    let status_col = header.iter().position(|h| h == "status").unwrap_or(0);
    let id = sw::SweepId::new(&src, &cases);
    let mut sink = Sink::create(&output, &shown, &id).map_err(Failure::of)?;
    let bar = indicatif::ProgressBar::new(range.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} cases, {per_sec}, eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let t0 = std::time::Instant::now();
    let (n, failed) = sw::run_cases(
        &src,
        &cases,
        range,
        stages,
        &mut sink,
        record.as_ref(),
        |r| {
            bar.inc(1);
            let si = sw::row_cells(r, stages);
            let row = figures::RowCells {
                shown: shown.cells(&si),
                si: &si,
            };
            let ok = si
                .get(status_col)
                .is_some_and(|s| crate::summary::Status::cell_is_ok(s));
            if let (Some(s), true) = (stats.as_mut(), ok) {
                s.add(&row, &shown);
            }
            if let Some(p) = plot.as_mut() {
                p.add(&row, ok);
            }
        },
    )
    .map_err(|e| Failure::new(Kind::Failed, e))?;
    bar.finish_and_clear();
    sink.finish().map_err(|e| Failure::new(Kind::Failed, e))?;
    let dt = t0.elapsed().as_secs_f64();
    eprintln!(
        "{n} cases ({failed} not ok) in {dt:.2} s ({:.1} cases/s) -> {}",
        n as f64 / dt,
        output.display()
    );
    if let Some(s) = &stats {
        s.finish(&shown, n, failed)?;
    }
    if let Some(p) = &plot {
        p.draw(&cases, units.units)?;
    }
    Ok(0)
}

/// What a Monte Carlo case draws: the input file's `[[sweep.random]]` and
/// `[[sweep.copula]]` blocks and those of each `--random` file (a later draw of an input
/// replacing an earlier one, said), the trends' conditions resolved (`sweep`,
/// `sensitivity`).
pub(super) fn monte_carlo_draws(
    src: &crate::config::Source,
    config: &std::path::Path,
    random: &[PathBuf],
) -> Result<crate::sweep::Draws, Failure> {
    use crate::sweep as sw;
    let mut d = sw::draws(src)?;
    for f in random {
        let more = sw::random::read_file(f, src)?;
        for p in d.extend_replacing(more, &f.display().to_string())? {
            eprintln!(
                "note: {p}: drawn from {} (it replaces the draw before it)",
                f.display()
            );
        }
    }
    d.resolve_conditions(src)?;
    if d.randoms.is_empty() {
        return Err(Failure::input(format!(
            "{}: needs [[sweep.random]] entries in the input file or a --random file",
            config.display()
        )));
    }
    Ok(d)
}

/// Each value of each axis must be accepted by the input on its own: a typo in a path,
/// or a value the field refuses (no unit, the wrong dimension), is refused before any
/// case runs, naming the value. What only a combination of values makes inconsistent is
/// that case's error.
fn check_axes(src: &config::Source, axes: &[crate::sweep::Axis]) -> Result<(), Failure> {
    for a in axes {
        for v in &a.values {
            let mut s = src.clone();
            s.set(&format!("{}={v}", a.path))?;
            if let Err(e) = config::build(&s) {
                if e.path == a.path && e.kind == ConfigErrorKind::UnknownField {
                    return Err(e.into());
                }
                if e.path == a.path {
                    return Err(Failure::input(format!(
                        "--vary {}: the value '{v}' is refused: {}",
                        a.path, e.message
                    )));
                }
            }
        }
    }
    Ok(())
}

/// The number a value starts with ("0.011 s" -> 0.011), NaN when it does not.
fn num_prefix(s: &str) -> f64 {
    let s = s.trim();
    let end = s
        .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E')))
        .unwrap_or(s.len());
    s[..end].parse().unwrap_or(f64::NAN)
}
