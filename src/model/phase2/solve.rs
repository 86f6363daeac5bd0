//! Phase II's unilateral constraints at one evaluation (MODEL.md section 4: the
//! over-inflation angle, the skirt floor and the crown limit), exact, with Baumgarte
//! stabilisation: the multipliers of the active set and the candidates of violated
//! inactive ones. Inlined into `compute_with` (the hot path).

use super::super::elementary::angle;
use super::mode::Constrained;
use super::terms::{Coefficients, Equations, Frustum, Lines};
use super::{Mode, ENGAGE_SLACK};
use crate::params::Params;
use nalgebra::{Matrix3, Vector3};

/// Unilateral constraints, exact (multipliers) with Baumgarte stabilisation. Each
/// constraint g_i >= 0 acts on the two radial coordinates only, with force
/// lambda_i * dg_i/dR; the multipliers make g_i'' + 2 w g_i' + w^2 g_i = 0 for every
/// active constraint. g_i'' is affine in the radial accelerations with the gradient
/// as coefficients, so it is evaluated once with the unconstrained accelerations.
/// theta_r depends on the state through the canopy strain (strain-corrected
/// porosity), and that dependence is kept in the gradient and both derivatives: it
/// is of the same size as that of theta_c itself.
#[inline(always)]
pub(super) fn constrain(
    p: &Params,
    mode: &Mode,
    li: &Lines,
    fr: &Frustum,
    co: &Coefficients,
    eq: &Equations,
    (vs, rs, us, vc, uc): (f64, f64, f64, f64, f64),
) -> Constrained {
    let Lines {
        dl,
        vk,
        ell_l,
        sin_l,
        cos_l,
        ..
    } = *li;
    let Frustum {
        ref arc,
        l_u,
        dc,
        d_r,
        ell_c,
        sin_c,
        cos_c,
        eps_c,
        ell_c_dot,
        l_u_dot,
        eps_c_dot,
        theta_c_dot,
        ..
    } = *fr;
    let Coefficients {
        lam_g,
        theta_r_raw,
        theta_r,
        ..
    } = *co;
    let Equations {
        f_rs,
        m_rad_s,
        f_rc,
        m_rad_c,
        a_s,
        a_c,
        a_f,
        ..
    } = *eq;
    let a_rs0 = f_rs / m_rad_s;
    let a_rc0 = f_rc / m_rad_c;
    let theta_l_dot = (dl * us - rs * (vk - vs)) / (ell_l * ell_l);
    let (k_thr, k_thr_dot) = if theta_r_raw > 0.0 && eps_c > 0.0 {
        let k = p.theta_r_line.slope * (1.0 - lam_g) / ((1.0 + eps_c) * (1.0 + eps_c));
        (k, -2.0 * k * eps_c_dot / (1.0 + eps_c))
    } else {
        (0.0, 0.0)
    };
    let theta_r_dot = k_thr * eps_c_dot;
    // theta_c - theta_l with one arctangent: atan2 of sin and cos of the difference.
    let g_over = angle(sin_c * cos_l - cos_c * sin_l, cos_c * cos_l + sin_c * sin_l) - theta_r;
    let g_floor = rs - p.min_skirt_radius_m;
    let g_crown = l_u - p.min_uninflated_length_m;
    let mut lambda = [0.0; 3];
    let (mut con_rs, mut con_rc) = (0.0, 0.0);
    let omega = p.constraint_omega_rad_s;
    let g_val = [g_over, g_floor, g_crown];
    let g_dot = [
        theta_c_dot - theta_l_dot - theta_r_dot,
        us,
        -arc.d_length * uc,
    ];
    // Far from every bound, with none active, the rest (gradients, second
    // derivatives, multipliers) is needed by nothing: the guards take g, the active
    // set and the impacts take their constraints only where g < slack (they
    // evaluate again there).
    if (0..3).all(|i| !mode.active[i] && g_val[i] >= ENGAGE_SLACK[i]) {
        Constrained {
            g_val,
            g_dot,
            ..Constrained::NONE
        }
    } else {
        let violated = |i: usize| !mode.active[i] && g_val[i] < -ENGAGE_SLACK[i];
        let mut lambda_cand = [f64::NAN; 3];
        let grad: [(f64, f64); 3];
        let b_out: [f64; 3];
        {
            // d(eps_c)/dR_s, d(eps_c)/dR_c.
            let de_drs = -sin_c / l_u;
            let de_drc = sin_c / l_u + ell_c * arc.d_length / (l_u * l_u);
            // Gradients (dg/dR_s, dg/dR_c), first derivatives and unconstrained second ones.
            grad = [
                (
                    -dc / (ell_c * ell_c) - dl / (ell_l * ell_l) - k_thr * de_drs,
                    dc / (ell_c * ell_c) - k_thr * de_drc,
                ),
                (1.0, 0.0),
                (0.0, -arc.d_length),
            ];
            let theta_dd = |x: f64, y: f64, xd: f64, yd: f64, xdd: f64, ydd: f64| {
                let r2 = x * x + y * y;
                (x * ydd - y * xdd) / r2 - 2.0 * (x * yd - y * xd) * (x * xd + y * yd) / (r2 * r2)
            };
            // eps_c'' with the unconstrained accelerations.
            let (dcd, drd) = (vs - vc, uc - us);
            let (dcdd, drdd) = (a_s - a_c, a_rc0 - a_rs0);
            let ell_dd = (dcd * dcd + dc * dcdd + drd * drd + d_r * drdd) / ell_c
                - ell_c_dot * ell_c_dot / ell_c;
            let l_u_dd = -arc.d2_length * uc * uc - arc.d_length * a_rc0;
            let eps_dd = ell_dd / l_u
                - 2.0 * ell_c_dot * l_u_dot / (l_u * l_u)
                - ell_c * l_u_dd / (l_u * l_u)
                + 2.0 * ell_c * l_u_dot * l_u_dot / (l_u * l_u * l_u);
            let theta_r_dd = k_thr * eps_dd + k_thr_dot * eps_c_dot;
            let g_dd0 = [
                theta_dd(dc, d_r, dcd, drd, dcdd, drdd)
                    // With a riser, the joint's acceleration taken as the
                    // forebody's (Baumgarte's terms hold the constraint).
                    - theta_dd(dl, rs, vk - vs, us, a_f - a_s, a_rs0)
                    - theta_r_dd,
                a_rs0,
                l_u_dd,
            ];
            let b_all: [f64; 3] = std::array::from_fn(|i| {
                -(g_dd0[i] + 2.0 * omega * g_dot[i] + omega * omega * g_val[i])
            });
            b_out = b_all;
            // Multipliers of the constraints in `set` (the others 0).
            let solve = |set: [bool; 3]| -> Vector3<f64> {
                let mass_metric = |i: usize, j: usize| {
                    grad[i].0 * grad[j].0 / m_rad_s + grad[i].1 * grad[j].1 / m_rad_c
                };
                // One constraint (the usual case): a scalar division.
                if set.iter().filter(|&&a| a).count() == 1 {
                    let i = set.iter().position(|&a| a).unwrap_or(0);
                    let mut x = Vector3::zeros();
                    let a = mass_metric(i, i);
                    if a != 0.0 && (b_all[i] / a).is_finite() {
                        x[i] = b_all[i] / a;
                    }
                    return x;
                }
                let mut a = Matrix3::<f64>::identity();
                let mut b = Vector3::<f64>::zeros();
                for i in (0..3).filter(|&i| set[i]) {
                    for j in (0..3).filter(|&j| set[j]) {
                        a[(i, j)] = mass_metric(i, j);
                    }
                    b[i] = b_all[i];
                }
                a.lu()
                    .solve(&b)
                    .filter(|s| s.iter().all(|v| v.is_finite()))
                    .unwrap_or_else(|| {
                        // Three constraints on two coordinates: least squares.
                        a.svd(true, true)
                            .solve(&b, 1e-12)
                            .unwrap_or_else(|_| Vector3::zeros())
                    })
            };
            if mode.active.iter().any(|&a| a) {
                let sol = solve(mode.active);
                for i in (0..3).filter(|&i| mode.active[i]) {
                    lambda[i] = sol[i];
                    con_rs += sol[i] * grad[i].0;
                    con_rc += sol[i] * grad[i].1;
                }
            }
            // What the multiplier of a violated, inactive constraint would be if it were
            // active: it engages when this rises through zero.
            for i in (0..3).filter(|&i| violated(i)) {
                let mut set = mode.active;
                set[i] = true;
                lambda_cand[i] = solve(set)[i];
            }
        }
        Constrained {
            g_val,
            g_dot,
            lambda,
            lambda_cand,
            grad,
            b_out,
            con_rs,
            con_rc,
        }
    }
}
