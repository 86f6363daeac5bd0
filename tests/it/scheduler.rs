//! Sweeps on cluster schedulers: `--shard auto` under a Kubernetes Indexed Job's and a
//! Slurm array's environment, the shipped manifests, and the merge's refusal of shards
//! of different sweeps. The Slurm test (ignored; `.ci/run` runs it) installs Slurm from
//! Debian's packages, starts a single-node cluster on this machine and submits the
//! shipped array job to it.

use crate::common;

use common::{bin, tmp};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

/// The shipped 23-ft input, with its Monte Carlo dispersions ([[sweep.random]]).
fn mc_input(_tag: &str) -> PathBuf {
    PathBuf::from("configs/23ft-ribbon.toml")
}

/// Options of the test sweep: short runs, 10 cases, a fixed seed.
const MC: [&str; 6] = [
    "--set",
    "simulation.end_time=0.3 s",
    "--monte-carlo",
    "10",
    "--seed",
    "11",
];

/// `MC` with other values for some of its options (`--seed 12`, `--monte-carlo 12`).
fn mc_with(changes: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = MC.iter().map(|s| s.to_string()).collect();
    for pair in changes.chunks(2) {
        match v.iter().position(|x| x == pair[0]) {
            Some(i) if pair[0] != "--set" => v[i + 1] = pair[1].to_string(),
            _ => v.extend([pair[0].to_string(), pair[1].to_string()]),
        }
    }
    v
}

/// `chutesim` with no scheduler variables inherited from whoever runs the tests.
fn clean_bin() -> Command {
    let mut c = bin();
    for k in chutesim::sweep::SHARD_ENV {
        c.env_remove(k);
    }
    c
}

/// `chutesim sweep INPUT ARGS... -o OUT` with the scheduler variables `env`.
fn sweep(input: &Path, args: &[&str], env: &[(&str, &str)], out: &Path) -> Output {
    clean_bin()
        .envs(env.iter().copied())
        .arg("sweep")
        .arg(input)
        .args(args)
        .arg("-o")
        .arg(out)
        .output()
        .unwrap()
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "exit {:?}: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn merge(parts: &[PathBuf], out: &Path) -> Output {
    bin()
        .arg("sweep-merge")
        .args(parts)
        .arg("-o")
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn an_indexed_job_sweep_merges_to_the_unsharded_run() {
    let input = mc_input("k8s");
    let whole = tmp("k8s", "whole.csv");
    ok(&sweep(&input, &MC, &[], &whole));
    // Pods 0..3 of an Indexed Job with completions 3, in any order.
    let mut parts = vec![];
    for k in ["2", "0", "1"] {
        let o = tmp("k8s", &format!("shard-{k}.csv"));
        let args = [&MC[..], &["--shard", "auto", "--shard-count", "3"]].concat();
        let err = ok(&sweep(&input, &args, &[("JOB_COMPLETION_INDEX", k)], &o));
        let i: usize = k.parse().unwrap();
        assert!(err.contains(&format!("shard {} of 3", i + 1)), "{err}");
        parts.push(o);
    }
    let merged = tmp("k8s", "merged.csv");
    ok(&merge(&parts, &merged));
    assert_eq!(
        std::fs::read(&merged).unwrap(),
        std::fs::read(&whole).unwrap(),
        "the merge equals the unsharded sweep byte for byte"
    );
    // A pod not told the count, and an index past it, are refused.
    for (extra, word) in [
        (&["--shard", "auto"][..], "--shard-count"),
        (&["--shard", "auto", "--shard-count", "2"][..], "outside"),
    ] {
        let args = [&MC[..], extra].concat();
        let o = sweep(
            &input,
            &args,
            &[("JOB_COMPLETION_INDEX", "2")],
            &tmp("k8s", "x.csv"),
        );
        assert_eq!(o.status.code(), Some(2), "{extra:?}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            e.contains(word) && e.contains("JOB_COMPLETION_INDEX=2"),
            "{e}"
        );
    }
}

#[test]
fn shard_auto_outside_a_scheduler_says_what_it_read() {
    let input = Path::new("configs/23ft-ribbon.toml");
    let args = ["--vary", "bag.response_time=0 s,1 ms", "--shard", "auto"];
    let o = sweep(input, &args, &[], &tmp("noenv", "x.csv"));
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    for v in chutesim::sweep::SHARD_ENV {
        assert!(e.contains(&format!("{v}=(unset)")), "{v}: {e}");
    }
    // Slurm variables that do not describe a range (--array=1,2,7) are refused too.
    let list = [
        ("SLURM_ARRAY_TASK_ID", "7"),
        ("SLURM_ARRAY_TASK_MIN", "1"),
        ("SLURM_ARRAY_TASK_MAX", "7"),
        ("SLURM_ARRAY_TASK_STEP", "1"),
        ("SLURM_ARRAY_TASK_COUNT", "3"),
    ];
    let o = sweep(input, &args, &list, &tmp("noenv", "y.csv"));
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("evenly spaced"));
}

