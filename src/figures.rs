//! One vocabulary for a run's figures: each scalar figure of a summary by the one name
//! (unit in the name, SI), its unit, and how to get it. The sweep's result table, the
//! archive's `runs` table (and its `--where`) use these names; the per-stage and
//! per-member figures follow one pattern (`stage{k}_` / `full_open_`, then the member's
//! name), written where they are listed.

use crate::summary::Summary;

/// One scalar figure of a run.
pub struct Figure {
    /// The column name (what `--where`, `--plot-y` and `--sort` take).
    pub name: &'static str,
    /// Its SI unit as the input files write it ("" for a ratio or a count).
    pub unit: &'static str,
    /// The value in a summary (None when the run did not get there).
    pub get: fn(&Summary) -> Option<f64>,
}

/// The snatch peak: load, time, deceleration.
pub const SNATCH: [Figure; 3] = [
    Figure {
        name: "snatch_peak_load_n",
        unit: "N",
        get: |s| s.snatch.map(|p| p.peak_load_n),
    },
    Figure {
        name: "snatch_peak_t_s",
        unit: "s",
        get: |s| s.snatch.map(|p| p.t_s),
    },
    Figure {
        name: "snatch_deceleration_g",
        unit: "g",
        get: |s| s.snatch.map(|p| p.deceleration_g),
    },
];

/// The deployment and opening's times, the line-stretch pressure and the end of the run.
pub const OPENING: [Figure; 7] = [
    Figure {
        name: "cut_delay_s",
        unit: "s",
        get: |s| s.cut_delay_s,
    },
    Figure {
        name: "q_line_stretch_pa",
        unit: "Pa",
        get: |s| s.q_line_stretch_pa,
    },
    Figure {
        name: "strip_time_s",
        unit: "s",
        get: |s| s.full_extension_t_s,
    },
    Figure {
        name: "full_open_t_s",
        unit: "s",
        get: |s| s.full_open_t_s,
    },
    Figure {
        name: "full_open_dp_d0",
        unit: "",
        get: |s| s.full_open_dp_d0,
    },
    Figure {
        name: "final_velocity_m_s",
        unit: "m/s",
        get: |s| Some(s.final_velocity_m_s),
    },
    Figure {
        name: "steps",
        unit: "",
        get: |s| Some(s.steps as f64),
    },
];

/// The descent after full open.
pub const DESCENT: [Figure; 2] = [
    Figure {
        name: "steady_descent_rate_m_s",
        unit: "m/s",
        get: |s| s.steady_descent.map(|d| d.rate_m_s),
    },
    Figure {
        name: "touchdown_velocity_m_s",
        unit: "m/s",
        get: |s| s.touchdown.map(|d| d.velocity_m_s),
    },
];

/// A stage's peak columns after its name (`stage1_`, `full_open_`).
pub const STAGE_PEAK: [&str; 3] = ["peak_load_n", "peak_t_s", "deceleration_g"];

/// A stage's design columns after its name: the opening load factor, the fill time and
/// constant, the steady drag area (`design::StageDesign`).
pub const STAGE_DESIGN: [&str; 4] = ["cx", "fill_time_s", "fill_constant", "drag_area_m2"];

/// The peak-load columns of the run table for `stages` stage columns (the last full
/// open): the snatch's, then each stage's - the figures a study of the loads takes by
/// default (`sweep`'s statistics, `sensitivity`, the campaign's sensitivity).
pub fn peak_load_columns(stages: usize) -> Vec<String> {
    let mut c = vec![SNATCH[0].name.to_string()];
    c.extend((1..=stages).map(|k| format!("{}_{}", stage_name(k, stages), STAGE_PEAK[0])));
    c
}

/// The name of stage `k` (1-based) of `stages`: the last is full open.
pub fn stage_name(k: usize, stages: usize) -> String {
    if k == stages {
        "full_open".to_string()
    } else {
        format!("stage{k}")
    }
}

/// Every figure of a summary by name, with its unit: the scalar ones, then each stage's
/// peak (`stage{k}_...`; the last `full_open_...` when the run reached full open).
pub fn named(s: &Summary) -> Vec<(String, &'static str, Option<f64>)> {
    let scalar = |f: &Figure| (f.name.to_string(), f.unit, (f.get)(s));
    let mut v: Vec<_> = SNATCH
        .iter()
        .chain(&OPENING)
        .chain(&DESCENT)
        .map(scalar)
        .collect();
    let n = s.stages.len();
    for (k, p) in s.stages.iter().enumerate() {
        let name = if k + 1 == n && s.full_open_t_s.is_some() {
            "full_open".to_string()
        } else {
            format!("stage{}", k + 1)
        };
        let units = ["N", "s", "g"];
        for ((col, unit), x) in
            STAGE_PEAK
                .iter()
                .zip(units)
                .zip([p.peak_load_n, p.t_s, p.deceleration_g])
        {
            v.push((format!("{name}_{col}"), unit, Some(x)));
        }
        // The stage's design figures (the run table's `STAGE_DESIGN` columns).
        let d = &p.design;
        for ((col, unit), x) in STAGE_DESIGN.iter().zip(["", "s", "", "m^2"]).zip([
            d.opening_load_factor,
            d.fill_time_s,
            d.fill_constant,
            d.steady_drag_area_m2,
        ]) {
            v.push((format!("{name}_{col}"), unit, x));
        }
    }
    // Each member kind's peak tension and margin of safety (the run table's).
    for m in &s.members {
        v.push((
            format!("{}_peak_tension_n", m.member),
            "N",
            Some(m.peak_tension_n),
        ));
        v.push((
            format!("{}_margin_of_safety", m.member),
            "",
            m.margin_of_safety,
        ));
    }
    v
}

/// Names the archive's `runs` table used before it took the sweep's, accepted by
/// `--where` for one release (with a note): the old name and the new.
pub fn renamed(old: &str) -> Option<String> {
    match old {
        "snatch_load_n" => Some("snatch_peak_load_n".into()),
        "dp_d0" => Some("full_open_dp_d0".into()),
        _ => old
            .strip_suffix("_load_n")
            .filter(|stage| {
                *stage == "full_open"
                    || stage
                        .strip_prefix("stage")
                        .is_some_and(|k| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()))
            })
            .map(|stage| format!("{stage}_peak_load_n")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_old_runs_names_map_to_the_sweeps() {
        assert_eq!(
            renamed("snatch_load_n").as_deref(),
            Some("snatch_peak_load_n")
        );
        assert_eq!(renamed("dp_d0").as_deref(), Some("full_open_dp_d0"));
        assert_eq!(
            renamed("stage2_load_n").as_deref(),
            Some("stage2_peak_load_n")
        );
        assert_eq!(
            renamed("full_open_load_n").as_deref(),
            Some("full_open_peak_load_n")
        );
        assert_eq!(renamed("snatch_peak_load_n"), None);
        assert_eq!(renamed("stagex_load_n"), None);
    }

    #[test]
    fn names_are_unique() {
        let mut names: Vec<&str> = SNATCH
            .iter()
            .chain(&OPENING)
            .chain(&DESCENT)
            .map(|f| f.name)
            .collect();
        let n = names.len();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), n);
    }
}
