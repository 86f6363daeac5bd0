//! Tests of the stiff methods of phase II: SDIRK4's tableau, its order and stability, and
//! the switching stepper on a stiff two-mass member problem with a closed-form solution.

use super::sdirk4::TABLEAU;
use super::*;
use nalgebra::{Matrix4, SVector, Vector4};

type V4 = SVector<f64, 4>;

fn tol(rtol: f64) -> Tolerances {
    Tolerances {
        rtol,
        atol: rtol * 1e-3,
        max_step: 10.0,
        min_step: 1e-14,
        initial_step: 1e-5,
    }
}

/// Runs `S` over `[0, t_end]` on `y' = a y`; the end state, the work and the switches.
fn integrate<S: Stepper<4, ()>>(
    tl: Tolerances,
    a: &Matrix4<f64>,
    y0: V4,
    t_end: f64,
) -> (V4, Counts, Vec<Switch>) {
    let mut f = |_t: f64, y: &V4| -> Result<Eval<4, ()>, ()> { Ok((a * y, ())) };
    let mut d = |_t: f64, y: &V4| -> Result<V4, ()> { Ok(a * y) };
    let mut s = S::start(tl, 0.0, y0, &mut f).unwrap().0;
    let (mut y, mut switches) = (y0, vec![]);
    while s.t() < t_end {
        y = s.step(t_end - s.t(), &mut f, &mut d).unwrap().y1;
        switches.extend(s.take_switch());
    }
    (y, s.counts(), switches)
}

/// A heavy mass (10 kg) on a soft spring to ground (10 N/m), and a light one (10 g)
/// hung on it by a stiff, damped member (1e5 N/m, 50 N s/m): the member's mode
/// (eigenvalues -2500 +- 1936i /s) is stiff against the slow swing (about 1 rad/s).
/// State (x1, v1, x2, v2).
fn two_masses() -> Matrix4<f64> {
    let (m1, m2, k0, k, c) = (10.0, 0.01, 10.0, 1e5, 50.0);
    Matrix4::new(
        0.0,
        1.0,
        0.0,
        0.0,
        -(k0 + k) / m1,
        -c / m1,
        k / m1,
        c / m1,
        0.0,
        0.0,
        0.0,
        1.0,
        k / m2,
        c / m2,
        -k / m2,
        -c / m2,
    )
}

#[test]
fn sdirk4_tableau_meets_the_order_conditions_and_is_l_stable() {
    let (a, c, b, bh, g) = (
        TABLEAU.a,
        TABLEAU.c,
        TABLEAU.b,
        TABLEAU.b_hat,
        TABLEAU.gamma,
    );
    // Full matrix with the diagonal.
    let full = |i: usize, j: usize| {
        if i == j {
            g
        } else if j < i {
            a[i][j]
        } else {
            0.0
        }
    };
    for (i, ci) in c.iter().enumerate() {
        assert!(((0..5).map(|j| full(i, j)).sum::<f64>() - ci).abs() < 1e-14);
    }
    let ac: Vec<f64> = (0..5)
        .map(|i| (0..5).map(|j| full(i, j) * c[j]).sum())
        .collect();
    let ac2: Vec<f64> = (0..5)
        .map(|i| (0..5).map(|j| full(i, j) * c[j] * c[j]).sum())
        .collect();
    let aac: Vec<f64> = (0..5)
        .map(|i| (0..5).map(|j| full(i, j) * ac[j]).sum())
        .collect();
    let dot = |w: &[f64; 5], v: &dyn Fn(usize) -> f64| (0..5).map(|i| w[i] * v(i)).sum::<f64>();
    let conditions = |w: &[f64; 5]| {
        [
            dot(w, &|_| 1.0) - 1.0,
            dot(w, &|i| c[i]) - 0.5,
            dot(w, &|i| c[i] * c[i]) - 1.0 / 3.0,
            dot(w, &|i| ac[i]) - 1.0 / 6.0,
            dot(w, &|i| c[i].powi(3)) - 0.25,
            dot(w, &|i| c[i] * ac[i]) - 0.125,
            dot(w, &|i| ac2[i]) - 1.0 / 12.0,
            dot(w, &|i| aac[i]) - 1.0 / 24.0,
        ]
    };
    let order4 = conditions(&b);
    assert!(order4.iter().all(|r| r.abs() < 1e-13), "{order4:?}");
    let order3 = conditions(&bh);
    assert!(order3[..4].iter().all(|r| r.abs() < 1e-13), "{order3:?}");
    // Not order 4: the difference is a real error estimate.
    assert!(order3[4..].iter().any(|r| r.abs() > 1e-3));
    // Stiffly accurate: the last row is the solution's weights, so R(infinity) = 0.
    assert_eq!(b[4], g);
    for j in 0..4 {
        assert_eq!(b[j], a[4][j]);
    }
}

