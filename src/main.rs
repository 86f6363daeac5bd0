//! `chutesim`: simulate, check, calibrate and inspect reefed ribbon parachute runs. The
//! commands and the exit codes are in `chutesim::cli`.

fn main() -> std::process::ExitCode {
    chutesim::cli::chutesim_main()
}
