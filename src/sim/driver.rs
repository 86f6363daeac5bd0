//! The one driver loop every phase runs in. A phase declares its state, its guards (the
//! event functions the model computes, each a discontinuity or a defining instant), what
//! happens when one crosses zero or a timed event is reached, and how the integration
//! restarts after a discrete change; the loop integrates, locates the earliest crossing
//! of every declared guard on the dense output, cuts the step there, hands each accepted
//! step to the recorders, tracks the peak load, and calls the phase's handlers - here
//! and only here do modes change.

use super::peak::PeakTracker;
use super::{Run, SimError, Stop};
use crate::events::{Event, EventKind};
use crate::model::{ModelError, Outputs};
use crate::ode::{bracket_root, Accepted, Dense, StepFailure, Stepper};
use crate::params::Params;
use nalgebra::SVector;

/// One evaluation: the derivative, the recorded outputs and the phase's solver data.
pub(super) type Evaluated<const N: usize, S> = (SVector<f64, N>, Box<(Outputs, S)>);
/// The model's right-hand side of a phase, with everything it computed.
pub(super) type EvalFn<const N: usize, M, S> =
    fn(&Params, f64, &SVector<f64, N>, &M) -> Result<Evaluated<N, S>, ModelError>;
/// The derivative alone (the integrator's inner stages).
pub(super) type DerivFn<const N: usize, M> =
    fn(&Params, f64, &SVector<f64, N>, &M) -> Result<SVector<f64, N>, ModelError>;

/// A phase of the run, as the driver sees it.
pub(super) trait Phase<const N: usize> {
    /// The discrete mode the right-hand side depends on.
    type Mode: Copy;
    /// What an evaluation returns besides the recorded outputs (the event functions and
    /// any constraint data).
    type Solver: Clone;
    /// One declared guard.
    type Guard: Copy + 'static;
    /// Name in error messages.
    const LABEL: &'static str;
    /// State components, in error messages.
    const STATE_NAMES: [&'static str; N];
    /// Every guard, in the order a tie at one instant is broken (the later wins).
    const GUARDS: &'static [Self::Guard];

    /// The value of guard `g` (None where not watched in the evaluated mode).
    fn guard(s: &Self::Solver, g: Self::Guard) -> Option<f64>;
    fn mode(&self) -> Self::Mode;
    /// The model of the phase.
    const EVAL: EvalFn<N, Self::Mode, Self::Solver>;
    const DERIV: DerivFn<N, Self::Mode>;

    /// The next time-triggered event or end (the step does not pass it).
    fn next_time(&self) -> f64;
    /// The largest step now (`integrator.max_step` unless the phase holds another).
    fn max_step(&self) -> f64;
    /// Factors on the finite-difference increments of a Newton method's Jacobian, per
    /// state component (`ode::Stepper::set_jacobian_scales`).
    const JACOBIAN_SCALES: [f64; N] = [1.0; N];
    /// The absolute tolerance of each state: `integrator.atol` for every one unless the
    /// phase gives some a physical scale (`Stepper::set_atol`).
    fn atol(&self, p: &Params) -> [f64; N] {
        [p.atol; N]
    }
    /// Bookkeeping of the summary after a step is recorded.
    fn recorded(&mut self, _r: &mut Run, _out: &Outputs) {}
    /// Fills the impulses of a velocity jump from `before` to `after` (the restart's) into
    /// the outputs recorded after it.
    fn jumped(&self, _out: &mut Outputs, _before: &SVector<f64, N>, _after: &SVector<f64, N>) {}
    /// A declared guard crossed zero at the end of the step.
    fn crossed(&mut self, cx: &mut Cx<N, Self::Mode>, c: Crossing<Self::Guard>) -> Handled<N>;
    /// A step that crossed nothing: timed events, the end time.
    fn timed(&mut self, cx: &mut Cx<N, Self::Mode>) -> Handled<N>;
    /// After the handlers, every step: conditions on the derivative (steady descent).
    fn settled(&mut self, _cx: &mut Cx<N, Self::Mode>, _f1: &SVector<f64, N>) -> Handled<N> {
        Ok(Flow::Continue)
    }
    /// The discrete change after an event, in one place: the state to restart from (a
    /// velocity jump, say) and the mode (set on `self`). `before` is the mode the step
    /// ran in.
    fn restart(
        &mut self,
        r: &mut Run,
        t: f64,
        y: SVector<f64, N>,
        before: Self::Mode,
    ) -> Result<SVector<f64, N>, SimError>;
    /// The run is interrupted during this phase.
    fn cancelled(
        &mut self,
        _r: &mut Run,
        _peaks: &mut PeakTracker<N, Self::Mode>,
    ) -> Result<(), SimError> {
        Ok(())
    }
}

/// Where a step ended: its time, state and recorded outputs.
pub(super) struct At<'a, const N: usize> {
    pub t: f64,
    pub y: &'a SVector<f64, N>,
    pub out: &'a Outputs,
}

