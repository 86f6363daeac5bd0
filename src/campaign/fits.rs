//! The campaign's fits: every test fitted with `fit`'s defaults in parallel, and the
//! digest that keys the cache of them (`fits.json`).

use super::{io, Campaign, CampaignError, ParamEstimate, TestEstimate};
use crate::fit::{Objective, PhaseChoice, Problem, Settings};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Fits every test of `c` in parallel; `done` is called as each finishes.
pub fn fit_tests(
    c: &Campaign,
    done: &(dyn Fn() + Sync),
) -> Result<Vec<TestEstimate>, CampaignError> {
    let frees: Vec<String> = c.frees.iter().map(|f| f.spec.clone()).collect();
    let settings = Settings {
        max_iter: 300,
        tolerance: 1e-2,
        explore: c.explore,
        seed: c.fit_seed,
    };
    let results: Vec<Result<TestEstimate, CampaignError>> = (0..c.tests.len())
        .into_par_iter()
        .map(|k| {
            let t = &c.tests[k];
            let at = |m: String| {
                CampaignError::Input(
                    c.src
                        .error(&format!("test[{k}]"), format!("test '{}': {m}", t.name))
                        .to_string(),
                )
            };
            let src = c.test_source(k)?;
            let opts = t
                .options
                .options(PathBuf::new(), PathBuf::new(), None)
                .map_err(&at)?;
            let prob = Problem::new(
                &src,
                &frees,
                &[(t.log.clone(), vec![])],
                opts,
                Objective::Likelihood,
                PhaseChoice::All,
            )
            .map_err(|e| at(e.to_string()))?;
            let r = prob
                .fit(&settings, &|_, _| {})
                .map_err(|e| at(e.to_string()))?;
            done();
            let conditions: Vec<(String, String)> = t
                .set
                .iter()
                .filter_map(|a| a.split_once('='))
                .map(|(p, v)| (p.trim().to_string(), v.trim().to_string()))
                .collect();
            let condition_si = conditions
                .iter()
                .filter_map(|(p, _)| {
                    crate::sweep::random::value_si(&src, p).map(|v| (p.clone(), v))
                })
                .collect();
            let case = &r.cases[0];
            Ok(TestEstimate {
                name: t.name.clone(),
                log: t.log_text.clone(),
                conditions,
                condition_si,
                // The campaign's parameters; a logger's fitted cutoff (appended after
                // them, `--anti-alias fit`) is a nuisance of that test's log, said in
                // its warnings.
                params: r
                    .parameters
                    .iter()
                    .take(frees.len())
                    .map(|p| {
                        let [lo, hi] = p.ci95_si.unwrap_or(p.bounds_si);
                        ParamEstimate {
                            path: p.path.clone(),
                            value_si: p.value_si,
                            lo_si: lo,
                            hi_si: hi,
                            informed: p.informed,
                            at_bound: p.at_bound,
                            interval: p.interval.clone(),
                        }
                    })
                    .collect(),
                converged: r.converged,
                explains_log: r.explains_log,
                explains_reason: r.explains_reason.clone(),
                objective: r.objective.end,
                offset_s: case.offset_s,
                noise_order: case.noise_order,
                evaluations: r.evaluations,
                wall_time_s: r.wall_time_s,
                warnings: r
                    .warnings
                    .iter()
                    .cloned()
                    .chain(r.parameters.iter().skip(frees.len()).map(|p| {
                        let ci = p.ci95_si.map_or("no interval".to_string(), |[lo, hi]| {
                            format!("95 % interval {lo:.4}-{hi:.4} Hz, {}", p.interval)
                        });
                        format!("the logger's fitted cutoff {} = {} ({ci})", p.path, p.value)
                    }))
                    .collect(),
            })
        })
        .collect();
    results.into_iter().collect()
}

/// The digest that keys the fits: the campaign file, the input, every log, the program.
pub(super) fn fits_key(c: &Campaign) -> Result<String, CampaignError> {
    use sha2::Digest;
    let mut h = sha2::Sha256::new();
    h.update(c.src.text.as_bytes());
    h.update(c.input_text.as_bytes());
    for t in &c.tests {
        h.update(std::fs::read(&t.log).map_err(|e| io(&t.log, e))?);
    }
    h.update(env!("CARGO_PKG_VERSION").as_bytes());
    h.update(crate::GIT_COMMIT.as_bytes());
    Ok(format!("{:x}", h.finalize()))
}

#[derive(Serialize, Deserialize)]
pub(super) struct FitsFile {
    pub(super) key: String,
    pub(super) tests: Vec<TestEstimate>,
}
