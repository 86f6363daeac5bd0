//! Phase II as the driver runs it: inflation from full extension through the reefed
//! stages (members going slack and taut, disreef at the cut times), the unilateral
//! constraints engaging and letting go, full open, and the end (a time after full open,
//! the end time, or a steady descent); a peak load per stage.

use super::driver::{close_window, Crossing, Cx, DerivFn, EvalFn, Flow, Handled, Phase};
use super::peak::PeakTracker;
use super::{Run, SimError, Stop};
use crate::events::{Event, EventKind};
use crate::model::phase2::{self, Mode, Solver};
use crate::model::Outputs;
use crate::params::{CutReference, Params};
use crate::records;
use crate::summary::StagePeak;
use crate::units::{n_to_lbf, G0};

/// The guards of phase II.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Guard {
    /// Suspension lines slack or taut.
    LineStrain,
    /// Radials slack or taut (first taut: `canopy_taut`).
    CanopyStrain,
    /// The reefing line slack or taut (first taut in a stage: `reef_taut`).
    ReefStrain,
    /// u_c through zero while full open is watched: a maximum of R_c.
    FullOpen,
    /// L_u reaches a breakpoint of the canopy mass distribution.
    MassBreakpoint,
    /// The forebody comes to rest along its path: the run ends (`super::APOGEE`).
    Apogee,
    /// The forebody reaches the ground: the run ends (`super::touchdown`).
    Ground,
    /// Constraint `i` reached while inactive.
    Engage(usize),
    /// Constraint `i`'s multiplier through zero: it lets go (active) or would push
    /// (inactive and violated).
    Multiplier(usize),
}

/// What phase II's handlers work with.
type Cx2<'c, 'a> = Cx<'c, 'a, { phase2::N }, Mode>;

/// Phase II and what it has seen so far.
pub(super) struct Inflation<'a> {
    p: &'a Params,
    mode: Mode,
    /// Absolute times of the disreefs.
    disreef_at: Vec<f64>,
    end_at: f64,
    /// R_c past which a maximum counts as full open.
    full_open_arm_m: f64,
    canopy_taut: bool,
    reef_taut_reported: Vec<bool>,
    steady_since: Option<f64>,
    /// Full open has been reached.
    opened: bool,
    /// Geometry at the end of the last recorded step (for the engagement events).
    last_geom: records::Geometry,
}

impl<'a> Inflation<'a> {
    /// The phase at full extension `t_ext` from state `y` (constraints that the initial
    /// shape violates engage at once).
    pub fn start(
        r: &mut Run<'a>,
        t_ext: f64,
        y: &phase2::Y,
    ) -> Result<(Inflation<'a>, phase2::Y), SimError> {
        let p = r.p;
        let n_reef = p.stages.len();
        let mut mode = Mode {
            stage: 0,
            active: [false; 3],
            watch_full_open: n_reef == 0,
            mass_span: mass_span(p, y),
        };
        let model = |e| SimError::Model {
            error: e,
            t_s: t_ext,
            phase: Self::LABEL,
        };
        let o = phase2::eval(p, t_ext, y, &mode).map_err(model)?.1 .0;
        let y0 = *y;
        let y = phase2::impact(p, t_ext, y, &mode).map_err(model)?;
        mode = phase2::settle_constraints(p, t_ext, &y, &mode).map_err(model)?;
        let jump = (
            y[phase2::US] - y0[phase2::US],
            y[phase2::UC] - y0[phase2::UC],
        );
        for i in 0..3 {
            if mode.active[i] {
                engage_event(r, i, t_ext, &o.geom, jump)?;
            }
        }
        let canopy_taut = o.geom.canopy_strain > 0.0;
        if canopy_taut {
            r.emit(
                Event::new(EventKind::CanopyTaut, t_ext)
                    .detail("taut from full extension (continuous load)")
                    .with("canopy_radius_ratio", o.geom.canopy_radius_ratio)
                    .with("inflated_arc_m", o.geom.inflated_arc_m),
            )?;
        }
        let t_ref = match p.cut_reference {
            CutReference::FirstMotion => 0.0, // first motion is t = 0
            CutReference::LineStretch => r.s.line_stretch_t_s.unwrap_or(t_ext),
            CutReference::FullExtension => t_ext,
        };
        // A reefing line cut before full extension (a cut time shorter than the time from
        // its reference to full extension) is cut at the first moment there is a canopy
        // to disreef: at full extension, with a warning event naming both times.
        let disreef_at: Vec<f64> = p.stages.iter().map(|s| t_ref + s.cut_time_s).collect();
        while let Some(&due) = disreef_at.get(mode.stage).filter(|&&d| d <= t_ext) {
            let from = mode.stage + 1;
            mode.stage += 1;
            r.emit(
                Event::new(EventKind::Disreef, t_ext)
                    .detail(format!(
                        "stage {from} to {}: reefing.stage[{}].cut_time ({} s after its reference) falls {:.6} s before full extension ({t_ext:.6} s): applied at full extension",
                        from + 1,
                        from - 1,
                        p.stages[from - 1].cut_time_s,
                        t_ext - due
                    ))
                    .with("stage", from as f64)
                    .with("scheduled_t_s", due)
                    .with("late_by_s", t_ext - due)
                    .with("skirt_radius_ratio", o.geom.skirt_radius_ratio)
                    .with("canopy_radius_ratio", o.geom.canopy_radius_ratio),
            )?;
        }
        mode.watch_full_open = mode.stage == n_reef;
        let phase = Inflation {
            p,
            mode,
            disreef_at,
            end_at: p.end_time_s,
            full_open_arm_m: p.initial_canopy_radius_m + 0.1 * p.nominal_radius_m(),
            canopy_taut,
            reef_taut_reported: vec![false; n_reef],
            steady_since: None,
            opened: false,
            last_geom: o.geom,
        };
        Ok((phase, y))
    }

