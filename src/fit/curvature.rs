//! The curvature of the likelihood at the optimum (Gauss-Newton): the whitened
//! residuals' Jacobian in the free parameters and the clock offsets, by central
//! differences with the noise model held. It gives the offsets' standard errors, the
//! parameters' correlation matrix, and the profiles' first step; the parameters'
//! intervals themselves are the profiles'.

use super::likelihood::ar_fit;
use super::{Lik, LikPoint, Problem};
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Step of the parameters' differences (unit box).
pub(crate) const H_U: f64 = 1e-3;

#[derive(Debug, Clone)]
pub struct Curvature {
    /// Standard error of each parameter, unit box (None: its column vanishes).
    pub sd_u: Vec<Option<f64>>,
    /// Standard error of each case's offset, s.
    pub offset_sd: Vec<Option<f64>>,
    /// Correlation of the parameters.
    pub correlation: Vec<Vec<Option<f64>>>,
    /// Covariance of the parameters, unit box.
    pub cov_u: Vec<Vec<Option<f64>>>,
}

impl Curvature {
    /// For a profile of parameter `j`: how the others' optimum moves with it (the
    /// regression slope) and their spread with it held (conditional sd), unit box.
    pub fn conditional(&self, j: usize) -> (Vec<f64>, Vec<f64>) {
        let p = self.cov_u.len();
        let vjj = self.cov_u[j][j].filter(|v| *v > 0.0);
        let mut slope = vec![];
        let mut sd = vec![];
        for i in (0..p).filter(|&i| i != j) {
            match (vjj, self.cov_u[i][j], self.cov_u[i][i]) {
                (Some(vjj), Some(vij), Some(vii)) => {
                    slope.push(vij / vjj);
                    sd.push((vii - vij * vij / vjj).max(0.0).sqrt().max(1e-4));
                }
                (_, _, Some(vii)) if vii > 0.0 => {
                    slope.push(0.0);
                    sd.push(vii.sqrt());
                }
                _ => {
                    slope.push(0.0);
                    sd.push(0.02);
                }
            }
        }
        (slope, sd)
    }
}

/// The whitened, scaled residuals of every case at the point `u` (evaluated as `at`) and
/// their Jacobian in the parameters (unit box; central differences of step `H_U`, the
/// runs in parallel; a column of zeros for a parameter in `fixed`) and in the offsets
/// (differences of the curves), with each case's noise held at its fit to the residuals
/// at `u`. Returns (residuals, columns: the parameters', then one per case's offset).
pub(crate) fn jacobian(
    prob: &Problem,
    lik: &Lik,
    u: &[f64],
    at: &LikPoint,
    fixed: &[bool],
) -> (Vec<f64>, Vec<Vec<f64>>) {
    let p = u.len();
    let nc = prob.cases.len();
    let noise: Vec<_> = (0..nc)
        .map(|k| {
            let mut buf = vec![];
            let r = lik.data[k].residuals(&at.runs[k].curve, at.offsets[k], &mut buf);
            ar_fit(&r, lik.orders[k], lik.orders[k])
        })
        .collect();
    let stacked = |curves: &[&super::likelihood::Curve], offs: &[f64]| -> Vec<f64> {
        let mut e = vec![];
        for k in 0..nc {
            let mut buf = vec![];
            let r = lik.data[k].residuals(curves[k], offs[k], &mut buf);
            let s = noise[k].sigma2.max(f64::MIN_POSITIVE).sqrt();
            e.extend(noise[k].whiten(&r).into_iter().map(|x| x / s));
        }
        e
    };
    let base_curves: Vec<&_> = at.runs.iter().map(|r| &r.curve).collect();
    let e0 = stacked(&base_curves, &at.offsets);
    let m = e0.len();
    let held = |j: usize| fixed.get(j).copied().unwrap_or(false);
    let jobs: Vec<(usize, f64)> = (0..p)
        .filter(|&j| !held(j))
        .flat_map(|j| [(j, 1.0), (j, -1.0)])
        .collect();
    let shifted: Vec<(usize, f64, Option<Vec<f64>>)> = jobs
        .par_iter()
        .map(|&(j, sign)| {
            let mut v = u.to_vec();
            v[j] = (v[j] + sign * H_U).clamp(0.0, 1.0);
            let d = v[j] - u[j];
            let theta = prob.theta_of(&v);
            let runs: Option<Vec<_>> = (0..nc).map(|k| prob.simulate(k, &theta).ok()).collect();
            let e = runs.map(|rs| {
                let cs: Vec<&_> = rs.iter().map(|r| &r.curve).collect();
                stacked(&cs, &at.offsets)
            });
            (j, d, e)
        })
        .collect();
    let mut cols: Vec<Vec<f64>> = vec![];
    for j in 0..p {
        let ok: Vec<(f64, &Vec<f64>)> = shifted
            .iter()
            .filter(|s| s.0 == j && s.1 != 0.0)
            .filter_map(|s| s.2.as_ref().map(|e| (s.1, e)))
            .collect();
        cols.push(match ok.as_slice() {
            [(d1, e1), (d2, e2)] => (0..m).map(|i| (e1[i] - e2[i]) / (d1 - d2)).collect(),
            [(d, e)] => (0..m).map(|i| (e[i] - e0[i]) / d).collect(),
            _ => vec![0.0; m],
        });
    }
    for k in 0..nc {
        let h = 0.2 * lik.data[k].step;
        let mut plus = at.offsets.clone();
        let mut minus = at.offsets.clone();
        plus[k] += h;
        minus[k] -= h;
        let (a, b) = (stacked(&base_curves, &plus), stacked(&base_curves, &minus));
        cols.push((0..m).map(|i| (a[i] - b[i]) / (2.0 * h)).collect());
    }
    (e0, cols)
}

