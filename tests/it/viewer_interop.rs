//! The interop checks with the `rerun` CLI and a Rerun server (ignored by default;
//! `.ci/run` installs the CLI and runs them): the saved `.rrd` read by the CLI, a live
//! run received whole, a viewer going away mid-run, `--rerun-spawn`.

#![allow(unused_imports)]
use super::viewer::*;
use crate::common;
use common::bin;
use prost::Message;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

#[test]
#[ignore]
fn interop_rerun_cli_reads_the_saved_rrd() {
    let rrd = tmp("cli.rrd");
    let o = bin()
        .args(RUN)
        .args([
            "--no-record",
            "--set",
            "simulation.end_time=0.5 s",
            "--rerun-save",
        ])
        .arg(&rrd)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let o = Command::new("rerun")
        .args(["rrd", "verify"])
        .arg(&rrd)
        .output()
        .expect("rerun on PATH");
    assert!(o.status.success(), "{}", text(&o));
    let o = Command::new("rerun")
        .args(["rrd", "stats"])
        .arg(&rrd)
        .output()
        .unwrap();
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    for w in [
        "Scalars:scalars",
        "Mesh3D:vertex_positions",
        "TextLog:text",
        "LineStrips3D:strips",
    ] {
        assert!(t.contains(w), "no {w} in: {t}");
    }
}

/// A headless Rerun gRPC server (`rerun --port P --save FILE`, the CLI from PyPI
/// rerun-sdk) in its own process group, saving what it receives.
struct Server {
    child: std::process::Child,
    port: u16,
    file: PathBuf,
}

