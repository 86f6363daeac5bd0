//! Physics of the stages and members: slack and taut lines, the reefing line on its
//! skirt, cut times, full open, the mass distribution, every equation of motion closing
//! on its recorded terms, and runs that end early.

#![allow(unused_imports)]
use super::physics::{event_t, last_disreef_t, run, C23, C76};
use crate::common::MODEL_MD_RADIAL_FORCE as PAPER_FORM;
use chutesim::config::{self, Source};
use chutesim::record::MemoryRecorder;
use chutesim::sim::{self, Outcome};
use std::path::Path;

/// Fractions of the steps, from `settle_s` after the first time each member goes taut in
/// a stage to the end of that stage, on which it is slack: (reefing line per reefed
/// stage, suspension lines per stage).
fn slack_fractions(rec: &MemoryRecorder, settle_s: f64) -> (Vec<f64>, Vec<f64>) {
    let stages = rec
        .steps
        .iter()
        .filter(|o| o.state.phase == 2)
        .map(|o| o.state.reef_stage)
        .max()
        .unwrap_or(0);
    let frac = |stage: u32, taut: &dyn Fn(&chutesim::model::Outputs) -> bool| {
        let steps: Vec<&chutesim::model::Outputs> = rec
            .steps
            .iter()
            .filter(|o| o.state.phase == 2 && o.state.reef_stage == stage)
            .collect();
        let Some(first) = steps.iter().find(|o| taut(o)).map(|o| o.state.t_s) else {
            return 1.0;
        };
        let s: Vec<bool> = steps
            .iter()
            .filter(|o| o.state.t_s >= first + settle_s)
            .map(|o| taut(o))
            .collect();
        s.iter().filter(|t| !**t).count() as f64 / s.len().max(1) as f64
    };
    let reef = (1..stages)
        .map(|k| frac(k, &|o| o.forces.reef_hoop_tension_n > 0.0))
        .collect();
    let lines = (1..=stages)
        .map(|k| frac(k, &|o| o.forces.line_tension_n > 0.0))
        .collect();
    (reef, lines)
}

#[test]
fn reefing_lines_and_suspension_lines_stay_taut_once_loaded() {
    // With members that lose energy on unloading (energy_return in the shipped inputs),
    // the suspension lines stay taut through every stage of both inputs, and the 23-ft
    // reefing line, once the skirt's arrival at it has settled (it arrives at ~13 m/s and
    // rebounds twice, each time with the restitution of its hysteresis, within 0.05 s),
    // stays taut until its disreef. Without the loss it is slack on more than half of
    // the reefed stage's steps.
    for file in ["configs/23ft-ribbon.toml", "configs/76ft-ribbon.toml"] {
        let (out, rec) = run(file, &[]);
        assert!(out.error.is_none());
        let (_, lines) = slack_fractions(&rec, 0.0);
        assert!(
            lines.iter().all(|&f| f == 0.0),
            "{file}: suspension lines slack {lines:?}"
        );
    }
    let (_, rec) = run("configs/23ft-ribbon.toml", &[]);
    let (reef, _) = slack_fractions(&rec, 0.1);
    assert_eq!(reef, vec![0.0], "reefing line slack after its arrival");
    // In MODEL.md's form (steady radial pressure: nothing else damps the radial
    // motion), the members' loss alone keeps the line taut; elastic members ring.
    let (_, paper) = run("configs/23ft-ribbon.toml", &PAPER_FORM);
    let (reef, _) = slack_fractions(&paper, 0.1);
    assert_eq!(reef, vec![0.0], "MODEL.md's form: reefing line slack");
    let elastic: Vec<&str> = PAPER_FORM
        .iter()
        .copied()
        .chain([
            "lines.energy_return=1",
            "canopy.radials.energy_return=1",
            "reefing.stage[0].energy_return=1",
        ])
        .collect();
    let (_, elastic) = run("configs/23ft-ribbon.toml", &elastic);
    let (reef, _) = slack_fractions(&elastic, 0.1);
    assert!(
        reef[0] > 0.3,
        "elastic members: reefing line slack on {:.0} %",
        100.0 * reef[0]
    );
}

