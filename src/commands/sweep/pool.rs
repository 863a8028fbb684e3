//! The local pool of `kinkseg sweep SWEEP --out DIR` and `kinkseg sweep run-point DIR INDEX`.
//!
//! The pool runs up to `--jobs` points at once, each as a process of this binary
//! (`run-point`, through `std::env::current_exe`) with its output in `DIR/logs/NAME.log`, with
//! one progress bar over the points. SIGINT/SIGTERM stop it from starting more points and are
//! passed on to the running ones, which write a checkpoint (a rerun resumes them).
//!
//! `run-point` is simulate + analyze through the same command lines a user types:
//! `simulate --scene DIR/scenes/NAME.toml --out DIR/NAME --deposits DIR/deposits` (or
//! `simulate --resume DIR/NAME` when a checkpoint is there, nothing when the simulation has
//! finished), then `analyze DIR/NAME --skip S`. A failure is written to `DIR/logs/NAME.failed`.
//! The points of one seed and box settle one deposit between them (`DIR/deposits/`,
//! [`kinkseg_sim::scene::deposit`]): the first point to need it settles it (two that start
//! together both do, and the second keeps the first's file), the rest read it.

use std::io::Write as _;
use std::os::unix::process::ExitStatusExt as _;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};

use super::{State, SweepArgs, failed_marker, load_dir, point_dir, state};
use crate::io::atomic::write_atomic;

fn step(words: &[String]) -> anyhow::Result<()> {
    let words: Vec<&str> = words.iter().map(String::as_str).collect();
    crate::commands::words::run(&words)
}

fn path_arg(p: &Path) -> String {
    p.display().to_string()
}