    /// Full open: the first maximum of R_c after the last disreef (`how` says how it was
    /// reached when not by u_c falling through zero).
    fn full_open(
        &mut self,
        r: &mut Run,
        t: f64,
        geom: &records::Geometry,
        how: &str,
    ) -> Result<(), SimError> {
        self.mode.watch_full_open = false;
        self.opened = true;
        let ratio = geom.canopy_radius_ratio;
        r.s.full_open_t_s = Some(t);
        r.s.full_open_dp_d0 = Some(ratio);
        r.emit(
            Event::new(EventKind::FullOpen, t)
                .detail(how)
                .with("canopy_radius_ratio", ratio)
                .with("projected_diameter_ratio", ratio)
                .with("skirt_radius_ratio", geom.skirt_radius_ratio),
        )?;
        if let Some(a) = self.p.after_full_open_s {
            self.end_at = self.end_at.min(t + a);
        }
        Ok(())
    }

    fn next_disreef(&self) -> f64 {
        self.disreef_at
            .get(self.mode.stage)
            .copied()
            .unwrap_or(f64::INFINITY)
    }

    /// Ends a stage's window (`stage` 0-based; `stages.len()` is full open): its peak
    /// load, as a `stage_peak` event and in the summary with its design figures.
    fn close_stage(
        &self,
        r: &mut Run,
        peaks: &mut PeakTracker<{ phase2::N }, Mode>,
    ) -> Result<(), SimError> {
        let p = self.p;
        let stage = self.mode.stage;
        let Some(pk) = close_window::<{ phase2::N }, Self>(p, peaks) else {
            return Ok(());
        };
        let accel = pk.deceleration_g;
        let design = r.design.close_stage(p, stage, pk.load_n);
        let label = if stage < p.stages.len() {
            format!("reefed stage {}", stage + 1)
        } else {
            "full open".to_string()
        };
        r.s.stages.push(StagePeak {
            stage: stage + 1,
            label: label.clone(),
            peak_load_n: pk.load_n,
            peak_load_lbf: n_to_lbf(pk.load_n),
            t_s: pk.t,
            deceleration_g: accel,
            design,
        });
        r.emit(
            Event::new(EventKind::StagePeak, pk.t)
                .detail(label)
                .with("stage", (stage + 1) as f64)
                .with("load_n", pk.load_n)
                .with("load_lbf", n_to_lbf(pk.load_n))
                .with("deceleration_g", accel),
        )
    }
}

