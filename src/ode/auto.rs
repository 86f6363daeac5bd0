//! A stepper that switches between an explicit and an implicit method as the problem's
//! stiffness comes and goes, in the spirit of LSODA (Petzold 1983) with the explicit
//! side's test of Hairer's `dopri5`:
//!
//! - **Explicit to implicit.** Dormand-Prince estimates `h |lambda|` from its last two
//!   stages (`Dopri5::h_lambda`) on every `TEST_EVERY`-th accepted step, and on every step
//!   once one was found stiff (Hairer's `dopri5` tests every `nstiff`-th step in the same
//!   way). Above `STIFF_H_LAMBDA` the step is at the method's stability limit; on
//!   `stiff_needed` such steps in a row (15 at first, Hairer's count; a run of 6 steps
//!   below it starts the count again) the step is held by stability, not accuracy, and
//!   the integration goes on with `Sdirk4`.
//! - **Implicit to explicit.** With the implicit method's Jacobian `J` (formed whenever
//!   its iterations need it), the spectral radius `rho(J)` is estimated by power
//!   iteration. Dormand-Prince would be stable at the implicit step `h` when
//!   `h rho < STIFF_H_LAMBDA`, and cheaper per unit time when `h rho` is below that
//!   times the ratio of the implicit method's cost per step (its evaluations and its
//!   linear algebra, `LINEAR_ALGEBRA_EVALS`) to the explicit one's six evaluations. On `NONSTIFF_NEEDED` consecutive such steps the explicit method takes over
//!   again; after a short stay (under `LONG_STAY` steps) the count of stiff steps that
//!   brings the implicit one back doubles (up to 64 times), so that a problem at the
//!   border cannot make the two alternate every few steps.
//!
//! Every switch happens at the end of an accepted step, carries the point (state,
//! derivative, step size, work counts) over unchanged, and is reported once through
//! `Stepper::take_switch` for the caller to record.

use super::{Accepted, Dopri5, Eval, Point, Sdirk4, StepFailure, Stepper};
use nalgebra::{SMatrix, SVector};

/// `h |lambda|` above which a Dormand-Prince step counts as held by stability (Hairer's
/// `dopri5`: 3.25; its stability region reaches 3.3 on the negative real axis).
pub const STIFF_H_LAMBDA: f64 = 3.25;
/// Accepted explicit steps between two tests of stiffness while none is suspected (a
/// stiff episode is found at most this many steps late; the test costs two norms).
const TEST_EVERY: u64 = 8;
/// Stiff steps in a row before the first switch to the implicit method (Hairer's 15).
const STIFF_NEEDED: u32 = 15;
/// Steps below the limit that start the count of stiff steps again (Hairer's 6).
const NONSTIFF_RESET: u32 = 6;
/// Implicit steps in a row that the explicit method would take as cheaply before the
/// switch back.
const NONSTIFF_NEEDED: u32 = 8;
/// Evaluations per Dormand-Prince step.
const EXPLICIT_EVALS: f64 = 6.0;
/// What an implicit step's linear algebra (a factorisation, ten or so solves with it,
/// the filtered error estimate) costs, in evaluations of phase II's right-hand side
/// (13 states): measured, `cargo bench --bench simulate`, the 23-ft input on SDIRK4 alone
/// against Dormand-Prince alone (docs/integrators.md). A constant, not a timing: the
/// switch must not depend on the machine's load.
const LINEAR_ALGEBRA_EVALS: f64 = 8.0;
/// The most the count of stiff steps that brings the implicit method back grows.
const MAX_BACKOFF: u32 = 64;
/// Implicit steps after which a stay counts as long (the count is not grown).
const LONG_STAY: u64 = 200;

/// A change of method, for the record.
#[derive(Debug, Clone, PartialEq)]
pub struct Switch {
    /// The time of the switch (the end of the step that decided it).
    pub t: f64,
    /// The method integrating from here: `"dopri5"` or `"sdirk4"`.
    pub to: &'static str,
    /// `h |lambda|` that decided it (the explicit method's estimate, or the step times
    /// the Jacobian's spectral radius).
    pub h_lambda: f64,
    /// The step size at the switch.
    pub h: f64,
    /// Why, in words.
    pub reason: String,
}

#[derive(Debug, Clone)]
enum Method<const N: usize> {
    Explicit(Dopri5<N>),
    Implicit(Sdirk4<N>),
}

