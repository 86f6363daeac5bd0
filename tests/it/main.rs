//! The integration tests, as one test binary (the library, with the Rerun SDK, is linked
//! once rather than once per file). Each module is one area; `common` holds the helpers
//! and the scratch folder every test writes into (removed when the test process ends).

mod common;

mod archive;
mod campaign;
mod cli;
mod deployment;
mod design;
mod fit;
mod fit_coverage;
mod full_open;
mod hardware;
mod hostile;
mod hostile_fit;
mod inputs;
mod layers;
mod layouts;
mod logger;
mod logger_unnamed;
mod pack;
mod paper_figures;
mod physics;
mod physics_stages;
mod reader_units;
mod real_logs;
mod recording;
mod recording_interop;
mod replay;
mod replay_input;
mod riser;
mod scheduler;
mod sensitivity;
mod stiff;
mod sweep;
mod sweep_stats;
mod units;
mod viewer;
mod viewer_interop;
