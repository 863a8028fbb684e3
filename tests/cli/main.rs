//! End-to-end tests of the `kinkseg` command line: one integration-test binary, one module per
//! subcommand.

mod common;
mod drive;
mod render;
mod track;