/// The switching stepper.
#[derive(Debug, Clone)]
pub struct Auto<const N: usize> {
    m: Method<N>,
    stiff: u32,
    nonstiff: u32,
    stiff_needed: u32,
    /// Implicit steps in a row the explicit method would take as cheaply.
    cheap: u32,
    /// The spectral radius of the implicit method's current Jacobian (`None` until
    /// estimated for it).
    rho: Option<f64>,
    /// Evaluations and steps since the switch to the implicit method.
    implicit_work: (u64, u64),
    /// The implicit method's Jacobian increments (`Stepper::set_jacobian_scales`).
    scales: [f64; N],
    switch: Option<Switch>,
    /// The point before the last call to `step`, until that step is counted.
    pending: Option<Pending>,
}

/// Where the stepper was before a step: what counting the step needs.
#[derive(Debug, Clone, Copy)]
struct Pending {
    t: f64,
    accepted: u64,
    rhs_evals: u64,
}

impl<const N: usize> Auto<N> {
    /// The method integrating now.
    pub fn method(&self) -> &'static str {
        match self.m {
            Method::Explicit(_) => "dopri5",
            Method::Implicit(_) => "sdirk4",
        }
    }

    fn pt(&self) -> &Point<N> {
        match &self.m {
            Method::Explicit(s) => &s.p,
            Method::Implicit(s) => &s.p,
        }
    }

    fn take_point(&self) -> Point<N> {
        match &self.m {
            Method::Explicit(s) => s.p.clone(),
            Method::Implicit(s) => s.p.clone(),
        }
    }

    /// Counts the last step, if it was accepted (and switches when a count is reached).
    fn settle(&mut self) {
        let Some(before) = self.pending.take() else {
            return;
        };
        let p = self.pt();
        if p.counts.accepted == before.accepted {
            return;
        }
        let (h, evals) = (p.t - before.t, p.counts.rhs_evals - before.rhs_evals);
        match self.m {
            Method::Explicit(_) => self.after_explicit(h),
            Method::Implicit(_) => self.after_implicit(h, evals),
        }
    }

    /// After an accepted explicit step: count it, and switch when the count is reached.
    fn after_explicit(&mut self, h: f64) {
        let Method::Explicit(s) = &mut self.m else {
            return;
        };
        let hl = s.h_lambda;
        if hl.is_nan() {
            // Not tested: the next step is, every `TEST_EVERY`-th.
            s.test_stiffness = s.p.counts.accepted % TEST_EVERY == 0;
            return;
        }
        if hl > STIFF_H_LAMBDA {
            self.nonstiff = 0;
            self.stiff += 1;
            if self.stiff >= self.stiff_needed {
                let p = self.take_point();
                self.switch = Some(Switch {
                    t: p.t,
                    to: "sdirk4",
                    h_lambda: hl,
                    h,
                    reason: format!(
                        "stiff: Dormand-Prince at its stability limit (h |lambda| > {STIFF_H_LAMBDA}) on {} steps in a row",
                        self.stiff
                    ),
                });
                let mut s = <Sdirk4<N> as Stepper<N, ()>>::at(p);
                <Sdirk4<N> as Stepper<N, ()>>::set_jacobian_scales(&mut s, self.scales);
                self.m = Method::Implicit(s);
                self.stiff = 0;
                self.cheap = 0;
                self.rho = None;
                self.implicit_work = (0, 0);
            }
        } else {
            self.nonstiff += 1;
            if self.nonstiff >= NONSTIFF_RESET {
                self.stiff = 0;
            }
        }
        // While stiffness is suspected every step is tested.
        if let Method::Explicit(s) = &mut self.m {
            s.test_stiffness = self.stiff > 0 || s.p.counts.accepted % TEST_EVERY == 0;
        }
    }

    /// After an accepted implicit step (`evals` its evaluations, the Jacobian's included).
    fn after_implicit(&mut self, h: f64, evals: u64) {
        let Method::Implicit(s) = &self.m else { return };
        self.implicit_work.0 += evals;
        self.implicit_work.1 += 1;
        let rho = match (self.rho, s.jacobian()) {
            (Some(r), _) if !s_jac_new(s) => r,
            (_, Some(j)) => {
                let r = spectral_radius(j);
                self.rho = Some(r);
                r
            }
            (r, None) => r.unwrap_or(f64::INFINITY),
        };
        let per_step = self.implicit_work.0 as f64 / self.implicit_work.1 as f64;
        let threshold =
            STIFF_H_LAMBDA * ((per_step + LINEAR_ALGEBRA_EVALS) / EXPLICIT_EVALS).max(1.0);
        let hl = h * rho;
        if hl < threshold {
            self.cheap += 1;
        } else {
            self.cheap = 0;
        }
        if self.cheap >= NONSTIFF_NEEDED {
            let p = self.take_point();
            self.switch = Some(Switch {
                t: p.t,
                to: "dopri5",
                h_lambda: hl,
                h,
                reason: format!(
                    "not stiff: h |lambda| = {hl:.2} below {threshold:.2} (Dormand-Prince stable at this step; an implicit step costs {per_step:.1} evaluations and linear algebra, an explicit one 6) on {} steps in a row",
                    self.cheap
                ),
            });
            let mut e = <Dopri5<N> as Stepper<N, ()>>::at(p);
            e.test_stiffness = true;
            self.m = Method::Explicit(e);
            self.stiff = 0;
            self.nonstiff = 0;
            // A short stay (the two alternating) makes the next switch wait longer; a
            // long one paid for itself, and the next starts from the first count.
            self.stiff_needed = if self.implicit_work.1 >= LONG_STAY {
                STIFF_NEEDED
            } else {
                (self.stiff_needed * 2).min(STIFF_NEEDED * MAX_BACKOFF)
            };
        }
    }
}