/// The curvature at `u` (unit box), whose evaluation is `at`.
pub fn at(prob: &Problem, lik: &Lik, u: &[f64], at: &LikPoint) -> Curvature {
    let p = u.len();
    let (e0, cols) = jacobian(prob, lik, u, at, &[]);
    let m = e0.len();
    let q = cols.len();
    let norms: Vec<f64> = cols
        .iter()
        .map(|c| c.iter().map(|x| x * x).sum::<f64>().sqrt())
        .collect();
    let big = norms.iter().cloned().fold(0.0, f64::max);
    let keep: Vec<usize> = (0..q)
        .filter(|&i| norms[i] > 1e-9 * big && norms[i].is_finite())
        .collect();
    let mut sd = vec![None; q];
    let mut cov_full = vec![vec![None; q]; q];
    if !keep.is_empty() {
        // Columns scaled to unit norm before inverting, then unscaled.
        let kq = keep.len();
        let js = DMatrix::from_fn(m, kq, |i, c| cols[keep[c]][i] / norms[keep[c]]);
        let jtj = js.transpose() * &js;
        let inv = jtj
            .clone()
            .try_inverse()
            .or_else(|| jtj.pseudo_inverse(1e-12).ok());
        if let Some(inv) = inv {
            for (a, &ia) in keep.iter().enumerate() {
                for (b, &ib) in keep.iter().enumerate() {
                    cov_full[ia][ib] = Some(inv[(a, b)] / (norms[ia] * norms[ib]));
                }
                let v = inv[(a, a)] / (norms[ia] * norms[ia]);
                if v.is_finite() && v > 0.0 {
                    sd[ia] = Some(v.sqrt());
                }
            }
        }
    }
    let mut correlation = vec![vec![None; p]; p];
    for a in 0..p {
        for b in 0..p {
            if let (Some(c), Some(sa), Some(sb)) = (cov_full[a][b], sd[a], sd[b]) {
                let r = c / (sa * sb);
                correlation[a][b] = r.is_finite().then_some(r.clamp(-1.0, 1.0));
            }
        }
    }
    Curvature {
        cov_u: (0..p)
            .map(|a| (0..p).map(|b| cov_full[a][b]).collect())
            .collect(),
        sd_u: sd[..p].to_vec(),
        offset_sd: sd[p..].to_vec(),
        correlation,
    }
}
