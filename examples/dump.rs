//! Prints selected recorded signals of a run as CSV, for quick looks:
//! `cargo run --release --example dump -- configs/23ft-ribbon.toml [--set P=V]... > run.csv`
use chutesim::{config, record::MemoryRecorder, sim};
use std::path::Path;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let sets: Vec<String> = args
        .iter()
        .skip(1)
        .filter(|a| a.contains('='))
        .cloned()
        .collect();
    let (_, p) = config::load(Path::new(&args[0]), &sets).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let mut rec = MemoryRecorder::default();
    let out = sim::run(&p, &mut rec, None);
    println!("h,t,phase,stage,accel_g,load_n,rs_r0,rc_r0,us,uc,theta_l_deg,theta_c_deg,margin_deg,eps_l,eps_c,eps_r,lam_over,lam_floor,lam_crown,l_u,vf,vs,vc,h,lc0,gd0");
    for (o, dg) in rec.steps.iter().zip(&rec.diagnostics) {
        print!("{:.3e},", dg.step_size_s);
        let s = &o.state;
        let g = &o.geom;
        let f = &o.forces;
        println!(
            "{:.6},{},{},{:.4},{:.1},{:.4},{:.4},{:.3},{:.3},{:.3},{:.3},{:.4},{:.5},{:.5},{:.5},{:.1},{:.1},{:.1},{:.4},{:.2},{:.2},{:.2},{:.6},{:.1},{:.4}",
            s.t_s, s.phase, s.reef_stage, o.derived.accel_g, o.derived.parachute_load_n, g.skirt_radius_ratio, g.canopy_radius_ratio,
            s.skirt_radial_velocity_m_s, s.canopy_radial_velocity_m_s, g.line_angle_rad.to_degrees(), g.canopy_angle_rad.to_degrees(),
            g.overinflation_margin_rad.to_degrees(), g.line_strain, g.canopy_strain, g.reef_strain,
            f.overinflation_multiplier, f.skirt_floor_multiplier, f.crown_limit_multiplier, g.uninflated_arc_m,
            s.forebody_velocity_m_s, s.skirt_velocity_m_s, s.canopy_velocity_m_s, o.coef.porosity, o.constraint_lambda_candidate[0], o.constraint_g_dot[0]
        );
    }
    eprintln!("{}", chutesim::report::text(&out.summary));
}
