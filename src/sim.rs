//! The run loop: integrates phase I then phase II, finds every event on the dense
//! output, applies the discrete changes of mode between steps (here and only here), and
//! hands each accepted step to a recorder.

use crate::design::DesignTracker;
use crate::events::{Event, EventKind};
use crate::model::{phase1, phase2, ModelError, Outputs, MEMBER_NAMES, N_GUARDS};
use crate::ode::{bracket_root, golden_max, Accepted, Dense, Dopri5, StepFailure, Tolerances};
use crate::params::{CutReference, Params};
use crate::pb;
use crate::record::{RecordError, Recorder, StepView};
pub use crate::summary::{Peak, StagePeak, Summary};
use crate::units::{n_to_lbf, G0};
use nalgebra::SVector;
use std::sync::atomic::{AtomicBool, Ordering};

/// Why a run stopped early.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("non-finite {quantity} at t = {t_s:.6} s in phase {phase}")]
    NonFinite {
        quantity: String,
        t_s: f64,
        phase: &'static str,
    },
    #[error("{error} at t = {t_s:.6} s in phase {phase}")]
    Model {
        error: ModelError,
        t_s: f64,
        phase: &'static str,
    },
    #[error("the step size fell below the minimum ({h_s:e} s) at t = {t_s:.6} s in phase {phase}: the error test cannot be met")]
    StepTooSmall {
        t_s: f64,
        h_s: f64,
        phase: &'static str,
    },
    #[error("recording failed: {0}")]
    Record(#[from] RecordError),
}

/// A run's result: the summary (always) and the error that stopped it (if any).
#[derive(Debug)]
pub struct Outcome {
    pub summary: Summary,
    pub error: Option<SimError>,
}

const PHASE1: &str = "I (deployment)";
const PHASE2: &str = "II (inflation)";

/// Tracks the maximum of the parachute load over a window of steps and refines it on
/// the dense output of the two steps around the best step end (golden section).
struct PeakTracker<const N: usize, M: Copy> {
    best: Option<PeakAt<N, M>>,
    pending: bool,
}

/// A candidate peak: where it is and the step it lies in.
#[derive(Clone, Copy)]
struct PeakAt<const N: usize, M: Copy> {
    t: f64,
    value: f64,
    y: SVector<f64, N>,
    mode: M,
    dense: Dense<N>,
    t_end: f64,
}

impl<const N: usize, M: Copy> PeakTracker<N, M> {
    fn new() -> Self {
        PeakTracker {
            best: None,
            pending: false,
        }
    }

    fn refine_in(
        c: &mut PeakAt<N, M>,
        d: &Dense<N>,
        t_end: f64,
        mode: M,
        load: &mut impl FnMut(f64, &SVector<f64, N>, &M) -> f64,
        tol: f64,
    ) {
        let (t, v) = golden_max(|t| load(t, &d.at(t), &mode), d.t0, t_end, tol);
        if v > c.value {
            c.t = t;
            c.value = v;
            c.y = d.at(t);
            c.mode = mode;
        }
    }

    /// `value` is the load at the end `t_end` of the step `dense`, run with `mode`.
    #[allow(clippy::too_many_arguments)]
    fn push(
        &mut self,
        dense: &Dense<N>,
        t_end: f64,
        y_end: &SVector<f64, N>,
        value: f64,
        mode: M,
        load: &mut impl FnMut(f64, &SVector<f64, N>, &M) -> f64,
        tol: f64,
    ) {
        if self.best.is_none_or(|b| value > b.value) {
            self.best = Some(PeakAt {
                t: t_end,
                value,
                y: *y_end,
                mode,
                dense: *dense,
                t_end,
            });
            self.pending = true;
        } else if self.pending {
            if let Some(mut c) = self.best {
                let (d0, te0, m0) = (c.dense, c.t_end, c.mode);
                Self::refine_in(&mut c, &d0, te0, m0, load, tol);
                Self::refine_in(&mut c, dense, t_end, mode, load, tol);
                self.best = Some(c);
            }
            self.pending = false;
        }
    }

