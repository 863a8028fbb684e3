//! `kinkseg simulate` end to end on a tiny scene: the folder's files, refusal to overwrite,
//! and a run killed by SIGKILL then resumed from its last checkpoint giving the same files as a
//! run that went straight through (bit for bit).

use std::path::Path;
use std::process::Command;

use crate::common::{kinkseg, scratch, text};

const TINY: &str = include_str!("../../data/fixtures/tiny-scene.toml");

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn simulate_writes_its_folder_and_refuses_to_overwrite() {
    let dir = scratch("simulate");
    std::fs::write(dir.join("tiny.toml"), TINY).unwrap();
    let out = kinkseg(
        &dir,
        &[
            "simulate",
            "--scene",
            "tiny.toml",
            "--out",
            "run",
            "--cycles",
            "1",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    let run = dir.join("run");
    for f in [
        "scene.toml",
        "series.csv",
        "kinks.csv",
        "strobe.parquet",
        "checkpoint.bin",
        "run.toml",
    ] {
        assert!(run.join(f).exists(), "{f} missing");
    }
    let series = String::from_utf8(read(&run.join("series.csv"))).unwrap();
    assert!(series.starts_with("t_s,plate_z_m,com_z_m,kinetic_energy_j,max_overlap_m\n"));
    assert!(
        series.lines().count() > 20,
        "at least 20 samples per period"
    );
    let scene = String::from_utf8(read(&run.join("scene.toml"))).unwrap();
    assert!(
        scene.contains("git ") && scene.contains("steps_per_contact") && scene.contains("seed = 1"),
        "{scene}"
    );
    let again = kinkseg(&dir, &["simulate", "--scene", "tiny.toml", "--out", "run"]);
    assert!(
        !again.status.success() && String::from_utf8_lossy(&again.stderr).contains("--resume"),
        "{}",
        text(&again)
    );
    let bad = kinkseg(&dir, &["simulate", "--scene", "nowhere", "--out", "x"]);
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("demo"),
        "{}",
        text(&bad)
    );
    std::fs::write(
        dir.join("typo.toml"),
        TINY.replace("depth = 3", "depht = 3"),
    )
    .unwrap();
    let typo = kinkseg(&dir, &["simulate", "--scene", "typo.toml", "--out", "y"]);
    assert!(
        String::from_utf8_lossy(&typo.stderr).contains("depht"),
        "{}",
        text(&typo)
    );
}

#[test]
fn sigkill_then_resume_matches_a_straight_run() {
    let dir = scratch("resume");
    std::fs::write(dir.join("tiny.toml"), TINY).unwrap();
    let straight = kinkseg(
        &dir,
        &[
            "simulate",
            "--scene",
            "tiny.toml",
            "--out",
            "straight",
            "--threads",
            "2",
        ],
    );
    assert!(straight.status.success(), "{}", text(&straight));
    // Start the same run, kill it once a checkpoint exists (mid-run), resume with 1 thread.
    let mut child = Command::new(env!("CARGO_BIN_EXE_kinkseg"))
        .args([
            "simulate",
            "--scene",
            "tiny.toml",
            "--out",
            "cut",
            "--threads",
            "1",
        ])
        .current_dir(&dir)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let ckpt = dir.join("cut/checkpoint.bin");
    let t0 = std::time::Instant::now();
    while !ckpt.exists() && t0.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    let status = child.wait().unwrap();
    if status.success() {
        eprintln!(
            "the run finished before it could be killed; the resume below continues a finished run's last checkpoint"
        );
    }
    let resumed = kinkseg(&dir, &["simulate", "--resume", "cut"]);
    assert!(resumed.status.success(), "{}", text(&resumed));
    for f in ["series.csv", "kinks.csv", "strobe.parquet"] {
        assert!(
            read(&dir.join("straight").join(f)) == read(&dir.join("cut").join(f)),
            "{f} differs after SIGKILL + resume"
        );
    }
}

/// `--resume DIR --cycles C` ends an unfinished run at C cycles: a 4-cycle run killed after its
/// first checkpoint and resumed with `--cycles 2` writes the same series, kinks and strobes as a
/// straight 2-cycle run, byte for byte; its scene.toml says so. Fewer cycles than the
/// checkpoint has run are refused, naming the count.
#[test]
fn resume_with_cycles_ends_the_run_there() {
    let dir = scratch("resume-cycles");
    std::fs::write(dir.join("tiny.toml"), TINY).unwrap();
    let straight = kinkseg(
        &dir,
        &[
            "simulate",
            "--scene",
            "tiny.toml",
            "--out",
            "two",
            "--cycles",
            "2",
        ],
    );
    assert!(straight.status.success(), "{}", text(&straight));
    let mut child = Command::new(env!("CARGO_BIN_EXE_kinkseg"))
        .args([
            "simulate",
            "--scene",
            "tiny.toml",
            "--out",
            "cut",
            "--threads",
            "1",
        ])
        .current_dir(&dir)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let ckpt = dir.join("cut/checkpoint.bin");
    let t0 = std::time::Instant::now();
    while !ckpt.exists() && t0.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    child.kill().unwrap();
    assert!(
        !child.wait().unwrap().success(),
        "the run finished before it could be killed"
    );
    let short = kinkseg(&dir, &["simulate", "--resume", "cut", "--cycles", "0.25"]);
    assert!(!short.status.success(), "{}", text(&short));
    assert!(
        text(&short).contains("--cycles 0.25") && text(&short).contains("already"),
        "{}",
        text(&short)
    );
    let resumed = kinkseg(&dir, &["simulate", "--resume", "cut", "--cycles", "2"]);
    assert!(resumed.status.success(), "{}", text(&resumed));
    for f in ["series.csv", "kinks.csv", "strobe.parquet"] {
        assert!(
            read(&dir.join("two").join(f)) == read(&dir.join("cut").join(f)),
            "{f} differs from the straight 2-cycle run"
        );
    }
    let scene = String::from_utf8(read(&dir.join("cut/scene.toml"))).unwrap();
    assert!(
        scene.contains("\ncycles = 2\n") && scene.contains("began with 4"),
        "{scene}"
    );
}

/// `--resume DIR --cycles C` above a finished run's count extends it: a 1-cycle run extended to
/// 2 writes the same series, kinks and strobes as a straight 2-cycle run, byte for byte, and
/// finishes again (run.toml back, the spool gone); a plain `--resume` of a finished run says
/// how to extend it.
#[test]
fn resume_with_more_cycles_extends_a_finished_run() {
    let dir = scratch("extend-finished");
    std::fs::write(dir.join("tiny.toml"), TINY).unwrap();
    for (out, cycles) in [("two", "2"), ("one", "1")] {
        let run = kinkseg(
            &dir,
            &[
                "simulate",
                "--scene",
                "tiny.toml",
                "--out",
                out,
                "--cycles",
                cycles,
            ],
        );
        assert!(run.status.success(), "{}", text(&run));
    }
    let plain = kinkseg(&dir, &["simulate", "--resume", "one"]);
    assert!(
        plain.status.success() && text(&plain).contains("--cycles above its 1"),
        "{}",
        text(&plain)
    );
    let extended = kinkseg(&dir, &["simulate", "--resume", "one", "--cycles", "2"]);
    assert!(extended.status.success(), "{}", text(&extended));
    assert!(text(&extended).contains("extending"), "{}", text(&extended));
    for f in ["series.csv", "kinks.csv", "strobe.parquet"] {
        assert!(
            read(&dir.join("two").join(f)) == read(&dir.join("one").join(f)),
            "{f} differs from the straight 2-cycle run"
        );
    }
    assert!(dir.join("one/run.toml").is_file());
    assert!(!dir.join("one/strobe.spool").exists());
    let scene = String::from_utf8(read(&dir.join("one/scene.toml"))).unwrap();
    assert!(
        scene.contains("\ncycles = 2\n") && scene.contains("began with 1"),
        "{scene}"
    );
}

/// The steering scene (48 σ × 6 σ, depth 5: 1,440 grains) without its subharmonic (r = 0:
/// the kink has no preferred side), with the strobe at `phase` rad: the slow checks below.
fn still_kink_scene(phase: f64, cycles: u32) -> String {
    let base = include_str!("../../data/scenes/kink-steer.toml");
    let s = base
        .replace("sub_ratio = 0.1", "sub_ratio = 0.0")
        .replace("cycles = 16", &format!("cycles = {cycles}"))
        .replace(
            "strobe_every_periods = 1",
            &format!("strobe_every_periods = 1\nstrobe_phase_rad = {phase}"),
        );
    assert!(s.contains("sub_ratio = 0.0") && s.contains("ly_m = 0.00099"));
    s
}

fn analysis(dir: &Path) -> serde_json::Value {
    let p = dir.join("analysis/analysis.json");
    serde_json::from_str(&String::from_utf8(read(&p)).unwrap()).unwrap()
}

/// The |u|² zone rule does not depend on the strobe phase, and a still kink does not drift.
/// The same run (the trajectory does not depend on when it is strobed) strobed at phase 0 and
/// at 2.2 rad (0.35 T: one domain landed, the other in flight) gives zone widths that agree
/// within 2 combined standard errors plus one σ (a systematic allowance); and
/// over the run the kink drifts by under a quarter of the zone width (the paper-fig2 check of
/// issue 4 on a cheaper scene). Measured with the rule before 2026-12-24 (the grains' own
/// |u|²): 14.0 ± 1.1 σ at phase 0, 13.0 ± 1.1 σ at 2.2 rad,
/// drifts 0.06 and −0.03 mm (the lab-z rule gave 7.0 ± 1.6 σ and 4.0 σ on the same runs);
/// with the mean-field rule (2026-12-24): 19.1 ± 1.4 σ and 16.2 ± 2.3 σ, drifts ±0.06 mm.
/// Slow (two 24-period runs of 1,440 grains: 17 min at a load average of 23 on 2 cores):
/// `cargo test --release --test cli -- --ignored zone_width_does_not_depend`.
#[test]
#[ignore = "slow: two DEM runs"]
fn zone_width_does_not_depend_on_the_strobe_phase() {
    let dir = scratch("zone-phase");
    let mut widths = Vec::new();
    for (name, phase) in [("phase0", 0.0), ("phase2.2", 2.2)] {
        std::fs::write(
            dir.join(format!("{name}.toml")),
            still_kink_scene(phase, 24),
        )
        .unwrap();
        let sim = kinkseg(
            &dir,
            &[
                "simulate",
                "--scene",
                &format!("{name}.toml"),
                "--out",
                name,
            ],
        );
        assert!(sim.status.success(), "{}", text(&sim));
        // The detector's first two windows after seeding are off (they hold more than 2T).
        let an = kinkseg(&dir, &["analyze", name, "--skip", "4"]);
        assert!(an.status.success(), "{}", text(&an));
        let a = analysis(&dir.join(name));
        let f = |k: &str| a[k].as_f64().unwrap_or(f64::NAN);
        let (w, e, drift) = (f("zone_width_m"), f("zone_width_err_m"), f("kink_drift_m"));
        eprintln!(
            "{name}: zone {:.3} ± {:.3} mm, kink drift {:.3} mm",
            w * 1e3,
            e * 1e3,
            drift * 1e3
        );
        assert!(w > 0.0 && e.is_finite(), "{a}");
        assert!(
            drift.abs() < 0.25 * w,
            "{name}: the kink drifted {drift} m, not ≪ the zone width {w} m"
        );
        widths.push((w, e));
    }
    let sigma = 165e-6;
    let ((w0, e0), (w1, e1)) = (widths[0], widths[1]);
    assert!(
        (w0 - w1).abs() <= 2.0 * e0.hypot(e1) + sigma,
        "zone width {w0} ± {e0} m at phase 0 vs {w1} ± {e1} m at 2.2 rad"
    );
}
