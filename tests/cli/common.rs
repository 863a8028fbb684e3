//! Helpers shared by the end-to-end tests: run the binary, make scratch folders.

use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs `kinkseg ARGS` in `dir`.
pub fn kinkseg(dir: &std::path::Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_kinkseg"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("kinkseg runs")
}

/// A fresh, empty scratch folder unique to this test.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("kinkseg-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Stdout and stderr of a run, for assertion messages.
pub fn text(out: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// The tiny DEM scene of the tests (144 grains, a checkpoint every cycle).
pub const TINY_SCENE: &str = include_str!("../../data/fixtures/tiny-scene.toml");

/// Starts `simulate` of the tiny scene for `cycles` on one thread into `dir/name` and returns
/// the running process once its first checkpoint exists (so that a signal cuts it mid-run).
pub fn started_until_checkpoint(
    dir: &std::path::Path,
    name: &str,
    cycles: &str,
) -> std::process::Child {
    std::fs::write(dir.join("tiny.toml"), TINY_SCENE).unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_kinkseg"))
        .args(["simulate", "--scene", "tiny.toml", "--out", name])
        .args(["--cycles", cycles, "--threads", "1"])
        .current_dir(dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("kinkseg runs");
    let ckpt = dir.join(name).join("checkpoint.bin");
    let t0 = std::time::Instant::now();
    while !ckpt.exists() && t0.elapsed() < std::time::Duration::from_secs(60) {
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    child
}

/// Runs `kinkseg render --scene SCENE --frames N --out OUT` plus `extra` in `dir`.
pub fn render(
    dir: &std::path::Path,
    scene: &str,
    frames: &str,
    out: &str,
    extra: &[&str],
) -> Output {
    let mut args = vec!["render", "--scene", scene, "--frames", frames, "--out", out];
    args.extend_from_slice(extra);
    kinkseg(dir, &args)
}

/// Two noiseless frames of the kinematic scene `kin-still` rendered into `dir/name`.
pub fn rendered_frames(dir: &std::path::Path, name: &str) -> PathBuf {
    let out = render(dir, "kin-still", "2", name, &["--noiseless"]);
    assert!(out.status.success(), "{}", text(&out));
    dir.join(name)
}

/// Asserts a clean refusal: exit 1, no panic text, and each of `wanted` in the message.
pub fn refused(out: &Output, wanted: &[&str]) {
    let t = text(out);
    assert_eq!(out.status.code(), Some(1), "{t}");
    assert!(!t.contains("panicked"), "panic text reached the user:\n{t}");
    for w in wanted {
        assert!(t.contains(w), "missing `{w}`:\n{t}");
    }
}

/// A finished run of the tiny scene (2 cycles, one thread) in `dir/name`.
pub fn tiny_run(dir: &std::path::Path, name: &str) -> std::path::PathBuf {
    std::fs::write(dir.join("tiny.toml"), TINY_SCENE).unwrap();
    let out = kinkseg(
        dir,
        &[
            "simulate",
            "--scene",
            "tiny.toml",
            "--out",
            name,
            "--cycles",
            "2",
            "--threads",
            "1",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    dir.join(name)
}

/// Rewrites `column` of one row of `SIMDIR/strobe.parquet` to `value`.
pub fn poke_strobe(sim: &std::path::Path, column: &str, row: usize, value: f64) {
    use polars::prelude::*;
    let df = kinkseg::io::simdir::read_strobe(sim).unwrap();
    let mut v: Vec<f64> = df
        .column(column)
        .unwrap()
        .f64()
        .unwrap()
        .into_no_null_iter()
        .collect();
    v[row] = value;
    let mut df = df.clone();
    df.with_column(Series::new(column.into(), v).into())
        .unwrap();
    let f = std::fs::File::create(sim.join("strobe.parquet")).unwrap();
    ParquetWriter::new(f).finish(&mut df).unwrap();
}

/// A WAV's spec and its channels in units of full scale (float, or PCM over its largest code).
pub fn read_wav(path: &std::path::Path) -> (hound::WavSpec, Vec<Vec<f64>>) {
    let mut r = hound::WavReader::open(path).unwrap();
    let spec = r.spec();
    let ch = spec.channels as usize;
    let raw: Vec<f64> = match spec.sample_format {
        hound::SampleFormat::Float => r.samples::<f32>().map(|s| f64::from(s.unwrap())).collect(),
        hound::SampleFormat::Int => {
            let full = f64::from((1i32 << (spec.bits_per_sample - 1)) - 1);
            r.samples::<i32>()
                .map(|s| f64::from(s.unwrap()) / full)
                .collect()
        }
    };
    let chans = (0..ch)
        .map(|c| raw.iter().skip(c).step_by(ch).copied().collect())
        .collect();
    (spec, chans)
}