#[test]
fn merge_refuses_shards_of_different_sweeps_naming_the_difference() {
    let input = mc_input("diff");
    let shard = |i: usize, extra: &[&str], input: &Path, name: &str| {
        let o = tmp("diff", name);
        let mut args = mc_with(extra);
        args.extend(["--shard".to_string(), format!("{i}/2")]);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        ok(&sweep(input, &args, &[], &o));
        o
    };
    let a1 = shard(1, &[], &input, "a1.csv");
    let other_input = tmp("diff", "other.toml");
    std::fs::write(
        &other_input,
        std::fs::read_to_string(&input).unwrap() + "\n# another file\n",
    )
    .unwrap();
    for (b2, word) in [
        (
            shard(2, &["--seed", "12"], &input, "seed.csv"),
            "Monte Carlo seed",
        ),
        (
            shard(2, &["--set", "forebody.mass=2400 lb"], &input, "set.csv"),
            "--set overrides",
        ),
        (shard(2, &[], &other_input, "input.csv"), "input file"),
        (
            shard(2, &["--monte-carlo", "12"], &input, "count.csv"),
            "case list",
        ),
    ] {
        let o = merge(&[a1.clone(), b2.clone()], &tmp("diff", "m.csv"));
        assert_eq!(o.status.code(), Some(2), "{word}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            e.contains("another sweep") && e.contains(word),
            "{word}: {e}"
        );
    }
    // The matching half merges, with a warning only when a shard is missing.
    let a2 = shard(2, &[], &input, "a2.csv");
    let m = tmp("diff", "ok.csv");
    let err = ok(&merge(&[a1.clone(), a2], &m));
    assert!(!err.contains("missing"), "{err}");
    let err = ok(&merge(&[a1], &m));
    assert!(
        err.contains("5 of the sweep's 10 cases are missing"),
        "{err}"
    );
}

#[test]
fn the_kubernetes_manifest_agrees_with_itself() {
    // The manifest without its comments.
    let text: String = std::fs::read_to_string("deploy/kubernetes/sweep.yaml")
        .unwrap()
        .lines()
        .filter(|l| !l.trim_start().starts_with('#'))
        .map(|l| format!("{l}\n"))
        .collect();
    let after = |key: &str| -> Vec<String> {
        text.match_indices(key)
            .map(|(i, _)| {
                text[i + key.len()..]
                    .trim_start_matches([' ', '"', ':'])
                    .split(|c: char| !c.is_ascii_digit())
                    .next()
                    .unwrap()
                    .to_string()
            })
            .collect()
    };
    let completions = after("completions:");
    assert_eq!(completions.len(), 1, "one Indexed Job");
    assert!(text.contains("completionMode: Indexed"));
    assert_eq!(
        after("--shard-count"),
        completions,
        "--shard-count = completions"
    );
    let shards: Vec<String> = text
        .lines()
        .skip_while(|l| !l.contains("name: SHARDS"))
        .nth(1)
        .map(after_value)
        .into_iter()
        .collect();
    assert_eq!(shards, completions, "the merge waits for every completion");
    assert!(text.contains("--shard auto") && text.contains("JOB_COMPLETION_INDEX"));
}

