//! `kinkseg kink-speed`: values split over two concurrent processes on one folder, then a run
//! without `--only` that reuses them both and writes the table.

use crate::common::{kinkseg, scratch, text};
use std::process::{Command, Stdio};

const TINY_KINK: &str = include_str!("../../data/fixtures/tiny-kink-scene.toml");

fn spawn(dir: &std::path::Path, only: &str) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_kinkseg"))
        .args(["kink-speed", "--scene", "tiny.toml", "--sub-ratio", "0.01"])
        .args([
            "--values", "2", "--cycles", "2", "--skip", "0", "--out", "ks",
        ])
        .args(["--only", only])
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("kinkseg runs")
}

#[test]
fn only_shares_a_folder_between_processes_and_a_full_run_reuses_them() {
    let dir = scratch("kink-speed-only");
    std::fs::write(dir.join("tiny.toml"), TINY_KINK).unwrap();
    let (a, b) = (spawn(&dir, "0"), spawn(&dir, "1"));
    for child in [a, b] {
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success(), "{}", text(&out));
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("no table written"),
            "{}",
            text(&out)
        );
    }
    for k in 0..2 {
        assert!(
            dir.join(format!("ks/dphi-{k}/run.toml")).exists(),
            "value {k} ran"
        );
    }
    assert!(
        !dir.join("ks/kink_speed.csv").exists(),
        "--only writes no table"
    );
    let out = kinkseg(
        &dir,
        &[
            "kink-speed",
            "--scene",
            "tiny.toml",
            "--sub-ratio",
            "0.01",
            "--values",
            "2",
            "--cycles",
            "2",
            "--skip",
            "0",
            "--out",
            "ks",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        err.matches("finished earlier, reusing").count(),
        2,
        "{}",
        text(&out)
    );
    let table = std::fs::read_to_string(dir.join("ks/kink_speed.csv")).unwrap();
    assert!(table.starts_with("dphi_rad,"), "{table}");
    assert_eq!(
        table.lines().count(),
        3,
        "a header and two values:\n{table}"
    );
}
