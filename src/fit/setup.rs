//! The likelihood's data of each case: the log's samples with the sign the start's
//! alignment chose (filtered on its own uniform grid with `--cfc`), the compared samples
//! (the window of a run, fixed while the parameters move), the offset's search window.

use super::likelihood::CaseData;
use super::verdict::QUIET_MAX_S;
use super::{Hold, Lik, Problem, Simulated, TRIAL_SEARCH_S};
use crate::compare::resample;
use crate::compare::PolarityChoice;
use std::ops::Range;

/// Fewest compared samples a case may have.
pub const MIN_SAMPLES: usize = 20;
/// Samples evaluated either side of the compared ones for a filtered model, s (the CFC
/// filter's start-up transient dies out well within it for classes 60 and up).
pub const FILTER_PAD_S: f64 = 0.2;

impl Problem {
    /// Each case's data from its run `runs[k]` aligned at `offsets[k]`; the noise
    /// orders start white (or are kept from `prev`).
    pub(crate) fn prepare(
        &self,
        runs: &[Simulated],
        offsets: &[f64],
        holds: &[Hold],
        prev: Option<&Lik>,
    ) -> Result<Lik, String> {
        let mut data = vec![];
        for (k, case) in self.cases.iter().enumerate() {
            let name = case.log.display();
            let raw = &case.raw;
            let sign = match holds[k].polarity {
                PolarityChoice::Inverted => -1.0,
                _ => 1.0,
            };
            let mut t = raw.t.clone();
            let mut y: Vec<f64> = raw.v.iter().map(|v| sign * v).collect();
            let median_dt = raw.median_dt_s;
            let mut filter = None;
            let clip: Vec<i8> = raw.clip.iter().map(|c| (sign as i8) * c).collect();
            if self.compare.cfc.is_some() && !clip.is_empty() {
                return Err(format!(
                    "{name}: --cfc on a clipped log ({} samples on the sensor's rail): the filter spreads the rail into its neighbours, which then cannot be censored; fit without --cfc, or cut the clipped stretch with --log-window",
                    clip.iter().filter(|c| **c != 0).count()
                ));
            }
            if let Some(class) = self.compare.cfc {
                // The filter needs uniform samples: the log on its own grid (at --rate
                // or its median rate), filtered once; the model, filtered the same way
                // on the same grid at every trial.
                let dt = self.compare.rate_hz.map_or(median_dt, |r| 1.0 / r);
                let (t0, t1) = (t[0], t[t.len() - 1]);
                let n = crate::compare::grid_samples(t1 - t0, dt)
                    .map_err(|e| format!("{name}: --cfc: {e}"))?;
                let u = resample(&t, &y, t0, dt, n);
                y = crate::compare::cfc::cfc_filter(&u, dt, class)
                    .map_err(|e| format!("{name}: --cfc: {e}"))?;
                t = (0..n).map(|i| t0 + i as f64 * dt).collect();
                if self.compare.cfc_simulated {
                    filter = Some((class, dt));
                }
            }
            let off = offsets[k];
            let run = &runs[k];
            let (r0, r1) = (run.curve.start(), run.curve.end());
            let (w0, w1) = match self.window(&run.sim)? {
                Some((a, b)) => (a.max(r0), b.min(r1)),
                None => (r0, r1),
            };
            let a = t.partition_point(|&x| x + off < w0);
            let b = t.partition_point(|&x| x + off <= w1);
            if b < a + MIN_SAMPLES {
                return Err(format!(
                    "{name}: aligned at offset {off:+.6} s, the log has {} samples in the compared window {w0:.3}-{w1:.3} s of the run (at least {MIN_SAMPLES} needed); give --offset or --window",
                    b.saturating_sub(a)
                ));
            }
            let dt = t.get(1).map_or(median_dt, |_| {
                if filter.is_some() {
                    t[1] - t[0]
                } else {
                    median_dt
                }
            });
            let pad = (FILTER_PAD_S / dt).ceil() as usize;
            let span = a.saturating_sub(pad)..(b + pad).min(t.len());
            let window = match self.compare.offset_s {
                Some(c) => (c, c),
                None => {
                    let half = TRIAL_SEARCH_S.min(self.compare.search_s);
                    (off - half, off + half)
                }
            };
            data.push(CaseData {
                t,
                y,
                idx: a..b,
                span,
                filter,
                log_filtered: self.compare.cfc.is_some(),
                window,
                step: 0.5 * median_dt,
                width: dt,
                sampling: self.compare.sampling,
                clip,
            });
        }
        let orders = match prev {
            Some(l) => l.orders.clone(),
            None => vec![0; self.cases.len()],
        };
        Ok(Lik {
            data,
            orders,
            tolerances: prev.map_or(Some(self.tolerances), |l| l.tolerances),
        })
    }
}

/// The samples of `d` before the run's first motion at `run_start` (aligned at
/// `offset`): up to `QUIET_MAX_S` of them, ending two samples before it and before the
/// compared ones.
pub fn quiet_range(d: &CaseData, offset: f64, run_start: f64) -> Range<usize> {
    let step = 2.0 * d.step;
    let end =
        d.t.partition_point(|&x| x + offset < run_start - 2.0 * step)
            .min(d.idx.start);
    let begin =
        d.t.partition_point(|&x| x + offset < run_start - QUIET_MAX_S);
    // A filtered log needs no margin at its head: the filter's ends are extended by
    // odd reflection (`cfc_filter`), so the start-up transient is of the noise's size.
    begin.min(end)..end
}