/// Runs point `index` of the sweep in `dir` (see the module docs).
pub fn run_point(dir: &Path, index: usize, threads: Option<usize>) -> anyhow::Result<()> {
    let sweep = load_dir(dir)?;
    let Some(p) = sweep.points.get(index) else {
        bail!(
            "{}: point {index} does not exist (the sweep has {} points, 0…{})",
            dir.display(),
            sweep.points.len(),
            sweep.points.len().saturating_sub(1)
        );
    };
    let pd = point_dir(dir, p);
    if state(dir, p) == State::Done {
        println!("{}: already finished", p.name);
        return Ok(());
    }
    let marker = failed_marker(dir, p);
    std::fs::create_dir_all(dir.join("logs"))?;
    if marker.exists() {
        std::fs::remove_file(&marker)?;
    }
    eprintln!(
        "point {} of {}: {}",
        index,
        sweep.points.len(),
        p.values
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let threads: Vec<String> = threads
        .map(|t| vec!["--threads".to_string(), t.to_string()])
        .unwrap_or_default();
    let result = (|| -> anyhow::Result<()> {
        if pd.join("run.toml").is_file() {
            eprintln!("simulation finished already; analysing");
        } else if pd.join("checkpoint.bin").is_file() {
            let mut w = vec!["simulate".into(), "--resume".into(), path_arg(&pd)];
            w.extend(threads.iter().cloned());
            step(&w)?;
        } else {
            let scene_path = dir.join("scenes").join(format!("{}.toml", p.name));
            std::fs::create_dir_all(dir.join("scenes"))?;
            let text = format!(
                "# scene of sweep point {} ({}), written by kinkseg sweep\n{}",
                p.name,
                sweep.file.name,
                toml::to_string(&p.scene)?
            );
            write_atomic(&scene_path, |w| Ok(w.write_all(text.as_bytes())?))?;
            // --force: a folder left by a run stopped during preparation holds no checkpoint.
            let mut w = vec![
                "simulate".into(),
                "--scene".into(),
                path_arg(&scene_path),
                "--out".into(),
                path_arg(&pd),
                "--force".into(),
                // One settled deposit per seed and box, shared by the points (its module docs).
                "--deposits".into(),
                path_arg(&dir.join("deposits")),
            ];
            w.extend(threads.iter().cloned());
            step(&w)?;
        }
        step(&[
            "analyze".into(),
            path_arg(&pd),
            "--skip".into(),
            sweep.file.skip_strobes.to_string(),
        ])?;
        for (keep, f) in [
            (sweep.file.output.keep_strobe, "strobe.parquet"),
            (sweep.file.output.keep_checkpoint, "checkpoint.bin"),
        ] {
            if !keep && pd.join(f).exists() {
                std::fs::remove_file(pd.join(f))?;
            }
        }
        Ok(())
    })();
    if let Err(e) = &result {
        // Paths relative to the sweep folder, so that sweep.csv names no machine's folders.
        let text = format!("{e:#}\n").replace(&format!("{}/", dir.display()), "DIR/");
        write_atomic(&marker, |w| Ok(w.write_all(text.as_bytes())?))?;
    }
    result.with_context(|| format!("sweep point {} ({})", p.name, dir.display()))
}

/// What became of one point in a local run.
#[derive(Debug, Clone)]
enum Outcome {
    Ran,
    Failed(String),
    Interrupted,
}

/// Runs the unfinished points of `sweep` in `out` on the local pool, then gathers.
pub fn run_local(sweep: &super::Sweep, out: &Path, args: &SweepArgs) -> anyhow::Result<()> {
    let states: Vec<State> = sweep.points.iter().map(|p| state(out, p)).collect();
    let done = states.iter().filter(|s| **s == State::Done).count();
    let failed_before: Vec<&str> = sweep
        .points
        .iter()
        .zip(&states)
        .filter(|(_, s)| matches!(s, State::Failed(_)))
        .map(|(p, _)| p.name.as_str())
        .collect();
    let todo: Vec<usize> = states
        .iter()
        .enumerate()
        .filter(|(_, s)| match s {
            State::Done => false,
            State::Failed(_) => args.retry_failed,
            _ => true,
        })
        .map(|(i, _)| i)
        .collect();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let (jobs, threads) = match (args.jobs, args.threads) {
        (Some(j), Some(t)) => (j, t),
        (Some(j), None) => (j, (cores / j.max(1)).max(1)),
        (None, Some(t)) => ((cores / t.max(1)).max(1), t),
        (None, None) => (cores, 1),
    };
    if jobs == 0 || threads == 0 {
        bail!("--jobs and --threads must be at least 1");
    }
    let jobs = jobs.min(todo.len()).max(1);
    eprintln!(
        "sweep {}: {} points, {} finished, {} to run ({} at a time, {} thread{} each){}",
        sweep.file.name,
        sweep.points.len(),
        done,
        todo.len(),
        jobs,
        threads,
        if threads == 1 { "" } else { "s" },
        if failed_before.is_empty() || args.retry_failed {
            String::new()
        } else {
            format!(
                "; {} failed before, skipped (--retry-failed runs them): {}",
                failed_before.len(),
                failed_before.join(", ")
            )
        }
    );
    let exe = std::env::current_exe().context("finding the kinkseg binary")?;
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))?;
    }
    let bar = ProgressBar::new(sweep.points.len() as u64);
    bar.set_style(ProgressStyle::with_template(
        "sweep {bar:40} {pos}/{len} points {msg} [{elapsed_precise}, eta {eta}]",
    )?);
    bar.set_position(done as u64);
    let next = AtomicUsize::new(0);
    let outcomes: Mutex<Vec<(usize, Outcome, f64)>> = Mutex::new(Vec::new());
    let running: Mutex<Vec<String>> = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| {
                loop {
                    if stop.load(Ordering::SeqCst) {
                        break;
                    }
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    let Some(&i) = todo.get(k) else { break };
                    let p = &sweep.points[i];
                    running.lock().expect("lock").push(p.name.clone());
                    bar.set_message(running.lock().expect("lock").join(" "));
                    let started = Instant::now();
                    let outcome = spawn_point(&exe, out, i, threads, &stop, &p.name);
                    running.lock().expect("lock").retain(|n| n != &p.name);
                    bar.set_message(running.lock().expect("lock").join(" "));
                    if !matches!(outcome, Outcome::Interrupted) {
                        bar.inc(1);
                    }
                    outcomes.lock().expect("lock").push((
                        i,
                        outcome,
                        started.elapsed().as_secs_f64(),
                    ));
                }
            });
        }
    });
    bar.finish_and_clear();
    let mut outcomes = outcomes.into_inner().expect("lock");
    outcomes.sort_by_key(|o| o.0);
    let mut failed = Vec::new();
    let mut interrupted = 0;
    for (i, o, secs) in &outcomes {
        let p = &sweep.points[*i];
        match o {
            Outcome::Ran => eprintln!("  {} finished in {:.0} s", p.name, secs),
            Outcome::Failed(why) => {
                eprintln!(
                    "  {} FAILED after {:.0} s: {why} (log: {})",
                    p.name,
                    secs,
                    out.join("logs").join(format!("{}.log", p.name)).display()
                );
                failed.push(p.name.clone());
            }
            Outcome::Interrupted => interrupted += 1,
        }
    }
    if stop.load(Ordering::SeqCst) || interrupted > 0 {
        bail!(
            "interrupted ({interrupted} point(s) stopped at a checkpoint): rerun `kinkseg sweep {} --out {}` to resume",
            args.sweep.as_deref().map_or(String::new(), path_arg),
            out.display()
        );
    }
    if !args.no_gather {
        super::gather::run(out)?;
    }
    if !failed.is_empty() {
        bail!(
            "{} point(s) failed: {} (errors in {}/logs/NAME.failed)",
            failed.len(),
            failed.join(", "),
            out.display()
        );
    }
    Ok(())
}

