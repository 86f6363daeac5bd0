//! The minimiser of `fit`, on the unit box of the bounds: a space-filling design (a
//! maximin Latin hypercube, seeded, sized to the number of parameters) evaluated in
//! parallel, then Nelder-Mead (argmin) from the best distinct design points. A start
//! whose neighbourhood is flat (a plateau: the objective does not change across the
//! first simplex) is reported and left for the next.

use super::FitError;
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::Mutex;

/// How the minimiser runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Nelder-Mead iterations per round (two rounds per start).
    pub max_iter: u64,
    /// Converged when the spread (sd) of the simplex's objectives falls below this, in
    /// the objective's units (deviance for the likelihood: its intervals' threshold is
    /// 3.84, so 1e-2 is far finer than any interval, and about the objective's roughness
    /// at the fit's tolerances, docs/fit.md). For the likelihood it is Levenberg-
    /// Marquardt's: converged when a Gauss-Newton step would gain less.
    pub tolerance: f64,
    /// Design points; None: `DESIGN_BASE + DESIGN_PER_PARAMETER x` the parameters.
    pub explore: Option<usize>,
    pub seed: u64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            max_iter: 300,
            tolerance: 1e-2,
            explore: None,
            seed: 1,
        }
    }
}

/// The default design: 22 points for one parameter, 34 for two, 58 for four.
pub const DESIGN_BASE: usize = 10;
pub const DESIGN_PER_PARAMETER: usize = 12;
/// Nelder-Mead starts from at most this many distinct design points.
pub const STARTS: usize = 2;
/// Design points closer than this (unit box, Euclidean) are one basin.
pub const DISTINCT: f64 = 0.15;
/// A first simplex whose objectives differ by less than this is flat.
pub const FLAT: f64 = 1e-3;

/// Objective of a point that could not be run: above any real objective (the one
/// sentinel, `minimise::BAD_POINT`).
pub use crate::minimise::BAD_POINT;

/// The design size for `p` parameters under `settings`.
pub fn design_size(p: usize, settings: &Settings) -> usize {
    settings
        .explore
        .unwrap_or(DESIGN_BASE + DESIGN_PER_PARAMETER * p)
}

/// A maximin Latin hypercube of `n` points in `[0, 1]^p`: the best (largest smallest
/// distance) of 32 seeded draws.
pub fn design(p: usize, n: usize, seed: u64) -> Vec<Vec<f64>> {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut best: (f64, Vec<Vec<f64>>) = (-1.0, vec![]);
    if n == 0 || p == 0 {
        return vec![];
    }
    for _ in 0..32 {
        let cols: Vec<Vec<f64>> = (0..p)
            .map(|_| {
                let mut c: Vec<f64> = (0..n)
                    .map(|i| (i as f64 + rng.random::<f64>()) / n as f64)
                    .collect();
                for i in (1..n).rev() {
                    let j = rng.random_range(0..=i);
                    c.swap(i, j);
                }
                c
            })
            .collect();
        let pts: Vec<Vec<f64>> = (0..n)
            .map(|i| cols.iter().map(|c| c[i]).collect())
            .collect();
        let mut dmin = f64::INFINITY;
        for a in 0..n {
            for b in a + 1..n {
                dmin = dmin.min(dist(&pts[a], &pts[b]));
            }
        }
        if dmin > best.0 {
            best = (dmin, pts);
        }
    }
    best.1
}

pub fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// An objective on the unit box: cached (Nelder-Mead revisits points; its vertices are
/// run in parallel before the solver asks for them), with the best point seen.
pub struct Cost<'a> {
    f: &'a (dyn Fn(&[f64]) -> f64 + Sync),
    cache: Mutex<HashMap<Vec<u64>, f64>>,
    /// Best objective and point (ties: the lexicographically smaller point, so that the
    /// order of parallel evaluation does not change the result).
    best: Mutex<(f64, Vec<f64>)>,
}

