//! `kinkseg track` end to end at the extremes of its input (issue 8, "The extremes": frames):
//! flat black and white frames, grains clipped at 255 and 65535, one frame, mixed sizes,
//! truncated PNG, TIFF and `.cine` files (a named error, or with `--skip-bad` a warning and a
//! gap), frames without grains (empty tables, exit 0, and the summary says so), grains only at
//! the border, and 12 bits in a 16-bit container with every automatic choice. The library-level
//! checks of the same cases, with the located positions scored, are in
//! `tracking/tests/extremes_frames.rs`.

use std::path::{Path, PathBuf};
use std::process::Output;

use kinkseg_tracking::frame_cine::{CineWrite, write_cine};
use kinkseg_tracking::synth::{Grain, Style, render, scatter};

use crate::common::{kinkseg, scratch, text};

const W: usize = 160;
const H: usize = 120;

fn save8(path: &Path, px: &[f32], w: usize, h: usize) {
    let buf: Vec<u8> = px.iter().map(|&v| v as u8).collect();
    image::GrayImage::from_raw(w as u32, h as u32, buf)
        .unwrap()
        .save(path)
        .unwrap();
}

fn save16(path: &Path, px: &[f32]) {
    let buf: Vec<u16> = px.iter().map(|&v| v as u16).collect();
    image::ImageBuffer::<image::Luma<u16>, _>::from_raw(W as u32, H as u32, buf)
        .unwrap()
        .save(path)
        .unwrap();
}

fn grains() -> Vec<Grain> {
    scatter(W, H, 12, 6.0, 22.0, 12.0, 21)
}

/// A folder of `n` grainy 8-bit frames named `f{k}.{ext}`.
fn folder(dir: &Path, name: &str, n: usize, ext: &str) -> PathBuf {
    let d = dir.join(name);
    std::fs::create_dir_all(&d).unwrap();
    for k in 0..n {
        let f = render(&Style::grainy(W, H), &grains(), k, k as u64);
        save8(&d.join(format!("f{k}.{ext}")), &f.pixels, W, H);
    }
    d
}

fn track(dir: &Path, input: &Path, extra: &[&str]) -> (Output, PathBuf) {
    let out = dir.join(format!(
        "t-{}",
        input.file_name().unwrap().to_string_lossy()
    ));
    let mut args = vec![
        "track",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--no-kinks",
        // The cases rerun into one folder: each replaces the last (only its own files).
        "--force",
    ];
    args.extend(extra);
    (kinkseg(dir, &args), out)
}

