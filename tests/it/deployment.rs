//! Phase I off the nominal path (docs/members.md, "Riser"; docs/inputs.md, "A deployment
//! that cannot go on"): a riser carries the tension of its curve while the strip runs
//! through its end, a concentrated mass is arrested by a linear column as a mass on a
//! spring, a canopy released from a towed bag strips, a pack that cannot leave the
//! forebody ends the run at once, and a drogue's settled descent costs what its dynamics
//! need. The users' own inputs are the copies in `tests/data/inputs/cases/`.

use super::inputs::{run_text, shipped};
use super::physics::{event_t, run};
use chutesim::config;
use chutesim::record::NullRecorder;
use chutesim::sim::{self, Outcome};
use rayon::prelude::*;
use std::path::Path;

const CASES: &str = "tests/data/inputs/cases";
const C23: &str = "configs/23ft-ribbon.toml";
const LBF: f64 = 4.448_221_615_260_5;

fn case(name: &str) -> String {
    format!("{CASES}/{name}")
}

fn run_null(file: &str, sets: &[&str]) -> Outcome {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let (_, p) = config::load(Path::new(file), &sets).unwrap_or_else(|e| panic!("{e}"));
    sim::run(&p, &mut NullRecorder, None)
}

#[test]
fn a_riser_strained_in_phase_one_carries_its_tension_and_the_strip_runs_through_its_end() {
    // Guards the stall at the riser's end: the lines' part of the column, micrometres
    // long, read slack; the strip stopped at exactly 4 m while the riser strained to 12.5 %
    // at zero tension, then snapped to 8.2 kN, reported as an 83-g "snatch".
    let (o, rec) = run(&case("main-bagged-riser.toml"), &[]);
    let s = &o.summary;
    assert_eq!(s.status, chutesim::summary::Status::Ok, "{:?}", s.error);
    let t_ls = s.line_stretch_t_s.expect("line stretch");
    let riser_m = 4.0;
    let mut past_end = 0;
    let mut prev: Option<&chutesim::model::Outputs> = None;
    for st in rec.steps.iter().filter(|x| x.state.phase == 1) {
        let (e, t) = (st.geom.riser_strain, st.forces.riser_tension_n);
        assert!(
            !(e > 0.01 && t <= 0.0),
            "t = {}: riser strain {e} at tension {t}",
            st.state.t_s
        );
        if let Some(p) = prev {
            // No step with the deployed length standing still while the column strains
            // on at no tension (before line stretch, with the strip free to run).
            let still = st.state.deployed_length_m == p.state.deployed_length_m;
            if still && st.state.t_s < t_ls && st.geom.riser_strain > p.geom.riser_strain {
                assert!(t > 0.0, "t = {}: a stall at zero tension", st.state.t_s);
            }
        }
        if st.state.deployed_length_m > riser_m + 0.01 && st.state.t_s < t_ls {
            past_end += 1;
        }
        prev = Some(st);
    }
    assert!(past_end > 10, "{past_end} steps past the riser's end");
    // The peak before line stretch is the riser's, not a snatch: near the strip's own
    // tension (the bag's 20-N internal force and the momentum the strip carries off; an
    // independent implementation of the column: 21 N), and line stretch at its time
    // (1.266 s there).
    let rs = s.riser_stretch.expect("a riser stretch peak");
    assert!(rs.t_s < t_ls);
    assert!(
        rs.peak_load_n > 20.0 && rs.peak_load_n < 30.0,
        "{}",
        rs.peak_load_n
    );
    assert!(
        (t_ls - 1.266).abs() < 0.01 * 1.266,
        "line stretch at {t_ls}"
    );
    assert!(event_t(&o, "riser_stretch").is_some());
    let snatch = s.snatch.expect("a snatch");
    assert!(
        snatch.t_s >= t_ls,
        "{} before line stretch {t_ls}",
        snatch.t_s
    );
}

