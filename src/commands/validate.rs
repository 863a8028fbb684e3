//! `kinkseg validate`: runs the DEM's known-answer checks ([`kinkseg_sim::validate`], docs/engine.md, "Validation")
//! and prints them as a table (check, expected, measured, tolerance, pass). Exit code 1 if any
//! check fails. `--quick` runs a subset in well under a minute.

use std::io::{IsTerminal, Write};

use anyhow::bail;
use clap::Args;
use kinkseg_sim::validate::{Verdict, format_table, run_all};

/// Arguments of `kinkseg validate`.
#[derive(Debug, Clone, Args)]
pub struct ValidateArgs {
    /// Run the quick subset (under a minute) instead of the full set (a few minutes).
    #[arg(long)]
    pub quick: bool,
}

/// Runs the checks, prints the table, fails if any row failed.
pub fn run(args: &ValidateArgs) -> anyhow::Result<()> {
    let tty = std::io::stderr().is_terminal();
    let t0 = std::time::Instant::now();
    let rows = run_all(args.quick, |name| {
        if tty {
            eprintln!("running: {name}");
        }
    });
    let mut out = std::io::stdout().lock();
    write!(out, "{}", format_table(&rows))?;
    let count = |v: Verdict| rows.iter().filter(|r| r.verdict == v).count();
    let (pass, fail, info) = (
        count(Verdict::Pass),
        count(Verdict::Fail),
        count(Verdict::Info),
    );
    writeln!(
        out,
        "{} checks: {pass} pass, {fail} fail, {info} reported ({}, {:.1} s)",
        rows.len(),
        if args.quick { "quick" } else { "full" },
        t0.elapsed().as_secs_f64()
    )?;
    out.flush()?;
    if fail > 0 {
        bail!("{fail} validation check(s) failed (rows marked FAIL above)");
    }
    Ok(())
}