fn after_value(line: &str) -> String {
    line.split(':')
        .nth(1)
        .unwrap()
        .trim()
        .trim_matches('"')
        .to_string()
}

/// Stops the test cluster however the test ends.
struct Cluster {
    dir: PathBuf,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = Command::new("bash")
            .arg("tests/it/slurm/cluster.sh")
            .arg("stop")
            .arg(&self.dir)
            .status();
    }
}

#[test]
#[ignore = "installs and starts Slurm; .ci/run runs it"]
fn interop_slurm_array_job_merges_to_the_unsharded_sweep() {
    let sh = |args: &[&str]| {
        Command::new("bash")
            .arg("tests/it/slurm/cluster.sh")
            .args(args)
            .output()
            .unwrap()
    };
    let o = sh(&["install"]);
    assert!(
        o.status.success(),
        "installing Slurm failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let dir = tmp("slurm", "cluster");
    let _ = std::fs::remove_dir_all(&dir);
    let cluster = Cluster { dir: dir.clone() };
    let o = sh(&["start", dir.to_str().unwrap()]);
    assert!(
        o.status.success(),
        "the Slurm cluster did not start: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let conf = String::from_utf8_lossy(&o.stdout).trim().to_string();

    let input = mc_input("slurm");
    let whole = tmp("slurm", "whole.csv");
    ok(&sweep(&input, &MC, &[], &whole));

    let out = tmp("slurm", "runs");
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new("bash")
        .arg("deploy/slurm/submit.sh")
        .arg("4")
        .arg(&input)
        .arg(&out)
        .args(MC)
        .env("SLURM_CONF", &conf)
        .env("CHUTESIM", env!("CARGO_BIN_EXE_chutesim"))
        .output()
        .unwrap();
    ok(&o);
    let said = String::from_utf8_lossy(&o.stdout);
    let merge_id = said
        .split_whitespace()
        .find_map(|w| w.strip_prefix("merge="))
        .unwrap_or_else(|| panic!("no merge job id in: {said}"))
        .to_string();

    // Wait (bounded) for the merge job to end.
    let t0 = Instant::now();
    let state = loop {
        let o = Command::new("scontrol")
            .args(["show", "job", &merge_id, "-o"])
            .env("SLURM_CONF", &conf)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        let state = text
            .split_whitespace()
            .find_map(|w| w.strip_prefix("JobState="))
            .unwrap_or("")
            .to_string();
        if matches!(
            state.as_str(),
            "COMPLETED" | "FAILED" | "CANCELLED" | "TIMEOUT" | "NODE_FAIL" | "OUT_OF_MEMORY"
        ) {
            break state;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "the merge job did not finish within 300 s (state {state}); logs in {}",
            out.display()
        );
        std::thread::sleep(Duration::from_millis(500));
    };
    let logs = || {
        std::fs::read_dir(&out)
            .map(|d| {
                d.flatten()
                    .filter(|e| e.path().extension().is_some_and(|x| x == "out"))
                    .map(|e| {
                        format!(
                            "--- {}\n{}",
                            e.path().display(),
                            std::fs::read_to_string(e.path()).unwrap_or_default()
                        )
                    })
                    .collect::<String>()
            })
            .unwrap_or_default()
    };
    assert_eq!(state, "COMPLETED", "merge job: {}", logs());
    // One table per task, each its own slice.
    let shards: Vec<_> = (1..=4)
        .map(|i| out.join(format!("shard-{i}.csv")))
        .collect();
    for s in &shards {
        assert!(s.exists(), "{} missing: {}", s.display(), logs());
    }
    assert_eq!(
        std::fs::read(out.join("results.csv")).unwrap(),
        std::fs::read(&whole).unwrap(),
        "the merged table equals the unsharded sweep byte for byte"
    );
    drop(cluster);
}