/// The 23-ft in a vacuum, with a linear riser and linear lines, its canopy held in the
/// bag for a second: at line stretch the bag and packed canopy are one mass on the
/// stretched column.
fn arrest(riser: &str) -> (Outcome, chutesim::record::MemoryRecorder) {
    let text = format!("{}\n\n[riser]\n{riser}\n", shipped(C23));
    run_text(
        "arrest.toml",
        &text,
        &[
            "atmosphere.density=0",
            "environment.gravity=0",
            "deployment.velocity=100 m/s",
            "deployment.bag_ejection_velocity=20 m/s",
            "bag.response_time=1 s",
            "bag.internal_force=1 lbf",
            "lines.energy_return=1",
            "lines.load_strain=[[0, \"0 lbf\"], [\"10 %\", \"2000 lbf\"]]",
            "simulation.end_time=0.7 s",
        ],
    )
}

#[test]
fn a_concentrated_mass_is_arrested_by_a_linear_column_as_a_mass_on_a_spring() {
    // Peak tension dv sqrt(k mu) (and the energy it stores, mu dv^2 / 2) for a column of
    // series stiffness k arresting the relative motion dv of forebody and bag (reduced
    // mass mu), from the tension T0 it already had: T_peak^2 = T0^2 + k mu dv^2.
    let (lr, kr_strain) = (3.0, 30_000.0 * LBF / 0.10);
    let (o, rec) = arrest(&format!(
        "length = \"{lr} m\"\nmass = \"0.5 kg\"\nload_strain = [[0, \"0 lbf\"], [\"10 %\", \"30000 lbf\"]]"
    ));
    let t_ls = o.summary.line_stretch_t_s.expect("line stretch");
    let at = rec.steps.iter().find(|x| x.state.t_s >= t_ls).unwrap();
    let dv = at.state.forebody_velocity_m_s - at.state.bag_velocity_m_s;
    let (m1, m2) = (at.coef.forebody_mass_kg, at.coef.bag_mass_kg);
    let mu = m1 * m2 / (m1 + m2);
    let lines_m = 23.75 * 0.3048;
    let kl = 32.0 * 2000.0 * LBF / 0.10 / lines_m;
    let k = 1.0 / (lr / kr_strain + 1.0 / kl);
    let t0 = at.forces.riser_tension_n;
    // The first maximum of the tension after line stretch, while the canopy is held.
    let mut peak = 0.0f64;
    for st in rec
        .steps
        .iter()
        .filter(|x| x.state.t_s >= t_ls && x.state.phase == 1)
    {
        if st.forces.riser_tension_n < peak {
            break;
        }
        peak = st.forces.riser_tension_n;
    }
    let want = (t0 * t0 + k * mu * dv * dv).sqrt();
    assert!(dv > 1.0, "dv {dv}");
    assert!(
        (peak / want - 1.0).abs() < 0.02,
        "peak {peak} N against dv sqrt(k mu) {want} N (dv {dv}, k {k}, mu {mu})"
    );
    let stored = peak * peak / (2.0 * k);
    let kinetic = 0.5 * mu * dv * dv + t0 * t0 / (2.0 * k);
    assert!(
        (stored / kinetic - 1.0).abs() < 0.02,
        "{stored} J against {kinetic} J"
    );
}

#[test]
fn a_canopy_released_from_a_towed_bag_strips_and_opens() {
    // Guards the tow: after a long bag response time the bag is towed at the forebody's
    // speed under a pull above its internal force; at the release the strip must start
    // (it did not, and the run ended "the bag stopped 3.27 m short of full extension").
    let named = [("2500 psf", "1 s"), ("1000 psf", "2 s")];
    let mut cases: Vec<(String, String)> = named
        .iter()
        .map(|(q, t)| (q.to_string(), t.to_string()))
        .collect();
    for q in ["300 psf", "1000 psf", "2500 psf"] {
        for t in ["0 s", "0.01 s", "0.05 s", "0.2 s", "0.5 s", "0.8 s", "1 s"] {
            cases.push((q.to_string(), t.to_string()));
        }
    }
    let bad: Vec<String> = cases
        .par_iter()
        .filter_map(|(q, t)| {
            let o = run_null(
                C23,
                &[
                    &format!("deployment.dynamic_pressure={q}"),
                    &format!("bag.response_time={t}"),
                ],
            );
            let s = &o.summary;
            let ok = s.status == chutesim::summary::Status::Ok
                && s.full_open_t_s.is_some()
                && o.error.is_none();
            (!ok).then(|| format!("{q}, {t}: {} {:?}", s.status, s.error))
        })
        .collect();
    assert!(bad.is_empty(), "{bad:#?}");
}