/// Slack intervals (s) of the reefing line of `stage` (1-based) after it first goes
/// taut, and how long it is taut at the end of the stage.
fn reef_slack_intervals(rec: &MemoryRecorder, stage: u32) -> (Vec<f64>, f64) {
    let steps: Vec<_> = rec
        .steps
        .iter()
        .filter(|o| o.state.phase == 2 && o.state.reef_stage == stage)
        .collect();
    let mut gaps = vec![];
    let (mut seen_taut, mut slack_from, mut taut_from) = (false, None, None);
    for o in &steps {
        let (t, taut) = (o.state.t_s, o.forces.reef_hoop_tension_n > 0.0);
        match (taut, seen_taut) {
            (true, _) => {
                if let Some(t0) = slack_from.take() {
                    gaps.push(t - t0);
                }
                taut_from.get_or_insert(t);
                seen_taut = true;
            }
            (false, true) => {
                slack_from.get_or_insert(t);
                taut_from = None;
            }
            (false, false) => {}
        }
    }
    let end = steps.last().map_or(0.0, |o| o.state.t_s);
    (gaps, taut_from.map_or(0.0, |t0| end - t0))
}

#[test]
fn a_reefing_line_settles_onto_its_skirt_and_ends_its_stage_taut() {
    // The skirt arrives at its reefing line at speed and may rebound; with the members'
    // loss the rebounds die out - each slack interval shorter than the one before - and
    // the line is taut through the end of its stage. (A ringing line, as with elastic
    // members in MODEL.md's form, is slack again and again for about the same time.)
    for file in [C23, C76] {
        let (out, rec) = run(file, &[]);
        assert!(out.error.is_none());
        let (_, p) = config::load(Path::new(file), &[]).unwrap();
        for stage in 1..=p.stages.len() as u32 {
            let (gaps, taut_at_end) = reef_slack_intervals(&rec, stage);
            assert!(
                gaps.len() <= 6,
                "{file} stage {stage}: {} rebounds",
                gaps.len()
            );
            for w in gaps.windows(2) {
                assert!(w[1] < w[0], "{file} stage {stage}: rebounds {gaps:?}");
            }
            assert!(
                taut_at_end > 0.1,
                "{file} stage {stage}: taut for the last {taut_at_end} s only ({gaps:?})"
            );
        }
    }
}

#[test]
fn a_cut_time_before_full_extension_disreefs_there_with_a_warning() {
    // 0 s after line stretch: the reefing line is cut before the canopy is out.
    let (out, rec) = run(
        "configs/23ft-ribbon.toml",
        &["reefing.stage[0].cut_time=0 s"],
    );
    assert!(out.error.is_none(), "{:?}", out.error);
    let ext = event_t(&out, "full_extension").unwrap();
    let d = out
        .summary
        .events
        .iter()
        .find(|e| e.name() == "disreef")
        .unwrap();
    assert_eq!(d.t_s, ext);
    assert_eq!(d.severity(), chutesim::events::Severity::Warning);
    let ls = out.summary.line_stretch_t_s.unwrap();
    assert!((d.values["scheduled_t_s"] - ls).abs() < 1e-12);
    assert!((d.values["late_by_s"] - (ext - ls)).abs() < 1e-12);
    // Phase II starts full open: time never runs backwards.
    assert!(rec
        .steps
        .windows(2)
        .all(|w| w[1].state.t_s >= w[0].state.t_s));
    assert!(rec
        .steps
        .iter()
        .filter(|o| o.state.phase == 2)
        .all(|o| o.state.reef_stage == 2));
}

#[test]
fn phase_one_line_slack_and_taut_are_located_also_while_the_bag_is_locked() {
    // A long bag response time: bag and packed canopy bounce on the stretched lines.
    let (out, rec) = run("configs/23ft-ribbon.toml", &["bag.response_time=0.05 s"]);
    assert!(out.error.is_none());
    let p1: Vec<_> = rec.steps.iter().filter(|o| o.state.phase == 1).collect();
    let mut changes = 0;
    for w in p1.windows(2) {
        // A change between slack and taut ends a step at zero strain (located to the
        // event tolerance, 1e-7 s at strain rates of ~10 /s).
        let (a, b) = (w[0].geom.line_strain, w[1].geom.line_strain);
        if (a > 0.0) != (b > 0.0) {
            assert!(
                a.abs() < 1e-6 || b.abs() < 1e-6,
                "the lines changed between slack and taut inside a step: {a} -> {b} at {}",
                w[1].state.t_s
            );
            changes += 1;
        }
    }
    assert!(
        changes >= 2,
        "expected the lines to go slack and taut again, found {changes} crossings"
    );
}

