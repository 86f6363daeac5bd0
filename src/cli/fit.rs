//! `chutesim fit`: the inputs that explain a flight log (see `crate::fit`).

use super::{fail, Failure, Sets};
use crate::compare::args::LogArgs;
use crate::compare::report;
use crate::config::Source;
use crate::error::Kind;
use crate::fit::{FitResult, Objective, PhaseChoice, Problem, Settings};
use crate::record::Recorder;
use crate::recording::{McapRecorder, RecordOptions, RunInfo};
use crate::scene::SceneSpec;
use anyhow::anyhow;
use clap::{ArgMatches, Args};
use std::fmt::Write;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct FitArgs {
    /// Input file (TOML).
    config: PathBuf,
    /// The flight log (CSV with a header); several logs: --case.
    log: Option<PathBuf>,
    /// A free parameter and its bounds, PATH=LO..HI, e.g. 'bag.response_time=0 s..0.05 s'
    /// (repeatable). It starts at the input's value (or --set's).
    #[arg(long = "free", value_name = "PATH=LO..HI", required = true)]
    frees: Vec<String>,
    // Before any --case a --set holds for every case; after a --case, for that case alone.
    #[command(flatten)]
    set: Sets,
    /// A further log sharing the free parameters; the --set that follow it are its own
    /// (repeatable).
    #[arg(long = "case", value_name = "LOG.csv")]
    cases: Vec<PathBuf>,
    #[command(flatten)]
    how: LogArgs,
    /// What is minimised (the likelihood gives intervals and the verdict its noise
    /// model; replay's metrics give neither interval).
    #[arg(long, value_enum, default_value = "likelihood")]
    objective: Objective,
    /// The part of each run that is compared.
    #[arg(long, value_enum, default_value = "all")]
    phase: PhaseChoice,
    /// Seed of the design points.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Design points drawn in the bounds (maximin Latin hypercube) and run in parallel
    /// before the local searches start from the best distinct ones (default: 10 + 12 per
    /// free parameter).
    #[arg(long)]
    explore: Option<usize>,
    /// Nelder-Mead iterations allowed per round.
    #[arg(long, default_value_t = 300)]
    max_iter: u64,
    /// Converged when the spread (sd) of the simplex's objectives is below this, in the
    /// objective's units (the likelihood's deviance: its 95 % intervals span a rise of 3.84).
    #[arg(long, default_value_t = 1e-2)]
    tolerance: f64,
    /// Write the result as JSON.
    #[arg(long, value_name = "OUT.json")]
    json: Option<PathBuf>,
    /// Write the input file with the fitted values set (each with a comment).
    #[arg(long, value_name = "FITTED.toml")]
    out_config: Option<PathBuf>,
    /// Record the best run (MCAP; one file per case, the first at this path).
    #[arg(short = 'o', long = "output", value_name = "BEST.mcap")]
    output: Option<PathBuf>,
    /// Plot the log, the start run and the best run (.svg or .png; one per case).
    #[arg(long, value_name = "FIT.svg")]
    plot: Option<PathBuf>,
}

/// The path of case `k`'s file: `path` itself for the first, `stem-caseK.ext` after.
fn per_case(path: &Path, k: usize) -> PathBuf {
    if k == 0 {
        return path.to_path_buf();
    }
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("fit");
    let ext = path.extension().and_then(|s| s.to_str()).unwrap_or("");
    path.with_file_name(format!("{stem}-case{}.{ext}", k + 1))
}