#[test]
fn a_pack_that_cannot_leave_the_forebody_fails_when_that_is_known() {
    // The bagged Hedy drogue ejected at 5 m/s from a rocket falling at its terminal
    // velocity (0.5 m^2), its pilot giving it less drag per unit mass than the rocket
    // has: the bag falls back onto the rocket, and the run ends as soon as its lines are
    // slack and it closes - not on the ground.
    let file = case("hedy-drogue-bagged.toml");
    for pilot in ["0 m^2", "0.001 m^2"] {
        let (o, rec) = run(
            &file,
            &[
                &format!("pilot.drag_area={pilot}"),
                "forebody.drag_area=0.5 m^2",
            ],
        );
        let s = &o.summary;
        assert_eq!(
            s.status,
            chutesim::summary::Status::Failed,
            "{pilot}: {:?}",
            s.end_reason
        );
        assert!(s.steps <= 20_000, "{pilot}: {} steps", s.steps);
        assert!(s.end_t_s < 1.0, "{pilot}: ended at {}", s.end_t_s);
        let why = s.error.as_deref().unwrap_or("");
        assert!(why.starts_with("deployment failed"), "{why}");
        assert!(
            s.end_reason.contains("nothing can pull it away"),
            "{}",
            s.end_reason
        );
        // The pack never passes through the forebody.
        for st in rec.steps.iter().filter(|x| x.state.phase == 1) {
            assert!(st.geom.separation_m > 0.0, "t = {}", st.state.t_s);
        }
    }
    // Runs the rule must not end: with the pilot's drag per unit mass above the
    // rocket's the bag falls behind again after it closes; in a vacuum (no drag on
    // either) the ejected bag separates for ever.
    for sets in [
        ["forebody.drag_area=0.5 m^2", "pilot.drag_area=0.3 m^2"],
        ["atmosphere.density=0", "simulation.end_time=0.5 s"],
    ] {
        let (o, _) = run(&file, &sets);
        let why = &o.summary.end_reason;
        assert!(!why.contains("nothing can pull it away"), "{sets:?}: {why}");
    }
}

#[test]
fn a_free_pack_that_falls_back_onto_the_rocket_costs_a_failed_run_s_worth() {
    // The Hedy drogue as a free pack ejected at 2 m/s from a rocket that falls faster
    // than its drag lets it, the pack given no drag of its own (a packed canopy that does
    // not spill: `deployment.pack_drag_area = 0`; the default, its canopy streaming,
    // leaves the rocket - tests/it/pack.rs): the pack pays out its riser, slows against the
    // rocket and closes on it. It ran 9.9 million steps (66 s, a 3.6-GB recording)
    // before the run ended on the rule, and 3.6 million after, while it paid out its
    // riser at the strip's momentum flux a hair above the slack kink (`LoadStrain::
    // load_continued`). The bound: at most 20 000 steps, 3 s, a 20-MB recording.
    let out = super::common::tmp("deployment", "free-pack.mcap");
    let t0 = std::time::Instant::now();
    let o = super::common::bin()
        .args(["simulate", &case("hedy-free-pack.toml"), "--force", "-o"])
        .arg(&out)
        .args(["--set", "deployment.bag_ejection_velocity=2 m/s"])
        .args(["--set", "deployment.pack_drag_area=0 m^2"])
        .output()
        .unwrap();
    let wall = t0.elapsed().as_secs_f64();
    let text = super::common::text(&o);
    assert_eq!(o.status.code(), Some(1), "{text}");
    assert!(text.contains("deployment failed"), "{text}");
    let bytes = std::fs::metadata(&out).unwrap().len();
    assert!(bytes < 20_000_000, "{bytes} bytes recorded");
    // Wall time is the machine's; steps are the run's (the bound on time is checked by
    // the steps: a few hundred steps take milliseconds).
    let (r, _) = run(
        &case("hedy-free-pack.toml"),
        &[
            "deployment.bag_ejection_velocity=2 m/s",
            "deployment.pack_drag_area=0 m^2",
        ],
    );
    assert_eq!(r.summary.status, chutesim::summary::Status::Failed);
    assert!(
        r.summary.steps <= 20_000,
        "{} steps ({wall:.2} s)",
        r.summary.steps
    );
}