#[test]
fn full_open_is_the_first_maximum_of_the_canopy_radius_also_through_an_engagement() {
    for file in ["configs/23ft-ribbon.toml", "configs/76ft-ribbon.toml"] {
        let (out, rec) = run(file, &[]);
        let t_fo = event_t(&out, "full_open").unwrap();
        let t_dis = last_disreef_t(&out);
        let rc = |o: &chutesim::model::Outputs| o.state.canopy_radius_m;
        let at = rec
            .steps
            .iter()
            .find(|o| o.state.t_s == t_fo)
            .expect("a step at full open");
        let before = rec
            .steps
            .iter()
            .filter(|o| o.state.t_s > t_dis && o.state.t_s < t_fo);
        assert!(
            before.clone().all(|o| rc(o) <= rc(at) * (1.0 + 1e-9)),
            "{file}"
        );
        // Growing just before: it is a maximum reached, not a plateau entered long ago.
        let last = before.last().unwrap();
        assert!(last.state.canopy_radial_velocity_m_s > 0.0, "{file}");
        let after = rec
            .steps
            .iter()
            .filter(|o| o.state.t_s > t_fo && o.state.t_s < t_fo + 0.02);
        assert!(
            after.clone().all(|o| rc(o) <= rc(at) * (1.0 + 1e-9)),
            "{file}"
        );
    }
}

#[test]
fn phase_two_masses_follow_the_chosen_distribution() {
    // 23-ft: cloth 15 lb, radials 30.8 lb, skirt hardware 12 lb, taper 0.25, gore of a
    // 20-deg cone of D_0 = 23 ft less the 2.3-ft vent's radius, skirt width 0.6 ft, lines
    // 68.4 lb; modified average with 2/3 of the cloth in the 2 ft after the skirt band.
    let lb = 0.45359237;
    let ft = 0.3048;
    let (cloth, radial, skirt, taper) = (15.0 * lb, 30.8 * lb, 12.0 * lb, 0.25);
    let gore = (23.0 / (2.0 * 20f64.to_radians().cos().sqrt()) - 1.15) * ft;
    let (w, ls, lines) = (0.6 * ft, 2.0 * ft, 68.4 * lb);
    // Mass from the skirt to arc length x, of each kind, computed here from its definition.
    let taper_mass = |a: f64, b: f64, m: f64, x: f64| {
        // Density d at a falling linearly to taper*d at b, total m.
        let d = 2.0 * m / ((b - a) * (1.0 + taper));
        let s = (x.clamp(a, b) - a) / (b - a);
        d * (b - a) * (s - 0.5 * (1.0 - taper) * s * s)
    };
    let flat_mass = |a: f64, b: f64, m: f64, x: f64| m * (x.clamp(a, b) - a) / (b - a);
    let kinds: [(&str, Vec<&str>, Box<dyn Fn(f64) -> f64>); 3] = [
        (
            "average",
            vec![],
            Box::new(move |x| flat_mass(0.0, w, skirt, x) + taper_mass(w, gore, cloth, x)),
        ),
        (
            "modified_average",
            vec![
                "canopy.mass_distribution.kind=modified_average",
                "canopy.mass_distribution.stick_length=2 ft",
            ],
            Box::new(move |x| {
                flat_mass(0.0, w, skirt, x)
                    + flat_mass(w, w + ls, 2.0 / 3.0 * cloth, x)
                    + taper_mass(w + ls, gore, cloth / 3.0, x)
            }),
        ),
        (
            "gross_average",
            vec!["canopy.mass_distribution.kind=gross_average"],
            Box::new(move |x| taper_mass(0.0, gore, cloth + skirt, x)),
        ),
    ];
    for (kind, sets, mass_to) in kinds.iter() {
        let (out, rec) = run("configs/23ft-ribbon.toml", sets);
        assert!(out.error.is_none(), "{kind}: {:?}", out.error);
        let mut crossed = false;
        for o in rec.steps.iter().filter(|o| o.state.phase == 2) {
            let l_u = o.geom.uninflated_arc_m;
            let want = 0.5 * lines + mass_to(l_u) + radial * l_u / gore;
            let got = o.coef.skirt_mass_kg;
            // The step that ends where L_u leaves its interval of the distribution may end
            // a little past the breakpoint (the crossing is located in time to the event
            // tolerance), on the interval's own piece continued: off by the density's jump
            // times that overshoot.
            let overshoot = [w, w + ls]
                .iter()
                .map(|&b| {
                    let d = 1e-7;
                    let jump = (mass_to(b + d) - 2.0 * mass_to(b) + mass_to(b - d)) / d;
                    let dist = (l_u - b).abs();
                    if dist < 1e-6 {
                        jump.abs() * dist
                    } else {
                        0.0
                    }
                })
                .fold(0.0, f64::max);
            assert!(
                (got - want).abs() < 1e-9 * want + overshoot,
                "{kind}: m_s {got} vs {want} at L_u {l_u}"
            );
            let total = 0.5 * lines + cloth + radial + skirt;
            assert!((o.coef.skirt_mass_kg + o.coef.canopy_mass_kg - total).abs() < 1e-9 * total);
            crossed |= (l_u - (w + ls)).abs() < 1e-6;
        }
        if *kind == "modified_average" {
            // The density jumps at the end of the stick length: L_u stops there.
            assert!(crossed, "no step ends where L_u crosses w + L_stick");
        }
    }
}

