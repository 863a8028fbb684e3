//! `kinkseg sweep SWEEP --out DIR --slurm`: a Slurm job array, one point per task.
//!
//! Writes `DIR/slurm/points.sbatch` (`#SBATCH --array=LIST[%M]` over the unfinished points,
//! each task running `kinkseg sweep run-point DIR $SLURM_ARRAY_TASK_ID --threads
//! $SLURM_CPUS_PER_TASK`) and `DIR/slurm/gather.sbatch` (`kinkseg sweep gather DIR`), then
//! submits the array with `sbatch --parsable` and the gather job with
//! `--dependency=afterany:JOBID`, printing both job ids (also appended to `DIR/slurm/jobs.txt`).
//! `--slurm-dry-run` only writes the scripts. Partition, time, memory, CPUs, account, the
//! number of tasks running at once and any other sbatch option go into the `#SBATCH` lines, so
//! a large sweep runs on a cluster without any change to kinkseg. The paths written are
//! absolute (the binary's and the folder's): the scripts are generated output.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Args;

use super::{State, Sweep, SweepArgs, state};
use crate::io::atomic::write_atomic;

/// The Slurm options of `kinkseg sweep`.
#[derive(Debug, Clone, Default, Args)]
pub struct SlurmArgs {
    /// Submit the points as a Slurm job array (sbatch) instead of running them here.
    #[arg(long, conflicts_with = "slurm_dry_run")]
    pub slurm: bool,
    /// Write the Slurm scripts (DIR/slurm/) without submitting them.
    #[arg(long)]
    pub slurm_dry_run: bool,
    /// `#SBATCH --partition`.
    #[arg(long, value_name = "NAME")]
    pub slurm_partition: Option<String>,
    /// `#SBATCH --time` per point (Slurm's formats: MM, HH:MM:SS, D-HH:MM, ...).
    #[arg(long, value_name = "TIME")]
    pub slurm_time: Option<String>,
    /// `#SBATCH --mem` per point (e.g. 4G).
    #[arg(long, value_name = "SIZE")]
    pub slurm_mem: Option<String>,
    /// `#SBATCH --cpus-per-task`: the threads of each point.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub slurm_cpus_per_task: usize,
    /// At most this many tasks running at once (`--array=...%N`).
    #[arg(long, value_name = "N")]
    pub slurm_max_running: Option<usize>,
    /// `#SBATCH --account`.
    #[arg(long, value_name = "NAME")]
    pub slurm_account: Option<String>,
    /// Any other sbatch option, as one word (`--qos=long`); repeatable.
    #[arg(long, value_name = "OPTION")]
    pub slurm_extra: Vec<String>,
    /// The kinkseg binary as the compute nodes see it (default: this one).
    #[arg(long, value_name = "PATH")]
    pub slurm_binary: Option<PathBuf>,
    /// Do not submit the gather job after the array.
    #[arg(long)]
    pub slurm_no_gather: bool,
}

/// Slurm's array list for sorted indices: `0-3,5,7-8`.
pub fn array_list(indices: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut k = 0;
    while k < indices.len() {
        let start = indices[k];
        let mut end = start;
        while k + 1 < indices.len() && indices[k + 1] == end + 1 {
            k += 1;
            end = indices[k];
        }
        parts.push(if end == start {
            start.to_string()
        } else {
            format!("{start}-{end}")
        });
        k += 1;
    }
    parts.join(",")
}

/// A word safe in a shell command and an `#SBATCH` line: no whitespace, quotes or shell
/// metacharacters.
fn check_word(
    option: &str,
    value: &str,
    allowed: &str,
    ok: impl Fn(char) -> bool,
) -> anyhow::Result<()> {
    if value.is_empty() || !value.chars().all(ok) {
        bail!("{option} {value:?}: {allowed}");
    }
    Ok(())
}

fn plain_path(c: char) -> bool {
    c.is_ascii_alphanumeric() || "/._-+@,=:".contains(c)
}

