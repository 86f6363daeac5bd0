//! Morris screening (Morris 1991; `mu*` of Campolongo, Cariboni & Saltelli 2007):
//! `R` trajectories of `k + 1` runs on a grid of `p` levels (p even), each step moving one
//! input by `Delta = p / (2 (p - 1))` of its range, in a random order. An input's
//! elementary effect is the change of the figure over its step; `mu*` the mean of their
//! absolute values, `sigma` their standard deviation (interaction or non-linearity).
//!
//! The levels are the centres of `p` equal-probability bins of each input's distribution
//! (`u = (l + 1/2) / p`): a step of `Delta` is half the probability range, and an effect
//! is per unit of probability (a change from the 25th to the 75th percentile for
//! `p = 4`). `mu*`'s interval is the percentile bootstrap over trajectories.

use super::bootstrap_ci;
use rand::{RngExt, SeedableRng};

/// One trajectory: its runs' probabilities, and per step the input moved and the signed
/// change of its probability.
pub struct Trajectory {
    pub points: Vec<Vec<f64>>,
    pub steps: Vec<(usize, f64)>,
}

/// `r` trajectories over `k` inputs on `levels` levels.
pub fn design(k: usize, r: usize, levels: usize, seed: u64) -> Vec<Trajectory> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x40_2215);
    let jump = levels / 2;
    let u = |l: usize| (l as f64 + 0.5) / levels as f64;
    (0..r)
        .map(|_| {
            let mut l: Vec<usize> = (0..k).map(|_| rng.random_range(0..levels)).collect();
            let order = super::space::permutation(k, &mut rng);
            let mut points = vec![l.iter().map(|&x| u(x)).collect::<Vec<f64>>()];
            let mut steps = vec![];
            for i in order {
                let up = l[i] + jump < levels;
                let before = l[i];
                l[i] = if up { l[i] + jump } else { l[i] - jump };
                steps.push((i, u(l[i]) - u(before)));
                points.push(l.iter().map(|&x| u(x)).collect());
            }
            Trajectory { points, steps }
        })
        .collect()
}

/// `(mu*, its interval, sigma)` per input from each trajectory's figures `f[t]` (one per
/// run of the trajectory), over the trajectories `use_t`.
pub fn indices(
    trajectories: &[Trajectory],
    f: &[Vec<f64>],
    use_t: &[usize],
    resamples: usize,
    seed: u64,
) -> Vec<(f64, [f64; 2], f64)> {
    let k = trajectories.first().map_or(0, |t| t.steps.len());
    // Each trajectory's effect of each input.
    let effects: Vec<Vec<f64>> = use_t
        .iter()
        .map(|&t| {
            let mut e = vec![0.0; k];
            for (s, &(i, du)) in trajectories[t].steps.iter().enumerate() {
                e[i] = (f[t][s + 1] - f[t][s]) / du;
            }
            e
        })
        .collect();
    let mu_star = |rows: &[usize], i: usize| {
        rows.iter().map(|&r| effects[r][i].abs()).sum::<f64>() / rows.len() as f64
    };
    let all: Vec<usize> = (0..effects.len()).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x3011_7a5);
    let mut boot: Vec<Vec<f64>> = vec![vec![]; k];
    for _ in 0..resamples {
        let pick = super::resample(&all, &mut rng);
        for (i, b) in boot.iter_mut().enumerate() {
            b.push(mu_star(&pick, i));
        }
    }
    (0..k)
        .map(|i| {
            let n = effects.len() as f64;
            let mean = effects.iter().map(|e| e[i]).sum::<f64>() / n;
            let sd = (effects.iter().map(|e| (e[i] - mean).powi(2)).sum::<f64>()
                / (n - 1.0).max(1.0))
            .sqrt();
            (
                mu_star(&all, i),
                bootstrap_ci(std::mem::take(&mut boot[i])),
                sd,
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_linear_function_has_its_slopes_as_effects_and_no_spread() {
        // f = 3 u0 - 2 u1 + 0 u2: every effect is exact on any grid.
        let t = design(3, 20, 4, 9);
        let f: Vec<Vec<f64>> = t
            .iter()
            .map(|t| t.points.iter().map(|u| 3.0 * u[0] - 2.0 * u[1]).collect())
            .collect();
        let use_t: Vec<usize> = (0..t.len()).collect();
        let m = indices(&t, &f, &use_t, 99, 1);
        for (i, want) in [3.0, 2.0, 0.0].into_iter().enumerate() {
            assert!((m[i].0 - want).abs() < 1e-9, "{i}: {:?}", m[i]);
            assert!(m[i].2 < 1e-9, "{i}: {:?}", m[i]);
        }
        // Every trajectory moves each input once, by half the probability range.
        for tr in &t {
            let mut seen: Vec<usize> = tr.steps.iter().map(|s| s.0).collect();
            seen.sort();
            assert_eq!(seen, vec![0, 1, 2]);
            assert!(tr.steps.iter().all(|s| (s.1.abs() - 0.5).abs() < 1e-12));
        }
    }

    #[test]
    fn an_interaction_shows_as_spread_and_an_inert_input_as_nothing() {
        // f = u0 u1: effects of u0 are u1 (spread), of u2 zero.
        let t = design(3, 50, 4, 2);
        let f: Vec<Vec<f64>> = t
            .iter()
            .map(|t| t.points.iter().map(|u| u[0] * u[1]).collect())
            .collect();
        let use_t: Vec<usize> = (0..t.len()).collect();
        let m = indices(&t, &f, &use_t, 99, 1);
        assert!(m[0].2 > 0.1 && m[1].2 > 0.1, "{m:?}");
        assert_eq!(m[2].0, 0.0);
        assert!(m[0].1[0] <= m[0].0 && m[0].0 <= m[0].1[1]);
    }
}