/// Whether the implicit method formed its Jacobian on the last step (the spectral
/// radius is estimated again then).
fn s_jac_new<const N: usize>(s: &Sdirk4<N>) -> bool {
    s.jacobian_formed_last_step()
}

/// The spectral radius of `j` by power iteration: `(|J^40 v| / |J^20 v|)^(1/20)` from
/// a vector with every component, normalised as it goes (a complex dominant pair makes
/// single ratios oscillate; their geometric mean over 20 products does not).
pub fn spectral_radius<const N: usize>(j: &SMatrix<f64, N, N>) -> f64 {
    let mut v = SVector::<f64, N>::from_fn(|i, _| 1.0 + 0.1 * i as f64);
    v /= v.norm();
    let mut log_growth = 0.0;
    for k in 0..40 {
        let w = j * v;
        let n = w.norm();
        if !(n > 0.0 && n.is_finite()) {
            return if n == 0.0 { 0.0 } else { f64::INFINITY };
        }
        if k >= 20 {
            log_growth += n.ln();
        }
        v = w / n;
    }
    (log_growth / 20.0).exp()
}

impl<const N: usize, O: Clone> Stepper<N, O> for Auto<N> {
    fn at(p: Point<N>) -> Self {
        let mut e = <Dopri5<N> as Stepper<N, O>>::at(p);
        e.test_stiffness = true;
        Auto {
            m: Method::Explicit(e),
            stiff: 0,
            nonstiff: 0,
            stiff_needed: STIFF_NEEDED,
            cheap: 0,
            rho: None,
            implicit_work: (0, 0),
            scales: [1.0; N],
            switch: None,
            pending: None,
        }
    }

    /// Keeps the method, its counts and (implicit) its Jacobian across a discontinuity.
    fn restart<E>(
        &mut self,
        t: f64,
        y: SVector<f64, N>,
        f: &mut impl FnMut(f64, &SVector<f64, N>) -> Result<Eval<N, O>, E>,
    ) -> Result<O, StepFailure<E>> {
        self.settle();
        match &mut self.m {
            Method::Explicit(s) => Stepper::<N, O>::restart(s, t, y, f),
            Method::Implicit(s) => Stepper::<N, O>::restart(s, t, y, f),
        }
    }

    fn step<E>(
        &mut self,
        h_limit: f64,
        f: &mut impl FnMut(f64, &SVector<f64, N>) -> Result<Eval<N, O>, E>,
        d: &mut impl FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
    ) -> Result<Accepted<N, O>, StepFailure<E>> {
        // The method's result is handed back as it came, by a call in tail position: the
        // step's output is large, and holding the result to count the step first cost a
        // copy of it per step (measured: 1.6 % of the 76-ft run's instructions). The step
        // is counted when the stepper is next used (`settle`).
        self.settle();
        self.pending = Some(Pending {
            t: self.pt().t,
            accepted: self.pt().counts.accepted,
            rhs_evals: self.pt().counts.rhs_evals,
        });
        match &mut self.m {
            Method::Explicit(s) => s.step(h_limit, f, d),
            Method::Implicit(s) => s.step(h_limit, f, d),
        }
    }

    fn take_switch(&mut self) -> Option<Switch> {
        self.settle();
        self.switch.take()
    }

    fn set_jacobian_scales(&mut self, scales: [f64; N]) {
        self.scales = scales;
        if let Method::Implicit(s) = &mut self.m {
            Stepper::<N, O>::set_jacobian_scales(s, scales);
        }
    }

    fn point(&self) -> &Point<N> {
        match &self.m {
            Method::Explicit(s) => &s.p,
            Method::Implicit(s) => &s.p,
        }
    }
    fn point_mut(&mut self) -> &mut Point<N> {
        match &mut self.m {
            Method::Explicit(s) => &mut s.p,
            Method::Implicit(s) => &mut s.p,
        }
    }
}
