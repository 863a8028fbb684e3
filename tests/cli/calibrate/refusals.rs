//! `kinkseg calibrate`'s refusals: a camera.toml it did not write, its own without --force,
//! and bad input, each refused before anything is written, naming the flag, the value and what
//! is allowed.

use super::{frames, ok};
use crate::common::{kinkseg, refused, scratch};

/// camera.toml files calibrate did not write are never replaced; its own only with --force;
/// --dry-run writes nothing.
#[test]
fn only_its_own_camera_toml_is_replaced() {
    let dir = scratch("calibrate-owner");
    let (_, lab) = frames(&dir);
    let args = [
        "calibrate",
        "lab",
        "--m-per-px",
        "8.25e-5",
        "--frame-rate",
        "46",
        "--freq",
        "92",
    ];
    let dry = ok(&dir, &[&args[..], &["--dry-run"]].concat());
    assert!(dry.contains("m_per_px = 0.0000825\n"), "{dry}");
    assert!(!lab.join("camera.toml").exists());
    ok(&dir, &args);
    refused(
        &kinkseg(&dir, &args),
        &["written by an earlier kinkseg calibrate", "--force"],
    );
    ok(&dir, &[&args[..], &["--force"]].concat());
    // A render's camera.toml (listed in its manifest): refused even with --force.
    let before = std::fs::read(dir.join("fr/camera.toml")).unwrap();
    let mut render = args.to_vec();
    render[1] = "fr";
    render.push("--force");
    refused(
        &kinkseg(&dir, &render),
        &["fr/camera.toml", "kinkseg render", "refusing"],
    );
    assert_eq!(std::fs::read(dir.join("fr/camera.toml")).unwrap(), before);
    // A hand-written one.
    std::fs::write(lab.join("camera.toml"), "m_per_px = 1e-4\n").unwrap();
    refused(
        &kinkseg(&dir, &[&args[..], &["--force"]].concat()),
        &["not written by kinkseg calibrate", "by hand"],
    );
    assert_eq!(
        std::fs::read_to_string(lab.join("camera.toml")).unwrap(),
        "m_per_px = 1e-4\n"
    );
}

/// Bad input: refused with the flag, the value and what is allowed; nothing written.
#[test]
fn bad_input_is_refused_before_anything_is_written() {
    let dir = scratch("calibrate-bad");
    let (_, lab) = frames(&dir);
    let base = ["calibrate", "lab", "--frame-rate", "46", "--freq", "92"];
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec![],
            vec!["no scale", "--points", "--wall-columns", "--find-walls"],
        ),
        (
            vec!["--points", "10,20,10,20", "--distance-m", "0.01"],
            vec!["--points 10,20,10,20", "coincide"],
        ),
        (
            vec!["--points", "10,20,110,20", "--distance-m", "-0.01"],
            vec!["--distance-m -0.01", "finite number > 0"],
        ),
        (
            vec!["--points", "10,20,110", "--distance-m", "0.01"],
            vec!["--points 10,20,110", "4 finite numbers"],
        ),
        (
            vec!["--points", "10,20,110,20"],
            vec!["--points needs --distance-m"],
        ),
        (
            vec!["--points", "10,20,400,20", "--distance-m", "0.01"],
            vec!["X2 = 400 px is outside the 320 × 240 px frames"],
        ),
        (
            vec!["--wall-columns", "300,10", "--inner-width-m", "0.02"],
            vec!["--wall-columns 300,10", "less than the right"],
        ),
        (
            vec!["--wall-columns", "10,300", "--inner-width-m", "-2"],
            vec!["--inner-width-m -2", "finite number > 0"],
        ),
        (
            vec!["--wall-columns", "10,300"],
            vec!["--wall-columns needs --inner-width-m"],
        ),
        (
            vec![
                "--m-per-px",
                "1e-4",
                "--wall-columns",
                "10,300",
                "--inner-width-m",
                "0.02",
            ],
            vec!["--m-per-px and --wall-columns", "one way"],
        ),
        (
            vec!["--points", "0,0,100,0", "--distance-m", "10"],
            vec!["--distance-m 10", "mm or µm"],
        ),
        (
            vec!["--m-per-px", "1e-4", "--strobe-parity", "2"],
            vec!["--strobe-parity 2", "allowed 0 or 1"],
        ),
        (
            vec!["--m-per-px", "1e-4", "--sync-channel", "2"],
            vec!["--sync-channel goes with --sync"],
        ),
        (
            vec!["--m-per-px", "1e-4", "--sync", "none.wav"],
            vec!["--sync none.wav", "no such file"],
        ),
        (
            vec!["--m-per-px", "1e-4", "--frame-interval-s", "0"],
            vec!["--frame-rate and --frame-interval-s"],
        ),
        (
            vec!["--m-per-px", "1e-4", "--out", "lab/frame_00009.png"],
            vec!["--out lab/frame_00009.png", "give a .toml file"],
        ),
    ];
    for (extra, wanted) in &cases {
        let args = [&base[..], extra].concat();
        refused(&kinkseg(&dir, &args), wanted);
        assert!(!lab.join("camera.toml").exists(), "{extra:?} wrote a file");
    }
    // No frame rate for PNGs; no drive frequency.
    refused(
        &kinkseg(
            &dir,
            &["calibrate", "lab", "--m-per-px", "1e-4", "--freq", "92"],
        ),
        &["PNG/TIFF frames carry no time stamps", "--frame-rate HZ"],
    );
    refused(
        &kinkseg(
            &dir,
            &[
                "calibrate",
                "lab",
                "--m-per-px",
                "1e-4",
                "--frame-rate",
                "46",
            ],
        ),
        &["no drive frequency", "--freq HZ"],
    );
    // A sync recording whose channel 1 is the drive's z (no square wave), and trigger times
    // after the recording's end.
    ok(
        &dir,
        &[
            "drive",
            "--freq",
            "92",
            "--a-max-g",
            "5",
            "--duration",
            "0.5",
            "--sync",
            "--out",
            "d.wav",
        ],
    );
    let strobe = ["--m-per-px", "1e-4", "--sync", "d.wav"];
    refused(
        &kinkseg(
            &dir,
            &[&base[..], &strobe[..], &["--trigger-log", "t.csv"]].concat(),
        ),
        &["--trigger-log t.csv", "no such file"],
    );
    std::fs::write(dir.join("t.csv"), "t_s\n0.1\n0.4\n0.7\n").unwrap();
    refused(
        &kinkseg(
            &dir,
            &[&base[..], &strobe[..], &["--trigger-log", "t.csv"]].concat(),
        ),
        &["channel 1", "not a square wave", "channel 2 of its WAV"],
    );
    refused(
        &kinkseg(
            &dir,
            &[
                &base[..],
                &strobe[..],
                &["--sync-channel", "2", "--trigger-log", "t.csv"],
            ]
            .concat(),
        ),
        &["1 of the 3 trigger times lie outside", "trigger 2 at 0.7 s"],
    );
    refused(
        &kinkseg(
            &dir,
            &[
                &base[..],
                &strobe[..],
                &["--sync-channel", "2", "--trigger-channel", "1"],
            ]
            .concat(),
        ),
        &["trigger channel 1", "no trigger pulses"],
    );
    assert!(!lab.join("camera.toml").exists());
}
