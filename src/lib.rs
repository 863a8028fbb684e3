//! kinkseg: the root crate. It joins the simulator (`kinkseg-sim`) and the tracker
//! (`kinkseg-tracking`), which never depend on each other, and holds what a lab runs: the CLI,
//! the drive-file writers, analysis, plots and reports.
//!
//! | module | job |
//! |---|---|
//! | [`cli`] | the command line: one subcommand per job |
//! | [`demo_cmd`] | `kinkseg demo`: simulate → analyze → render → track → report.html |
//! | [`demo_report`] | the demo's self-contained report.html |
//! | [`drive_cmd`] | `kinkseg drive`: sample [`kinkseg_sim::drive`] into files |
//! | [`drive_files`] | the WAV, CSV and Keysight .arb writers and the `<stem>.toml` sidecar |
//! | [`plot`] | PNG plots with an embedded font |
//! | [`validate_cmd`] | `kinkseg validate`: the DEM's known-answer checks as a table |
//! | [`bench_cmd`] | `kinkseg bench dem`: DEM throughput on built-in scenes |
//! | [`render_cmd`] | `kinkseg render`: frames + truth + camera.toml from a scene |
//! | [`render_dem`] | a simulation folder's strobes as spheres to render |
//! | [`kink_speed`] | `kinkseg kink-speed`: kink speed against a constant Δφ (DEM) |
//! | [`frames_out`] | frame files: PNG/TIFF 8/16-bit, multi-page TIFF |
//! | [`simulate_cmd`] | `kinkseg simulate`: prepare, run, checkpoint, resume |
//! | [`sim_out`] | the files of a simulation folder, converted to SI |
//! | [`analyze_sim`] | `kinkseg analyze SIMDIR`: u-field, |u|² profile, zone width, rolls |
//! | [`analyze_track`] | `kinkseg analyze TRACKDIR`: calibration, trapping outputs and plots |
//! | [`trapping`] | the trapping rules: distance to the kink, states, zone, MSD, leak speed |
//! | [`compare_cmd`] | `kinkseg compare`: measured vs simulated trapping, verdicts, report |
//! | [`report`] | self-contained HTML pages, plots embedded |
//! | [`xyplot`] | one generic x–y chart, panels side by side |
//! | [`scenes`] | the built-in scenes embedded from `data/scenes/` |
//! | [`track_cmd`] | `kinkseg track`: features, tracks, kinks, track.toml, overlay |
//! | [`bench_track`] | `kinkseg bench track`: the whole track run timed and scored on synthetic frames |
//! | [`sweep`] | `kinkseg sweep`: a grid of scenes, local pool or Slurm array, gathered and fitted |
//! | [`tradeoff`] | `kinkseg tradeoff`: speed against accuracy, one study per knob |
//! | [`atomic`] | write-to-temporary-then-rename, so no half file ever has a final name |
//! | [`outdir`] | output folders: manifest, lock, replace only the tool's own files |

pub mod analyze_sim;
pub mod analyze_track;
pub mod atomic;
pub mod bench_cmd;
pub mod bench_track;
pub mod cli;
pub mod compare_cmd;
pub mod demo_cmd;
pub mod demo_report;
pub mod drive_cmd;
pub mod drive_files;
pub mod frames_out;
pub mod kink_speed;
pub mod outdir;
pub mod plot;
pub mod render_cmd;
pub mod render_dem;
pub mod report;
pub mod scenes;
pub mod sim_out;
pub mod simulate_cmd;
pub mod sweep;
pub mod track_cmd;
pub mod tradeoff;
pub mod trapping;
pub mod validate_cmd;
pub mod xyplot;
