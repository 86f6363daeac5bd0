//! A parameter's dispersion from its per-test estimates: each family (normal,
//! lognormal, uniform, triangular) about a location that is a constant or a line in a
//! condition, fitted by maximum likelihood with each estimate's own measurement error
//! (`mle`), chosen by AIC, checked by Anderson-Darling, with parametric-bootstrap
//! intervals.
//!
//! Small samples: the maximum-likelihood scatter is biased low (for a normal by the
//! factor sqrt((n - k)/n)); the scatter parameters are bias-corrected with the
//! parametric bootstrap (twice the estimate less the replicates' mean, in log scale).
//! The intervals are the bootstrap's basic intervals in the same scales.

use super::mle::line_fit;
pub use super::mle::{anderson_darling, fit, Limit, Location, Model, Sample};
use crate::dist::{inv_phi, Family};
use rand::SeedableRng;
use rand_distr::Distribution;
use serde::Serialize;

/// A draw of a sample like `s` (same conditions and measurement errors) from `m`. A
/// censored estimate stays censored at its limit when the draw falls on that side;
/// otherwise it is observed with the median error of the observed ones.
fn simulate(m: &Model, s: &Sample, rng: &mut rand_chacha::ChaCha8Rng) -> Sample {
    let mut out = s.clone();
    let median = |v: Vec<f64>| -> f64 {
        let mut v: Vec<f64> = v.into_iter().filter(|x| x.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        if v.is_empty() {
            0.0
        } else {
            v[v.len() / 2]
        }
    };
    let obs = |v: &Vec<f64>| {
        (0..s.x.len())
            .filter(|&i| s.lim[i] == Limit::Observed)
            .map(|i| v[i])
            .collect::<Vec<f64>>()
    };
    let (s_med, sl_med) = (median(obs(&s.s)), median(obs(&s.s_log)));
    for i in 0..s.x.len() {
        let d = m.at(s.c[i]);
        let u: f64 = rand_distr::Uniform::new(0.0, 1.0)
            .expect("unit")
            .sample(rng);
        let theta = d.quantile(u);
        let z: f64 = rand_distr::StandardNormal.sample(rng);
        match s.lim[i] {
            Limit::Below(l) if theta < l => continue,
            Limit::Above(l) if theta > l => continue,
            Limit::Observed => {}
            _ => {
                out.lim[i] = Limit::Observed;
                out.s[i] = s_med;
                out.s_log[i] = sl_med;
            }
        }
        out.x[i] = if m.family.log_space() {
            theta * (out.s_log[i] * z).exp()
        } else {
            theta + out.s[i].max(0.0) * z
        };
    }
    out
}

/// One family's fit and its checks.
#[derive(Debug, Clone, Serialize)]
pub struct Candidate {
    pub family: Family,
    /// The fit (None: the family cannot describe the sample).
    pub model: Option<Model>,
    pub log_likelihood: f64,
    pub aic: f64,
    /// Anderson-Darling statistic of the estimates' transforms and its p-value by
    /// parametric bootstrap (the parameters refitted in every replicate).
    pub anderson_darling: f64,
    pub ad_p_value: f64,
    pub note: String,
    #[serde(skip)]
    replicates: Vec<Model>,
}

/// Replicates of each parametric bootstrap.
pub const BOOTSTRAP: usize = 199;

/// Fits `family` and its bootstrap (`BOOTSTRAP` replicates from `seed`).
pub fn candidate(family: Family, location: Location, s: &Sample, seed: u64) -> Candidate {
    let Some(m) = fit(family, location, s) else {
        return Candidate {
            family,
            model: None,
            log_likelihood: f64::NAN,
            aic: f64::INFINITY,
            anderson_darling: f64::NAN,
            ad_p_value: f64::NAN,
            note: if family.log_space() {
                "not a candidate: a value or its interval's lower end is not positive".into()
            } else {
                "not a candidate for this sample".into()
            },
            replicates: vec![],
        };
    };
    let ll = -m.nll(s);
    let aic = 2.0 * m.parameters() as f64 - 2.0 * ll;
    let ad = anderson_darling(&m.pit(s));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ (family as u64) << 56);
    let mut reps = vec![];
    let mut above = 0;
    for _ in 0..BOOTSTRAP {
        let sb = simulate(&m, s, &mut rng);
        if let Some(mb) = fit(family, location, &sb) {
            if anderson_darling(&mb.pit(&sb)) >= ad {
                above += 1;
            }
            reps.push(mb);
        }
    }
    Candidate {
        family,
        log_likelihood: ll,
        aic,
        anderson_darling: ad,
        ad_p_value: (1 + above) as f64 / (1 + reps.len()) as f64,
        note: String::new(),
        model: Some(m),
        replicates: reps,
    }
}