impl Server {
    fn start(name: &str) -> Server {
        use std::os::unix::process::CommandExt;
        let port = closed_port();
        let file = tmp(name);
        let child = Command::new("rerun")
            .arg("--port")
            .arg(port.to_string())
            .arg("--save")
            .arg(&file)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .process_group(0)
            .spawn()
            .expect("rerun on PATH");
        let t0 = Instant::now();
        while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(
                t0.elapsed() < Duration::from_secs(30),
                "the server did not start"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
        Server { child, port, file }
    }

    /// Signals the server's whole group (the CLI wrapper and the viewer binary).
    fn stop(&mut self, signal: &str) {
        // `--` before the negative id: the group, not a signal number or every process.
        Command::new("kill")
            .args(["-s", signal, "--"])
            .arg(format!("-{}", self.child.id()))
            .status()
            .unwrap();
        self.child.wait().unwrap();
    }
}

/// Interop: a real Rerun gRPC server (`rerun --port P --save FILE`, PyPI rerun-sdk
/// 0.36.3, headless) takes the live stream; what it saved holds every step of every
/// recorded quantity, as the MCAP of the same run.
#[test]
#[ignore]
fn interop_a_rerun_server_receives_the_whole_live_run() {
    let mut server = Server::start("live.rrd");
    let (port, got) = (server.port, server.file.clone());
    let mcap = tmp("live.mcap");
    let o = bin()
        .args(RUN)
        .arg("-o")
        .arg(&mcap)
        .arg(format!(
            "--rerun-connect=rerun+http://127.0.0.1:{port}/proxy"
        ))
        // Completeness, not timing: room for a slow machine to deliver the backlog.
        .args(["--rerun-flush-timeout", "30s"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{err}");
    assert!(err.contains("streamed the run"), "{err}");
    assert!(!err.contains("warning"), "{err}");
    // The server ends when the stream does; else stop it (its whole process group).
    let t0 = Instant::now();
    while server.child.try_wait().unwrap().is_none() && t0.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(100));
    }
    if server.child.try_wait().unwrap().is_none() {
        server.stop("TERM");
    }
    let (counts, _) = read_mcap(&mcap);
    let rows = read_rrd(&got).rows();
    for (topic, ty) in chutesim::recording::STEP_TOPICS {
        for f in schema_fields(ty) {
            let e = format!("{topic}/{f}");
            assert_eq!(rows.get(&e), Some(&counts[topic]), "{e}");
        }
    }
    assert_eq!(rows["/events"], counts["/events"]);
    assert_eq!(rows["/scene/lines"], counts["/scene"]);
}

/// Interop: a real Rerun server that is killed while a long run streams to it gives one
/// warning mid-run; the run ends normally with a complete MCAP.
#[test]
#[ignore]
fn interop_a_viewer_that_goes_away_mid_run_is_one_warning() {
    let mut server = Server::start("gone.rrd");
    let (port, got) = (server.port, server.file.clone());
    let mcap = tmp("gone.mcap");
    let child = bin()
        .args(RUN)
        .args(common::LONG_RUN)
        .arg("-o")
        .arg(&mcap)
        .arg(format!(
            "--rerun-connect=rerun+http://127.0.0.1:{port}/proxy"
        ))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Once the server has taken some of the run, it goes (its whole process group).
    common::wait_for_size(&got, 1_000_000, Duration::from_secs(30));
    server.stop("KILL");
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{err}");
    assert_eq!(err.matches("warning:").count(), 1, "{err}");
    assert!(
        err.contains("went away") || err.contains("not taking data"),
        "{err}"
    );
    let rec = chutesim::reading::Recording::read(&mcap).unwrap();
    assert!(rec.complete);
}

/// Interop: `--rerun-spawn` starts the `rerun` on PATH and streams the run to it. The
/// `rerun` found first is a stand-in that starts the real CLI headless with `--save` on
/// the port the SDK asks for (a viewer window needs a display), so what arrived can be
/// read back.
#[test]
#[ignore]
fn interop_rerun_spawn_starts_the_viewer_and_streams_to_it() {
    use std::os::unix::fs::PermissionsExt;
    let real = std::env::split_paths(&std::env::var_os("PATH").unwrap())
        .map(|d| d.join("rerun"))
        .find(|p| p.is_file())
        .expect("rerun on PATH");
    let dir = tmp("spawn-bin");
    std::fs::create_dir_all(&dir).unwrap();
    let got = tmp("spawned.rrd");
    let pid_file = tmp("spawned.pid");
    let fake = dir.join("rerun");
    std::fs::write(
        &fake,
        format!(
            "#!/bin/sh\n\
             if [ \"$1\" = --version ]; then exec '{real}' --version; fi\n\
             for a in \"$@\"; do case $a in --port=*) port=${{a#--port=}};; esac; done\n\
             echo $$ > '{pid}'\n\
             exec '{real}' --port \"$port\" --save '{got}' > /dev/null 2>&1\n",
            real = real.display(),
            pid = pid_file.display(),
            got = got.display()
        ),
    )
    .unwrap();
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let path = std::env::join_paths(
        std::iter::once(dir.clone())
            .chain(std::env::split_paths(&std::env::var_os("PATH").unwrap())),
    )
    .unwrap();
    let mcap = tmp("spawned.mcap");
    let o = bin()
        .args(RUN)
        .arg("-o")
        .arg(&mcap)
        .args(["--rerun-spawn", "--rerun-flush-timeout", "30s"])
        .env("PATH", path)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    // The stand-in detaches into its own session: stop its group.
    if let Ok(pid) = std::fs::read_to_string(&pid_file) {
        std::thread::sleep(Duration::from_millis(500));
        Command::new("kill")
            .args(["-s", "TERM", "--"])
            .arg(format!("-{}", pid.trim()))
            .status()
            .unwrap();
        std::thread::sleep(Duration::from_millis(500));
    }
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("streamed the run to the Rerun viewer at rerun+http://127.0.0.1:"),
        "{err}"
    );
    let (counts, _) = read_mcap(&mcap);
    let rows = read_rrd(&got).rows();
    assert_eq!(rows["/derived/deceleration_g"], counts["/derived"]);
    assert_eq!(rows["/events"], counts["/events"]);
}
