//! End-to-end tests of the `kinkseg` command line: one integration-test binary, one module per
//! subcommand.

mod architecture;
mod bad_classes;
mod bad_input;
mod bad_messages;
mod bad_panics;
mod bad_ranges;
mod calibrate;
mod common;
mod data_loss;
mod dem;
mod docs;
mod drive;
mod drive_check;
mod extremes_drive;
mod extremes_sim;
mod extremes_track;
mod fuzz_tables;
mod render;
mod report;
mod simulate;
mod sweep;
mod track;
mod track_preview;
mod tradeoff_dem;
mod tradeoff_track;
