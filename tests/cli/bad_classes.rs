//! Each class of bad input (non-finite, huge, negative, wrong type, truncated, wrong unit)
//! through every command that reads that kind of input (issue "Bad input gets a clear error",
//! the sibling hunt): DEM scene files (simulate, simulate --print-scene, sweep), strobe files
//! (analyze, render), track folders (analyze), frames (track) and the drive's numbers (drive).
//! Each case must be refused: exit 1 (2 for a flag clap rejects), no panic text, the file or
//! flag and the value named, and no output left behind.

use std::path::Path;
use std::process::Output;

use crate::common::{TINY_SCENE, kinkseg, poke_strobe, scratch, text, tiny_run};

/// A clean refusal naming each of `wanted`; returns 1 for the count.
fn clean(case: &str, out: &Output, wanted: &[&str]) -> usize {
    let t = text(out);
    assert!(
        matches!(out.status.code(), Some(1) | Some(2)),
        "{case}: not refused\n{t}"
    );
    assert!(!t.contains("panicked"), "{case}: panic text\n{t}");
    for w in wanted {
        assert!(t.contains(w), "{case}: missing `{w}`\n{t}");
    }
    1
}

/// The classes applied to one numeric TOML value, as (class, replacement, what the message
/// names besides the key).
const TOML_CLASSES: [(&str, &str, &str); 5] = [
    ("non-finite", "nan", "NaN"),
    ("huge", "1e300", "1e300"),
    ("negative", "-1", "-1"),
    ("wrong type", "\"wide\"", "wide"),
    ("wrong unit", "1980", "1980"),
];

#[test]
fn scene_files_through_simulate_print_scene_and_sweep() {
    let dir = scratch("bad-class-scene");
    let mut n = 0;
    let from = "lx_m = 1.98e-3";
    for (class, value, named) in TOML_CLASSES {
        let text_ = TINY_SCENE.replacen(from, &format!("lx_m = {value}"), 1);
        std::fs::write(dir.join("s.toml"), &text_).unwrap();
        let case = format!("scene lx_m {class}");
        let out = kinkseg(&dir, &["simulate", "--scene", "s.toml", "--out", "o"]);
        // serde names the key itself for a wrong type; the checks name the dotted field.
        let key = if class == "wrong type" {
            "lx_m"
        } else {
            "layer.lx_m"
        };
        n += clean(&case, &out, &[key, named]);
        assert!(!dir.join("o").exists(), "{case}");
        let out = kinkseg(&dir, &["simulate", "--print-scene", "s.toml"]);
        n += clean(&format!("{case} print"), &out, &[key, named]);
        std::fs::write(
            dir.join("sw.toml"),
            "name = \"s\"\nscene = \"s.toml\"\ncycles = 1\n[[grid]]\nkey = \"a_max_g\"\nvalues = [3]\n",
        )
        .unwrap();
        let out = kinkseg(&dir, &["sweep", "sw.toml", "--out", "sw"]);
        n += clean(&format!("{case} sweep"), &out, &["sw.toml", key]);
        assert!(!dir.join("sw").exists(), "{case} sweep");
    }
    // Wrong unit of the drive: 49 (m/s² typed as g) lands grains faster than the contact holds.
    std::fs::write(
        dir.join("u.toml"),
        TINY_SCENE.replacen("a_max_g = 3.0", "a_max_g = 49", 1),
    )
    .unwrap();
    let out = kinkseg(&dir, &["simulate", "--scene", "u.toml", "--out", "o"]);
    n += clean(
        "scene a_max_g unit",
        &out,
        &["drive.a_max_g` = 49", "overlap_limit"],
    );
    // Truncated: the file cut in the middle of a table.
    let cut = &TINY_SCENE[..TINY_SCENE.find("[drive]").unwrap() + 4];
    std::fs::write(dir.join("t.toml"), cut).unwrap();
    for args in [
        vec!["simulate", "--scene", "t.toml", "--out", "o"],
        vec!["simulate", "--print-scene", "t.toml"],
    ] {
        let out = kinkseg(&dir, &args);
        n += clean("scene truncated", &out, &["t.toml"]);
    }
    assert!(!dir.join("o").exists());
    assert_eq!(n, 18);
}

