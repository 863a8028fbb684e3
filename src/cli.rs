//! The command line (clap derive): one subcommand per job, each handled by its own module.

use clap::{Parser, Subcommand};

/// kinkseg: kinks, convection rolls and trapped large grains in vertically oscillated granular
/// layers. SI units on the command line and in files.
#[derive(Debug, Parser)]
#[command(name = "kinkseg", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands (README.md, "Commands").
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Write plate-drive files (WAV, CSV, Keysight .arb) from f and one of A, a_max, V_max,
    /// with a Δφ(t) program.
    Drive(crate::commands::drive::DriveArgs),
    /// Measure what the shaker did from a recording of the plate: delivered Γ, r, Δφ(t),
    /// distortion, and with --played the shaker's transfer and its correction.
    DriveCheck(crate::commands::drive_check::DriveCheckArgs),
    /// Run the DEM's known-answer physics checks and print them as a table (docs/engine.md, "Validation").
    Validate(crate::commands::validate::ValidateArgs),
    /// Throughput on fixed scenes; the last line is machine-readable.
    Bench(crate::commands::bench::BenchArgs),
    /// Run a DEM scene into a simulation folder (or --resume one).
    Simulate(crate::commands::simulate::SimulateArgs),
    /// The whole chain on the embedded default scene, ending in report.html.
    Demo(crate::commands::demo::DemoArgs),
    /// Analyse a simulation folder (u-field and rolls, |u|² profile, zone width) or a track
    /// folder (trapping of large grains by the kink).
    Analyze(crate::commands::analyze::AnalyzeArgs),
    /// Compare measured (a track folder) with simulated (a simulation or a sweep) trapping.
    Compare(crate::commands::compare::CompareArgs),
    /// Measure the kink's speed against a constant Δφ with the DEM (the steering law).
    KinkSpeed(crate::commands::kink_speed::KinkSpeedArgs),
    /// Render synthetic top-view frames with ground truth from a kinematic scene (or a DEM run).
    Render(crate::commands::render::RenderArgs),
    /// Write a lab's camera.toml beside its frames: the scale, frame interval, strobe phase and
    /// parity, each with where it came from.
    Calibrate(crate::commands::calibrate::CalibrateArgs),
    /// Locate and link grains and find kink lines in frames (folder, glob, multi-page TIFF,
    /// .cine, video).
    Track(crate::commands::track::TrackArgs),
    /// A grid of scenes (e.g. a_max × f) run locally or as a Slurm job array, then gathered.
    Sweep(crate::commands::sweep::SweepArgs),
    /// Speed against accuracy: each knob's cost and error measured against a reference run.
    Tradeoff(crate::commands::tradeoff::TradeoffArgs),
    /// Write a scene, prepared by kinkseg, as a LAMMPS deck (past one machine: MPI, Slurm).
    Export(crate::commands::export::ExportArgs),
    /// Read a LAMMPS run of an exported deck back into a simulation folder.
    Import(crate::commands::import::ImportArgs),
}

/// Runs one parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Drive(args) => crate::commands::drive::run(&args),
        Command::DriveCheck(args) => crate::commands::drive_check::run(&args),
        Command::Validate(args) => crate::commands::validate::run(&args),
        Command::Bench(args) => crate::commands::bench::run(&args),
        Command::Render(args) => crate::commands::render::run(&args),
        Command::Simulate(args) => crate::commands::simulate::run(&args),
        Command::Analyze(args) => crate::commands::analyze::run(&args),
        Command::Compare(args) => crate::commands::compare::run(&args),
        Command::Demo(args) => crate::commands::demo::run(&args),
        Command::KinkSpeed(args) => crate::commands::kink_speed::run(&args),
        Command::Calibrate(args) => crate::commands::calibrate::run(&args),
        Command::Track(args) => crate::commands::track::run(&args),
        Command::Sweep(args) => crate::commands::sweep::run(&args),
        Command::Tradeoff(args) => crate::commands::tradeoff::run(&args),
        Command::Export(args) => crate::commands::export::run(&args),
        Command::Import(args) => crate::commands::import::run(&args),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_is_consistent() {
        Cli::command().debug_assert();
    }
}