#[test]
fn a_drogue_s_settled_descent_costs_at_most_a_thousand_steps_a_second() {
    // The bagged Hedy drogue (17 kg, 0.92 m): 1 300-2 700 steps per second after full
    // open before the radial velocities' tolerance took their physical scale and the
    // unloading law became smooth through rest (docs/integrators.md).
    let (o, rec) = run(
        &case("hedy-drogue-bagged.toml"),
        &["simulation.after_full_open=10 s"],
    );
    assert_eq!(
        o.summary.status,
        chutesim::summary::Status::Ok,
        "{:?}",
        o.summary.error
    );
    let t_open = o.summary.full_open_t_s.expect("full open");
    let (a, b) = (t_open + 1.0, o.summary.end_t_s);
    let n = rec
        .diagnostics
        .iter()
        .filter(|x| x.t_s > a && x.t_s <= b)
        .count() as f64;
    assert!(b - a > 5.0);
    assert!(n / (b - a) <= 1000.0, "{} steps/s", n / (b - a));
}

#[test]
fn a_forebody_far_from_its_stated_descent_is_said_with_the_drag_area_that_descent_implies() {
    // The Prometheus example with the drag area it once had (0.02 m^2, the airframe
    // alone) though it falls at 85 deg under its drogue: `check` says its forebody drag
    // area does not hold the stated velocity steady, and names the one that would. With
    // that drag area the forebody's drag balances the weight of the forebody and its
    // pack along the path at first motion (before it, the pack rides in the rocket), and
    // nothing is said.
    let file = "examples/rocketry/prometheus-main.toml";
    let old = "forebody.drag_area=0.02 m^2";
    let o = crate::common::bin()
        .args(["check", file, "--set", old])
        .output()
        .unwrap();
    let t = crate::common::text(&o);
    let w = t
        .lines()
        .find(|l| l.contains("descends steadily"))
        .unwrap_or_else(|| panic!("no descent warning: {t}"));
    let implied: f64 = w
        .split("implies a forebody drag area of ")
        .nth(1)
        .and_then(|x| x.split_whitespace().next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("{w}"));
    let set = format!("forebody.drag_area={implied} m^2");
    let o = crate::common::bin()
        .args(["check", file, "--set", &set])
        .output()
        .unwrap();
    assert!(
        !crate::common::text(&o).contains("descends steadily"),
        "{}",
        crate::common::text(&o)
    );
    // (The pack's ejection loads the forebody through the strip from the first step:
    // with a barely moving pack the balance is the drag's and the weight's.)
    let (_, rec) = run(
        file,
        &[
            &set,
            "simulation.end_time=0.05 s",
            "deployment.bag_ejection_velocity=0.01 m/s",
        ],
    );
    let first = &rec.steps[0];
    assert!(
        first.forces.line_tension_n < 1e-3 * 15.4 * 9.8,
        "a load at first motion: {} N",
        first.forces.line_tension_n
    );
    let (_, p) = chutesim::config::load(Path::new(file), &[set.clone()]).unwrap();
    let weight = (p.forebody_mass_kg + p.bag_mass_kg()) * 9.80665 * 85f64.to_radians().sin();
    let drag = -first.forces.forebody_drag_n;
    assert!(
        (drag / weight - 1.0).abs() < 0.01,
        "drag {drag} N against the weight of forebody and pack along the path {weight} N"
    );
}