pub fn fit(args: FitArgs, m: &ArgMatches) -> Result<u8, Failure> {
    // Each --set belongs to the --case before it (none: every case).
    let set_at: Vec<usize> = m
        .indices_of("sets")
        .map(|i| i.collect())
        .unwrap_or_default();
    let case_at: Vec<usize> = m
        .indices_of("cases")
        .map(|i| i.collect())
        .unwrap_or_default();
    let mut global = vec![];
    let mut own: Vec<Vec<String>> = vec![vec![]; args.cases.len()];
    for (s, &i) in args.set.sets.iter().zip(&set_at) {
        match case_at.iter().rposition(|&c| c < i) {
            Some(k) => own[k].push(s.clone()),
            None => global.push(s.clone()),
        }
    }
    let mut src = Source::from_file(&args.config)?;
    for s in &global {
        src.set(s)?;
    }
    crate::config::build(&src)?;
    let mut cases: Vec<(PathBuf, Vec<String>)> = vec![];
    if let Some(l) = &args.log {
        cases.push((l.clone(), vec![]));
    }
    cases.extend(args.cases.iter().cloned().zip(own));
    if !(args.tolerance > 0.0) {
        return Err(Failure::input("--tolerance: expected a positive number"));
    }
    if let Some(p) = &args.plot {
        let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("");
        if !matches!(ext.to_ascii_lowercase().as_str(), "svg" | "png") {
            return Err(Failure::input(format!(
                "--plot {}: expected a .svg or .png file",
                p.display()
            )));
        }
    }
    let opts = args
        .how
        .options(PathBuf::new(), PathBuf::new(), None)
        .map_err(Failure::input)?;
    let prob = Problem::new(&src, &args.frees, &cases, opts, args.objective, args.phase)
        .map_err(Failure::of)?;
    for f in &prob.frees {
        if let Some(n) = &f.start_note {
            eprintln!("note: {n}");
        }
    }
    let settings = Settings {
        max_iter: args.max_iter,
        tolerance: args.tolerance,
        explore: args.explore,
        seed: args.seed,
    };
    // The evaluations a fit takes are known only for its design: the rest is an
    // estimate from the stages' typical counts (measured on the Hedy and 23-ft fits:
    // about 85 a parameter for the local searches and 260 for its profile, more with
    // the likelihood's noise order), raised as the fit passes it, so the time left is
    // an estimate and is said to be one.
    let p = prob.frees.len();
    let expected = crate::fit::search::design_size(p, &settings) + p * (85 + 260) + 20;
    let bar = indicatif::ProgressBar::new(expected as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "fit [{elapsed}] {pos} of ~{len} evaluations (the total an estimate), ~{eta} left; {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let progress = |n: usize, best: f64| {
        if n as u64 >= bar.length().unwrap_or(0) {
            bar.set_length((n as f64 * 1.2) as u64 + 1);
        }
        bar.set_position(n as u64);
        bar.set_message(format!("objective {best:.6}"));
    };
    let r = prob.fit(&settings, &progress).map_err(Failure::of)?;
    bar.finish_and_clear();
    crate::out!("{}", text(&prob, &r));
    for w in &r.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(p) = &args.json {
        let t = serde_json::to_string_pretty(&r).map_err(|e| fail(Kind::Failed)(e.into()))?;
        std::fs::write(p, t)
            .map_err(|e| fail(Kind::Failed)(anyhow!("--json {}: {e}", p.display())))?;
    }
    if let Some(p) = &args.out_config {
        let text = crate::fit::fitted_config(&prob, &r, &global, &src.text)
            .map_err(|e| fail(Kind::Failed)(anyhow!("--out-config: {e}")))?;
        std::fs::write(p, text)
            .map_err(|e| fail(Kind::Failed)(anyhow!("--out-config {}: {e}", p.display())))?;
    }
    if let Some(p) = &args.plot {
        for k in 0..prob.cases.len() {
            let best = &r.best_runs[k].report;
            let start = &r.start_runs[k].sim;
            let on_grid: Vec<f64> = best
                .series
                .t
                .iter()
                .map(|&t| crate::compare::log::interp(&start.t, &start.v, t).unwrap_or(f64::NAN))
                .collect();
            let path = per_case(p, k);
            report::plot_overlay(best, &[("start run".into(), on_grid)], &path)
                .map_err(|e| fail(Kind::Failed)(e.into()))?;
        }
    }
    if let Some(p) = &args.output {
        for k in 0..prob.cases.len() {
            record_best(&prob, &r, k, &per_case(p, k))?;
        }
    }
    if !r.converged {
        eprintln!(
            "error: the fit did not converge ({}); the best point found is reported and written",
            r.termination
        );
    }
    if !r.explains_log {
        eprintln!(
            "error: the best run does not explain the log: {}; the best point found is reported and written",
            r.explains_reason
        );
    }
    Ok(if r.converged && r.explains_log {
        0
    } else {
        super::exit_code(Kind::NotConverged)
    })
}

