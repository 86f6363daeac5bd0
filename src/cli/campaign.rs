//! `chutesim campaign`: a test campaign reduced to dispersions and design loads (see
//! `chutesim::campaign`).

use crate::Failure;
use anyhow::anyhow;
use chutesim::campaign::{self, Campaign, RunOptions};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub(crate) struct CampaignArgs {
    /// The campaign file (TOML): input, free parameters and their dispersion models,
    /// log options, tests, Monte Carlo.
    campaign: PathBuf,
    /// Folder of the results (created): estimates.csv, dispersions.toml,
    /// montecarlo.csv, loads.json, loads.txt, exceedance.svg, dispersions.svg, and the
    /// copies of every input with their digests (inputs/, manifest.json).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Fit every test again even where DIR/fits.json holds this campaign's fits.
    #[arg(long)]
    refit: bool,
    /// Monte Carlo cases (replaces monte_carlo.cases).
    #[arg(long, value_name = "N")]
    cases: Option<usize>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

pub(crate) fn campaign(args: CampaignArgs) -> Result<u8, Failure> {
    let fail = |e: campaign::CampaignError| Failure {
        code: e.code(),
        err: anyhow!("{e}"),
    };
    if let Some(t) = args.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .map_err(|e| Failure {
                code: 2,
                err: anyhow!("--threads: {e}"),
            })?;
    }
    if args.cases == Some(0) {
        return Err(Failure {
            code: 2,
            err: anyhow!("--cases: must be at least 1"),
        });
    }
    let c = Campaign::read(&args.campaign).map_err(fail)?;
    let bar = indicatif::ProgressBar::new(c.tests.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg:>14} {bar:40} {pos}/{len} [{elapsed}, eta {eta}]")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let stage = std::sync::Mutex::new(String::new());
    let progress = |what: &str, done: usize, total: usize| {
        let mut s = stage.lock().expect("progress");
        if *s != what {
            *s = what.to_string();
            bar.reset();
            bar.set_length(total as u64);
            bar.set_message(what.to_string());
        }
        bar.set_position(done as u64);
    };
    let opts = RunOptions {
        out: args.out.clone(),
        refit: args.refit,
        cases: args.cases,
        command_line: std::env::args().collect::<Vec<_>>().join(" "),
    };
    let r = campaign::run(&c, &opts, &progress);
    bar.finish_and_clear();
    let o = r.map_err(fail)?;
    print!("{}", campaign::output_text(&c, &o));
    for w in &o.warnings {
        eprintln!("warning: {w}");
    }
    eprintln!(
        "{} tests {} in {:.1} s, {} cases in {:.1} s -> {}",
        o.estimates.len(),
        if o.reused_fits { "reused from fits.json" } else { "fitted" },
        o.fit_time_s,
        o.loads.cases,
        o.mc_time_s,
        args.out.display()
    );
    Ok(0)
}
