//! `chutesim campaign`: a test campaign reduced to dispersions and design loads (see
//! `crate::campaign`).

use super::{Failure, Parallel};
use crate::campaign::{self, Campaign, RunOptions};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct CampaignArgs {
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
    /// Fit the tests and their dispersions only (fits.json, estimates.csv,
    /// dispersions.toml): the first step before the Monte Carlo's shards.
    #[arg(long, conflicts_with = "shard")]
    no_monte_carlo: bool,
    /// Rows of the sensitivity study of the stages' peak loads over the fitted
    /// dispersions after the Monte Carlo (Sobol' indices, or Shapley effects when the
    /// dispersions are correlated; Sobol rounds up to a power of two; 0: none).
    #[arg(long, default_value_t = 64, value_name = "N")]
    sensitivity_samples: usize,
    /// The threads, and the Monte Carlo's slice: `--shard` flies only its cases into
    /// montecarlo-shard-I-of-N.csv, reusing DIR/fits.json; a later run without --shard
    /// merges the complete set and gives the loads.
    #[command(flatten)]
    parallel: Parallel,
}

pub fn campaign(args: CampaignArgs) -> Result<u8, Failure> {
    let fail = Failure::of::<campaign::CampaignError>;
    args.parallel.start_threads()?;
    if args.cases == Some(0) {
        return Err(Failure::input("--cases: must be at least 1"));
    }
    let shard = args.parallel.shard()?;
    let c = Campaign::read(&args.campaign).map_err(fail)?;
    let bar = indicatif::ProgressBar::new(c.tests.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg:>14} {bar:40} {pos}/{len} [{elapsed}, eta {eta}]",
        )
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
        shard,
        no_monte_carlo: args.no_monte_carlo,
        sensitivity_samples: args.sensitivity_samples,
        command_line: std::env::args().collect::<Vec<_>>().join(" "),
    };
    let r = campaign::run(&c, &opts, &progress);
    bar.finish_and_clear();
    let o = r.map_err(fail)?;
    crate::out!("{}", campaign::output_text(&c, &o));
    for w in &o.warnings {
        eprintln!("warning: {w}");
    }
    eprintln!(
        "{} tests {} in {:.1} s; Monte Carlo {} in {:.1} s -> {}",
        o.estimates.len(),
        if o.reused_fits {
            "reused from fits.json"
        } else {
            "fitted"
        },
        o.fit_time_s,
        o.monte_carlo,
        o.mc_time_s,
        args.out.display()
    );
    Ok(0)
}