#[test]
fn sdirk4_converges_at_fourth_order_on_a_smooth_problem() {
    let a = Matrix4::new(
        0.0, 1.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -4.0, 0.0,
    );
    let y0 = Vector4::new(1.0, 0.0, 0.0, 2.0);
    let exact = (a * 10.0).exp() * y0;
    let mut runs = vec![];
    for rtol in [1e-6, 1e-8, 1e-10] {
        let (y, c, _) = integrate::<Sdirk4<4>>(tol(rtol), &a, y0, 10.0);
        runs.push(((y - exact).norm(), c.accepted));
    }
    assert!(
        runs[0].0 < 1e-4 && runs[1].0 < 1e-6 && runs[2].0 < 1e-8,
        "{runs:?}"
    );
    // Fourth order: 100x tighter costs about 100^(1/4) ~ 3.2x the steps.
    let ratio = runs[2].1 as f64 / runs[1].1 as f64;
    assert!(ratio > 2.0 && ratio < 5.0, "{runs:?}");
}

#[test]
fn the_stiff_member_problem_is_solved_by_both_methods_and_the_stiff_one_at_large_steps() {
    let a = two_masses();
    let y0 = Vector4::new(1.0, 0.0, 1.001, 0.0);
    let t_end = 10.0;
    let exact = (a * t_end).exp() * y0;
    let scale = exact.norm();
    // Each converges to the closed form as the tolerance tightens (global errors over
    // 10 s, some 100 steps of the slow swing: within 1e-5 at 1e-8, 1e-7 at 1e-10).
    for (rtol, bound) in [(1e-8, 1e-5), (1e-10, 1e-7)] {
        let tl = tol(rtol);
        let (ye, _, _) = integrate::<Dopri5<4>>(tl, &a, y0, t_end);
        let (yi, _, _) = integrate::<Sdirk4<4>>(tl, &a, y0, t_end);
        let (ya, _, _) = integrate::<Auto<4>>(tl, &a, y0, t_end);
        for (name, y) in [("dopri5", ye), ("sdirk4", yi), ("auto", ya)] {
            let e = (y - exact).norm() / scale;
            assert!(e < bound, "{name} at rtol {rtol}: error {e:e}");
        }
    }
    let tl = tol(1e-8);
    let (_, ce, _) = integrate::<Dopri5<4>>(tl, &a, y0, t_end);
    let (_, ci, _) = integrate::<Sdirk4<4>>(tl, &a, y0, t_end);
    let (_, ca, sw) = integrate::<Auto<4>>(tl, &a, y0, t_end);
    // Dormand-Prince is held at |h lambda| ~ 3.3 for the member's |lambda| ~ 3160 /s:
    // about 10 000 steps over 10 s; the implicit method follows the slow swing.
    assert!(ce.accepted > 8_000, "{ce:?}");
    assert!(ci.accepted * 3 < ce.accepted, "{ci:?} {ce:?}");
    assert!(ca.accepted * 3 < ce.accepted, "{ca:?} {ce:?}");
    // The switch was made once the explicit step sat at its limit, and reported.
    assert!(!sw.is_empty() && sw[0].to == "sdirk4" && sw[0].h_lambda > auto::STIFF_H_LAMBDA);
}

#[test]
fn the_switching_stepper_stays_explicit_on_a_problem_that_is_not_stiff() {
    let a = Matrix4::new(
        0.0, 1.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -4.0, 0.0,
    );
    let y0 = Vector4::new(1.0, 0.0, 0.0, 2.0);
    let (ye, ce, _) = integrate::<Dopri5<4>>(tol(1e-8), &a, y0, 10.0);
    let (ya, ca, sw) = integrate::<Auto<4>>(tol(1e-8), &a, y0, 10.0);
    assert!(sw.is_empty(), "{sw:?}");
    assert_eq!((ye, ce), (ya, ca));
}

#[test]
fn the_spectral_radius_is_that_of_the_dominant_eigenvalues() {
    // Real dominant eigenvalue, and a complex dominant pair (|lambda| = |-2500 + 1936i|).
    let d = Matrix4::from_diagonal(&Vector4::new(-3.0, 0.5, -700.0, 2.0));
    assert!((auto::spectral_radius(&d) - 700.0).abs() < 1e-6 * 700.0);
    let r = auto::spectral_radius(&two_masses());
    let expected = (2500f64.powi(2) + (1e7 - 2500f64.powi(2)).max(0.0)).sqrt();
    assert!((r - expected).abs() < 0.05 * expected, "{r} vs {expected}");
}
