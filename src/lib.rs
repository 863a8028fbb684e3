//! kinkseg: the root crate. It joins the simulator (`kinkseg-sim`) and the tracker
//! (`kinkseg-tracking`), which never depend on each other, and holds what a lab runs: the CLI,
//! the drive-file writers, analysis, plots and reports.
//!
//! | module | job |
//! |---|---|
//! | [`cli`] | the command line: one subcommand per job |
//! | [`drive_cmd`] | `kinkseg drive`: sample [`kinkseg_sim::drive`] into files |
//! | [`drive_files`] | the WAV, CSV and Keysight .arb writers and the `<stem>.toml` sidecar |
//! | [`plot`] | PNG plots with an embedded font |
//! | [`atomic`] | write-to-temporary-then-rename, so no half file ever has a final name |

pub mod atomic;
pub mod cli;
pub mod drive_cmd;
pub mod drive_files;
pub mod plot;