/// Runs `analyze SIM` and `render SIM` on a poked strobe file; both must refuse.
fn both_refuse(dir: &Path, case: &str, wanted: &[&str]) -> usize {
    let mut n = 0;
    let out = kinkseg(dir, &["analyze", "sim"]);
    n += clean(&format!("{case}: analyze"), &out, wanted);
    assert!(!dir.join("sim/analysis/analysis.json").exists(), "{case}");
    let out = kinkseg(dir, &["render", "sim", "--out", "fr"]);
    n += clean(&format!("{case}: render"), &out, wanted);
    assert!(!dir.join("fr").exists(), "{case}: render left --out");
    n
}

#[test]
fn strobe_files_through_analyze_and_render() {
    let dir = scratch("bad-class-strobe");
    let sim = tiny_run(&dir, "sim");
    let good = std::fs::read(sim.join("strobe.parquet")).unwrap();
    let restore = || std::fs::write(sim.join("strobe.parquet"), &good).unwrap();
    let mut n = 0;
    for (class, column, value, wanted) in [
        ("non-finite", "x_m", f64::NAN, "column `x_m` row 3 is NaN"),
        (
            "non-finite",
            "y_m",
            f64::INFINITY,
            "column `y_m` row 3 is inf",
        ),
        ("huge", "x_m", 1e300, "x_m"),
        ("negative", "radius_m", -1e-4, "radius_m"),
        // Positions in mm where metres are due put the grain far outside the box.
        ("wrong unit", "x_m", 1.0, "x_m"),
    ] {
        restore();
        poke_strobe(&sim, column, 3, value);
        n += both_refuse(
            &dir,
            &format!("strobe {column} {class}"),
            &["strobe.parquet", wanted],
        );
    }
    // Wrong type: a position column of text.
    restore();
    {
        use polars::prelude::*;
        let mut df = kinkseg::io::simdir::read_strobe(&sim).unwrap();
        let words: Vec<String> = (0..df.height()).map(|i| format!("p{i}")).collect();
        df.with_column(Series::new("x_m".into(), words).into())
            .unwrap();
        let f = std::fs::File::create(sim.join("strobe.parquet")).unwrap();
        ParquetWriter::new(f).finish(&mut df).unwrap();
    }
    n += both_refuse(&dir, "strobe x_m wrong type", &["strobe.parquet", "x_m"]);
    // Truncated: the first half of the file.
    std::fs::write(sim.join("strobe.parquet"), &good[..good.len() / 2]).unwrap();
    n += both_refuse(&dir, "strobe truncated", &["strobe.parquet"]);
    assert_eq!(n, 14);
}

#[test]
fn track_folders_through_analyze() {
    let dir = scratch("bad-class-tracks");
    let td = dir.join("tracks");
    std::fs::create_dir_all(&td).unwrap();
    let camera = "m_per_px = 1e-5\nframe_interval_s = 0.029\ndrive_frequency_hz = 69\nlayer_depth_m = 1e-3\nlarge_diameter_m = 5e-4\nheight_px = 100\n";
    std::fs::write(
        td.join("kinks.csv"),
        "frame,kink,y,x\n0,0,0,50\n0,0,100,50\n1,0,0,50\n1,0,100,50\n2,0,0,50\n2,0,100,50\n",
    )
    .unwrap();
    let mut n = 0;
    let run = |rows: &str, cam: &str| {
        std::fs::write(td.join("camera.toml"), cam).unwrap();
        std::fs::write(
            td.join("tracks.csv"),
            format!("frame,particle,x,y,size\n{rows}"),
        )
        .unwrap();
        kinkseg(&dir, &["analyze", "tracks"])
    };
    let good = "0,1,40,50,3\n1,1,41,50,3\n2,1,42,50,3\n";
    for (class, rows, wanted) in [
        ("non-finite", "0,1,nan,50,3\n1,1,41,50,3\n", "tracks.csv"),
        ("huge", "0,1,1e300,50,3\n1,1,41,50,3\n", "tracks.csv"),
        ("negative", "-1,1,40,50,3\n1,1,41,50,3\n", "frame"),
        ("wrong type", "0,1,forty,50,3\n1,1,41,50,3\n", "forty"),
        ("truncated", "0,1,40,50,3\n1,1,4", "tracks.csv"),
    ] {
        let out = run(rows, camera);
        n += clean(&format!("tracks {class}"), &out, &[wanted]);
        assert!(!td.join("analysis").exists(), "tracks {class}");
    }
    // camera.toml: each class on m_per_px (wrong unit: µm per px written as m per px).
    for (class, value, wanted) in [
        ("non-finite", "nan", "m_per_px"),
        ("huge", "1e300", "m_per_px"),
        ("negative", "-1e-5", "m_per_px"),
        ("wrong type", "\"ten\"", "m_per_px"),
        ("wrong unit", "10", "m_per_px"),
    ] {
        let out = run(good, &camera.replace("1e-5", value));
        n += clean(
            &format!("camera m_per_px {class}"),
            &out,
            &["camera.toml", wanted],
        );
        assert!(!td.join("analysis").exists(), "camera {class}");
    }
    let out = run(good, &camera[..camera.len() / 2]);
    n += clean("camera truncated", &out, &["camera.toml"]);
    assert_eq!(n, 11);
}