/// Checks every equation of motion of every recorded step: the recorded force terms sum
/// to mass x recorded acceleration; at a velocity jump (two steps at one time), the
/// recorded impulse equals inertia x the jump of the velocity.
fn equations_close(file: &str, sets: &[&str]) -> usize {
    let (out, rec) = run(file, sets);
    assert!(out.error.is_none(), "{file}: {:?}", out.error);
    let close = |what: &str, t: f64, terms: &[f64], ma: f64| {
        let scale = terms.iter().fold(ma.abs(), |m, x| m.max(x.abs())).max(1e-9);
        let sum: f64 = terms.iter().sum();
        assert!(
            (sum - ma).abs() <= 1e-9 * scale,
            "{file}: {what} at {t}: terms sum to {sum}, m a = {ma}"
        );
    };
    for o in &rec.steps {
        let (f, k, d, s, t) = (&o.forces, &o.coef, &o.derived, &o.state, o.state.t_s);
        let fore = [f.forebody_gravity_n, f.forebody_drag_n, f.forebody_line_n];
        close(
            "forebody",
            t,
            &fore,
            k.forebody_mass_kg * d.forebody_acceleration_m_s2,
        );
        let m_total = d.total_mass_kg
            + if s.phase == 2 {
                k.added_mass_axial_kg
            } else {
                0.0
            };
        let path = m_total * s.forebody_velocity_m_s * d.flight_path_angle_rate_rad_s;
        close("flight path", t, &[f.path_gravity_n], path);
        if s.phase == 1 {
            let bag = [
                f.bag_gravity_n,
                f.bag_pilot_drag_n,
                f.bag_line_n,
                f.bag_strip_flux_n,
                f.bag_static_line_n,
            ];
            close("bag", t, &bag, k.bag_mass_kg * d.bag_acceleration_m_s2);
            continue;
        }
        let sk = [
            f.skirt_canopy_n,
            f.skirt_line_n,
            f.skirt_gravity_n,
            f.skirt_mass_flux_n,
        ];
        close(
            "skirt axial",
            t,
            &sk,
            k.skirt_mass_kg * d.skirt_acceleration_m_s2,
        );
        let skr = [
            f.skirt_radial_canopy_n,
            f.skirt_radial_line_n,
            f.skirt_radial_reef_n,
            f.skirt_radial_mass_flux_n,
            f.skirt_radial_added_mass_rate_n,
            f.skirt_radial_constraint_n,
        ];
        let m_rs = k.skirt_mass_kg + k.added_mass_skirt_radial_kg;
        close(
            "skirt radial",
            t,
            &skr,
            m_rs * d.skirt_radial_acceleration_m_s2,
        );
        let c = [
            f.canopy_tension_n,
            f.canopy_drag_n,
            f.canopy_gravity_n,
            f.canopy_added_mass_rate_n,
        ];
        let m_xc = k.canopy_mass_kg + k.added_mass_axial_kg;
        close("canopy axial", t, &c, m_xc * d.canopy_acceleration_m_s2);
        let cr = [
            f.canopy_radial_tension_n,
            f.canopy_radial_added_mass_rate_n,
            f.canopy_radial_aero_n,
            f.canopy_radial_constraint_n,
        ];
        let m_rc = k.canopy_mass_kg + k.added_mass_canopy_radial_kg;
        close(
            "canopy radial",
            t,
            &cr,
            m_rc * d.canopy_radial_acceleration_m_s2,
        );
    }
    // Impulses: a recorded pair at one time is the state before and after a jump.
    let mut jumps = 0;
    for w in rec.steps.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if a.state.t_s != b.state.t_s || b.state.phase != 2 {
            assert_eq!(b.forces.skirt_radial_impulse_n_s, 0.0);
            assert_eq!(b.forces.canopy_radial_impulse_n_s, 0.0);
            continue;
        }
        jumps += 1;
        let (k, fb) = (&b.coef, &b.forces);
        let m_rs = k.skirt_mass_kg + k.added_mass_skirt_radial_kg;
        let m_rc = k.canopy_mass_kg + k.added_mass_canopy_radial_kg;
        let du_s = b.state.skirt_radial_velocity_m_s - a.state.skirt_radial_velocity_m_s;
        let du_c = b.state.canopy_radial_velocity_m_s - a.state.canopy_radial_velocity_m_s;
        let j = (m_rs * du_s, m_rc * du_c);
        let sc = j.0.abs().max(j.1.abs());
        assert!(
            sc > 0.0,
            "{file}: a recorded jump at {} with no velocity change",
            b.state.t_s
        );
        assert!((fb.skirt_radial_impulse_n_s - j.0).abs() <= 1e-9 * sc);
        assert!((fb.canopy_radial_impulse_n_s - j.1).abs() <= 1e-9 * sc);
        // The axial velocities and every position are continuous.
        assert_eq!(a.state.skirt_velocity_m_s, b.state.skirt_velocity_m_s);
        assert_eq!(a.state.canopy_velocity_m_s, b.state.canopy_velocity_m_s);
        assert_eq!(a.state.canopy_radius_m, b.state.canopy_radius_m);
    }
    jumps
}