/// The interval of the canopy mass distribution's breakpoints that L_u moves in at `y`
/// (R_c growing: L_u falling).
fn mass_span(p: &Params, y: &phase2::Y) -> (f64, f64) {
    let l_u = p.gore_length_m - p.crown.arc(y[phase2::RC]).length_m;
    p.canopy_mass.span(l_u, y[phase2::UC] >= 0.0)
}

/// The first engagement of constraint `i` (later ones are not events).
/// The first engagement of constraint `i`, with the jumps (du_s, du_c) of the radial
/// velocities it made (0 when it engaged without one).
fn engage_event(
    r: &mut Run,
    i: usize,
    t: f64,
    g: &records::Geometry,
    jump: (f64, f64),
) -> Result<(), SimError> {
    if r.engaged_reported[i] {
        return Ok(());
    }
    r.engaged_reported[i] = true;
    r.emit(
        Event::new(EventKind::ConstraintEngaged, t)
            .detail(phase2::CONSTRAINT_NAMES[i])
            .with("skirt_radius_ratio", g.skirt_radius_ratio)
            .with("canopy_radius_ratio", g.canopy_radius_ratio)
            .with("overinflation_margin_rad", g.overinflation_margin_rad)
            .with("skirt_radial_velocity_jump_m_s", jump.0)
            .with("canopy_radial_velocity_jump_m_s", jump.1),
    )
}