/// What a handler works with: the run, the peak of the current window, the step's end.
pub(super) struct Cx<'c, 'a, const N: usize, M: Copy> {
    pub r: &'c mut Run<'a>,
    pub peaks: &'c mut PeakTracker<N, M>,
    pub at: At<'c, N>,
}

/// A guard's zero crossing: which, and its values before and after.
#[derive(Debug, Clone, Copy)]
pub(super) struct Crossing<G> {
    pub guard: G,
    pub prev: f64,
    pub now: f64,
}

/// What a handler returns.
pub(super) type Handled<const N: usize> = Result<Flow<N>, SimError>;

/// What the loop does after a handler.
pub(super) enum Flow<const N: usize> {
    Continue,
    /// A discrete change happened: restart the integration at the step end.
    Restart,
    /// The run ends.
    Stop(Stop),
    /// The phase ends; the next starts from this state (and the strains to carry on:
    /// the lines', the riser's).
    Exit(SVector<f64, N>, (f64, f64)),
}

/// A closed peak window: when, the load, and the forebody deceleration there (g, the
/// recorded `deceleration_g`).
pub(super) struct WindowPeak {
    pub t: f64,
    pub load_n: f64,
    pub deceleration_g: f64,
}

/// Closes the peak window of phase `P` (refining its maximum on the dense output).
pub(super) fn close_window<const N: usize, P: Phase<N>>(
    p: &Params,
    peaks: &mut PeakTracker<N, P::Mode>,
) -> Option<WindowPeak> {
    let mut load = |t: f64, y: &SVector<f64, N>, m: &P::Mode| {
        (P::EVAL)(p, t, y, m).map_or(f64::NEG_INFINITY, |o| o.1 .0.derived.parachute_load_n)
    };
    let pk = peaks.close(&mut load, p.event_tolerance_s)?;
    let deceleration_g =
        (P::EVAL)(p, pk.t, &pk.y, &pk.mode).map_or(f64::NAN, |o| o.1 .0.derived.deceleration_g);
    Some(WindowPeak {
        t: pk.t,
        load_n: pk.value,
        deceleration_g,
    })
}

/// How a phase ended.
pub(super) enum Ended<const N: usize> {
    Stop(Stop),
    Exit {
        t: f64,
        y: SVector<f64, N>,
        strain: (f64, f64),
    },
}

fn failure<E: Into<ModelError>>(
    f: StepFailure<E>,
    names: &[&str],
    phase: &'static str,
) -> SimError {
    match f {
        StepFailure::Model(e) => SimError::Model {
            error: e.into(),
            t_s: f64::NAN,
            phase,
        },
        StepFailure::NonFinite { t, index } => SimError::NonFinite {
            quantity: format!(
                "rate of change of {}",
                names.get(index).copied().unwrap_or("state")
            ),
            t_s: t,
            phase,
        },
        StepFailure::StepTooSmall { t, h } => SimError::StepTooSmall {
            t_s: t,
            h_s: h,
            phase,
        },
    }
}

