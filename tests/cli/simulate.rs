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
