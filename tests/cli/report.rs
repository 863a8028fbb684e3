//! The analysis of tracks, the comparison and the report, end to end.

use crate::common::{kinkseg, scratch, text};

/// A short demo (6 cycles) writes every stage's output, a comparison with verdicts, and a
/// self-contained report (no external images: every plot is a data: URI).
#[test]
fn a_short_demo_ends_in_a_self_contained_report() {
    let dir = scratch("demo-short");
    let out = kinkseg(&dir, &["demo", "--out", "d", "--cycles", "6"]);
    assert!(out.status.success(), "{}", text(&out));
    let d = dir.join("d");
    for f in [
        "drive.wav",
        "sim/strobe.parquet",
        "sim/analysis/analysis.json",
        "frames/camera.toml",
        "tracks/tracks.csv",
        "tracks/analysis/analysis.json",
        "tracks/analysis/grains.csv",
        "tracks/analysis/distance.png",
        "tracks/compare/compare.json",
        "tracks/compare/report.html",
    ] {
        assert!(d.join(f).exists(), "missing {f}\n{}", text(&out));
    }
    // The render of the periodic box tiles in y, and the tracker located it wrapped and
    // closed gaps as the demo asks.
    let camera = std::fs::read_to_string(d.join("frames/camera.toml")).unwrap();
    assert!(camera.contains("tiles_y = true"), "{camera}");
    let track: toml::Table =
        toml::from_str(&std::fs::read_to_string(d.join("tracks/track.toml")).unwrap()).unwrap();
    assert_eq!(track["located_wrapped_y"].as_bool(), Some(true));
    assert_eq!(track["link"]["gap_close"].as_integer(), Some(20));
    let html = std::fs::read_to_string(d.join("report.html")).unwrap();
    assert!(html.contains("data:image/png;base64,"));
    // The page opens with the verdict box: the question and the answer before the first
    // section, and every missing value's reason in it.
    let boxed = html.find("<b>Answer.</b>").expect("a verdict box");
    assert!(
        html.find("<b>Question.</b>").unwrap() < boxed
            && boxed < html.find("<h2>Drive</h2>").unwrap(),
        "the verdict box is not at the top"
    );
    // No number printed as NaN or as fixed decimals that round it to zero.
    for bad in ["NaN", "0.000000", "0.0000 ± 0.0000", "inf "] {
        assert!(!html.contains(bad), "report.html prints {bad:?}");
    }
    assert!(
        !html.contains("src=\"sim/"),
        "a plot is linked, not embedded"
    );
    let cmp: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(d.join("tracks/compare/compare.json")).unwrap(),
    )
    .unwrap();
    let q = cmp["quantities"].as_array().unwrap();
    assert!(q.len() >= 4);
    for x in q {
        let v = x["verdict"].as_str().unwrap();
        assert!(
            [
                "agrees",
                "differs",
                "not available",
                "no uncertainty",
                "two rules"
            ]
            .contains(&v),
            "{v}"
        );
        // A missing value says why; a complete row says nothing.
        let missing = x["missing"].as_str().unwrap();
        let complete = x["measured"].is_f64() && x["simulated"].is_f64();
        assert_eq!(missing.is_empty(), complete, "{x}");
    }
    // Exactly one row holds two rules (the paper's comparison), and it carries its ratio.
    let two: Vec<_> = q.iter().filter(|x| x["rules"] == "two rules").collect();
    assert_eq!(two.len(), 1, "{cmp}");
    assert!(two[0]["ratio"].is_f64() || two[0]["ratio"].is_null());
    let verdict_box = &html[..html.find("<h2>Drive</h2>").unwrap()];
    for x in q {
        let missing = x["missing"].as_str().unwrap();
        if !missing.is_empty() {
            let shown = missing
                .replace('&', "&amp;")
                .replace('<', "&lt;")
                .replace('>', "&gt;");
            assert!(verdict_box.contains(&shown), "the box lacks {missing:?}");
        }
    }
    // The report opens in a browser: where Chromium is installed (`.ci/run` does not install
    // it; `apt-get install chromium`), a headless screenshot is not blank.
    if let Some(shot) = chromium_screenshot(&d.join("report.html"), &dir) {
        let img = image::open(&shot).unwrap().to_luma8();
        let px: Vec<u8> = img.pixels().map(|p| p.0[0]).collect();
        let dark = px.iter().filter(|&&v| v < 128).count() as f64 / px.len() as f64;
        let (lo, hi) = (px.iter().min().unwrap(), px.iter().max().unwrap());
        assert!(
            hi - lo > 100 && dark > 0.002,
            "blank screenshot (dark fraction {dark})"
        );
    }
}