/// The scripts' text: (points.sbatch, gather.sbatch).
pub fn scripts(
    sweep: &Sweep,
    dir: &Path,
    exe: &Path,
    todo: &[usize],
    a: &SlurmArgs,
) -> anyhow::Result<(String, String)> {
    let (d, e) = (dir.display().to_string(), exe.display().to_string());
    check_word(
        "--out",
        &d,
        "for Slurm the folder's absolute path may hold only letters, digits and /._-+@,=:",
        plain_path,
    )?;
    check_word(
        "--slurm-binary",
        &e,
        "the binary's path may hold only letters, digits and /._-+@,=:",
        plain_path,
    )?;
    let name_ok = |c: char| c.is_ascii_alphanumeric() || "._-,".contains(c);
    if let Some(p) = &a.slurm_partition {
        check_word(
            "--slurm-partition",
            p,
            "letters, digits and ._-, only",
            name_ok,
        )?;
    }
    if let Some(p) = &a.slurm_account {
        check_word(
            "--slurm-account",
            p,
            "letters, digits and ._-, only",
            name_ok,
        )?;
    }
    if let Some(t) = &a.slurm_time {
        check_word(
            "--slurm-time",
            t,
            "Slurm's time formats: MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS",
            |c| c.is_ascii_digit() || c == ':' || c == '-',
        )?;
    }
    if let Some(m) = &a.slurm_mem {
        let digits = m.trim_end_matches(['K', 'M', 'G', 'T']);
        if digits.is_empty()
            || !digits.chars().all(|c| c.is_ascii_digit())
            || m.len() - digits.len() > 1
        {
            bail!("--slurm-mem {m:?}: a whole number with an optional K, M, G or T (4G, 16000M)");
        }
    }
    if a.slurm_cpus_per_task == 0 {
        bail!("--slurm-cpus-per-task 0: at least 1");
    }
    if a.slurm_max_running == Some(0) {
        bail!("--slurm-max-running 0: at least 1");
    }
    for x in &a.slurm_extra {
        if !x.starts_with("--")
            || x.chars()
                .any(|c| c.is_whitespace() || c == '\'' || c == '"')
        {
            bail!(
                "--slurm-extra {x:?}: one sbatch option as one word, starting with -- (e.g. --qos=long)"
            );
        }
    }
    let mut head = String::from("#!/bin/bash\n");
    let job = format!("kinkseg-{}", sweep.file.name);
    let mut common = Vec::new();
    if let Some(p) = &a.slurm_partition {
        common.push(format!("--partition={p}"));
    }
    if let Some(p) = &a.slurm_account {
        common.push(format!("--account={p}"));
    }
    common.extend(a.slurm_extra.iter().cloned());
    head.push_str(&format!(
        "# kinkseg sweep {}: {} points, one per array task; written by kinkseg {} (git {}).\n\
         # Submit with `sbatch {d}/slurm/points.sbatch`; gather with `kinkseg sweep gather {d}`.\n",
        sweep.file.name,
        sweep.points.len(),
        env!("CARGO_PKG_VERSION"),
        env!("KINKSEG_GIT_HASH"),
    ));
    let mut points = head.clone();
    let throttle = a
        .slurm_max_running
        .map_or(String::new(), |m| format!("%{m}"));
    let mut lines = vec![
        format!("--job-name={job}"),
        format!("--array={}{throttle}", array_list(todo)),
        format!("--output={d}/logs/slurm-%A_%a.out"),
        "--ntasks=1".to_string(),
        format!("--cpus-per-task={}", a.slurm_cpus_per_task),
    ];
    if let Some(t) = &a.slurm_time {
        lines.push(format!("--time={t}"));
    }
    if let Some(m) = &a.slurm_mem {
        lines.push(format!("--mem={m}"));
    }
    lines.extend(common.iter().cloned());
    for l in &lines {
        points.push_str(&format!("#SBATCH {l}\n"));
    }
    points.push_str(&format!(
        "set -euo pipefail\n\
         exec '{e}' sweep run-point '{d}' \"$SLURM_ARRAY_TASK_ID\" --threads \"${{SLURM_CPUS_PER_TASK:-{}}}\"\n",
        a.slurm_cpus_per_task
    ));
    let mut gather = head;
    let mut glines = vec![
        format!("--job-name={job}-gather"),
        format!("--output={d}/logs/slurm-gather-%j.out"),
        "--ntasks=1".to_string(),
        "--cpus-per-task=1".to_string(),
        "--time=00:30:00".to_string(),
    ];
    glines.extend(common);
    for l in &glines {
        gather.push_str(&format!("#SBATCH {l}\n"));
    }
    gather.push_str(&format!(
        "set -euo pipefail\nexec '{e}' sweep gather '{d}'\n"
    ));
    Ok((points, gather))
}

