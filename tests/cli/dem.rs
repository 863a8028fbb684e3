//! `kinkseg validate` and `kinkseg bench dem` end to end: the table's shape and exit code, the
//! bench's machine-readable last line (and nothing after it on either stream), bad input.

use crate::common::{kinkseg, scratch, text};

#[test]
fn validate_quick_passes_and_prints_the_table() {
    let dir = scratch("validate-quick");
    let out = kinkseg(&dir, &["validate", "--quick"]);
    assert!(out.status.success(), "{}", text(&out));
    let stdout = String::from_utf8(out.stdout.clone()).unwrap();
    let mut lines = stdout.lines();
    let head: Vec<&str> = lines.next().unwrap().split_whitespace().collect();
    assert_eq!(head, ["check", "expected", "measured", "tolerance", "pass"]);
    assert!(!stdout.contains("FAIL"), "{stdout}");
    for must in [
        "head-on e=0.7",
        "grain-plate",
        "oblique",
        "lift-off",
        "inelastic ball",
        "determinism",
    ] {
        assert!(stdout.contains(must), "missing {must}:\n{stdout}");
    }
    let last = stdout.lines().last().unwrap();
    assert!(last.contains(" 0 fail") && last.contains("quick"), "{last}");
}

#[test]
fn bench_dem_last_line_is_machine_readable() {
    let dir = scratch("bench-mini");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_kinkseg"))
        .args([
            "bench",
            "dem",
            "--scene",
            "bench-mini",
            "--cycles",
            "0.05",
            "--threads",
            "2",
        ])
        .env("KINKSEG_CACHE", dir.join("cache"))
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    // Not a terminal: no progress bar, nothing at all on stderr.
    assert!(out.stderr.is_empty(), "{}", text(&out));
    let stdout = String::from_utf8(out.stdout.clone()).unwrap();
    assert!(stdout.ends_with('\n'));
    let last = stdout.lines().last().unwrap();
    let fields: Vec<&str> = last.split(' ').collect();
    assert_eq!(fields.len(), 3, "{last}");
    let rate: f64 = fields[0]
        .strip_prefix("particle_steps_per_s=")
        .unwrap()
        .parse()
        .unwrap();
    assert!(rate > 0.0 && rate.is_finite());
    assert_eq!(&fields[1..], ["threads=2", "grains=96"]);
    for stage in [
        "kick+drift",
        "neighbours",
        "pair forces",
        "gather+walls+kick",
        "guards",
    ] {
        assert!(stdout.contains(stage), "missing stage {stage}:\n{stdout}");
    }
    // The settled start was cached, and a second run reuses it.
    assert!(dir.join("cache/bench-mini-start-v1.txt").exists());
}

#[test]
fn bench_dem_refuses_unknown_scene_and_bad_cycles() {
    let dir = scratch("bench-bad");
    let out = kinkseg(&dir, &["bench", "dem", "--scene", "nope"]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("unknown scene `nope`") && err.contains("bench-layer"),
        "{err}"
    );
    let out = kinkseg(
        &dir,
        &["bench", "dem", "--scene", "bench-mini", "--cycles", "0"],
    );
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
}

#[test]
fn bench_dem_writes_the_lammps_scene() {
    let dir = scratch("bench-lammps");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_kinkseg"))
        .args(["bench", "dem", "--scene", "bench-mini", "--cycles", "0.1"])
        .arg("--write-lammps")
        .arg(dir.join("lmp"))
        .env("KINKSEG_CACHE", dir.join("cache"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    let data = std::fs::read_to_string(dir.join("lmp/start.data")).unwrap();
    assert!(data.contains("96 atoms") && data.contains("Atoms # sphere"));
    // The last atom's row: id 96, type 1, diameter 1 (the shared data-file writer's).
    let atom = data
        .lines()
        .find(|l| l.split_whitespace().count() == 10 && l.starts_with("96 1 "))
        .unwrap();
    assert_eq!(
        atom.split_whitespace()
            .nth(2)
            .unwrap()
            .parse::<f64>()
            .unwrap(),
        1.0
    );
    let params = std::fs::read_to_string(dir.join("lmp/params.lmp")).unwrap();
    // k_n of a unit pair (m_eff = 1/2) at e = 0.7, t_c = 0.005: 199 936; walls twice that.
    let var = |name: &str| -> f64 {
        let l = params
            .lines()
            .find(|l| l.starts_with(&format!("variable {name} ")))
            .unwrap();
        l.split_whitespace().nth(3).unwrap().parse().unwrap()
    };
    assert!((var("kn") - 199_936.4).abs() < 1.0);
    assert!((var("knw") / var("kn") - 2.0).abs() < 1e-12);
    assert!((var("gt") / var("gn") - 0.5).abs() < 1e-12);
    assert_eq!(var("steps"), 3483.0);
}