/// Screenshots `html` with headless Chromium into `dir`, if Chromium is installed.
fn chromium_screenshot(
    html: &std::path::Path,
    dir: &std::path::Path,
) -> Option<std::path::PathBuf> {
    let exe = ["chromium", "chromium-browser", "google-chrome"]
        .into_iter()
        .find(|e| {
            std::process::Command::new(e)
                .arg("--version")
                .output()
                .is_ok_and(|o| o.status.success())
        })?;
    let shot = dir.join("report.png");
    let profile = dir.join("chromium-profile");
    let out = std::process::Command::new(exe)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            "--window-size=1280,2400",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("file://{}", html.canonicalize().unwrap().display()))
        .output()
        .expect("chromium runs");
    assert!(
        out.status.success() && shot.exists(),
        "chromium failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(shot)
}

/// Bad input to analyze and compare is refused with the folder and what is missing.
#[test]
fn analyze_and_compare_refuse_bad_folders() {
    let dir = scratch("analyze-bad");
    std::fs::create_dir_all(dir.join("t")).unwrap();
    std::fs::write(
        dir.join("t/tracks.csv"),
        "frame,particle,x,y,size\n0,1,5,5,2\n",
    )
    .unwrap();
    // No kinks.csv.
    let out = kinkseg(&dir, &["analyze", "t"]);
    assert!(!out.status.success());
    assert!(text(&out).contains("kinks.csv"), "{}", text(&out));
    // Kinks but no calibration.
    std::fs::write(
        dir.join("t/kinks.csv"),
        "frame,kink,y,x\n0,0,0,10\n0,0,9,10\n",
    )
    .unwrap();
    let out = kinkseg(&dir, &["analyze", "t"]);
    assert!(!out.status.success());
    assert!(text(&out).contains("--m-per-px"), "{}", text(&out));
    // A bad number names the file, line and column.
    std::fs::write(
        dir.join("t/tracks.csv"),
        "frame,particle,x,y,size\n0,1,five,5,2\n",
    )
    .unwrap();
    let out = kinkseg(&dir, &["analyze", "t", "--m-per-px", "1e-5"]);
    assert!(
        text(&out).contains("line 2") && text(&out).contains("`x`"),
        "{}",
        text(&out)
    );
    // Neither kind of folder.
    let out = kinkseg(
        &dir,
        &["compare", "--measured", "t", "--simulated", "nowhere"],
    );
    assert!(!out.status.success());
    let out = kinkseg(&dir, &["analyze", "nowhere"]);
    assert!(
        text(&out).contains("neither a track folder"),
        "{}",
        text(&out)
    );
}

/// The paper's trapping in the `demo` scene (a kinked bidisperse layer, 90 T): its large grains
/// end nearer the kink than they started, and more of them are trapped at the end than at the
/// first strobe with a kink line. Slow (2 minutes idle in release):
/// `cargo test --release --test cli -- --ignored demo_scene_traps`.
#[test]
#[ignore]
fn demo_scene_traps_its_large_grains() {
    let dir = scratch("demo-traps");
    let out = kinkseg(&dir, &["simulate", "--scene", "demo", "--out", "s"]);
    assert!(out.status.success(), "{}", text(&out));
    let out = kinkseg(&dir, &["analyze", "s", "--skip", "2"]);
    assert!(out.status.success(), "{}", text(&out));
    let read = |p: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join(p)).unwrap()).unwrap()
    };
    let a = read("s/analysis/analysis.json");
    let t = read("s/analysis/trapping/analysis.json");
    let (d0, d1) = (
        a["large_mean_distance_start_m"].as_f64().unwrap(),
        a["large_mean_distance_end_m"].as_f64().unwrap(),
    );
    let (n0, n1) = (
        t["trapped_at_start"].as_u64().unwrap(),
        t["trapped_at_end"].as_u64().unwrap(),
    );
    eprintln!("mean distance {d0:.2e} → {d1:.2e} m; trapped {n0} → {n1}");
    assert!(d1 < d0, "the large grains did not end nearer the kink");
    assert!(
        n1 > n0,
        "no more grains trapped at the end than at the start"
    );
}