/// A model error without a time takes the time of the step it happened in.
fn with_time(e: SimError, t: f64) -> SimError {
    match e {
        SimError::Model { error, t_s, phase } if t_s.is_nan() => SimError::Model {
            error,
            t_s: t,
            phase,
        },
        other => other,
    }
}

/// The earliest zero crossing over a step of any declared guard: its index in
/// `P::GUARDS` and the bracket of the root.
fn earliest_crossing<const N: usize, P: Phase<N>>(
    s0: &P::Solver,
    s1: &P::Solver,
    dense: &Dense<N>,
    t1: f64,
    guards_at: &mut impl FnMut(f64, &SVector<f64, N>) -> Option<P::Solver>,
    xtol: f64,
) -> Option<(usize, f64, f64)> {
    let nan = f64::NAN;
    let mut best: Option<(usize, f64, f64)> = None;
    for (i, &g) in P::GUARDS.iter().enumerate() {
        let (a, b) = (
            P::guard(s0, g).unwrap_or(nan),
            P::guard(s1, g).unwrap_or(nan),
        );
        if !(a.is_finite() && b.is_finite()) || a == 0.0 || (a > 0.0) == (b > 0.0) && b != 0.0 {
            continue;
        }
        let hi_limit = best.map_or(t1, |b| b.2);
        let (lo, hi) = bracket_root(
            |t| {
                guards_at(t, &dense.at(t))
                    .and_then(|s| P::guard(&s, g))
                    .unwrap_or(nan)
            },
            dense.t0,
            a,
            t1,
            if b == 0.0 {
                -a.signum() * f64::MIN_POSITIVE
            } else {
                b
            },
            xtol,
        );
        if hi <= hi_limit || best.is_none() {
            best = Some((i, lo, hi));
        }
    }
    best
}

