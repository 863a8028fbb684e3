//! A subcommand's typed arguments from the words a user would type (`["simulate", "--scene",
//! "demo"]`), for the orchestrators (`demo`, `kink-speed`, `sweep run-point`, `tradeoff
//! kinematic`) that run another command's step: the same clap definition and defaults as the
//! command line, without going back up to it, and one dispatcher ([`run`]) over the steps they
//! run.

use anyhow::Context;
use clap::{Args, FromArgMatches};

/// Parses `words` (the subcommand's name first) as `A`, the subcommand's arguments.
pub fn parse<A: Args + FromArgMatches>(words: &[&str]) -> anyhow::Result<A> {
    // The subcommand's name stands where a binary name would (clap skips it).
    words.first().context("no subcommand given")?;
    let cmd = A::augment_args(clap::Command::new("kinkseg"));
    let m = cmd
        .try_get_matches_from(words)
        .with_context(|| format!("`kinkseg {}`", words.join(" ")))?;
    A::from_arg_matches(&m).with_context(|| format!("`kinkseg {}`", words.join(" ")))
}

/// Runs the step `words` (`words[0]` the subcommand: drive, simulate, analyze, render, track or
/// compare), echoing it as `$ kinkseg …` on stderr.
pub fn run(words: &[&str]) -> anyhow::Result<()> {
    eprintln!("\n$ kinkseg {}", words.join(" "));
    let ran = match words.first().copied() {
        Some("drive") => super::drive::run(&parse(words)?),
        Some("simulate") => super::simulate::run(&parse(words)?),
        Some("analyze") => super::analyze::run(&parse(words)?),
        Some("render") => super::render::run(&parse(words)?),
        Some("track") => super::track::run(&parse(words)?),
        Some("compare") => super::compare::run(&parse(words)?),
        other => anyhow::bail!("not a step an orchestrator runs: {other:?}"),
    };
    ran.with_context(|| format!("step `kinkseg {}`", words.join(" ")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_subcommand_parses_with_its_defaults() {
        let a: super::super::analyze::AnalyzeArgs =
            parse(&["analyze", "sim", "--skip", "3"]).unwrap();
        assert_eq!((a.dir.to_str(), a.skip), (Some("sim"), 3));
        assert_eq!(a.m_per_px, None);
        assert!(parse::<super::super::analyze::AnalyzeArgs>(&["analyze", "--bogus"]).is_err());
        assert!(run(&["demo"]).is_err()); // not a step: the orchestrators run no orchestrator
    }
}
