//! One module per subcommand: each turns its clap arguments into a config and calls the
//! library ([`crate::analysis`], [`crate::io`], [`crate::report`], the simulator, the tracker).
//! Orchestrators (`demo`, `kink-speed`, `sweep`, `tradeoff`) run another command's step by its
//! typed arguments, parsed from the words a user would type by [`words::parse`] (one place),
//! so that each stage's command line in a report is exactly what ran.
//!
//! | module | command |
//! |---|---|
//! | [`drive`] | `kinkseg drive`: sample the plate drive into files (`--transfer`: pre-compensated) |
//! | [`drive_check`] | `kinkseg drive-check`: what the shaker delivered, its transfer and correction |
//! | [`validate`] | `kinkseg validate`: the DEM's known-answer checks as a table |
//! | [`bench`] | `kinkseg bench dem`: DEM throughput on built-in scenes |
//! | [`bench_track`] | `kinkseg bench track`: the whole track run timed and scored on synthetic frames |
//! | [`simulate`] | `kinkseg simulate`: prepare, run, checkpoint, resume |
//! | [`analyze`] | `kinkseg analyze SIMDIR|TRACKDIR`: flow and zone, or trapping |
//! | [`compare`] | `kinkseg compare`: measured vs simulated trapping, verdicts, report |
//! | [`render`] | `kinkseg render`: frames + truth + camera.toml from a scene |
//! | [`calibrate`] | `kinkseg calibrate`: a lab's camera.toml, each value with its provenance |
//! | [`track`] | `kinkseg track`: features, tracks, kinks, track.toml, overlay |
//! | [`track_toml`] | `track.toml`: the parameters, choices and timings of a track run |
//! | [`track_preview`] | `kinkseg track --preview`: locate on 3 frames drawn, the mass histogram; no linking |
//! | [`kink_speed`] | `kinkseg kink-speed`: kink speed against a constant Δφ (DEM) |
//! | [`demo`] | `kinkseg demo`: simulate → analyze → render → track → report.html |
//! | [`sweep`] | `kinkseg sweep`: a grid of scenes, local pool or Slurm array, gathered and fitted |
//! | [`tradeoff`] | `kinkseg tradeoff`: speed against accuracy, one study per knob |
//! | [`export`] | `kinkseg export lammps`: a prepared scene as a LAMMPS deck |
//! | [`import`] | `kinkseg import lammps`: a LAMMPS run of a deck as a simulation folder |
//! | [`import_dump`] | `kinkseg import lammps --dump`: a plain `dump custom` of a user's own run |
//! | [`words`] | a subcommand's typed arguments from the words a user types |

pub mod analyze;
pub mod bench;
pub mod bench_track;
pub mod calibrate;
pub mod compare;
pub mod demo;
pub mod drive;
pub mod drive_check;
pub mod export;
pub mod import;
pub mod import_dump;
pub mod kink_speed;
pub mod render;
pub mod simulate;
pub mod sweep;
pub mod track;
pub mod track_preview;
pub mod track_toml;
pub mod tradeoff;
pub mod validate;
pub mod words;