/// A reported quantity of the chosen model, with its 95 % bootstrap interval.
#[derive(Debug, Clone, Serialize)]
pub struct Estimate {
    pub name: String,
    pub value: f64,
    pub ci95: [f64; 2],
}

/// What a parameter's dispersion came to.
#[derive(Debug, Clone, Serialize)]
pub struct Fitted {
    pub family: Family,
    /// The model flown (bias-corrected scatter).
    pub model: Model,
    /// "AIC over the candidates", or why the fallback was taken.
    pub method: String,
    pub candidates: Vec<Candidate>,
    /// The location at the reference conditions (trend: the lowest and highest tested),
    /// the slope (trend), and each scatter parameter, with intervals.
    pub estimates: Vec<Estimate>,
    pub n: usize,
}

/// Fewest estimates a family is fitted to (constant; a trend needs one more).
pub const MIN_TESTS: usize = 5;

/// The dispersion of a sample: every family in `families` fitted, the lowest AIC
/// chosen, its scatter bias-corrected and its quantities given bootstrap intervals.
/// With fewer estimates than `MIN_TESTS` (+1 for a trend), a uniform over the observed
/// range (about the least-squares line for a trend).
pub fn disperse(s: &Sample, location: Location, families: &[Family], seed: u64) -> Fitted {
    let need = MIN_TESTS + usize::from(location != Location::Constant);
    let refs = reference_conditions(s);
    if s.x.len() < need || s.observed_count() < 3 {
        // The fallback describes the observed estimates alone.
        let keep: Vec<usize> = (0..s.x.len())
            .filter(|&i| s.lim[i] == Limit::Observed)
            .collect();
        let s = &s.subset(&keep);
        let n = s.x.len();
        // CPAS's fallback: uniform over what was seen.
        let super::mle::LineData { c0, uc, y } = super::mle::LineData::of(location, s);
        let line = match location {
            Location::Constant => {
                let lo = s.x.iter().cloned().fold(f64::INFINITY, f64::min);
                let hi = s.x.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                vec![0.5 * (lo + hi)]
            }
            _ => {
                let (a, b) = line_fit(&uc, &y);
                vec![a, b]
            }
        };
        let mut model = Model {
            family: Family::Uniform,
            location,
            line,
            c0,
            scatter: vec![1.0],
        };
        let half = (0..n)
            .map(|i| (s.x[i] - model.loc(s.c[i])).abs())
            .fold(0.0, f64::max)
            .max(1e-12 * s.x.iter().map(|x| x.abs()).fold(0.0, f64::max));
        model.scatter = vec![half];
        let estimates = describe(&model, &refs, &[]);
        return Fitted {
            family: Family::Uniform,
            model,
            method: format!(
                "{n} usable estimates, fewer than the {need} a fit of the families needs (or than 3 observed): uniform over the observed range{} (as CPAS did), no intervals",
                if location == Location::Constant { "" } else { " about the least-squares line" }
            ),
            candidates: vec![],
            estimates,
            n,
        };
    }
    let n = s.x.len();
    let candidates: Vec<Candidate> = families
        .iter()
        .map(|&f| candidate(f, location, s, seed))
        .collect();
    let best = candidates
        .iter()
        .filter(|c| c.model.is_some())
        .min_by(|a, b| a.aic.total_cmp(&b.aic))
        .expect("the normal always fits");
    let m = best.model.clone().expect("chosen");
    // Bias correction of the scatter (log scale) from the replicates.
    let reps = &best.replicates;
    let mut model = m.clone();
    for (j, v) in model.scatter.iter_mut().enumerate() {
        let mean = reps.iter().map(|r| r.scatter[j].ln()).sum::<f64>() / reps.len().max(1) as f64;
        if !reps.is_empty() && mean.is_finite() {
            *v = (2.0 * m.scatter[j].ln() - mean).exp();
        }
    }
    let estimates = describe(&m, &refs, reps)
        .into_iter()
        .zip(describe(&model, &refs, &[]))
        .map(|(e, bc)| Estimate {
            value: bc.value,
            ..e
        })
        .collect();
    Fitted {
        family: best.family,
        model,
        method: format!(
            "lowest AIC of {} candidates; scatter bias-corrected by the parametric bootstrap ({} replicates)",
            candidates.iter().filter(|c| c.model.is_some()).count(),
            reps.len()
        ),
        candidates,
        estimates,
        n,
    }
}