#[test]
fn frames_through_track() {
    let dir = scratch("bad-class-frames");
    let png = {
        let img = image::GrayImage::from_pixel(64, 48, image::Luma([30u8]));
        let mut bytes = Vec::new();
        img.write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .unwrap();
        bytes
    };
    let mut n = 0;
    for (class, bytes, wanted) in [
        ("truncated", png[..png.len() / 2].to_vec(), "f000.png"),
        ("wrong type", b"not an image at all".to_vec(), "f000.png"),
    ] {
        let fr = dir.join(format!("fr-{}", class.replace(' ', "-")));
        std::fs::create_dir_all(&fr).unwrap();
        std::fs::write(fr.join("f000.png"), &bytes).unwrap();
        std::fs::write(fr.join("f001.png"), &png).unwrap();
        let name = fr.file_name().unwrap().to_str().unwrap().to_string();
        let out = kinkseg(&dir, &["track", &name, "--out", "t"]);
        n += clean(&format!("frames {class}"), &out, &[wanted]);
        assert!(!dir.join("t").exists(), "frames {class}");
    }
    assert_eq!(n, 2);
}

#[test]
fn drive_numbers_through_drive() {
    let dir = scratch("bad-class-drive");
    let mut n = 0;
    for (class, flag, value, wanted) in [
        ("non-finite", "--freq", "nan", "NaN"),
        ("non-finite", "--a-max-g", "inf", "inf"),
        ("huge", "--amp", "1e300", "--allow-unusual"),
        ("huge", "--duration", "1e300", "samples"),
        ("negative", "--freq", "-3", "-3"),
        ("negative", "--sub-ratio", "-0.5", "-0.5"),
        ("wrong type", "--freq", "fast", "fast"),
        ("wrong unit", "--a-max-g", "49", "check the unit"),
        ("wrong unit", "--amp", "0.15", "check the unit"),
    ] {
        let mut args = vec!["drive", "--out", "d.wav"];
        let defaults = [("--freq", "60"), ("--a-max-g", "3"), ("--duration", "0.1")];
        let strength = ["--amp", "--a-max-g"];
        for (f, v) in defaults {
            let replaced = f == flag || (strength.contains(&f) && strength.contains(&flag));
            if !replaced {
                args.extend([f, v]);
            }
        }
        let arg = format!("{flag}={value}");
        args.push(&arg);
        let out = kinkseg(&dir, &args);
        n += clean(
            &format!("drive {flag} {class}"),
            &out,
            &[flag_name(flag), wanted],
        );
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            0,
            "{flag} {value}"
        );
    }
    assert_eq!(n, 9);
}

/// What a message names for a flag: the flag, or the quantity it sets.
fn flag_name(flag: &str) -> &str {
    match flag {
        "--freq" => "f",
        "--a-max-g" => "a_max",
        "--amp" => "A",
        "--sub-ratio" => "r",
        other => other,
    }
}