    /// Closes the window and returns its refined peak.
    fn close(
        &mut self,
        load: &mut impl FnMut(f64, &SVector<f64, N>, &M) -> f64,
        tol: f64,
    ) -> Option<PeakAt<N, M>> {
        if self.pending {
            if let Some(mut c) = self.best {
                let (d0, te0, m0) = (c.dense, c.t_end, c.mode);
                Self::refine_in(&mut c, &d0, te0, m0, load, tol);
                self.best = Some(c);
            }
        }
        let out = self.best;
        *self = PeakTracker::new();
        out
    }
}

/// State shared by both phases of a run.
struct Run<'a> {
    p: &'a Params,
    rec: &'a mut dyn Recorder,
    cancel: Option<&'a AtomicBool>,
    s: Summary,
    over_range_reported: u8,
    engaged_reported: [bool; 3],
    diag: pb::Diagnostics,
    design: DesignTracker,
    evals_before: u64,
    rejected_before: u64,
    steps_before: u64,
}

enum Stop {
    Done(String),
    Interrupted,
}

impl<'a> Run<'a> {
    fn emit(&mut self, e: Event) -> Result<(), SimError> {
        self.design.event(e.kind, e.t_s);
        self.rec.event(&e)?;
        self.s.events.push(e);
        Ok(())
    }

    fn tolerances(&self) -> Tolerances {
        Tolerances {
            rtol: self.p.rtol,
            atol: self.p.atol,
            max_step: self.p.max_step_s,
            min_step: self.p.min_step_s,
            initial_step: self.p.initial_step_s,
        }
    }

    /// Books an accepted step (integrator counters, constraint statistics, over-range
    /// events) and hands it to the recorder.
    fn record<const N: usize, O>(
        &mut self,
        integ: &Dopri5<N, O>,
        out: &Outputs,
        h: f64,
        err: f64,
    ) -> Result<(), SimError> {
        self.diag = pb::Diagnostics {
            t_s: out.state.t_s,
            step_size_s: h,
            error_norm: err,
            rejected_steps: self.rejected_before + integ.rejected,
            rhs_evals: self.evals_before + integ.rhs_evals,
            accepted_steps: self.steps_before + integ.accepted,
        };
        self.rec.step(StepView {
            out,
            diag: &self.diag,
        })?;
        self.design.step(self.p, out);
        self.s.steps = self.diag.accepted_steps;
        self.s.rhs_evals = self.diag.rhs_evals;
        self.s.rejected_steps = self.diag.rejected_steps;
        if out.state.phase == 2 {
            let g = &out.geom;
            self.s.max_overinflation_violation_deg = self
                .s
                .max_overinflation_violation_deg
                .max(-g.overinflation_margin_rad.to_degrees());
            self.s.max_skirt_floor_violation_m = self
                .s
                .max_skirt_floor_violation_m
                .max(self.p.min_skirt_radius_m - out.state.skirt_radius_m);
            self.s.max_crown_violation_m = self
                .s
                .max_crown_violation_m
                .max(self.p.min_uninflated_length_m - g.uninflated_arc_m);
        }
        let new = out.over_range & !self.over_range_reported;
        if new != 0 {
            for (i, name) in MEMBER_NAMES.iter().enumerate() {
                if new & (1 << i) != 0 {
                    let (strain, force) = match i {
                        0 => (out.geom.line_strain, out.forces.line_tension_n),
                        1 => (out.geom.canopy_strain, out.forces.radial_tension_n),
                        _ => (out.geom.reef_strain, out.forces.reef_hoop_tension_n),
                    };
                    let e = Event::new(EventKind::MemberOverRange, out.state.t_s)
                        .detail(format!("{name} strained past the last point of their load-strain table (normally the breaking load)"))
                        .with("strain", strain)
                        .with("force_n", force);
                    self.emit(e)?;
                }
            }
            self.over_range_reported |= new;
        }
        Ok(())
    }

    /// Adds a finished integrator's counters to the run's (before a restart).
    fn bank<const N: usize, O>(&mut self, integ: &Dopri5<N, O>) {
        self.evals_before += integ.rhs_evals;
        self.rejected_before += integ.rejected;
        self.steps_before += integ.accepted;
    }

    fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
    }
}

