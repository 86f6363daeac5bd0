//! `fit` over hostile logs: a log whose cells mix readings with anything a hostile log
//! holds gives a fit or an error saying why, never a panic (the readers' own property
//! tests are in `hostile`).

use super::hostile::{cell, config, log_file};
use proptest::prelude::*;
use std::path::Path;

proptest! {
    #![proptest_config(config(8))]

    #[test]
    fn a_fit_on_a_hostile_log_is_a_result_or_an_error_saying_why(
        cells in prop::collection::vec(cell(), 400),
        numbers in 0.0f64..1.0,
    ) {
        // A 20-s log at 100 Hz whose cells mix readings (a share `numbers` of them, a
        // bump at 10 s where the opening would be) with anything a hostile log holds.
        let rows: Vec<String> = (0..2000)
            .map(|i| {
                let t = i as f64 * 0.01;
                let c = &cells[i % cells.len()];
                let reading = (i * 7919 % 1000) as f64 / 1000.0 < numbers;
                let v = if reading {
                    format!("{}", 1.0 + 4.0 * (-((t - 10.0) / 0.2).powi(2)).exp())
                } else {
                    c.clone()
                };
                format!("{t},{v}")
            })
            .collect();
        let log = log_file("fit-prop.csv", "time,accel_g", &rows);
        let src = chutesim::config::Source::from_file(Path::new("examples/rocketry/hedy-drogue.toml")).unwrap();
        let opts = crate::common::log_args(&[])
            .options(Default::default(), log.clone(), None)
            .unwrap();
        let problem = chutesim::fit::Problem::new(
            &src,
            &["deployment.bag_ejection_velocity=2 m/s..20 m/s".to_string()],
            &[(log, vec![])],
            opts,
            chutesim::fit::Objective::Likelihood,
            chutesim::fit::PhaseChoice::All,
        );
        if let Ok(problem) = problem {
            let settings = chutesim::fit::Settings { max_iter: 20, explore: Some(6), ..Default::default() };
            match problem.fit(&settings, &|_, _| {}) {
                Ok(r) => prop_assert!(r.parameters[0].value_si.is_finite()),
                Err(e) => prop_assert!(!e.to_string().is_empty()),
            }
        }
    }
}