/// Runs `phase` from `(t0, y0)` with the integrator `S` until it exits or the run stops.
pub(super) fn drive<const N: usize, P: Phase<N>, S: Stepper<N, Box<(Outputs, P::Solver)>>>(
    r: &mut Run,
    phase: &mut P,
    t0: f64,
    y0: SVector<f64, N>,
) -> Result<Ended<N>, SimError> {
    let p = r.p;
    let tol = r.tolerances();
    let xtol = p.event_tolerance_s;
    let fail = |f| failure(f, &P::STATE_NAMES, P::LABEL);
    let model = |t: f64| {
        move |e| SimError::Model {
            error: e,
            t_s: t,
            phase: P::LABEL,
        }
    };
    let mut load = |t: f64, y: &SVector<f64, N>, m: &P::Mode| {
        (P::EVAL)(p, t, y, m).map_or(f64::NEG_INFINITY, |o| o.1 .0.derived.parachute_load_n)
    };
    let mut peaks = PeakTracker::<N, P::Mode>::new();
    let mode = phase.mode();
    let (mut integ, mut s_prev) = S::start(tol, t0, y0, &mut |t, y| (P::EVAL)(p, t, y, &mode))
        .map_err(fail)
        .map_err(|e| with_time(e, t0))?;
    integ.set_jacobian_scales(P::JACOBIAN_SCALES);
    integ.set_atol(phase.atol(p));
    loop {
        if r.cancelled() {
            phase.cancelled(r, &mut peaks)?;
            return Ok(Ended::Stop(Stop::Interrupted));
        }
        let mode = phase.mode();
        let t_limit = phase.next_time();
        let t_start = integ.t();
        integ.set_max_step(phase.max_step());
        let acc: Accepted<N, Box<(Outputs, P::Solver)>> = integ
            .step(
                t_limit - t_start,
                &mut |t, y| (P::EVAL)(p, t, y, &mode),
                &mut |t, y| (P::DERIV)(p, t, y, &mode),
            )
            .map_err(fail)
            .map_err(|e| with_time(e, t_start))?;
        let t1 = acc.dense.t1();
        let crossing = earliest_crossing::<N, P>(
            &s_prev.1,
            &acc.out1.1,
            &acc.dense,
            t1,
            &mut |t, y| (P::EVAL)(p, t, y, &mode).ok().map(|o| o.1 .1),
            xtol,
        );
        // `end` holds the outputs and the solver data at the step's end.
        let (t_end, y_end, end) = match crossing {
            Some((_, _, hi)) if hi < t1 => {
                let y = acc.dense.at(hi);
                (hi, y, (P::EVAL)(p, hi, &y, &mode).map_err(model(hi))?.1)
            }
            _ => (t1, acc.y1, acc.out1),
        };
        let out_end = &end.0;
        r.record(integ.counts(), out_end, t_end - t_start, acc.error_norm)?;
        if let Some(sw) = integ.take_switch() {
            // Decided at the step's end: where a crossing cut the step, the switch is
            // made there (the restart keeps the method).
            r.emit(
                Event::new(EventKind::IntegratorSwitch, t_end)
                    .detail(format!("{} to {}: {}", P::LABEL, sw.to, sw.reason))
                    .with("step_s", sw.h)
                    .with("h_lambda", sw.h_lambda),
            )?;
        }
        r.s.end_t_s = t_end;
        r.s.final_velocity_m_s = out_end.state.forebody_velocity_m_s;
        r.s.final_altitude_m = out_end.state.altitude_m;
        phase.recorded(r, out_end);
        peaks.push(
            &acc.dense,
            t_end,
            &y_end,
            out_end.derived.parachute_load_n,
            mode,
            &mut load,
            xtol,
        );

        let mut cx = Cx {
            r: &mut *r,
            peaks: &mut peaks,
            at: At {
                t: t_end,
                y: &y_end,
                out: out_end,
            },
        };
        let flow = match crossing {
            Some((i, _, _)) => {
                let guard = P::GUARDS[i];
                let nan = f64::NAN;
                let c = Crossing {
                    guard,
                    prev: P::guard(&s_prev.1, guard).unwrap_or(nan),
                    now: P::guard(&end.1, guard).unwrap_or(nan),
                };
                // Every located crossing is a discontinuity: the integration restarts.
                match phase.crossed(&mut cx, c)? {
                    Flow::Continue => Flow::Restart,
                    other => other,
                }
            }
            None => phase.timed(&mut cx)?,
        };
        let restart = match flow {
            Flow::Continue => false,
            Flow::Restart => true,
            Flow::Stop(s) => return Ok(Ended::Stop(s)),
            Flow::Exit(y, strain) => {
                r.bank(integ.counts());
                return Ok(Ended::Exit {
                    t: t_end,
                    y,
                    strain,
                });
            }
        };
        if let Flow::Stop(s) = phase.settled(&mut cx, &acc.f1)? {
            return Ok(Ended::Stop(s));
        }
        if restart {
            let y = phase.restart(r, t_end, y_end, mode)?;
            let mode = phase.mode();
            if y != y_end {
                // A velocity jump: the state after it is recorded at the same time, with
                // the impulses that made it.
                let mut out = (P::EVAL)(p, t_end, &y, &mode).map_err(model(t_end))?.1 .0;
                phase.jumped(&mut out, &y_end, &y);
                r.record(integ.counts(), &out, 0.0, 0.0)?;
                phase.recorded(r, &out);
            }
            r.bank(integ.counts());
            s_prev = integ
                .restart(t_end, y, &mut |t, y| (P::EVAL)(p, t, y, &mode))
                .map_err(fail)
                .map_err(|e| with_time(e, t_end))?;
        } else {
            // The step ended where the next starts (a cut step always restarts).
            s_prev = end;
        }
    }
}