impl<'a> Cost<'a> {
    pub fn new(f: &'a (dyn Fn(&[f64]) -> f64 + Sync)) -> Cost<'a> {
        Cost {
            f,
            cache: Mutex::new(HashMap::new()),
            best: Mutex::new((f64::INFINITY, vec![])),
        }
    }

    /// The objective at `u` projected on the box, plus a penalty growing with the
    /// distance outside it (Nelder-Mead has no bounds of its own).
    pub fn eval(&self, u: &[f64]) -> f64 {
        let uc: Vec<f64> = u.iter().map(|x| x.clamp(0.0, 1.0)).collect();
        let d = dist(u, &uc);
        let k: Vec<u64> = uc.iter().map(|x| x.to_bits()).collect();
        let cached = self.cache.lock().expect("cache").get(&k).copied();
        let f = match cached {
            Some(f) => f,
            None => {
                let f = (self.f)(&uc);
                let f = if f.is_finite() { f } else { BAD_POINT };
                self.cache.lock().expect("cache").insert(k, f);
                let mut b = self.best.lock().expect("best");
                if f < b.0 || (f == b.0 && uc.partial_cmp(&b.1) == Some(std::cmp::Ordering::Less)) {
                    *b = (f, uc.clone());
                }
                f
            }
        };
        f + d * (1.0 + f.abs())
    }

    /// Many points in parallel.
    pub fn eval_many(&self, pts: &[Vec<f64>]) -> Vec<f64> {
        pts.par_iter().map(|u| self.eval(u)).collect()
    }

    pub fn best(&self) -> (f64, Vec<f64>) {
        self.best.lock().expect("best").clone()
    }
}

/// What one local search found.
#[derive(Debug, Clone)]
pub struct Local {
    pub u: Vec<f64>,
    pub f: f64,
    pub converged: bool,
    pub termination: String,
    /// The first simplex was flat: the start lies on a plateau.
    pub flat: bool,
    /// Nelder-Mead (the first stage) converged.
    pub first_converged: bool,
}

/// The simplex: `u0` and one vertex `step` along each axis (inward at the upper bound).
fn simplex_around(u0: &[f64], step: f64) -> Vec<Vec<f64>> {
    let mut s = vec![u0.to_vec()];
    for i in 0..u0.len() {
        let mut v = u0.to_vec();
        v[i] = if v[i] + step <= 1.0 {
            v[i] + step
        } else {
            v[i] - step
        };
        s.push(v);
    }
    s
}

/// Nelder-Mead from `u0` in two rounds (the second restarts from the first's best with a
/// smaller simplex, so that a simplex collapsed early is not taken for convergence).
pub fn nelder_mead(
    cost: &Cost,
    u0: &[f64],
    step: f64,
    tolerance: f64,
    max_iter: u64,
) -> Result<Local, FitError> {
    let mut flat = false;
    let f = |u: &[f64]| cost.eval(u);
    let out = crate::minimise::rounds(
        &f,
        u0,
        cost.eval(u0),
        &simplex_around,
        &mut |round, simplex| {
            let f = cost.eval_many(simplex);
            let spread = f.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                - f.iter().cloned().fold(f64::INFINITY, f64::min);
            if round == 0 && spread < FLAT {
                flat = true;
            }
        },
        &|b| b.iter().map(|x| x.clamp(0.0, 1.0)).collect(),
        &crate::minimise::Restarts {
            scales: &[step, 0.2 * step],
            sd_tolerance: tolerance,
            max_iters: max_iter,
            stop: crate::minimise::Stop::UnlessConverged,
        },
    );
    match out.error {
        Some(crate::minimise::RoundError::Setup(e)) => return Err(FitError::input(e)),
        Some(crate::minimise::RoundError::Run(e)) => {
            return Err(FitError::run(format!("the minimiser failed: {e}")))
        }
        None => {}
    }
    Ok(Local {
        u: out.x,
        f: out.f,
        converged: out.converged,
        termination: format!("round {}: {}", out.last_round + 1, out.termination),
        flat,
        first_converged: out.converged,
    })
}

/// Up to `k` starts among `pts` (objectives `f`): the best, then the next best at least
/// `DISTINCT` from every start already taken.
pub fn distinct_starts(pts: &[Vec<f64>], f: &[f64], k: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..pts.len()).filter(|&i| f[i] < BAD_POINT).collect();
    order.sort_by(|&a, &b| f[a].total_cmp(&f[b]).then(a.cmp(&b)));
    let mut out: Vec<usize> = vec![];
    for i in order {
        if out.len() >= k {
            break;
        }
        if out.iter().all(|&j| dist(&pts[i], &pts[j]) >= DISTINCT) {
            out.push(i);
        }
    }
    out
}

/// Keeps why a point could not be scored, if it is the first.
pub(super) fn keep_first(first: &std::sync::Mutex<Option<String>>, why: Result<f64, String>) {
    if let Ok(mut w) = first.lock() {
        w.get_or_insert_with(|| match why {
            Ok(f) => format!("the objective is {f}"),
            Err(e) => e,
        });
    }
}

/// The first failure a fit kept, in words.
pub(super) fn said(first: &std::sync::Mutex<Option<String>>) -> String {
    first
        .lock()
        .ok()
        .and_then(|w| w.clone())
        .unwrap_or_else(|| "no point scored".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_design_is_a_latin_hypercube() {
        let d = design(3, 20, 7);
        assert_eq!(d.len(), 20);
        for j in 0..3 {
            let mut bins: Vec<usize> = d.iter().map(|u| (u[j] * 20.0) as usize).collect();
            bins.sort();
            assert_eq!(bins, (0..20).collect::<Vec<_>>());
        }
        assert_eq!(d, design(3, 20, 7));
    }

    #[test]
    fn a_narrow_basin_beside_a_plateau_is_found() {
        // Flat above 0.35 (a plateau at 1), a narrow well at 0.2 - what a start in the
        // middle of the bounds would miss.
        let f = |u: &[f64]| -> f64 {
            let x = u[0];
            let y = u[1];
            if x > 0.35 {
                1.0
            } else {
                1.0 - (-((x - 0.2) / 0.05).powi(2)).exp() + 0.1 * (y - 0.6).powi(2)
            }
        };
        let cost = Cost::new(&f);
        let pts = design(2, design_size(2, &Settings::default()), 1);
        let fs = cost.eval_many(&pts);
        let starts = distinct_starts(&pts, &fs, STARTS);
        let l = nelder_mead(&cost, &pts[starts[0]], 0.1, 1e-10, 500).unwrap();
        assert!(
            (l.u[0] - 0.2).abs() < 1e-3 && (l.u[1] - 0.6).abs() < 1e-2,
            "{:?}",
            l.u
        );
        let flat = nelder_mead(&cost, &[0.7, 0.5], 0.1, 1e-10, 50).unwrap();
        assert!(flat.flat);
    }
}
