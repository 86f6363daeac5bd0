//! The unilateral constraints of phase II between steps: the active set that solves
//! the complementarity problem of the multipliers (after every event), and the
//! inelastic impulse when a constraint is met while closing.

use super::phase2::{eval, Mode, Solver, ENGAGE_SLACK, UC, US, Y};
use super::ModelError;
use crate::params::Params;
use nalgebra::{Matrix3, Vector3};

/// Solves the small linear complementarity problem `w = A x + q >= 0`, `x >= 0`,
/// `x . w = 0` over the constraints in `cand` by enumerating their subsets (at most 8;
/// `A` = G M^-1 G^T is positive definite for independent gradients, so the solution is
/// unique). Returns the set with `x > 0` allowed, or `None` when no subset fits
/// (degenerate gradients).
fn lcp(a: &Matrix3<f64>, q: &Vector3<f64>, cand: [bool; 3]) -> Option<([bool; 3], Vector3<f64>)> {
    let idx: Vec<usize> = (0..3).filter(|&i| cand[i]).collect();
    for bits in 0..(1u32 << idx.len()) {
        let mut set = [false; 3];
        for (k, &i) in idx.iter().enumerate() {
            set[i] = bits & (1 << k) != 0;
        }
        let mut m = Matrix3::<f64>::identity();
        let mut rhs = Vector3::<f64>::zeros();
        for i in (0..3).filter(|&i| set[i]) {
            for j in (0..3).filter(|&j| set[j]) {
                m[(i, j)] = a[(i, j)];
            }
            rhs[i] = -q[i];
        }
        let Some(x) = m
            .lu()
            .solve(&rhs)
            .filter(|x| x.iter().all(|v| v.is_finite()))
        else {
            continue;
        };
        let w = a * x + q;
        let ok = (0..3).all(|i| {
            if set[i] {
                x[i] >= -1e-12 * (1.0 + q[i].abs())
            } else if cand[i] {
                w[i] >= -1e-12 * (1.0 + q[i].abs())
            } else {
                true
            }
        });
        if ok {
            return Some((set, x));
        }
    }
    None
}

fn constraint_matrix(o: &Solver) -> Matrix3<f64> {
    let (ms, mc) = o.radial_masses;
    let g = o.constraint_grad;
    Matrix3::from_fn(|i, j| g[i].0 * g[j].0 / ms + g[i].1 * g[j].1 / mc)
}

/// Settles the active set of the constraints at `(t, y)` (after an event): the set that
/// solves the complementarity problem of the multipliers (every active multiplier
/// pushes, every inactive candidate would not be violated further by the
/// stabilisation law) among the active constraints and those at or past their bound.
pub fn settle_constraints(p: &Params, t: f64, y: &Y, mode: &Mode) -> Result<Mode, ModelError> {
    let o = eval(p, t, y, mode)?.1 .1;
    let cand: [bool; 3] =
        std::array::from_fn(|i| mode.active[i] || o.constraint_g[i] < ENGAGE_SLACK[i]);
    let q = -Vector3::from(o.constraint_b);
    let mut m = *mode;
    if let Some((set, _)) = lcp(&constraint_matrix(&o), &q, cand) {
        m.active = set;
    }
    Ok(m)
}

/// Inelastic contact at engagement: the radial velocities jump (mass-weighted, along
/// the constraint gradients) so that no active constraint is still closing (g' < 0).
/// Baumgarte stabilisation alone would let a constraint met at speed overshoot by about
/// g'/(e w), which at disreef (skirt opening at tens of m/s) is of the order of a degree.
/// The constraints are coupled (the canopy strain enters theta_r), so the impulses are
/// found together, as a complementarity problem: each pushes, and each constraint left
/// without one ends up opening, not closing.
pub fn impact(p: &Params, t: f64, y: &Y, mode: &Mode) -> Result<Y, ModelError> {
    let o = eval(p, t, y, mode)?.1 .1;
    let cand: [bool; 3] =
        std::array::from_fn(|i| mode.active[i] || o.constraint_g[i] < ENGAGE_SLACK[i]);
    if !(0..3).any(|i| cand[i] && o.constraint_g_dot[i] < 0.0) {
        return Ok(*y);
    }
    let q = Vector3::from(o.constraint_g_dot);
    let Some((set, mu)) = lcp(&constraint_matrix(&o), &q, cand) else {
        return Ok(*y);
    };
    let (ms, mc) = o.radial_masses;
    let g = o.constraint_grad;
    let mut out = *y;
    for i in (0..3).filter(|&i| set[i]) {
        out[US] += mu[i] * g[i].0 / ms;
        out[UC] += mu[i] * g[i].1 / mc;
    }
    Ok(out)
}
