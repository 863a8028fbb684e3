//! `kinkseg simulate` at the extremes of its input (issue 8, "The extremes"): one grain runs to
//! its folder; zero grains, a layer deeper than the box with a seeded kink, dt above t_c/10 and
//! a box too narrow for its largest grain stop before anything is written, with an error that
//! names the scene field and what to do. (SIGKILL then resume: `simulate.rs`.)

use crate::common::{kinkseg, scratch, text};

const TINY: &str = include_str!("../../data/fixtures/tiny-scene.toml");

/// Runs `kinkseg simulate` on `scene_text` into `out` in `dir`.
fn simulate(dir: &std::path::Path, scene_text: &str, out: &str) -> std::process::Output {
    let file = format!("{out}.toml");
    std::fs::write(dir.join(&file), scene_text).unwrap();
    kinkseg(
        dir,
        &[
            "simulate",
            "--scene",
            &file,
            "--out",
            out,
            "--cycles",
            "1",
            "--threads",
            "1",
        ],
    )
}

/// One grain (depth 1/48 in the tiny scene's 12 σ × 4 σ box): the run finishes, writes every
/// file, and its series has a finite centre of mass above the plate throughout.
#[test]
fn one_grain_runs_to_its_folder() {
    let dir = scratch("extremes-one-grain");
    let out = simulate(&dir, &TINY.replace("depth = 3", "depth = 0.0209"), "one");
    assert!(out.status.success(), "{}", text(&out));
    let run = std::fs::read_to_string(dir.join("one/run.toml")).unwrap();
    assert!(run.contains("grains = 1\n"), "{run}");
    let series = std::fs::read_to_string(dir.join("one/series.csv")).unwrap();
    let mut rows = 0;
    for line in series.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let (plate_z, com_z) = (v[1], v[2]);
        assert!(
            com_z.is_finite() && com_z > plate_z,
            "COM {com_z} m, plate {plate_z} m"
        );
        rows += 1;
    }
    assert!(rows >= 20, "{rows} rows");
    assert!(dir.join("one/strobe.parquet").exists());
}

/// Each refusal: exit status non-zero, the field named in the error with what is allowed, and
/// no output folder created.
#[test]
fn impossible_scenes_are_refused_naming_the_field() {
    let dir = scratch("extremes-refused");
    let big =
        "[[large]]\nname = \"big\"\ndiameter_m = 495e-6\ndensity_kg_m3 = 2500\ncount = 1\n[drive]";
    for (name, scene, field, advice) in [
        (
            "zero",
            TINY.replace("depth = 3", "depth = 0.01"),
            "layer.depth",
            "rounds to 0",
        ),
        (
            "coarse-dt",
            TINY.replace("steps_per_contact = 20", "steps_per_contact = 8"),
            "contact.steps_per_contact",
            "raise it",
        ),
        (
            "deep-kink",
            TINY.replace("depth = 3", "depth = 8")
                .replace("seed = false", "seed = true"),
            "layer.depth",
            "deeper than the box",
        ),
        (
            "narrow",
            TINY.replace("[drive]", big),
            "layer.ly_m",
            "3 × (largest diameter",
        ),
    ] {
        let out = simulate(&dir, &scene, name);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(field) && err.contains(advice),
            "{name}: {}",
            text(&out)
        );
        assert!(
            !dir.join(name).exists(),
            "{name}: an output folder was made"
        );
    }
}