impl Phase<{ phase2::N }> for Inflation<'_> {
    type Mode = Mode;
    type Solver = Solver;
    type Guard = Guard;
    const LABEL: &'static str = "II (inflation)";
    const STATE_NAMES: [&'static str; phase2::N] = phase2::STATE_NAMES;
    const GUARDS: &'static [Guard] = &[
        Guard::LineStrain,
        Guard::CanopyStrain,
        Guard::ReefStrain,
        Guard::FullOpen,
        Guard::MassBreakpoint,
        Guard::Apogee,
        Guard::Ground,
        Guard::Engage(0),
        Guard::Engage(1),
        Guard::Engage(2),
        Guard::Multiplier(0),
        Guard::Multiplier(1),
        Guard::Multiplier(2),
    ];

    fn guard(s: &Solver, g: Guard) -> Option<f64> {
        let g_ = &s.guards;
        match g {
            Guard::LineStrain => Some(g_.line_strain),
            Guard::CanopyStrain => Some(g_.canopy_strain),
            Guard::ReefStrain => Some(g_.reef_strain),
            Guard::FullOpen => g_.full_open,
            Guard::MassBreakpoint => Some(g_.mass_span),
            Guard::Apogee => Some(g_.forebody_velocity),
            Guard::Ground => Some(g_.height_above_ground),
            Guard::Engage(i) => g_.engage[i],
            Guard::Multiplier(i) => Some(g_.multiplier[i]),
        }
    }
    fn mode(&self) -> Mode {
        self.mode
    }
    const EVAL: EvalFn<{ phase2::N }, Mode, Solver> = phase2::eval;
    const DERIV: DerivFn<{ phase2::N }, Mode> = phase2::deriv;

    /// The axial velocities' increments a thousandth of the others': a settled descent
    /// sits on the hysteresis law's kink at zero strain rate with an oscillation of the
    /// strain rates far below what `sqrt(eps |v|)` at tens of m/s moves them by, so the
    /// Jacobian's velocity columns would straddle the kink and Newton's iterations diverge
    /// (docs/integrators.md). Rounding left in those columns (~1e-5 of them) costs
    /// iterations, not accuracy.
    const JACOBIAN_SCALES: [f64; phase2::N] = {
        let mut s = [1.0; phase2::N];
        s[phase2::VF] = 1e-3;
        s[phase2::VS] = 1e-3;
        s[phase2::VC] = 1e-3;
        s
    };

    /// The radial velocities by their physical scale: `rtol` times the deployment
    /// velocity (the speed the inflation's radial motions are driven by, reached in every
    /// fill), not `atol` alone. They sit near zero in every steady state (a reefed stage,
    /// the descent), where `atol` (1e-9 m/s by default) would have the integrator
    /// resolve motions of nanometres per second: at the hysteresis law's zero-rate kink
    /// the settled descent kept a creep of the skirt radius of 1e-8 m/s that held the
    /// steps to ~1e-4 s (docs/integrators.md). Every other state keeps `atol`: its own
    /// magnitude (positions, axial velocities, radii) sets its error scale through
    /// `rtol`.
    fn atol(&self, p: &Params) -> [f64; phase2::N] {
        let mut a = [p.atol; phase2::N];
        let radial = p.atol.max(p.rtol * p.deployment_velocity_m_s.abs());
        a[phase2::US] = radial;
        a[phase2::UC] = radial;
        a
    }

    /// `integrator.max_step` up to full open, `integrator.descent_max_step` after it:
    /// the descent's step follows its own time scale (docs/integrators.md).
    fn max_step(&self) -> f64 {
        if self.opened {
            self.p.descent_max_step_s
        } else {
            self.p.max_step_s
        }
    }

    fn next_time(&self) -> f64 {
        self.next_disreef().min(self.end_at)
    }

    fn jumped(&self, out: &mut Outputs, before: &phase2::Y, after: &phase2::Y) {
        // Radial inertias depend on the positions only, which do not jump.
        let ms = out.coef.skirt_mass_kg + out.coef.added_mass_skirt_radial_kg;
        let mc = out.coef.canopy_mass_kg + out.coef.added_mass_canopy_radial_kg;
        out.forces.skirt_radial_impulse_n_s = ms * (after[phase2::US] - before[phase2::US]);
        out.forces.canopy_radial_impulse_n_s = mc * (after[phase2::UC] - before[phase2::UC]);
    }

    fn recorded(&mut self, r: &mut Run, out: &Outputs) {
        r.s.end_dp_d0 = Some(out.geom.canopy_radius_ratio);
        self.last_geom = out.geom;
    }

    fn crossed(&mut self, cx: &mut Cx2, c: Crossing<Guard>) -> Handled<{ phase2::N }> {
        let Cx { r, at, peaks } = cx;
        let (g, prev, now) = (c.guard, c.prev, c.now);
        let rising = prev < 0.0 && now >= 0.0;
        let falling = prev > 0.0 && now <= 0.0;
        let geom = &at.out.geom;
        match g {
            Guard::Apogee if falling => {
                self.close_stage(r, peaks)?;
                return Ok(Flow::Stop(Stop::Done(super::APOGEE.into())));
            }
            Guard::Ground if falling => {
                self.close_stage(r, peaks)?;
                return Ok(Flow::Stop(super::touchdown(r, at.t, at.out)?));
            }
            Guard::CanopyStrain if rising && !self.canopy_taut => {
                self.canopy_taut = true;
                r.emit(
                    Event::new(EventKind::CanopyTaut, at.t)
                        .with("canopy_radius_ratio", geom.canopy_radius_ratio)
                        .with("inflated_arc_m", geom.inflated_arc_m),
                )?;
            }
            Guard::ReefStrain if rising && !self.reef_taut_reported[self.mode.stage] => {
                self.reef_taut_reported[self.mode.stage] = true;
                r.emit(
                    Event::new(EventKind::ReefTaut, at.t)
                        .with("stage", (self.mode.stage + 1) as f64)
                        .with("skirt_radius_ratio", geom.skirt_radius_ratio),
                )?;
            }
            // Constraint reached while inactive.
            Guard::Engage(i) if !self.mode.active[i] && falling => self.mode.active[i] = true,
            Guard::Multiplier(i) => {
                if self.mode.active[i] && falling {
                    // Multiplier fell through zero: the constraint lets go.
                    self.mode.active[i] = false;
                } else if !self.mode.active[i] && rising {
                    // A violated constraint would now push: it engages.
                    self.mode.active[i] = true;
                }
            }
            // A maximum of R_c counts as full open once R_c has grown by a tenth of R_0
            // past its value at the last disreef: ringing of the reefed shape around the
            // disreef is not the full-open maximum.
            Guard::FullOpen if falling && at.out.state.canopy_radius_m >= self.full_open_arm_m => {
                self.full_open(r, at.t, &at.out.geom, "")?;
            }
            _ => {}
        }
        Ok(Flow::Restart)
    }

    fn timed(&mut self, cx: &mut Cx2) -> Handled<{ phase2::N }> {
        let Cx { r, peaks, at } = cx;
        let p = self.p;
        if (at.t - self.next_disreef()).abs() <= 1e-12 {
            self.close_stage(r, peaks)?;
            let from = self.mode.stage + 1;
            self.mode.stage += 1;
            if self.mode.stage == p.stages.len() {
                self.mode.watch_full_open = true;
                self.full_open_arm_m = at.out.state.canopy_radius_m + 0.1 * p.nominal_radius_m();
            }
            r.emit(
                Event::new(EventKind::Disreef, at.t)
                    .detail(format!("stage {from} to {}", from + 1))
                    .with("stage", from as f64)
                    .with("skirt_radius_ratio", at.out.geom.skirt_radius_ratio)
                    .with("canopy_radius_ratio", at.out.geom.canopy_radius_ratio),
            )?;
            return Ok(Flow::Restart);
        }
        if at.t >= self.end_at - 1e-12 {
            self.close_stage(r, peaks)?;
            let why = if r.s.full_open_t_s.is_some() && self.end_at < p.end_time_s {
                format!("{} s after full open", p.after_full_open_s.unwrap_or(0.0))
            } else {
                format!("end time {} s", p.end_time_s)
            };
            return Ok(Flow::Stop(Stop::Done(why)));
        }
        Ok(Flow::Continue)
    }

    /// Steady descent: |dv_f/dt| below the tolerance for the hold time after full open.
    fn settled(&mut self, cx: &mut Cx2, f1: &phase2::Y) -> Handled<{ phase2::N }> {
        let Cx { r, peaks, at } = cx;
        let (Some(tol_g), Some(_)) = (self.p.steady_descent_g, r.s.full_open_t_s) else {
            return Ok(Flow::Continue);
        };
        if (f1[phase2::VF]).abs() / G0 < tol_g {
            let since = *self.steady_since.get_or_insert(at.t);
            if at.t - since >= self.p.steady_hold_s {
                self.close_stage(r, peaks)?;
                return Ok(Flow::Stop(Stop::Done("steady descent".into())));
            }
        } else {
            self.steady_since = None;
        }
        Ok(Flow::Continue)
    }

    fn restart(
        &mut self,
        r: &mut Run,
        t: f64,
        y: phase2::Y,
        before: Mode,
    ) -> Result<phase2::Y, SimError> {
        let p = self.p;
        let model = |e| SimError::Model {
            error: e,
            t_s: t,
            phase: Self::LABEL,
        };
        // Velocity level first (a constraint met while closing stops closing), then the
        // active set of the multipliers.
        let y0 = y;
        self.mode.mass_span = mass_span(p, &y);
        let y = phase2::impact(p, t, &y, &self.mode).map_err(model)?;
        self.mode = phase2::settle_constraints(p, t, &y, &self.mode).map_err(model)?;
        let jump = (
            y[phase2::US] - y0[phase2::US],
            y[phase2::UC] - y0[phase2::UC],
        );
        for i in 0..3 {
            if self.mode.active[i] && !before.active[i] {
                engage_event(r, i, t, &self.last_geom, jump)?;
            }
        }
        // A constraint that engages while R_c still grows can stop it in a velocity jump
        // (u_c to 0 or below): that is the maximum of R_c, with no sign change of u_c for
        // the guard to find.
        if self.mode.watch_full_open
            && y0[phase2::UC] > 0.0
            && y[phase2::UC] <= 0.0
            && y[phase2::RC] >= self.full_open_arm_m
        {
            let geom = self.last_geom;
            self.full_open(
                r,
                t,
                &geom,
                "reached in the velocity jump of a constraint's engagement",
            )?;
        }
        Ok(y)
    }

    fn cancelled(
        &mut self,
        r: &mut Run,
        peaks: &mut PeakTracker<{ phase2::N }, Mode>,
    ) -> Result<(), SimError> {
        self.close_stage(r, peaks)
    }
}
