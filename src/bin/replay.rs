//! `replay`: check recordings against flight data. The command and the exit codes are in
//! `chutesim::cli` (the same table as `chutesim`'s).

fn main() -> std::process::ExitCode {
    chutesim::cli::replay_main()
}