/// Data rows of a CSV (the header is checked to be there).
fn rows(path: &Path) -> Vec<Vec<String>> {
    let body = std::fs::read_to_string(path).unwrap();
    let mut lines = body.lines();
    assert!(
        lines.next().is_some_and(|h| h.starts_with("frame,")),
        "{body}"
    );
    lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn flat_frames_and_frames_without_grains() {
    let dir = scratch("x-flat");
    for (name, value) in [("black", 0.0f32), ("white", 255.0)] {
        let d = dir.join(name);
        std::fs::create_dir_all(&d).unwrap();
        for k in 0..3 {
            save8(&d.join(format!("f{k}.png")), &vec![value; W * H], W, H);
        }
        // Automatic diameter: refused, naming the frame and what to give.
        let (o, _) = track(&dir, &d, &[]);
        assert!(!o.status.success(), "{name}: {}", text(&o));
        let e = stderr(&o);
        assert!(
            e.contains("frame 0") && e.contains("--diameter") && e.contains("flat"),
            "{name}: {e}"
        );
        // Given a diameter: empty tables, exit 0, and the summary says there were no grains.
        let (o, out) = track(&dir, &d, &["--diameter", "9"]);
        assert!(o.status.success(), "{name}: {}", text(&o));
        assert!(rows(&out.join("tracks.csv")).is_empty());
        assert!(rows(&out.join("features.csv")).is_empty());
        let s = String::from_utf8_lossy(&o.stdout);
        assert!(s.contains("no grains found"), "{name}: {s}");
    }
    // A textured layer with no large grain.
    let d = dir.join("layer");
    std::fs::create_dir_all(&d).unwrap();
    for k in 0..3 {
        let f = render(&Style::grainy(W, H), &[], k, k as u64);
        save8(&d.join(format!("f{k}.png")), &f.pixels, W, H);
    }
    let (o, out) = track(&dir, &d, &["--diameter", "12", "--minmass", "2000"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(rows(&out.join("tracks.csv")).is_empty(), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("no grains found"));
}

#[test]
fn saturated_one_frame_border_and_twelve_bits() {
    let dir = scratch("x-sat");
    let g = grains();
    // Clipped at 255 and at 65535, one frame each: every grain found once.
    for (max, name) in [(255.0, "sat8"), (65535.0, "sat16")] {
        let style = Style {
            background: 0.1 * max,
            grain_level: 1.6 * max,
            noise: 0.01 * max,
            max_value: max,
            ..Style::clean(W, H)
        };
        let f = render(&style, &g, 0, 1);
        let d = dir.join(name);
        std::fs::create_dir_all(&d).unwrap();
        if max > 255.0 {
            save16(&d.join("only.png"), &f.pixels);
        } else {
            save8(&d.join("only.png"), &f.pixels, W, H);
        }
        let (o, out) = track(&dir, &d, &[]);
        assert!(o.status.success(), "{name}: {}", text(&o));
        let t = rows(&out.join("tracks.csv"));
        assert_eq!(t.len(), g.len(), "{name}: {}", text(&o));
        // One frame: every trajectory has one point.
        let ids: std::collections::BTreeSet<&str> = t.iter().map(|r| r[1].as_str()).collect();
        assert_eq!(ids.len(), t.len());
    }
    // Grains centred on the edges and corners (half outside): located, never a panic, and
    // every position finite.
    let r = 6.0;
    let border: Vec<Grain> = [
        (0.0, 40.0),
        ((W - 1) as f64, 70.0),
        (50.0, 0.0),
        (110.0, (H - 1) as f64),
        (0.0, 0.0),
    ]
    .iter()
    .map(|&(x, y)| Grain { x, y, radius: r })
    .collect();
    let d = dir.join("border");
    std::fs::create_dir_all(&d).unwrap();
    let f = render(&Style::grainy(W, H), &border, 0, 2);
    save8(&d.join("f0.png"), &f.pixels, W, H);
    for refine in ["fit", "radial", "centroid"] {
        let (o, out) = track(&dir, &d, &["--diameter", "12", "--refine", refine]);
        assert!(o.status.success(), "{refine}: {}", text(&o));
        let t = rows(&out.join("tracks.csv"));
        let xy: Vec<(f64, f64)> = t
            .iter()
            .map(|row| (row[2].parse().unwrap(), row[3].parse().unwrap()))
            .collect();
        assert!(
            xy.iter().all(|(x, y)| x.is_finite() && y.is_finite()),
            "{refine}: {xy:?}"
        );
        // Edge grains located: a tracked point within r/2 of each true centre.
        let located = border
            .iter()
            .filter(|g| xy.iter().any(|(x, y)| (x - g.x).hypot(y - g.y) < 0.5 * r))
            .count();
        if refine == "centroid" {
            // trackpy's margin rule drops them (the layer's texture peaks inside remain).
            assert_eq!(located, 0, "{refine}: edge grains kept: {xy:?}");
        } else {
            assert!(located >= 4, "{refine}: {located} of 5 edge grains");
        }
    }
    // 12 bits in a 16-bit PNG: the automatic diameter, invert and minmass find every grain.
    let style = Style {
        background: 800.0,
        grain_level: 3300.0,
        noise: 40.0,
        max_value: 4095.0,
        ..Style::clean(W, H)
    };
    let d = dir.join("bits12");
    std::fs::create_dir_all(&d).unwrap();
    for k in 0..2 {
        save16(
            &d.join(format!("f{k}.png")),
            &render(&style, &g, k, k as u64).pixels,
        );
    }
    let (o, out) = track(&dir, &d, &[]);
    assert!(o.status.success(), "{}", text(&o));
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(
        s.contains("(estimated)") && s.contains("invert false (auto)") && s.contains("(auto)"),
        "{s}"
    );
    assert_eq!(rows(&out.join("tracks.csv")).len(), 2 * g.len(), "{s}");
}

#[test]
fn mixed_sizes_and_truncated_files_are_named_or_skipped() {
    let dir = scratch("x-cut");
    // Mixed sizes: frame 2 is taller.
    let d = folder(&dir, "mixed", 4, "png");
    let f = render(&Style::grainy(W, H + 8), &grains(), 2, 2);
    save8(&d.join("f2.png"), &f.pixels, W, H + 8);
    // Truncated PNG and TIFF: frame 1 cut to half its bytes.
    let png = folder(&dir, "png", 4, "png");
    let tif = folder(&dir, "tif", 4, "tif");
    for p in [png.join("f1.png"), tif.join("f1.tif")] {
        let b = std::fs::read(&p).unwrap();
        std::fs::write(&p, &b[..b.len() / 2]).unwrap();
    }
    let cases: [(&Path, &str, &str, Vec<&str>); 3] = [
        (&d, "frame 2", "f2.png", vec!["0", "1", "3"]),
        (&png, "frame 1", "f1.png", vec!["0", "2", "3"]),
        (&tif, "frame 1", "f1.tif", vec!["0", "2", "3"]),
    ];
    for (input, frame, file, kept) in cases {
        let (o, _) = track(&dir, input, &["--diameter", "12"]);
        assert!(!o.status.success(), "{file}: {}", text(&o));
        let e = stderr(&o);
        assert!(e.contains(frame) && e.contains(file), "{file}: {e}");
        let (o, out) = track(&dir, input, &["--diameter", "12", "--skip-bad"]);
        assert!(o.status.success(), "{file}: {}", text(&o));
        assert!(
            stderr(&o).contains(&format!("warning: skipping {frame}")),
            "{file}: {}",
            text(&o)
        );
        let frames: std::collections::BTreeSet<String> = rows(&out.join("features.csv"))
            .into_iter()
            .map(|r| r[0].clone())
            .collect();
        assert_eq!(frames.into_iter().collect::<Vec<_>>(), kept, "{file}");
        let toml = std::fs::read_to_string(out.join("track.toml")).unwrap();
        let skipped = &frame["frame ".len()..];
        assert!(
            toml.contains(&format!("skipped_frames = [{skipped}]")),
            "{file}: {toml}"
        );
    }
    // A .cine cut inside its last image.
    let style = Style {
        background: 800.0,
        grain_level: 3300.0,
        noise: 40.0,
        max_value: 4095.0,
        ..Style::clean(W, H)
    };
    let frames: Vec<Vec<u16>> = (0..3)
        .map(|k| {
            render(&style, &grains(), k, k as u64)
                .pixels
                .iter()
                .map(|&v| v as u16)
                .collect()
        })
        .collect();
    let cine = dir.join("run.cine");
    write_cine(
        &cine,
        &CineWrite {
            width: W,
            height: H,
            bit_count: 16,
            real_bpp: 12,
            top_down: false,
            frames: &frames,
            timestamps_s: &[1.7e9, 1.7e9 + 1e-3, 1.7e9 + 2e-3],
            exposures_s: &[1e-4; 3],
        },
    )
    .unwrap();
    let b = std::fs::read(&cine).unwrap();
    std::fs::write(&cine, &b[..b.len() - W * H]).unwrap();
    let (o, _) = track(&dir, &cine, &[]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("frame 2") && e.contains("run.cine"), "{e}");
    let (o, out) = track(&dir, &cine, &["--skip-bad"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        stderr(&o).contains("warning: skipping frame 2"),
        "{}",
        text(&o)
    );
    let frames: std::collections::BTreeSet<String> = rows(&out.join("features.csv"))
        .into_iter()
        .map(|r| r[0].clone())
        .collect();
    assert_eq!(frames.into_iter().collect::<Vec<_>>(), vec!["0", "1"]);
}
