//! Physical ranges (issue "Bad input gets a clear error", class 3): what cannot be simulated is
//! refused with the numbers that say why; what is only unusual, or would run for over a day,
//! needs an explicit flag; what a drive file cannot hold (a step after its end) is refused,
//! and what a shaker cannot follow (an unplaced jump) is warned about.

use crate::common::{TINY_SCENE, kinkseg, refused, scratch, text};

fn scene(dir: &std::path::Path, name: &str, from: &str, to: &str) {
    assert!(TINY_SCENE.contains(from), "{from}");
    std::fs::write(dir.join(name), TINY_SCENE.replacen(from, to, 1)).unwrap();
}

/// a_max = 10⁹ g threw grains hundreds of km; r = 10⁶ ran. Both make the plate land grains
/// faster than the contact can hold (overlap past its limit): refused with the estimate.
#[test]
fn a_drive_the_contact_cannot_hold_is_refused() {
    let dir = scratch("bad-range-impossible");
    for (name, from, to, field) in [
        ("g.toml", "a_max_g = 3.0", "a_max_g = 1e9", "drive.a_max_g"),
        (
            "r.toml",
            "a_max_g = 3.0",
            "a_max_g = 3.0\nsub_ratio = 1e6",
            "r = 1000000",
        ),
    ] {
        scene(&dir, name, from, to);
        let out = kinkseg(
            &dir,
            &["simulate", "--scene", name, "--out", "o", "--allow-unusual"],
        );
        refused(&out, &[field, "overlap_limit", "m/s"]);
        assert!(!dir.join("o").exists());
    }
}

/// 25 g is unusual, not impossible: refused with the reason, run with --allow-unusual.
#[test]
fn an_unusual_drive_needs_the_flag() {
    let dir = scratch("bad-range-unusual");
    scene(&dir, "u.toml", "a_max_g = 3.0", "a_max_g = 25");
    let base = [
        "simulate", "--scene", "u.toml", "--out", "o", "--cycles", "0.05",
    ];
    let out = kinkseg(&dir, &base);
    refused(&out, &["a_max = 25 g", "over 20 g", "--allow-unusual"]);
    assert!(!dir.join("o").exists());
    let mut with = base.to_vec();
    with.extend(["--allow-unusual", "--threads", "1"]);
    let out = kinkseg(&dir, &with);
    assert!(out.status.success(), "{}", text(&out));
    // A sweep refuses such a point before it starts any.
    std::fs::write(
        dir.join("sw.toml"),
        "name = \"s\"\nscene = \"u.toml\"\ncycles = 1\n[[grid]]\nkey = \"a_max_g\"\nvalues = [3, 22]\n",
    )
    .unwrap();
    let out = kinkseg(&dir, &["sweep", "sw.toml", "--out", "sw"]);
    refused(&out, &["p001", "a_max = 22 g", "--allow-unusual"]);
    assert!(!dir.join("sw").exists());
}

/// A run estimated at over a day of production needs --allow-long.
#[test]
fn a_run_of_over_a_day_needs_the_flag() {
    let dir = scratch("bad-range-long");
    scene(&dir, "l.toml", "cycles = 4", "cycles = 1e9");
    let out = kinkseg(&dir, &["simulate", "--scene", "l.toml", "--out", "o"]);
    refused(&out, &["days of production", "--allow-long"]);
    assert!(!dir.join("o").exists());
}

fn drive(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    let mut v = vec!["drive", "--duration", "0.1"];
    v.extend(args);
    kinkseg(dir, &v)
}

/// `--amp 1e300` was written; `--freq 1e-300` reported clipping of "NaN of full scale" and
/// named volt flags that were not given; a step after the end was written without a word.
#[test]
fn drive_refuses_values_out_of_range_and_writes_nothing() {
    let dir = scratch("bad-range-drive");
    let out = drive(&dir, &["--freq", "60", "--amp", "1e300", "--out", "a.wav"]);
    refused(&out, &["A = 1.000e300 m", "--allow-unusual"]);
    let out = drive(
        &dir,
        &["--freq", "1e-300", "--a-max-g", "3", "--out", "b.wav"],
    );
    refused(&out, &["f = 1e-300 Hz", "A = inf m"]);
    assert!(!text(&out).contains("full scale"), "{}", text(&out));
    let out = drive(
        &dir,
        &[
            "--freq",
            "60",
            "--a-max-g",
            "3",
            "--dphi",
            "step:5,1",
            "--out",
            "c.wav",
        ],
    );
    refused(&out, &["t0 = 5 s", "the file's end (0.1 s)"]);
    let out = drive(
        &dir,
        &[
            "--freq",
            "60",
            "--a-max-g",
            "3",
            "--sub-ratio",
            "0.9",
            "--out",
            "d.wav",
        ],
    );
    refused(&out, &["r = 0.9", "--allow-unusual"]);
    let out = drive(
        &dir,
        &[
            "--freq",
            "60",
            "--a-max-g",
            "25",
            "--allow-unusual",
            "--out",
            "e.wav",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| !n.starts_with("e."))
        .collect();
    assert!(left.is_empty(), "refusals wrote {left:?}");
}

/// An unplaced jump moves the plate in one sample: written, with a warning that says how to
/// place it; none with --continuous-step.
#[test]
fn drive_warns_of_an_unplaced_jump() {
    let dir = scratch("bad-range-jump");
    let base = ["--freq", "60", "--a-max-g", "3", "--dphi", "step:0.05,1"];
    let mut a = base.to_vec();
    a.extend(["--out", "a.wav"]);
    let out = drive(&dir, &a);
    assert!(out.status.success(), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("warning") && err.contains("--continuous-step"),
        "{err}"
    );
    let mut b = base.to_vec();
    b.extend(["--continuous-step", "--out", "b.wav"]);
    let out = drive(&dir, &b);
    assert!(out.status.success(), "{}", text(&out));
    assert!(!String::from_utf8_lossy(&out.stderr).contains("warning"));
}

/// `analyze --flow-until` takes a time in s > 0, for a simulation folder only: a negative or
/// non-finite end is refused with the allowed range before any folder is read; on a track
/// folder the flag is refused by name (it has no flow to window).
#[test]
fn a_flow_window_that_cannot_be_is_refused() {
    let dir = scratch("bad-range-flow-until");
    for bad in ["-1", "0", "NaN", "inf"] {
        let flag = format!("--flow-until={bad}");
        let out = kinkseg(&dir, &["analyze", "nowhere", &flag]);
        refused(&out, &["--flow-until", "allowed: a time in s > 0"]);
    }
    std::fs::create_dir_all(dir.join("tracks")).unwrap();
    std::fs::write(dir.join("tracks/tracks.csv"), "frame,particle,x,y\n").unwrap();
    let out = kinkseg(&dir, &["analyze", "tracks", "--flow-until", "1"]);
    refused(
        &out,
        &["--flow-until is for a simulation folder", "track folder"],
    );
    assert!(!dir.join("tracks/analysis").exists());
}
