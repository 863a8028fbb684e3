//! kinkseg: the root crate. It joins the simulator (`kinkseg-sim`), the tracker
//! (`kinkseg-tracking`) and the science (`kinkseg-analysis`, here as [`analysis`]), which never
//! depend on each other, and holds what a lab runs, in layers that only import downwards:
//!
//! | module | job |
//! |---|---|
//! | [`cli`] | the command line: one subcommand per job, handed to [`commands`] |
//! | [`commands`] | one module per subcommand: its arguments into a config, the library called |
//! | [`report`] | PNG plots with an embedded font, the x–y charts, the HTML pages |
//! | [`io`] | every file contract: simulation, track and frame folders, drive files, scenes, summaries, output folders |
//! | [`analysis`] | the science as a library (`src/analysis/`, its own crate: no clap, polars, plotters or files) |
//!
//! `cli` → `commands` → `report`, `io` → `analysis`; `tests/cli/architecture.rs` checks that no
//! file of `src/` imports one that imports it back.

pub use kinkseg_analysis as analysis;

pub mod cli;
pub mod commands;
pub mod io;
pub mod report;
