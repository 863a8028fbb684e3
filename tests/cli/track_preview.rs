//! `kinkseg track --preview` and the automatic minmass's evidence end to end, on frames of the
//! tracker's second, independent frame model (`tracking/tests/support/model.rs`): the preview
//! writes its overlays, histogram and preview.toml and links nothing; a full run with only
//! `--diameter` and `--invert` reaches the precision and recall of the library test and writes
//! `[minmass_evidence]`; frames with no grains warn (stderr and track.toml).

#[path = "../../tracking/tests/support/model.rs"]
mod model;

use std::path::{Path, PathBuf};

use model::{Model, Truth, score};

use crate::common::{kinkseg, render, scratch, text};

fn write_frames(dir: &Path, frames: &[Truth]) -> PathBuf {
    let f = dir.join("frames");
    std::fs::create_dir_all(&f).unwrap();
    for t in frames {
        let fr = &t.frame;
        let img = image::GrayImage::from_fn(fr.width as u32, fr.height as u32, |x, y| {
            image::Luma([fr.pixels[y as usize * fr.width + x as usize] as u8])
        });
        img.save(f.join(format!("f{:03}.png", fr.number))).unwrap();
    }
    f
}

#[test]
fn preview_writes_overlays_histogram_and_evidence_without_linking() {
    let dir = scratch("track-preview");
    let truth = Model::glass(4).render(5);
    let frames = write_frames(&dir, &truth);
    let p = dir.join("p");
    let args = [
        "track",
        frames.to_str().unwrap(),
        "--preview",
        p.to_str().unwrap(),
        "--diameter",
        "17",
        "--invert",
        "yes",
    ];
    let o = kinkseg(&dir, &args);
    assert!(o.status.success(), "{}", text(&o));
    // 5 frames: the first, the middle and the last.
    for name in [
        "preview_frame_0.png",
        "preview_frame_2.png",
        "preview_frame_4.png",
        "mass_histogram.png",
        "preview.toml",
    ] {
        let f = p.join(name);
        assert!(
            f.is_file() && std::fs::metadata(&f).unwrap().len() > 100,
            "{name}: {}",
            text(&o)
        );
    }
    assert!(!p.join("tracks.csv").exists(), "the preview links nothing");
    let toml = std::fs::read_to_string(p.join("preview.toml")).unwrap();
    assert!(
        toml.contains("[minmass_evidence]") && toml.contains("verdict = \"bimodal\""),
        "{toml}"
    );
    assert!(toml.contains("features_per_frame = [36, 36, 36]"), "{toml}");
    // Again without --force: refused, the earlier preview kept.
    let again = kinkseg(&dir, &args);
    assert!(!again.status.success(), "{}", text(&again));
    // --preview and --out together: refused before anything is written.
    let both = kinkseg(
        &dir,
        &[
            "track",
            frames.to_str().unwrap(),
            "--preview",
            dir.join("q").to_str().unwrap(),
            "--out",
            dir.join("t").to_str().unwrap(),
        ],
    );
    assert!(
        !both.status.success() && !dir.join("q").exists() && !dir.join("t").exists(),
        "{}",
        text(&both)
    );
}

#[test]
fn automatic_minmass_on_the_second_model_and_its_evidence() {
    let dir = scratch("track-auto-minmass");
    let truth = Model::glass(4).render(4);
    let frames = write_frames(&dir, &truth);
    let out = dir.join("t");
    let o = kinkseg(
        &dir,
        &[
            "track",
            frames.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--diameter",
            "17",
            "--invert",
            "yes",
            "--no-kinks",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let toml = std::fs::read_to_string(out.join("track.toml")).unwrap();
    assert!(
        toml.contains("[minmass_evidence]") && toml.contains("ambiguous = false"),
        "{toml}"
    );
    let rows: Vec<Vec<f64>> = std::fs::read_to_string(out.join("features.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let (mut matched_p, mut matched_r, mut nf, mut nt) = (0.0, 0.0, 0usize, 0usize);
    for t in &truth {
        let found: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r[0] as usize == t.frame.number)
            .map(|r| (r[1], r[2]))
            .collect();
        let (p, r) = score(&found, &t.grains, 8.5);
        matched_p += p * found.len() as f64;
        matched_r += r * t.grains.len() as f64;
        nf += found.len();
        nt += t.grains.len();
    }
    let (p, r) = (matched_p / nf as f64, matched_r / nt as f64);
    // Measured 1.000 and 1.000 (2026-12-24); 0.98 is the target.
    assert!(p >= 0.98 && r >= 0.98, "precision {p}, recall {r}");
}

#[test]
fn frames_with_no_grains_warn() {
    let dir = scratch("track-no-grains");
    let frames = write_frames(&dir, &Model::empty(6).render(2));
    let out = dir.join("t");
    let o = kinkseg(
        &dir,
        &[
            "track",
            frames.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--diameter",
            "17",
            "--invert",
            "yes",
            "--no-kinks",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("warning: automatic minmass"),
        "{}",
        text(&o)
    );
    let toml = std::fs::read_to_string(out.join("track.toml")).unwrap();
    assert!(
        toml.contains("verdict = \"texture_only\"") && toml.contains("ambiguous = true"),
        "{toml}"
    );
    let n = std::fs::read_to_string(out.join("features.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    // Measured: 1 feature in 2 frames (of 106 texture peaks a frame: under 1 %).
    assert!(n <= 2, "{n} features on frames with no grains");
}

/// The automatic diameter on the project's own `kin-moving` render (large grains 15.8 px on a
/// layer of 4 px small grains): it gave 2.90 px (the frame's edge answered the smallest
/// scales); now the larger of the two scales that peak, measured 14.7 px.
#[test]
fn automatic_diameter_on_kin_moving_finds_the_large_grains() {
    let dir = scratch("track-preview-kin");
    let o = render(&dir, "kin-moving", "1", "f", &[]);
    assert!(o.status.success(), "{}", text(&o));
    let o = kinkseg(&dir, &["track", "f", "--preview", "p"]);
    assert!(o.status.success(), "{}", text(&o));
    let toml: toml::Table = std::fs::read_to_string(dir.join("p/preview.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let d = toml["locate"]["diameter"].as_float().unwrap();
    assert!(
        (d - 15.76).abs() < 0.15 * 15.76,
        "estimated {d} px, large grains 15.76 px"
    );
}