#[test]
fn in_a_vacuum_the_columns_work_is_what_it_stores_and_dissipates_and_the_kinetic_energys_change() {
    // The arrest of the bag and its held canopy on the riser and lines in series, no air,
    // no gravity: from line stretch to the canopy's release nothing strips and nothing
    // else does work, so the kinetic energy of forebody and bag, the energy stored in the
    // members (their loading curves' integrals) and what their hysteresis dissipated
    // (the loading curve's force less the member's, times its stretch, summed step by
    // step) add to a constant. The riser unloads hysteretically (energy_return 0.6),
    // the lines elastically.
    let (lr, kr) = (3.0, 30_000.0 * LBF / 0.10);
    let (o, rec) = arrest(&format!(
        "length = \"{lr} m\"\nmass = \"0.5 kg\"\nenergy_return = 0.6\nload_strain = [[0, \"0 lbf\"], [\"10 %\", \"30000 lbf\"]]"
    ));
    let t_full = o.summary.line_stretch_t_s.expect("line stretch");
    let lines_m = 23.75 * 0.3048;
    let kl = 32.0 * 2000.0 * LBF / 0.10; // the 32 lines' loading curve, N per unit strain
    let steps: Vec<_> = rec
        .steps
        .iter()
        .filter(|x| x.state.t_s > t_full && x.state.phase == 1)
        .collect();
    assert!(steps.len() > 100, "{} steps", steps.len());
    let kinetic = |x: &chutesim::model::Outputs| {
        0.5 * x.coef.forebody_mass_kg * x.state.forebody_velocity_m_s.powi(2)
            + 0.5 * x.coef.bag_mass_kg * x.state.bag_velocity_m_s.powi(2)
    };
    let stored = |x: &chutesim::model::Outputs| {
        let (er, el) = (x.geom.riser_strain.max(0.0), x.geom.line_strain.max(0.0));
        0.5 * kr * er * er * lr + 0.5 * kl * el * el * lines_m
    };
    let e0 = kinetic(steps[0]) + stored(steps[0]);
    let mut dissipated = 0.0;
    let mut worst = (0.0f64, 0.0);
    let most = steps.iter().map(|x| stored(x)).fold(0.0, f64::max);
    for w in steps.windows(2) {
        let (a, b) = (w[0], w[1]);
        // (P_L - P) L d(eps), trapezoidal, for the riser and the lines.
        let loss = |pa: f64, pb: f64, ea: f64, eb: f64, k: f64, l: f64| {
            let (qa, qb) = (k * ea.max(0.0) - pa, k * eb.max(0.0) - pb);
            -0.5 * (qa + qb) * (eb - ea) * l
        };
        dissipated += loss(
            a.forces.riser_tension_n,
            b.forces.riser_tension_n,
            a.geom.riser_strain,
            b.geom.riser_strain,
            kr,
            lr,
        );
        dissipated += loss(
            a.forces.line_tension_n,
            b.forces.line_tension_n,
            a.geom.line_strain,
            b.geom.line_strain,
            kl,
            lines_m,
        );
        let e = kinetic(b) + stored(b) + dissipated;
        if (e - e0).abs() > worst.0.abs() {
            worst = (e - e0, b.state.t_s);
        }
    }
    assert!(
        dissipated > 1e-4 * e0,
        "the riser's hysteresis dissipates: {dissipated} J"
    );
    // Within 1e-6 of the run's energy, and within 1e-3 of the most the column stored.
    assert!(
        worst.0.abs() <= 1e-6 * e0 && worst.0.abs() <= 1e-3 * most,
        "energy off by {} J at {} s (of {e0} J; {most} J stored at most)",
        worst.0,
        worst.1
    );
}