/// Records case `k`'s run at the best point, its metadata naming the fit.
fn record_best(prob: &Problem, r: &FitResult, k: usize, path: &Path) -> Result<(), Failure> {
    let src = prob
        .source_at(k, &r.best_theta)
        .map_err(|e| fail(Kind::Failed)(anyhow!(e)))?;
    let p = crate::config::build(&src)?;
    let stamp = humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string();
    let params: Vec<serde_json::Value> = r
        .parameters
        .iter()
        .map(|x| serde_json::to_value(x).unwrap_or_default())
        .collect();
    let info = RunInfo {
        command_line: std::env::args().collect::<Vec<_>>().join(" "),
        input_file: src.file.clone(),
        input_text: src.text.clone(),
        resolved_toml: src.resolved_toml(),
        overrides: src.overrides.clone(),
        params_json: serde_json::to_string_pretty(&p).unwrap_or_default(),
        wall_start_utc: stamp,
        extra: [
            (
                "fit_log".to_string(),
                prob.cases[k].log.display().to_string(),
            ),
            (
                "fit_parameters_json".to_string(),
                serde_json::to_string(&params).unwrap_or_default(),
            ),
            (
                "fit_objective".to_string(),
                format!(
                    "{} over {}: {} at the start, {} at the best point (converged: {})",
                    r.objective.kind,
                    r.objective.phase,
                    r.objective.start,
                    r.objective.end,
                    r.converged
                ),
            ),
        ]
        .into_iter()
        .collect(),
    };
    let mut rec = McapRecorder::create(
        path,
        true,
        RecordOptions::default(),
        &info,
        SceneSpec::new(&p),
    )
    .map_err(|e| fail(Kind::Failed)(e.into()))?;
    let out = crate::sim::run(&p, &mut rec as &mut dyn Recorder, None);
    if let Some(e) = out.error {
        return Err(fail(Kind::Failed)(anyhow!(
            "-o {}: the best run failed: {e}",
            path.display()
        )));
    }
    Ok(())
}

/// The result as a table.
fn text(prob: &Problem, r: &FitResult) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "fit: {} free parameter(s), {} log(s), objective {} over {}",
        prob.frees.len(),
        prob.cases.len(),
        r.objective.kind,
        r.objective.phase
    );
    let _ = writeln!(
        o,
        "  objective {:.6} at the start, {:.6} at the best point; {} evaluations ({} failed; {} design points, {} local searches) in {:.1} s",
        r.objective.start,
        r.objective.end,
        r.evaluations,
        r.failed_evaluations,
        r.design_points,
        r.starts,
        r.wall_time_s,
    );
    let _ = writeln!(
        o,
        "  converged: {} ({})",
        if r.converged { "yes" } else { "NO" },
        r.termination
    );
    let _ = writeln!(
        o,
        "  explains the log: {} ({})",
        if r.explains_log { "yes" } else { "NO" },
        r.explains_reason
    );
    let _ = writeln!(
        o,
        "  {:<36} {:>16} {:>44} {:>14}",
        "parameter", "best", "95 % interval", "start"
    );
    for (f, p) in prob.frees.iter().zip(&r.parameters) {
        let ci = p.interval_text(&|v| f.show(v));
        let _ = writeln!(
            o,
            "  {:<36} {:>16} {:>44} {:>14}{}",
            f.path,
            f.show(p.value_si),
            ci,
            f.show(p.start_si),
            match (p.informed, p.ci95_si.is_some()) {
                (true, _) => "",
                (false, true) => "  (not informed on both sides)",
                (false, false) => "",
            }
        );
    }
    if prob.frees.len() > 1 {
        let _ = writeln!(o, "  correlation:");
        for (i, row) in r.correlation.iter().enumerate() {
            let cells: Vec<String> = row
                .iter()
                .map(|c| c.map_or("     -".into(), |c| format!("{c:+.3}")))
                .collect();
            let _ = writeln!(o, "    {:<34} {}", prob.frees[i].path, cells.join("  "));
        }
    }
    for c in &r.cases {
        let off = match c.offset_ci95_s {
            Some([a, b]) => format!("{:+.6} s (95 % {a:+.6} .. {b:+.6})", c.offset_s),
            None => format!("{:+.6} s", c.offset_s),
        };
        let _ = writeln!(
            o,
            "  log {}: offset {off}{}, sign {}, correlation {:.4}, window {:.3}-{:.3} s, noise AR({}), residual rms {:.4} g against the log's noise {:.4} g",
            c.log,
            if c.offset_at_bound { " ON THE SEARCH WINDOW'S EDGE" } else { "" },
            c.polarity,
            c.correlation,
            c.window_s[0],
            c.window_s[1],
            c.noise_order,
            c.verdict.residual_rms,
            c.verdict.noise.rms
        );
        let _ = writeln!(o, "    judged by {}", c.verdict.judged_by);
        if let Some(l) = &c.logger_check {
            let _ = writeln!(
                o,
                "    logger check: {} ({} evaluations, {:.2} s)",
                if l.filtered {
                    l.text()
                } else {
                    format!(
                        "no low-pass explains the log better than none (the best, {}-pole {} at {:.1} Hz: likelihood ratio {:.2}, below {:.2})",
                        l.order, l.kind, l.cutoff_hz, l.likelihood_ratio, l.threshold
                    )
                },
                l.evaluations,
                l.wall_time_s
            );
        }
    }
    for n in &r.notes {
        let _ = writeln!(o, "  note: {n}");
    }
    o
}