/// The lowest and highest condition of the sample.
fn reference_conditions(s: &Sample) -> [f64; 2] {
    [
        s.c.iter().cloned().fold(f64::INFINITY, f64::min),
        s.c.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
    ]
}

/// The model's reported quantities, with basic bootstrap intervals from `reps`
/// (locations and slopes in their own scale, scatter in log scale; none without
/// replicates).
fn describe(m: &Model, refs: &[f64; 2], reps: &[Model]) -> Vec<Estimate> {
    type Q = (String, Box<dyn Fn(&Model) -> f64>, bool);
    let mut qs: Vec<Q> = vec![];
    match m.location {
        Location::Constant => qs.push(("location".into(), Box::new(|m: &Model| m.loc(0.0)), false)),
        Location::Trend { .. } => {
            let (a, b) = (refs[0], refs[1]);
            qs.push((
                "location_at_lowest_condition".into(),
                Box::new(move |m: &Model| m.loc(a)),
                false,
            ));
            qs.push((
                "location_at_highest_condition".into(),
                Box::new(move |m: &Model| m.loc(b)),
                false,
            ));
            qs.push(("slope".into(), Box::new(|m: &Model| m.line[1]), false));
        }
    }
    let names: &[&str] = match m.family {
        Family::Normal => &["sd"],
        Family::Lognormal => &["log_sd"],
        Family::Uniform => &["half_width"],
        Family::Triangular => &["below", "above"],
    };
    for (j, n) in names.iter().enumerate() {
        qs.push((n.to_string(), Box::new(move |m: &Model| m.scatter[j]), true));
    }
    qs.into_iter()
        .map(|(name, f, log)| {
            let v = f(m);
            let ci95 = if reps.len() >= 20 {
                let t = |x: f64| if log { x.ln() } else { x };
                let back = |x: f64| if log { x.exp() } else { x };
                let mut r: Vec<f64> = reps
                    .iter()
                    .map(|r| t(f(r)))
                    .filter(|x| x.is_finite())
                    .collect();
                r.sort_by(f64::total_cmp);
                let q = |p: f64| {
                    let h = p * (r.len() - 1) as f64;
                    let (i, fr) = (h.floor() as usize, h.fract());
                    r[i] + fr * (r[(i + 1).min(r.len() - 1)] - r[i])
                };
                let (lo, hi) = (q(0.025), q(0.975));
                let mut ci = [back(2.0 * t(v) - hi), back(2.0 * t(v) - lo)];
                if ci[0] > ci[1] {
                    ci.swap(0, 1);
                }
                ci
            } else {
                [f64::NAN, f64::NAN]
            };
            Estimate {
                name,
                value: v,
                ci95,
            }
        })
        .collect()
}

/// The Gaussian copula's correlation of several parameters from their estimates'
/// normal scores (each estimate through its own dispersion's distribution function).
pub fn normal_scores(m: &Model, s: &Sample) -> Vec<f64> {
    m.pit(s)
        .into_iter()
        .map(|u| inv_phi(u.clamp(1e-9, 1.0 - 1e-9)))
        .collect()
}

