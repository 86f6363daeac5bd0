//! Which slice of the case list a job runs: `--shard I/N`, or `auto` from a
//! scheduler's job-array environment.

use super::SweepError;

/// The job-array variables `--shard auto` reads.
pub const SHARD_ENV: [&str; 6] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_MAX",
    "SLURM_ARRAY_TASK_STEP",
    "SLURM_ARRAY_TASK_COUNT",
    "JOB_COMPLETION_INDEX",
];

/// The slice `--shard SPEC` names, as (I, N), 1-based: `I/N`, or `auto` for the
/// scheduler's job-array environment (read through `env`): a Slurm array task
/// (`SLURM_ARRAY_TASK_ID` relative to `SLURM_ARRAY_TASK_MIN` in steps of
/// `SLURM_ARRAY_TASK_STEP`, of `SLURM_ARRAY_TASK_COUNT`) or a Kubernetes Indexed Job
/// (`JOB_COMPLETION_INDEX`, 0-based, of `shard_count`, which the pod is not told).
/// `shard_count` (`--shard-count`) is only taken with `auto`; with Slurm it must agree.
pub fn parse_shard(
    spec: &str,
    shard_count: Option<usize>,
    env: &dyn Fn(&str) -> Option<String>,
) -> Result<(usize, usize), SweepError> {
    if spec.trim() != "auto" {
        if shard_count.is_some() {
            return Err(SweepError::Input(format!(
                "--shard-count goes with --shard auto, not --shard {spec}"
            )));
        }
        let parse = || -> Option<(usize, usize)> {
            let (i, n) = spec.split_once('/')?;
            Some((i.trim().parse().ok()?, n.trim().parse().ok()?))
        };
        let (i, n) = parse()
            .ok_or_else(|| SweepError::Input(format!("--shard {spec}: expected I/N or auto")))?;
        if n == 0 || i == 0 || i > n {
            return Err(SweepError::Input(format!(
                "--shard {spec}: I must be between 1 and N"
            )));
        }
        return Ok((i, n));
    }
    let read: Vec<(&str, Option<String>)> = SHARD_ENV.iter().map(|k| (*k, env(k))).collect();
    let said = || {
        read.iter()
            .map(|(k, v)| format!("{k}={}", v.as_deref().unwrap_or("(unset)")))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let fail = |why: String| SweepError::Input(format!("--shard auto: {why} (read {})", said()));
    let get = |k: &str| read.iter().find(|r| r.0 == k).and_then(|r| r.1.clone());
    let int = |k: &str| -> Result<Option<i64>, SweepError> {
        match get(k) {
            None => Ok(None),
            Some(v) => v
                .trim()
                .parse::<i64>()
                .map(Some)
                .map_err(|_| fail(format!("{k}={v} is not a whole number"))),
        }
    };
    let slurm = get("SLURM_ARRAY_TASK_ID").is_some();
    let k8s = get("JOB_COMPLETION_INDEX").is_some();
    match (slurm, k8s) {
        (true, true) => Err(fail(
            "both a Slurm array task and a Kubernetes Indexed Job are described; unset one".into(),
        )),
        (false, false) => Err(fail(
            "no job-array environment: run it as a Slurm array task (sbatch --array) or a \
             Kubernetes Indexed Job (with --shard-count N), or give --shard I/N"
                .into(),
        )),
        (true, false) => {
            let id = int("SLURM_ARRAY_TASK_ID")?.expect("present");
            let (Some(min), Some(count)) =
                (int("SLURM_ARRAY_TASK_MIN")?, int("SLURM_ARRAY_TASK_COUNT")?)
            else {
                return Err(fail(
                    "SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_COUNT are needed with SLURM_ARRAY_TASK_ID"
                        .into(),
                ));
            };
            let step = int("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1);
            if count < 1 || step < 1 {
                return Err(fail("the task count and step must be at least 1".into()));
            }
            if let Some(max) = int("SLURM_ARRAY_TASK_MAX")? {
                // A list such as --array=1,2,7 has no index from its task id alone.
                if max != min + (count - 1) * step {
                    return Err(fail(
                        "the array is not an evenly spaced range (MIN + (COUNT-1) STEP != MAX): \
                         submit it as --array=A-B or A-B:S"
                            .into(),
                    ));
                }
            }
            let off = id - min;
            if off < 0 || off % step != 0 || off / step >= count {
                return Err(fail(format!(
                    "task {id} is not one of the {count} tasks from {min} in steps of {step}"
                )));
            }
            let (i, n) = ((off / step) as usize + 1, count as usize);
            if let Some(c) = shard_count.filter(|c| *c != n) {
                return Err(fail(format!(
                    "--shard-count {c} disagrees with SLURM_ARRAY_TASK_COUNT={n}"
                )));
            }
            Ok((i, n))
        }
        (false, true) => {
            let idx = int("JOB_COMPLETION_INDEX")?.expect("present");
            let Some(n) = shard_count else {
                return Err(fail(
                    "a Kubernetes Indexed Job does not tell the pod its completion count: give \
                     --shard-count N (the Job's spec.completions)"
                        .into(),
                ));
            };
            if n == 0 || idx < 0 || idx as usize >= n {
                return Err(fail(format!(
                    "JOB_COMPLETION_INDEX={idx} is outside 0..{n} (--shard-count {n})"
                )));
            }
            Ok((idx as usize + 1, n))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env_of<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| vars.iter().find(|v| v.0 == k).map(|v| v.1.to_string())
    }

    fn slurm<'a>(
        id: &'a str,
        min: &'a str,
        max: &'a str,
        step: &'a str,
        count: &'a str,
    ) -> [(&'a str, &'a str); 5] {
        [
            ("SLURM_ARRAY_TASK_ID", id),
            ("SLURM_ARRAY_TASK_MIN", min),
            ("SLURM_ARRAY_TASK_MAX", max),
            ("SLURM_ARRAY_TASK_STEP", step),
            ("SLURM_ARRAY_TASK_COUNT", count),
        ]
    }

    #[test]
    fn explicit_shards_are_checked() {
        let none = env_of(&[]);
        assert_eq!(parse_shard("3/8", None, &none).unwrap(), (3, 8));
        assert!(parse_shard("0/8", None, &none).is_err());
        assert!(parse_shard("9/8", None, &none).is_err());
        assert!(parse_shard("x", None, &none).is_err());
        assert!(parse_shard("3/8", Some(8), &none)
            .unwrap_err()
            .to_string()
            .contains("--shard-count"));
    }

    #[test]
    fn a_slurm_array_task_is_its_position_in_the_array() {
        // --array=1-50: task 1 is the first shard.
        let v = slurm("1", "1", "50", "1", "50");
        assert_eq!(parse_shard("auto", None, &env_of(&v)).unwrap(), (1, 50));
        // --array=0-9: ids from 0.
        let v = slurm("9", "0", "9", "1", "10");
        assert_eq!(parse_shard("auto", None, &env_of(&v)).unwrap(), (10, 10));
        // --array=3-9:3 is tasks 3, 6, 9 (as Slurm 22.05 sets them).
        let v = slurm("6", "3", "9", "3", "3");
        assert_eq!(parse_shard("auto", None, &env_of(&v)).unwrap(), (2, 3));
        assert_eq!(parse_shard("auto", Some(3), &env_of(&v)).unwrap(), (2, 3));
    }

    #[test]
    fn inconsistent_slurm_values_name_the_variables() {
        for (v, word) in [
            // --array=1,2,7: a list, not a range.
            (slurm("7", "1", "7", "1", "3"), "evenly spaced"),
            (slurm("12", "1", "10", "1", "10"), "not one of"),
            (slurm("4", "3", "9", "3", "3"), "not one of"),
            (slurm("x", "1", "10", "1", "10"), "whole number"),
            (slurm("1", "1", "0", "1", "0"), "at least 1"),
        ] {
            let e = parse_shard("auto", None, &env_of(&v))
                .unwrap_err()
                .to_string();
            assert!(e.contains(word), "{e}");
            assert!(e.contains("SLURM_ARRAY_TASK_ID="), "{e}");
        }
        let v = slurm("2", "1", "4", "1", "4");
        let e = parse_shard("auto", Some(5), &env_of(&v))
            .unwrap_err()
            .to_string();
        assert!(e.contains("disagrees"), "{e}");
        let e = parse_shard("auto", None, &env_of(&[("SLURM_ARRAY_TASK_ID", "1")]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("SLURM_ARRAY_TASK_MIN"), "{e}");
    }

    #[test]
    fn a_kubernetes_indexed_job_needs_its_count() {
        let v = [("JOB_COMPLETION_INDEX", "0")];
        assert_eq!(parse_shard("auto", Some(4), &env_of(&v)).unwrap(), (1, 4));
        let v = [("JOB_COMPLETION_INDEX", "3")];
        assert_eq!(parse_shard("auto", Some(4), &env_of(&v)).unwrap(), (4, 4));
        assert!(parse_shard("auto", None, &env_of(&v))
            .unwrap_err()
            .to_string()
            .contains("--shard-count"));
        assert!(parse_shard("auto", Some(3), &env_of(&v))
            .unwrap_err()
            .to_string()
            .contains("outside"));
    }

    #[test]
    fn no_or_two_schedulers_is_an_error_saying_what_was_read() {
        let e = parse_shard("auto", None, &env_of(&[]))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("no job-array environment") && e.contains("JOB_COMPLETION_INDEX=(unset)"),
            "{e}"
        );
        let v = [("JOB_COMPLETION_INDEX", "0"), ("SLURM_ARRAY_TASK_ID", "1")];
        let e = parse_shard("auto", Some(2), &env_of(&v))
            .unwrap_err()
            .to_string();
        assert!(e.contains("both"), "{e}");
    }
}
