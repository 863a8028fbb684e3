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
    Drive(crate::drive_cmd::DriveArgs),
    /// Run the DEM's known-answer physics checks and print them as a table (docs/engine.md, "Validation").
    Validate(crate::validate_cmd::ValidateArgs),
    /// Throughput on fixed scenes; the last line is machine-readable.
    Bench(crate::bench_cmd::BenchArgs),
    /// Run a DEM scene into a simulation folder (or --resume one).
    Simulate(crate::simulate_cmd::SimulateArgs),
    /// The whole chain on the embedded default scene, ending in report.html.
    Demo(crate::demo_cmd::DemoArgs),
    /// Analyse a simulation folder (u-field and rolls, |u|² profile, zone width) or a track
    /// folder (trapping of large grains by the kink).
    Analyze(crate::analyze_sim::AnalyzeArgs),
    /// Compare measured (a track folder) with simulated (a simulation or a sweep) trapping.
    Compare(crate::compare_cmd::CompareArgs),
    /// Measure the kink's speed against a constant Δφ with the DEM (the steering law).
    KinkSpeed(crate::kink_speed::KinkSpeedArgs),
    /// Render synthetic top-view frames with ground truth from a kinematic scene (or a DEM run).
    Render(crate::render_cmd::RenderArgs),
    /// Locate and link grains and find kink lines in frames (folder, glob, multi-page TIFF,
    /// .cine, video).
    Track(crate::track_cmd::TrackArgs),
    /// A grid of scenes (e.g. a_max × f) run locally or as a Slurm job array, then gathered.
    Sweep(crate::sweep::SweepArgs),
    /// Speed against accuracy: each knob's cost and error measured against a reference run.
    Tradeoff(crate::tradeoff::TradeoffArgs),
}

/// Runs one parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Drive(args) => crate::drive_cmd::run(&args),
        Command::Validate(args) => crate::validate_cmd::run(&args),
        Command::Bench(args) => crate::bench_cmd::run(&args),
        Command::Render(args) => crate::render_cmd::run(&args),
        Command::Simulate(args) => crate::simulate_cmd::run(&args),
        Command::Analyze(args) => crate::analyze_sim::run(&args),
        Command::Compare(args) => crate::compare_cmd::run(&args),
        Command::Demo(args) => crate::demo_cmd::run(&args),
        Command::KinkSpeed(args) => crate::kink_speed::run(&args),
        Command::Track(args) => crate::track_cmd::run(&args),
        Command::Sweep(args) => crate::sweep::run(&args),
        Command::Tradeoff(args) => crate::tradeoff::run(&args),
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