/// Runs `exe sweep run-point out i` with its output appended to the point's log; passes a stop
/// request on as SIGTERM (the simulation writes a checkpoint and exits with 130).
fn spawn_point(
    exe: &Path,
    out: &Path,
    i: usize,
    threads: usize,
    stop: &AtomicBool,
    name: &str,
) -> Outcome {
    let log_path = out.join("logs").join(format!("{name}.log"));
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log_path);
    let mut log = match log {
        Ok(f) => f,
        Err(e) => return Outcome::Failed(format!("{}: {e}", log_path.display())),
    };
    let since = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let _ = writeln!(
        log,
        "== kinkseg sweep run-point {} {i} --threads {threads} (unix time {since})",
        out.display()
    );
    let (Ok(o), Ok(e)) = (log.try_clone(), log.try_clone()) else {
        return Outcome::Failed("cannot share the log file".into());
    };
    let child = Command::new(exe)
        .args(["sweep", "run-point"])
        .arg(out)
        .arg(i.to_string())
        .args(["--threads", &threads.to_string()])
        .stdin(Stdio::null())
        .stdout(o)
        .stderr(e)
        .spawn();
    let mut child = match child {
        Ok(c) => c,
        Err(e) => return Outcome::Failed(format!("cannot start {}: {e}", exe.display())),
    };
    let mut forwarded = false;
    loop {
        match child.try_wait() {
            Ok(Some(status)) => {
                return match status.code() {
                    Some(0) => Outcome::Ran,
                    Some(130) => Outcome::Interrupted,
                    _ if stop.load(Ordering::SeqCst) => Outcome::Interrupted,
                    code => {
                        let why = std::fs::read_to_string(
                            out.join("logs").join(format!("{name}.failed")),
                        )
                        .ok()
                        .and_then(|t| t.lines().next().map(str::to_string))
                        .unwrap_or_else(|| match (code, status.signal()) {
                            (_, Some(sig)) => format!("killed by signal {sig}"),
                            (c, None) => format!("exit status {c:?}"),
                        });
                        Outcome::Failed(why)
                    }
                };
            }
            Ok(None) => {}
            Err(e) => return Outcome::Failed(format!("waiting for the point: {e}")),
        }
        if stop.load(Ordering::SeqCst) && !forwarded {
            // The point's own handler writes a checkpoint on SIGTERM.
            let _ = Command::new("kill")
                .args(["-TERM", &child.id().to_string()])
                .status();
            forwarded = true;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}