/// Which of the watched guards changed sign over a step, and the earliest root.
fn earliest_crossing<const N: usize>(
    g0: &[f64; N_GUARDS],
    g1: &[f64; N_GUARDS],
    dense: &Dense<N>,
    t1: f64,
    guard_at: &mut impl FnMut(f64, &SVector<f64, N>) -> Option<[f64; N_GUARDS]>,
    xtol: f64,
) -> Option<(usize, f64, f64)> {
    let mut best: Option<(usize, f64, f64)> = None;
    for i in 0..N_GUARDS {
        let (a, b) = (g0[i], g1[i]);
        if !(a.is_finite() && b.is_finite()) || a == 0.0 || (a > 0.0) == (b > 0.0) && b != 0.0 {
            continue;
        }
        let hi_limit = best.map_or(t1, |b| b.2);
        let (lo, hi) = bracket_root(
            |t| guard_at(t, &dense.at(t)).map_or(f64::NAN, |g| g[i]),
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

fn step_failure<E: Into<ModelError>>(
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

/// Runs a simulation from first motion to its end condition, handing every accepted
/// step to `rec`. `cancel`, when set, ends the run cleanly at the next step.
pub fn run(p: &Params, rec: &mut dyn Recorder, cancel: Option<&AtomicBool>) -> Outcome {
    let mut r = Run {
        p,
        rec,
        cancel,
        s: Summary {
            name: p.name.clone(),
            ..Default::default()
        },
        over_range_reported: 0,
        engaged_reported: [false; 3],
        diag: pb::Diagnostics::default(),
        design: DesignTracker::new(p),
        evals_before: 0,
        rejected_before: 0,
        steps_before: 0,
    };
    let result = run_phases(&mut r);
    let (reason, error) = match result {
        Ok(Stop::Done(reason)) => (reason, None),
        Ok(Stop::Interrupted) => ("interrupted".to_string(), None),
        Err(e) => (format!("error: {e}"), Some(e)),
    };
    r.s.status = if error.is_some() {
        "error".into()
    } else if reason == "interrupted" {
        "interrupted".into()
    } else {
        "ok".into()
    };
    r.s.error = error.as_ref().map(|e| e.to_string());
    r.s.end_reason = reason.clone();
    r.s.members = r.design.members(p);
    let full_open_cds =
        r.s.stages
            .iter()
            .find(|st| st.stage == p.stages.len() + 1)
            .and_then(|st| st.design.steady_drag_area_m2);
    r.s.steady_descent = r.design.steady_descent(p, full_open_cds);
    let end = Event::new(EventKind::End, r.s.end_t_s)
        .detail(reason)
        .with("velocity_m_s", r.s.final_velocity_m_s)
        .with("altitude_m", r.s.final_altitude_m);
    let mut error = error;
    if !matches!(error, Some(SimError::Record(_))) {
        if let Err(e) = r.emit(end) {
            error.get_or_insert(e);
        }
    } else {
        r.s.events.push(end);
    }
    if let Err(e) = r.rec.finish(&r.s) {
        error.get_or_insert(SimError::Record(e));
        r.s.status = "error".into();
    }
    Outcome {
        summary: r.s,
        error,
    }
}

/// Stations along sigma where `l` crossing is an event: density breakpoints, cutter,
/// line stretch, full extension.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Station {
    Breakpoint,
    Cutter,
    LineStretch,
    FullExtension,
}

fn stations(p: &Params) -> Vec<(f64, Station)> {
    let mut v: Vec<(f64, Station)> = p
        .deploy_mass
        .breakpoints()
        .into_iter()
        .map(|s| (s, Station::Breakpoint))
        .collect();
    v.push((p.cutter_station_m, Station::Cutter));
    v.push((p.line_length_m, Station::LineStretch));
    v.push((p.total_length_m(), Station::FullExtension));
    // Several kinds at one sigma: keep the most significant (a breakpoint at line
    // stretch is handled by the line-stretch event, which restarts the integration too).
    v.sort_by(|a, b| a.0.total_cmp(&b.0).then((b.1 as u8).cmp(&(a.1 as u8))));
    v.dedup_by(|b, a| (a.0 - b.0).abs() < 1e-9);
    v.retain(|s| s.0 > p.initial_length_m);
    v
}

fn run_phases(r: &mut Run) -> Result<Stop, SimError> {
    let p = r.p;
    let tol = r.tolerances();
    let xtol = p.event_tolerance_s;
    let stations = stations(p);
    let mut next = 0usize;
    let mut mode = phase1::Mode {
        strip: phase1::Strip::Idle,
        next_station_m: stations[0].0,
    };
    let y0 = phase1::initial_state(p);
    let eval1 = |t: f64, y: &phase1::Y, m: &phase1::Mode| phase1::eval(p, t, y, m);
    let mut load1 = |t: f64, y: &phase1::Y, m: &phase1::Mode| {
        eval1(t, y, m).map_or(f64::NEG_INFINITY, |o| o.1.derived.parachute_load_n)
    };
    {
        let (_, o) = eval1(0.0, &y0, &mode).map_err(|e| SimError::Model {
            error: e,
            t_s: 0.0,
            phase: PHASE1,
        })?;
        let e = Event::new(EventKind::FirstMotion, 0.0)
            .with("velocity_m_s", o.state.forebody_velocity_m_s)
            .with("dynamic_pressure_pa", o.derived.dynamic_pressure_pa)
            .with("altitude_m", o.state.altitude_m)
            .with("mach", o.derived.mach);
        r.emit(e)?;
        r.s.final_velocity_m_s = o.state.forebody_velocity_m_s;
        r.s.final_altitude_m = o.state.altitude_m;
    }
    let mut integ = Dopri5::start(tol, 0.0, y0, &mut |t, y| eval1(t, y, &mode))
        .map_err(|f| step_failure(f, &phase1::STATE_NAMES, PHASE1))?;
    let mut strip_started = false;
    let mut t_cut: Option<f64> = None;
    let mut release_at: Option<f64> = None;
    let mut released = false;
    let mut snatch = PeakTracker::<{ phase1::N }, phase1::Mode>::new();

    // Phase I.
    let (y_ext, eps_ext) = loop {
        if r.cancelled() {
            return Ok(Stop::Interrupted);
        }
        let t_time = release_at
            .filter(|_| !released)
            .unwrap_or(f64::INFINITY)
            .min(p.end_time_s);
        let g_prev = integ.out.guards;
        let t0 = integ.t;
        let acc: Accepted<{ phase1::N }, Outputs> = integ
            .step(t_time - t0, &mut |t, y| eval1(t, y, &mode), &mut |t, y| {
                phase1::deriv(p, t, y, &mode)
            })
            .map_err(|f| step_failure(f, &phase1::STATE_NAMES, PHASE1))
            .map_err(|e| with_time(e, t0))?;
        let t1 = acc.dense.t1();
        let crossing = earliest_crossing(
            &g_prev,
            &acc.out1.guards,
            &acc.dense,
            t1,
            &mut |t, y| eval1(t, y, &mode).ok().map(|o| o.1.guards),
            xtol,
        );
        let (t_end, y_end, out_end) = match crossing {
            Some((_, _, hi)) if hi < t1 => {
                let y = acc.dense.at(hi);
                let o = eval1(hi, &y, &mode)
                    .map_err(|e| SimError::Model {
                        error: e,
                        t_s: hi,
                        phase: PHASE1,
                    })?
                    .1;
                (hi, y, o)
            }
            _ => (t1, acc.y1, acc.out1.clone()),
        };
        r.record(&integ, &out_end, t_end - t0, acc.error_norm)?;
        r.s.end_t_s = t_end;
        r.s.final_velocity_m_s = out_end.state.forebody_velocity_m_s;
        r.s.final_altitude_m = out_end.state.altitude_m;
        snatch.push(
            &acc.dense,
            t_end,
            &y_end,
            out_end.derived.parachute_load_n,
            mode,
            &mut load1,
            xtol,
        );

        let mut restart = false;
        if let Some((gi, _, _)) = crossing {
            restart = true;
            match gi {
                phase1::G_STRIP_FORCE | phase1::G_STRIP_DV => {}
                phase1::G_STATION => {
                    let (sigma, kind) = stations[next];
                    match kind {
                        Station::Breakpoint => {}
                        Station::Cutter => {
                            t_cut = Some(t_end);
                            r.emit(Event::new(EventKind::Cutter, t_end).with("station_m", sigma))?;
                        }
                        Station::LineStretch => {
                            let q = out_end.derived.dynamic_pressure_pa;
                            let tc = t_cut.unwrap_or(t_end);
                            let tau = p.bag_response_time.table.eval(q);
                            let t_rel = tc + tau;
                            r.s.q_line_stretch_pa = Some(q);
                            r.s.line_stretch_t_s = Some(t_end);
                            r.s.cut_delay_s = Some(t_end - tc);
                            r.s.bag_response_time_s = Some(tau);
                            let dt_m = (t_rel - t_end).max(0.0);
                            r.s.concentrated_interval_s = Some(dt_m);
                            r.emit(
                                Event::new(EventKind::LineStretch, t_end)
                                    .with("dynamic_pressure_pa", q)
                                    .with("velocity_m_s", out_end.state.forebody_velocity_m_s)
                                    .with("cut_delay_s", t_end - tc)
                                    .with("bag_response_time_s", tau)
                                    .with("line_tension_n", out_end.forces.line_tension_n),
                            )?;
                            if t_rel <= t_end {
                                released = true;
                                r.emit(
                                    Event::new(EventKind::CanopyRelease, t_rel)
                                        .detail("bag response time shorter than the cut delay: no concentrated interval")
                                        .with("bag_response_time_s", tau)
                                        .with("concentrated_interval_s", 0.0),
                                )?;
                            } else {
                                release_at = Some(t_rel);
                                mode.strip = phase1::Strip::Locked;
                            }
                        }
                        Station::FullExtension => {}
                    }
                    if kind == Station::FullExtension {
                        r.s.full_extension_t_s = Some(t_end);
                        r.emit(
                            Event::new(EventKind::FullExtension, t_end)
                                .with("line_strain", out_end.geom.line_strain)
                                .with("line_tension_n", out_end.forces.line_tension_n)
                                .with("bag_velocity_m_s", out_end.state.bag_velocity_m_s)
                                .with("velocity_m_s", out_end.state.forebody_velocity_m_s),
                        )?;
                        if let Some(pk) = snatch.close(&mut load1, xtol) {
                            let (tp, load) = (pk.t, pk.value);
                            let accel = eval1(tp, &pk.y, &pk.mode)
                                .map_or(f64::NAN, |o| o.1.derived.accel_g.abs());
                            r.s.snatch_rise_s = r.s.line_stretch_t_s.map(|t| tp - t);
                            r.s.snatch = Some(Peak {
                                peak_load_n: load,
                                peak_load_lbf: n_to_lbf(load),
                                t_s: tp,
                                accel_g: accel,
                            });
                            r.emit(
                                Event::new(EventKind::SnatchPeak, tp)
                                    .with("load_n", load)
                                    .with("load_lbf", n_to_lbf(load))
                                    .with("accel_g", accel),
                            )?;
                        }
                        break (y_end, out_end.geom.line_strain);
                    }
                    next += 1;
                    mode.next_station_m = stations[next].0;
                }
                _ => {}
            }
        } else if release_at.is_some() && !released && (t_end - release_at.unwrap()).abs() <= 1e-12
        {
            restart = true;
            released = true;
            let dt_m = r.s.concentrated_interval_s.unwrap_or(0.0);
            r.emit(
                Event::new(EventKind::CanopyRelease, t_end)
                    .with(
                        "bag_response_time_s",
                        r.s.bag_response_time_s.unwrap_or(0.0),
                    )
                    .with("concentrated_interval_s", dt_m),
            )?;
            mode.strip = phase1::Strip::Idle;
        } else if t_end >= p.end_time_s {
            return Ok(Stop::Done(format!(
                "end time {} s reached before full extension",
                p.end_time_s
            )));
        }
        if restart {
            // Strip mode follows from the state after the event.
            if mode.strip != phase1::Strip::Locked {
                // Guards as seen outside the lock (they are not watched while locked).
                let idle = phase1::Mode {
                    strip: phase1::Strip::Idle,
                    ..mode
                };
                let o = &eval1(t_end, &y_end, &idle)
                    .map_err(|e| SimError::Model {
                        error: e,
                        t_s: t_end,
                        phase: PHASE1,
                    })?
                    .1;
                let active =
                    o.guards[phase1::G_STRIP_FORCE] > 0.0 && o.guards[phase1::G_STRIP_DV] > 0.0;
                mode.strip = if active {
                    phase1::Strip::Active
                } else {
                    phase1::Strip::Idle
                };
                if active && !strip_started {
                    strip_started = true;
                    r.emit(
                        Event::new(EventKind::StripStart, t_end)
                            .with("line_tension_n", o.forces.line_tension_n)
                            .with("deployed_length_m", o.state.deployed_length_m),
                    )?;
                }
            }
            r.bank(&integ);
            let h = integ.h;
            integ = Dopri5::start(tol, t_end, y_end, &mut |t, y| eval1(t, y, &mode))
                .map_err(|f| step_failure(f, &phase1::STATE_NAMES, PHASE1))
                .map_err(|e| with_time(e, t_end))?;
            integ.h = h;
        }
    };
    let t_ext = r.s.full_extension_t_s.unwrap_or(0.0);
    r.bank(&integ);

    // Phase II.
    let mut y2 = phase2::initial_state(p, &y_ext, eps_ext).map_err(|e| SimError::Model {
        error: e,
        t_s: t_ext,
        phase: PHASE2,
    })?;
    let n_reef = p.stages.len();
    let mut m2 = phase2::Mode {
        stage: 0,
        active: [false; 3],
        watch_full_open: n_reef == 0,
    };
    let eval2 = |t: f64, y: &phase2::Y, m: &phase2::Mode| phase2::eval(p, t, y, m);
    let mut load2 = |t: f64, y: &phase2::Y, m: &phase2::Mode| {
        eval2(t, y, m).map_or(f64::NEG_INFINITY, |o| o.1.derived.parachute_load_n)
    };
    let mut canopy_taut = false;
    // Constraints violated at the start engage at once.
    {
        let (_, o) = eval2(t_ext, &y2, &m2).map_err(|e| SimError::Model {
            error: e,
            t_s: t_ext,
            phase: PHASE2,
        })?;
        let model_err = |e| SimError::Model {
            error: e,
            t_s: t_ext,
            phase: PHASE2,
        };
        y2 = phase2::impact(p, t_ext, &y2, &m2).map_err(model_err)?;
        m2 = phase2::settle_constraints(p, t_ext, &y2, &m2).map_err(model_err)?;
        for i in 0..3 {
            if m2.active[i] {
                engage_event(r, i, t_ext, &o)?;
            }
        }
        if o.geom.canopy_strain > 0.0 {
            canopy_taut = true;
            r.emit(
                Event::new(EventKind::CanopyTaut, t_ext)
                    .detail("taut from full extension (continuous load)")
                    .with("canopy_radius_ratio", o.geom.canopy_radius_ratio)
                    .with("inflated_arc_m", o.geom.inflated_arc_m),
            )?;
        }
    }
    let t_ref = match p.cut_reference {
        CutReference::FirstMotion => 0.0, // first motion is t = 0
        CutReference::LineStretch => r.s.line_stretch_t_s.unwrap_or(t_ext),
        CutReference::FullExtension => t_ext,
    };
    let disreef_times: Vec<f64> = p.stages.iter().map(|s| t_ref + s.cut_time_s).collect();
    let mut end_at = p.end_time_s;
    let mut full_open_arm_m = p.initial_canopy_radius_m + 0.1 * p.nominal_radius_m();
    let mut reef_taut_reported = vec![false; n_reef];
    let mut steady_since: Option<f64> = None;
    let mut stage_peak = PeakTracker::<{ phase2::N }, phase2::Mode>::new();
    let mut integ = Dopri5::start(tol, t_ext, y2, &mut |t, y| eval2(t, y, &m2))
        .map_err(|f| step_failure(f, &phase2::STATE_NAMES, PHASE2))
        .map_err(|e| with_time(e, t_ext))?;
    loop {
        if r.cancelled() {
            close_stage(r, &mut stage_peak, m2.stage)?;
            return Ok(Stop::Interrupted);
        }
        let t_disreef = disreef_times
            .get(m2.stage)
            .copied()
            .unwrap_or(f64::INFINITY);
        let t_time = t_disreef.min(end_at);
        let g_prev = integ.out.guards;
        let t0 = integ.t;
        let acc = integ
            .step(t_time - t0, &mut |t, y| eval2(t, y, &m2), &mut |t, y| {
                phase2::deriv(p, t, y, &m2)
            })
            .map_err(|f| step_failure(f, &phase2::STATE_NAMES, PHASE2))
            .map_err(|e| with_time(e, t0))?;
        let t1 = acc.dense.t1();
        let crossing = earliest_crossing(
            &g_prev,
            &acc.out1.guards,
            &acc.dense,
            t1,
            &mut |t, y| eval2(t, y, &m2).ok().map(|o| o.1.guards),
            xtol,
        );
        let (t_end, y_end, out_end) = match crossing {
            Some((_, _, hi)) if hi < t1 => {
                let y = acc.dense.at(hi);
                let o = eval2(hi, &y, &m2)
                    .map_err(|e| SimError::Model {
                        error: e,
                        t_s: hi,
                        phase: PHASE2,
                    })?
                    .1;
                (hi, y, o)
            }
            _ => (t1, acc.y1, acc.out1.clone()),
        };
        r.record(&integ, &out_end, t_end - t0, acc.error_norm)?;
        r.s.end_t_s = t_end;
        r.s.final_velocity_m_s = out_end.state.forebody_velocity_m_s;
        r.s.final_altitude_m = out_end.state.altitude_m;
        r.s.end_dp_d0 = Some(out_end.geom.canopy_radius_ratio);
        stage_peak.push(
            &acc.dense,
            t_end,
            &y_end,
            out_end.derived.parachute_load_n,
            m2,
            &mut load2,
            xtol,
        );

        let mut restart = false;
        let mode_before = m2;
        let mut y_end = y_end;
        if let Some((gi, _, _)) = crossing {
            restart = true;
            let prev = g_prev[gi];
            let now = out_end.guards[gi];
            let rising = prev < 0.0 && now >= 0.0;
            match gi {
                phase2::G_CANOPY if rising && !canopy_taut => {
                    canopy_taut = true;
                    r.emit(
                        Event::new(EventKind::CanopyTaut, t_end)
                            .with("canopy_radius_ratio", out_end.geom.canopy_radius_ratio)
                            .with("inflated_arc_m", out_end.geom.inflated_arc_m),
                    )?;
                }
                phase2::G_REEF if rising && !reef_taut_reported[m2.stage] => {
                    reef_taut_reported[m2.stage] = true;
                    r.emit(
                        Event::new(EventKind::ReefTaut, t_end)
                            .with("stage", (m2.stage + 1) as f64)
                            .with("skirt_radius_ratio", out_end.geom.skirt_radius_ratio),
                    )?;
                }
                g if (phase2::G_FUNCTION..phase2::G_FUNCTION + 3).contains(&g) => {
                    // Constraint reached while inactive.
                    let i = g - phase2::G_FUNCTION;
                    if !m2.active[i] && prev > 0.0 && now <= 0.0 {
                        m2.active[i] = true;
                    }
                }
                g if (phase2::G_MULTIPLIER..phase2::G_MULTIPLIER + 3).contains(&g) => {
                    let i = g - phase2::G_MULTIPLIER;
                    if m2.active[i] && prev > 0.0 && now <= 0.0 {
                        // Multiplier fell through zero: the constraint lets go.
                        m2.active[i] = false;
                    } else if !m2.active[i] && prev < 0.0 && now >= 0.0 {
                        // A violated constraint would now push: it engages.
                        m2.active[i] = true;
                    }
                }
                // A maximum of R_c counts as full open once R_c has grown by a tenth of
                // R_0 past its value at the last disreef: ringing of the reefed shape
                // around the disreef is not the full-open maximum.
                phase2::G_FULL_OPEN
                    if prev > 0.0
                        && now <= 0.0
                        && out_end.state.canopy_radius_m >= full_open_arm_m =>
                {
                    m2.watch_full_open = false;
                    let ratio = out_end.geom.canopy_radius_ratio;
                    r.s.full_open_t_s = Some(t_end);
                    r.s.full_open_dp_d0 = Some(ratio);
                    r.emit(
                        Event::new(EventKind::FullOpen, t_end)
                            .with("canopy_radius_ratio", ratio)
                            .with("projected_diameter_ratio", ratio)
                            .with("skirt_radius_ratio", out_end.geom.skirt_radius_ratio),
                    )?;
                    if let Some(a) = p.after_full_open_s {
                        end_at = end_at.min(t_end + a);
                    }
                }
                _ => {}
            }
        } else if (t_end - t_disreef).abs() <= 1e-12 {
            restart = true;
            close_stage(r, &mut stage_peak, m2.stage)?;
            let from = m2.stage + 1;
            m2.stage += 1;
            if m2.stage == n_reef {
                m2.watch_full_open = true;
                full_open_arm_m = out_end.state.canopy_radius_m + 0.1 * p.nominal_radius_m();
            }
            r.emit(
                Event::new(EventKind::Disreef, t_end)
                    .detail(format!("stage {from} to {}", from + 1))
                    .with("stage", from as f64)
                    .with("skirt_radius_ratio", out_end.geom.skirt_radius_ratio)
                    .with("canopy_radius_ratio", out_end.geom.canopy_radius_ratio),
            )?;
        } else if t_end >= end_at - 1e-12 {
            close_stage(r, &mut stage_peak, m2.stage)?;
            let why = if r.s.full_open_t_s.is_some() && end_at < p.end_time_s {
                format!("{} s after full open", p.after_full_open_s.unwrap_or(0.0))
            } else {
                format!("end time {} s", p.end_time_s)
            };
            return Ok(Stop::Done(why));
        }
        // Steady descent: |dv_f/dt| below the tolerance for the hold time after full open.
        if let (Some(tol_g), Some(_)) = (p.steady_descent_g, r.s.full_open_t_s) {
            let a = (acc.f1[phase2::VF]).abs() / G0;
            if a < tol_g {
                let since = *steady_since.get_or_insert(t_end);
                if t_end - since >= p.steady_hold_s {
                    close_stage(r, &mut stage_peak, m2.stage)?;
                    return Ok(Stop::Done("steady descent".into()));
                }
            } else {
                steady_since = None;
            }
        }
        if restart {
            let model_err = |e| SimError::Model {
                error: e,
                t_s: t_end,
                phase: PHASE2,
            };
            // Velocity level first (a constraint met while closing stops closing), then
            // the active set of the multipliers.
            y_end = phase2::impact(p, t_end, &y_end, &m2).map_err(model_err)?;
            m2 = phase2::settle_constraints(p, t_end, &y_end, &m2).map_err(model_err)?;
            for i in 0..3 {
                if m2.active[i] && !mode_before.active[i] {
                    engage_event(r, i, t_end, &out_end)?;
                }
            }
            r.bank(&integ);
            let h = integ.h;
            integ = Dopri5::start(tol, t_end, y_end, &mut |t, y| eval2(t, y, &m2))
                .map_err(|f| step_failure(f, &phase2::STATE_NAMES, PHASE2))
                .map_err(|e| with_time(e, t_end))?;
            integ.h = h;
        }
    }
}

/// Ends a stage's window: emits its peak load (`stage` 0-based; `stages.len()` is full open).
fn close_stage(
    r: &mut Run,
    tracker: &mut PeakTracker<{ phase2::N }, phase2::Mode>,
    stage: usize,
) -> Result<(), SimError> {
    let p = r.p;
    let mut load = |t: f64, y: &phase2::Y, m: &phase2::Mode| {
        phase2::eval(p, t, y, m).map_or(f64::NEG_INFINITY, |o| o.1.derived.parachute_load_n)
    };
    let Some(pk) = tracker.close(&mut load, p.event_tolerance_s) else {
        return Ok(());
    };
    let accel =
        phase2::eval(p, pk.t, &pk.y, &pk.mode).map_or(f64::NAN, |o| o.1.derived.accel_g.abs());
    let design = r.design.close_stage(p, stage, pk.value);
    let label = if stage < p.stages.len() {
        format!("reefed stage {}", stage + 1)
    } else {
        "full open".to_string()
    };
    r.s.stages.push(StagePeak {
        stage: stage + 1,
        label: label.clone(),
        peak_load_n: pk.value,
        peak_load_lbf: n_to_lbf(pk.value),
        t_s: pk.t,
        accel_g: accel,
        design,
    });
    r.emit(
        Event::new(EventKind::StagePeak, pk.t)
            .detail(label)
            .with("stage", (stage + 1) as f64)
            .with("load_n", pk.value)
            .with("load_lbf", n_to_lbf(pk.value))
            .with("accel_g", accel),
    )
}

fn engage_event(r: &mut Run, i: usize, t: f64, o: &Outputs) -> Result<(), SimError> {
    if r.engaged_reported[i] {
        return Ok(());
    }
    r.engaged_reported[i] = true;
    r.emit(
        Event::new(EventKind::ConstraintEngaged, t)
            .detail(phase2::CONSTRAINT_NAMES[i])
            .with("skirt_radius_ratio", o.geom.skirt_radius_ratio)
            .with("canopy_radius_ratio", o.geom.canopy_radius_ratio)
            .with("overinflation_margin_rad", o.geom.overinflation_margin_rad),
    )
}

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