#[test]
fn in_a_vacuum_phase_twos_members_mass_transfer_and_constraints_account_for_the_kinetic_energy() {
    // Phase II with no air and no gravity: the kinetic energy of forebody, skirt and
    // canopy changes only by the work the members take (lines, radials, reefing line,
    // riser: the integral of each tension over its member's stretched length), the
    // transfer of canopy mass between the skirt and canopy points (the skirt's equation
    // takes dm_s/dt (v_c - v_s): its kinetic energy changes by -dm_s/dt |v_c - v_s|^2 / 2)
    // and the constraints' forces (their power, and their impulses' jumps).
    let text = format!(
        "{}\n\n[riser]\nlength = \"3 m\"\nmass = \"0.5 kg\"\nenergy_return = 0.6\nload_strain = [[0, \"0 lbf\"], [\"10 %\", \"30000 lbf\"]]\n",
        shipped(C23)
    );
    let (o, rec) = run_text(
        "ledger2.toml",
        &text,
        &[
            "atmosphere.density=0",
            "environment.gravity=0",
            "deployment.velocity=100 m/s",
            "deployment.bag_ejection_velocity=40 m/s",
            "simulation.end_time=0.8 s",
        ],
    );
    let steps: Vec<_> = rec.steps.iter().filter(|x| x.state.phase == 2).collect();
    assert!(
        steps.len() > 100,
        "{} phase-2 steps; {:?}",
        steps.len(),
        o.summary.end_reason
    );
    let kinetic = |x: &chutesim::model::Outputs| {
        let s = &x.state;
        let c = &x.coef;
        0.5 * c.forebody_mass_kg * s.forebody_velocity_m_s.powi(2)
            + 0.5
                * c.skirt_mass_kg
                * (s.skirt_velocity_m_s.powi(2) + s.skirt_radial_velocity_m_s.powi(2))
            + 0.5
                * c.canopy_mass_kg
                * (s.canopy_velocity_m_s.powi(2) + s.canopy_radial_velocity_m_s.powi(2))
    };
    let e0 = kinetic(steps[0]);
    let (mut members, mut transfer, mut constraint) = (0.0, 0.0, 0.0);
    let mut worst = (0.0f64, 0.0);
    let two_pi = 2.0 * std::f64::consts::PI;
    for w in steps.windows(2) {
        let (a, b) = (w[0], w[1]);
        let dt = b.state.t_s - a.state.t_s;
        if dt == 0.0 {
            // A constraint's impulse: the jump of the kinetic energy at one time.
            constraint += kinetic(a) - kinetic(b);
            continue;
        }
        let trap = |fa: f64, fb: f64, xa: f64, xb: f64| 0.5 * (fa + fb) * (xb - xa);
        members += trap(
            a.forces.line_tension_n,
            b.forces.line_tension_n,
            a.geom.line_length_m,
            b.geom.line_length_m,
        );
        members += trap(
            a.forces.radial_tension_n,
            b.forces.radial_tension_n,
            a.geom.canopy_length_m,
            b.geom.canopy_length_m,
        );
        members += trap(
            a.forces.reef_hoop_tension_n,
            b.forces.reef_hoop_tension_n,
            two_pi * a.state.skirt_radius_m,
            two_pi * b.state.skirt_radius_m,
        );
        members += trap(
            a.forces.riser_tension_n,
            b.forces.riser_tension_n,
            a.geom.riser_length_m,
            b.geom.riser_length_m,
        );
        let loss = |x: &chutesim::model::Outputs| {
            let s = &x.state;
            let dv = s.canopy_velocity_m_s - s.skirt_velocity_m_s;
            let du = s.canopy_radial_velocity_m_s - s.skirt_radial_velocity_m_s;
            // dm_s/dt = -dm_c/dt.
            -0.5 * x.coef.canopy_mass_flux_kg_s * (dv * dv + du * du)
        };
        transfer += 0.5 * (loss(a) + loss(b)) * dt;
        let power = |x: &chutesim::model::Outputs| {
            x.forces.skirt_radial_constraint_n * x.state.skirt_radial_velocity_m_s
                + x.forces.canopy_radial_constraint_n * x.state.canopy_radial_velocity_m_s
        };
        constraint -= 0.5 * (power(a) + power(b)) * dt;
        let e = kinetic(b) + members + transfer + constraint;
        if (e - e0).abs() > worst.0.abs() {
            worst = (e - e0, b.state.t_s);
        }
    }
    // Within 1e-6 of the run's energy, and within 0.2 % of what was exchanged (the
    // members' 34 J, the transfer's 1 J: a term left out is seen).
    let exchanged = members.abs() + transfer.abs() + constraint.abs();
    assert!(
        exchanged > 10.0 && transfer.abs() > 0.5,
        "{members} J, {transfer} J"
    );
    assert!(
        worst.0.abs() <= 1e-6 * e0 && worst.0.abs() <= 2e-3 * exchanged,
        "energy off by {} J at {} s (of {e0} J; {exchanged} J exchanged: members {members} J, transfer {transfer} J, constraints {constraint} J)",
        worst.0,
        worst.1
    );
}