fn sbatch(args: &[&str]) -> anyhow::Result<String> {
    let out = std::process::Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .output()
        .map_err(|e| {
            anyhow::anyhow!(
                "cannot run sbatch ({e}): is Slurm installed here (Debian: apt-get install slurm-client)?"
            )
        })?;
    if !out.status.success() {
        bail!(
            "sbatch {} failed ({}): {}",
            args.join(" "),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    // `--parsable` prints `JOBID` or `JOBID;CLUSTER`.
    let text = String::from_utf8_lossy(&out.stdout);
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        bail!("sbatch printed {:?}, not a job id", text.trim());
    }
    Ok(id)
}

/// Writes the scripts for the unfinished points and submits them (unless a dry run).
pub fn run(sweep: &Sweep, out: &Path, args: &SweepArgs) -> anyhow::Result<()> {
    let a = &args.slurm;
    let dir = std::fs::canonicalize(out).with_context(|| format!("{}", out.display()))?;
    let exe = match &a.slurm_binary {
        Some(p) => p.clone(),
        None => std::fs::canonicalize(std::env::current_exe()?)?,
    };
    if !exe.is_absolute() {
        bail!("--slurm-binary {}: give an absolute path", exe.display());
    }
    let todo: Vec<usize> = sweep
        .points
        .iter()
        .filter(|p| match state(&dir, p) {
            State::Done => false,
            State::Failed(_) => args.retry_failed,
            _ => true,
        })
        .map(|p| p.index)
        .collect();
    if todo.is_empty() {
        println!(
            "sweep {}: every point is finished or failed (--retry-failed runs failed ones); gather with `kinkseg sweep gather {}`",
            sweep.file.name,
            dir.display()
        );
        return Ok(());
    }
    let (points, gather) = scripts(sweep, &dir, &exe, &todo, a)?;
    let sdir = dir.join("slurm");
    std::fs::create_dir_all(&sdir)?;
    let (pp, gp) = (sdir.join("points.sbatch"), sdir.join("gather.sbatch"));
    write_atomic(&pp, |w| Ok(w.write_all(points.as_bytes())?))?;
    write_atomic(&gp, |w| Ok(w.write_all(gather.as_bytes())?))?;
    println!(
        "wrote {} ({} of {} points: --array={}) and {}",
        pp.display(),
        todo.len(),
        sweep.points.len(),
        array_list(&todo),
        gp.display()
    );
    if a.slurm_dry_run {
        println!("dry run: submit with `sbatch {}`", pp.display());
        return Ok(());
    }
    let jid = sbatch(&[&pp.display().to_string()])?;
    let mut record = format!("points {jid}\n");
    println!("submitted job array {jid} ({} tasks)", todo.len());
    if !a.slurm_no_gather {
        let dep = format!("--dependency=afterany:{jid}");
        let gid = sbatch(&[&dep, &gp.display().to_string()])?;
        println!("submitted gather job {gid} (runs after {jid} ends)");
        record.push_str(&format!("gather {gid}\n"));
    }
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(sdir.join("jobs.txt"))?;
    f.write_all(record.as_bytes())?;
    println!("job id: {jid}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn array_lists_compress_runs() {
        assert_eq!(array_list(&[0, 1, 2, 3, 5, 7, 8]), "0-3,5,7-8");
        assert_eq!(array_list(&[4]), "4");
        assert_eq!(array_list(&[]), "");
    }
}