/// Pearson correlation and its 95 % interval (Fisher's z).
pub fn correlation(a: &[f64], b: &[f64]) -> (f64, [f64; 2]) {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let sab: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let saa: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let sbb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    let r = (sab / (saa * sbb).sqrt()).clamp(-0.999_999, 0.999_999);
    let z = r.atanh();
    let h = 1.959_963_984_540_054 / (n - 3.0).max(1.0).sqrt();
    (r, [(z - h).tanh(), (z + h).tanh()])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::file::TrendSpace;
    use crate::dist::Dist;

    fn sample(d: &dyn Fn(f64) -> Dist, n: usize, seed: u64, err: f64) -> (Sample, Vec<f64>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let c: Vec<f64> = (0..n)
            .map(|i| 300.0 + 2200.0 * i as f64 / (n - 1) as f64)
            .collect();
        let mut x = vec![];
        let mut truth = vec![];
        for &ci in &c {
            let dd = d(ci);
            let u: f64 = rand_distr::Uniform::new(0.0, 1.0).unwrap().sample(&mut rng);
            let th = dd.quantile(u);
            let z: f64 = rand_distr::StandardNormal.sample(&mut rng);
            truth.push(th);
            x.push(th + err * z);
        }
        let s_log = x.iter().map(|v: &f64| err / v.abs()).collect();
        (Sample::observed(x, vec![err; n], s_log, c), truth)
    }

    #[test]
    fn aic_recovers_the_family_of_a_large_sample() {
        let cases = [
            Dist::new(Family::Normal, 10.0, 1.0, 0.0),
            Dist::new(Family::Lognormal, 10.0, 0.5, 0.0),
            Dist::new(Family::Uniform, 10.0, 2.0, 0.0),
            Dist::new(Family::Triangular, 10.0, 1.0, 4.0),
        ];
        for (k, d) in cases.iter().enumerate() {
            let (s, _) = sample(&|_| *d, 600, 11 + k as u64, 0.0);
            let fits: Vec<(Family, f64)> = Family::ALL
                .iter()
                .filter_map(|&f| {
                    fit(f, Location::Constant, &s)
                        .map(|m| (f, 2.0 * m.parameters() as f64 + 2.0 * m.nll(&s)))
                })
                .collect();
            let best = fits.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
            assert_eq!(best.0, d.family, "{d:?}: {fits:?}");
        }
    }

    #[test]
    fn the_measurement_error_is_taken_out_of_the_scatter() {
        // True sd 1 observed with an error of sd 1: the estimates spread by sqrt(2),
        // the fit recovers 1.
        let d = Dist::new(Family::Normal, 5.0, 1.0, 0.0);
        let (s, _) = sample(&|_| d, 4000, 3, 1.0);
        let m = fit(Family::Normal, Location::Constant, &s).unwrap();
        assert!((m.scatter[0] - 1.0).abs() < 0.06, "{:?}", m.scatter);
        let (s, _) = sample(&|_| Dist::new(Family::Uniform, 0.0, 2.0, 0.0), 4000, 4, 0.5);
        let m = fit(Family::Uniform, Location::Constant, &s).unwrap();
        assert!((m.scatter[0] - 2.0).abs() < 0.08, "{:?}", m.scatter);
    }

    #[test]
    fn a_trend_and_its_lognormal_scatter_are_recovered() {
        // Fig. 6's line: 0.020 s at 300 psf to 0.008 s at 2500 psf, a power law, with
        // lognormal scatter of log sd 0.15.
        let b = (0.008f64 / 0.020).ln() / (2500f64 / 300.0).ln();
        let law = move |c: f64| 0.020 * (c / 300.0).powf(b);
        let (s, _) = sample(
            &|c| Dist::new(Family::Lognormal, law(c), 0.15, 0.0),
            800,
            5,
            0.0,
        );
        let m = fit(
            Family::Lognormal,
            Location::Trend {
                space: TrendSpace::Log,
            },
            &s,
        )
        .unwrap();
        assert!((m.line[1] - b).abs() < 0.03, "{:?}", m.line);
        assert!((m.loc(1000.0) / law(1000.0) - 1.0).abs() < 0.02);
        assert!((m.scatter[0] - 0.15).abs() < 0.01);
    }

    #[test]
    fn bootstrap_intervals_cover_the_truth_at_their_level() {
        // Forty samples of 12 from a normal trend with measurement error: the 95 %
        // intervals of the scatter and of the location at the lowest condition cover
        // the truth in at least 34 of 40 (binomial: 95 % coverage gives >= 35 in 91 %
        // of studies, >= 34 in 97 %).
        let law = |c: f64| 0.02 - 4e-6 * c;
        let mut cover = [0usize; 2];
        let studies = 40;
        for k in 0..studies {
            let (s, _) = sample(
                &|c| Dist::new(Family::Normal, law(c), 0.002, 0.0),
                12,
                100 + k,
                0.001,
            );
            let f = disperse(
                &s,
                Location::Trend {
                    space: TrendSpace::Linear,
                },
                &[Family::Normal],
                7 + k,
            );
            let get = |n: &str| f.estimates.iter().find(|e| e.name == n).unwrap().clone();
            let sd = get("sd");
            let lo = get("location_at_lowest_condition");
            if (sd.ci95[0]..=sd.ci95[1]).contains(&0.002) {
                cover[0] += 1;
            }
            if (lo.ci95[0]..=lo.ci95[1]).contains(&law(300.0)) {
                cover[1] += 1;
            }
        }
        assert!(cover.iter().all(|&c| c >= 34), "{cover:?} of {studies}");
    }

    #[test]
    fn censored_estimates_are_taken_for_what_they_say() {
        // A lognormal (median 10 ms, log sd 0.3) whose values below a detection limit
        // of 9 ms are known only to lie below it (a third of them): the censored
        // likelihood recovers the median and scatter; leaving them out does not.
        let d = Dist::new(Family::Lognormal, 0.010, 0.3, 0.0);
        let (mut s, _) = sample(&|_| d, 3000, 21, 0.0);
        let (x, c) = (s.x.clone(), s.c.clone());
        let limit = 0.009;
        for i in 0..s.x.len() {
            s.s_log[i] = 1e-4;
            if s.x[i] < limit {
                s.lim[i] = Limit::Below(limit);
                s.x[i] = limit;
            }
        }
        assert!(s.observed_count() < 2400);
        let m = fit(Family::Lognormal, Location::Constant, &s).unwrap();
        assert!((m.line[0] / 0.010 - 1.0).abs() < 0.03, "{:?}", m.line);
        assert!((m.scatter[0] / 0.3 - 1.0).abs() < 0.06, "{:?}", m.scatter);
        let keep: Vec<usize> = (0..x.len()).filter(|&i| x[i] >= limit).collect();
        let pick = |v: &Vec<f64>| keep.iter().map(|&i| v[i]).collect::<Vec<f64>>();
        let dropped = Sample::observed(
            pick(&x),
            vec![0.0; keep.len()],
            vec![1e-4; keep.len()],
            pick(&c),
        );
        let b = fit(Family::Lognormal, Location::Constant, &dropped).unwrap();
        assert!(b.line[0] / 0.010 - 1.0 > 0.05, "{:?}", b.line);
    }

    #[test]
    fn few_estimates_fall_back_to_the_observed_range() {
        let s = Sample::observed(
            vec![1.0, 2.0, 4.0],
            vec![0.1; 3],
            vec![0.1; 3],
            vec![0.0; 3],
        );
        let f = disperse(&s, Location::Constant, &Family::ALL, 1);
        assert_eq!(f.family, Family::Uniform);
        let d = f.model.at(0.0);
        assert_eq!(d.support(), (1.0, 4.0));
        assert!(f.method.contains("fewer"));
    }

    #[test]
    fn the_anderson_darling_statistic_is_small_for_uniform_scores() {
        let u: Vec<f64> = (0..100).map(|i| (i as f64 + 0.5) / 100.0).collect();
        assert!(anderson_darling(&u) < 0.1);
        let bad: Vec<f64> = (0..100).map(|i| 0.5 + 0.4 * (i as f64 / 100.0)).collect();
        assert!(anderson_darling(&bad) > 5.0);
    }
}
