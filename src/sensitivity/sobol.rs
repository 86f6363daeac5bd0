//! Sobol' indices by the Saltelli design: matrices A and B of `N` rows from one
//! scrambled Sobol' sequence of `2k` dimensions (A its first `k`, B its last), and for
//! each input `i` the matrix AB_i (A with column `i` from B): `N (k + 2)` runs.
//!
//! Estimators (the pair SciPy's `stats.sobol_indices` calls `saltelli_2010`), with `V`
//! the variance of the runs of A and B together:
//! - first order, Saltelli et al. 2010: `S_i = mean(f_B (f_AB_i - f_A)) / V`;
//! - total, Jansen 1999: `S_Ti = mean((f_A - f_AB_i)^2) / (2 V)`.
//!
//! Intervals: the percentile bootstrap over the rows (a row's A, B and AB_i runs resampled
//! together).

use super::bootstrap_ci;
use rand::SeedableRng;

/// The largest row count the Sobol' generator gives (2^16 points).
pub const MAX_ROWS: usize = 1 << 16;

/// The probabilities of each run, in the design's order: A's rows, B's, then each
/// AB_i's; with the matrix label (`A`, `B`, `AB:i`) and the row.
pub fn design(k: usize, n: usize, seed: u64) -> Vec<(Matrix, usize, Vec<f64>)> {
    // The sequence's own seed: the run's seed folded to 32 bits.
    let s = (seed ^ (seed >> 32)) as u32;
    // Points in [0, 1) at 2^-24 steps: moved to the middle of their cell, never 0.
    let q = |i: usize, d: usize| {
        f64::from(sobol_burley::sample(i as u32, d as u32, s)) + 0.5 / (1u64 << 24) as f64
    };
    let a: Vec<Vec<f64>> = (0..n).map(|i| (0..k).map(|d| q(i, d)).collect()).collect();
    let b: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..k).map(|d| q(i, k + d)).collect())
        .collect();
    let mut out = vec![];
    for (i, r) in a.iter().enumerate() {
        out.push((Matrix::A, i, r.clone()));
    }
    for (i, r) in b.iter().enumerate() {
        out.push((Matrix::B, i, r.clone()));
    }
    for j in 0..k {
        for i in 0..n {
            let mut r = a[i].clone();
            r[j] = b[i][j];
            out.push((Matrix::AB(j), i, r));
        }
    }
    out
}

/// Which matrix a run belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Matrix {
    A,
    B,
    AB(usize),
}

/// The indices of one figure: (first order, total) per input, and the variance.
pub struct Estimate {
    pub mean: f64,
    pub variance: f64,
    pub s1: Vec<f64>,
    pub st: Vec<f64>,
}

/// The estimators on rows `rows` of `fa`, `fb`, `fab[i]`.
/// The outputs are centred on the mean of A's and B's (as SciPy's `sobol_indices` does):
/// the first-order estimator's expectation does not change (`E[f_AB - f_A] = 0`), its
/// variance no longer carries the figure's mean.
pub fn estimate(fa: &[f64], fb: &[f64], fab: &[Vec<f64>], rows: &[usize]) -> Estimate {
    let n = rows.len() as f64;
    let all = || {
        rows.iter()
            .map(|&r| fa[r])
            .chain(rows.iter().map(|&r| fb[r]))
    };
    let mean = all().sum::<f64>() / (2.0 * n);
    let variance = all().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (2.0 * n);
    let s1 = fab
        .iter()
        .map(|f| {
            rows.iter()
                .map(|&r| (fb[r] - mean) * (f[r] - fa[r]))
                .sum::<f64>()
                / n
                / variance
        })
        .collect();
    let st = fab
        .iter()
        .map(|f| rows.iter().map(|&r| (fa[r] - f[r]).powi(2)).sum::<f64>() / (2.0 * n) / variance)
        .collect();
    Estimate {
        mean,
        variance,
        s1,
        st,
    }
}