#[test]
fn every_equation_of_motion_closes_on_the_recorded_terms_with_the_impulses_at_jumps() {
    let mut jumps = 0;
    for file in ["configs/23ft-ribbon.toml", "configs/76ft-ribbon.toml"] {
        jumps += equations_close(file, &[]);
    }
    // The constraints engage with the state moving into them at least once.
    assert!(jumps > 0, "no velocity jump in either input");
}

#[test]
fn a_deployment_flown_upward_ends_where_the_forebody_comes_to_rest() {
    // Straight up, weight and drag take the speed out: the model's equations are along
    // the flight path, so the run ends at the located zero of v_f (apogee) - in phase II
    // for the 76-ft at its 200 psf, still stripping (phase I) for the 23-ft at 20 psf -
    // with no error, and nothing is recorded past it (before, the 23-ft case flew on
    // backwards to its end time and the 76-ft one failed on the step size).
    for (file, sets, phase) in [
        (C76, vec!["deployment.flight_path_angle=\"-90 deg\""], 2),
        (
            C23,
            vec![
                "deployment.flight_path_angle=\"-90 deg\"",
                "deployment.dynamic_pressure=\"20 psf\"",
            ],
            1,
        ),
    ] {
        let (out, rec) = run(file, &sets);
        assert!(out.error.is_none(), "{file}: {:?}", out.error);
        assert!(
            out.summary.end_reason.starts_with("apogee"),
            "{file}: {}",
            out.summary.end_reason
        );
        let last = rec.steps.last().expect("steps");
        assert_eq!(last.state.phase, phase, "{file}");
        // Located to the event tolerance (1e-9 s) at a deceleration of about 1 g.
        assert!(
            last.state.forebody_velocity_m_s.abs() < 1e-6,
            "{file}: v_f = {}",
            last.state.forebody_velocity_m_s
        );
        let n = rec.steps.len();
        assert!(
            rec.steps[..n - 1]
                .iter()
                .all(|o| o.state.forebody_velocity_m_s > 0.0),
            "{file}: a step before the end has v_f <= 0"
        );
    }
}

#[test]
fn a_run_that_ends_in_phase_one_after_line_stretch_reports_its_snatch() {
    // The same trajectory up to the end: a run cut between the snatch and full extension
    // has the whole run's snatch (time and load); one cut before line stretch has none.
    let (full, _) = run(C23, &[]);
    let snatch = full.summary.snatch.as_ref().expect("snatch");
    let (ext, stretch) = (
        full.summary.full_extension_t_s.expect("full extension"),
        full.summary.line_stretch_t_s.expect("line stretch"),
    );
    assert!(snatch.t_s > stretch && snatch.t_s < ext);
    let cut = format!("simulation.end_time=\"{} s\"", 0.5 * (snatch.t_s + ext));
    let (out, _) = run(C23, &[&cut]);
    assert!(out.summary.full_extension_t_s.is_none());
    let s = out.summary.snatch.as_ref().expect("snatch of the cut run");
    // (The steps after the peak may be cut differently: equal to the tolerance.)
    assert!(
        (s.t_s - snatch.t_s).abs() < 1e-6,
        "{} vs {}",
        s.t_s,
        snatch.t_s
    );
    assert!((s.peak_load_n / snatch.peak_load_n - 1.0).abs() < 1e-6);
    let early = format!("simulation.end_time=\"{} s\"", 0.9 * stretch);
    let (out, _) = run(C23, &[&early]);
    assert!(out.summary.snatch.is_none());
}