/// The indices with their 95 % bootstrap intervals over `resamples` resamples of the
/// rows: (estimate, S1 intervals, ST intervals).
pub fn indices(
    fa: &[f64],
    fb: &[f64],
    fab: &[Vec<f64>],
    rows: &[usize],
    resamples: usize,
    seed: u64,
) -> (Estimate, Vec<[f64; 2]>, Vec<[f64; 2]>) {
    let e = estimate(fa, fb, fab, rows);
    let k = fab.len();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5a17_e111);
    let mut s1: Vec<Vec<f64>> = vec![vec![]; k];
    let mut st: Vec<Vec<f64>> = vec![vec![]; k];
    for _ in 0..resamples {
        let pick = super::resample(rows, &mut rng);
        let b = estimate(fa, fb, fab, &pick);
        for i in 0..k {
            s1[i].push(b.s1[i]);
            st[i].push(b.st[i]);
        }
    }
    (
        e,
        s1.into_iter().map(bootstrap_ci).collect(),
        st.into_iter().map(bootstrap_ci).collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Ishigami function, `sin x1 + 7 sin^2 x2 + 0.1 x3^4 sin x1`, inputs uniform on
    /// [-pi, pi]: its indices are known in closed form (Ishigami & Homma 1990; the
    /// values SALib and SciPy test against).
    fn ishigami(u: &[f64]) -> f64 {
        let x: Vec<f64> = u
            .iter()
            .map(|p| std::f64::consts::PI * (2.0 * p - 1.0))
            .collect();
        x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
    }

    #[test]
    fn the_ishigami_functions_indices_come_out_within_their_intervals() {
        let (a, b) = (7.0f64, 0.1f64);
        let pi4 = std::f64::consts::PI.powi(4);
        let v1 = 0.5 * (1.0 + b * pi4 / 5.0).powi(2);
        let v2 = a * a / 8.0;
        let v13 = b * b * pi4 * pi4 * 8.0 / 225.0;
        let v = v1 + v2 + v13;
        let s1 = [v1 / v, v2 / v, 0.0];
        let st = [(v1 + v13) / v, v2 / v, v13 / v];
        let n = 4096;
        let d = design(3, n, 3);
        let f: Vec<f64> = d.iter().map(|(_, _, u)| ishigami(u)).collect();
        let fa = f[0..n].to_vec();
        let fb = f[n..2 * n].to_vec();
        let fab: Vec<Vec<f64>> = (0..3)
            .map(|j| f[(2 + j) * n..(3 + j) * n].to_vec())
            .collect();
        let rows: Vec<usize> = (0..n).collect();
        let (e, c1, ct) = indices(&fa, &fb, &fab, &rows, 200, 1);
        for i in 0..3 {
            assert!(
                (e.s1[i] - s1[i]).abs() < 0.03,
                "S1[{i}] {} vs {}",
                e.s1[i],
                s1[i]
            );
            assert!(
                (e.st[i] - st[i]).abs() < 0.03,
                "ST[{i}] {} vs {}",
                e.st[i],
                st[i]
            );
            // The intervals hold the truth (wide enough) and are narrow (informative).
            assert!(
                c1[i][0] - 0.01 <= s1[i] && s1[i] <= c1[i][1] + 0.01,
                "{:?} {}",
                c1[i],
                s1[i]
            );
            assert!(
                ct[i][0] - 0.01 <= st[i] && st[i] <= ct[i][1] + 0.01,
                "{:?} {}",
                ct[i],
                st[i]
            );
            assert!(c1[i][1] - c1[i][0] < 0.2);
        }
        assert!((e.variance - v).abs() / v < 0.05, "{} vs {v}", e.variance);
    }

    #[test]
    fn the_intervals_cover_the_ishigami_indices_over_many_seeds() {
        // 40 scramblings at N = 512 (fixed seeds): each 95 % interval holds its index in
        // at least 34 of 40 (the bootstrap treats the scrambled rows as independent, so
        // it errs wide, not narrow).
        let (a, b) = (7.0f64, 0.1f64);
        let pi4 = std::f64::consts::PI.powi(4);
        let (v1, v2, v13) = (
            0.5 * (1.0 + b * pi4 / 5.0).powi(2),
            a * a / 8.0,
            b * b * pi4 * pi4 * 8.0 / 225.0,
        );
        let v = v1 + v2 + v13;
        let truth = [[v1 / v, v2 / v, 0.0], [(v1 + v13) / v, v2 / v, v13 / v]];
        let n = 512;
        let mut covered = [[0usize; 3]; 2];
        for seed in 0..40u64 {
            let d = design(3, n, 1000 + seed);
            let f: Vec<f64> = d.iter().map(|(_, _, u)| ishigami(u)).collect();
            let fab: Vec<Vec<f64>> = (0..3)
                .map(|j| f[(2 + j) * n..(3 + j) * n].to_vec())
                .collect();
            let rows: Vec<usize> = (0..n).collect();
            let (_, c1, ct) = indices(&f[0..n], &f[n..2 * n], &fab, &rows, 199, seed);
            for i in 0..3 {
                covered[0][i] += usize::from(c1[i][0] <= truth[0][i] && truth[0][i] <= c1[i][1]);
                covered[1][i] += usize::from(ct[i][0] <= truth[1][i] && truth[1][i] <= ct[i][1]);
            }
        }
        for (k, name) in ["S1", "ST"].iter().enumerate() {
            for i in 0..3 {
                assert!(
                    covered[k][i] >= 34,
                    "{name}[{i}] covered in {} of 40",
                    covered[k][i]
                );
            }
        }
    }

    #[test]
    fn a_linear_function_has_its_squared_weights_as_indices() {
        // f = 4 u0 + 2 u1 + 1 u2, uniform inputs: S1_i = ST_i = a_i^2 / sum a^2.
        let a = [4.0, 2.0, 1.0];
        let want: Vec<f64> = a.iter().map(|x| x * x / 21.0).collect();
        let n = 1024;
        let d = design(3, n, 5);
        let f: Vec<f64> = d
            .iter()
            .map(|(_, _, u)| (0..3).map(|i| a[i] * u[i]).sum())
            .collect();
        let fab: Vec<Vec<f64>> = (0..3)
            .map(|j| f[(2 + j) * n..(3 + j) * n].to_vec())
            .collect();
        let rows: Vec<usize> = (0..n).collect();
        let (e, c1, ct) = indices(&f[0..n], &f[n..2 * n], &fab, &rows, 199, 5);
        for i in 0..3 {
            assert!(
                c1[i][0] <= want[i] && want[i] <= c1[i][1],
                "S1[{i}] {:?} vs {}",
                c1[i],
                want[i]
            );
            assert!(
                ct[i][0] <= want[i] && want[i] <= ct[i][1],
                "ST[{i}] {:?} vs {}",
                ct[i],
                want[i]
            );
            assert!((e.st[i] - want[i]).abs() < 0.01);
        }
    }
}
