//! The tracker at the extremes of its input (issue 8, "The extremes": frames). Each case either
//! gives the right answer or stops with an error that names the frame, the file or the
//! parameter: all-black and all-white frames, grains clipped at full scale (8- and 16-bit), a
//! single frame, frames of mixed sizes, truncated PNG, TIFF and `.cine` files, frames with no
//! grains (an empty result, not an error), grains only at the border (half outside the frame)
//! and 16-bit frames that use 12 bits (the automatic diameter, invert and minmass).
//!
//! Frames are small synthetic ones (`synth`) with known grain centres, so each test runs in a
//! fraction of a second.

use std::path::{Path, PathBuf};

use kinkseg_tracking::frame_cine::{CineWrite, write_cine};
use kinkseg_tracking::locate::RefineMethod;
use kinkseg_tracking::synth::{Grain, Style, render, scatter, score};
use kinkseg_tracking::{
    Frame, FrameReader, InputOptions, LocateOptions, TrackConfig, TrackError, TrackOutput, track,
};

const W: usize = 160;
const H: usize = 120;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("kinkseg-extremes-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs the whole tracker on `input`, collecting the warnings.
fn run(input: &Path, cfg: &TrackConfig) -> (Result<TrackOutput, TrackError>, Vec<String>) {
    let mut warnings = Vec::new();
    let out =
        FrameReader::open(input.to_str().unwrap(), &InputOptions::default()).and_then(|mut r| {
            track(&mut r, cfg, &mut |_| {}, &mut |w| {
                warnings.push(w.to_string())
            })
        });
    (out, warnings)
}

/// The default configuration (every automatic choice) with kinks off, or a given diameter.
fn config(diameter: Option<f64>) -> TrackConfig {
    let mut cfg = TrackConfig::default();
    cfg.locate.diameter = diameter;
    cfg.kinks.enabled = false;
    cfg
}

fn save_png8(path: &Path, f: &Frame) {
    let buf: Vec<u8> = f.pixels.iter().map(|&v| v as u8).collect();
    image::GrayImage::from_raw(f.width as u32, f.height as u32, buf)
        .unwrap()
        .save(path)
        .unwrap();
}

fn save_png16(path: &Path, f: &Frame) {
    let buf: Vec<u16> = f.pixels.iter().map(|&v| v as u16).collect();
    image::ImageBuffer::<image::Luma<u16>, _>::from_raw(f.width as u32, f.height as u32, buf)
        .unwrap()
        .save(path)
        .unwrap();
}

fn flat(value: f32, max_value: f32) -> Frame {
    Frame::new(0, W, H, max_value, vec![value; W * H])
}

/// Bright grains of radius 6 px on a dark layer, well inside the frame.
fn grains(seed: u64) -> Vec<Grain> {
    scatter(W, H, 12, 6.0, 22.0, 12.0, seed)
}

fn found_xy(out: &TrackOutput, frame: usize) -> Vec<(f64, f64)> {
    let f = &out.features;
    (0..f.frame.len())
        .filter(|&i| f.frame[i] == frame)
        .map(|i| (f.f.x[i], f.f.y[i]))
        .collect()
}

fn truth_xy(g: &[Grain]) -> Vec<(f64, f64)> {
    g.iter().map(|g| (g.x, g.y)).collect()
}

#[test]
fn all_black_and_all_white_frames() {
    for (name, value) in [("black", 0.0), ("white", 255.0)] {
        let d = scratch(name);
        for k in 0..3 {
            save_png8(&d.join(format!("f{k}.png")), &flat(value, 255.0));
        }
        // With the diameter given: no grains, an empty result and no error.
        let (out, _) = run(&d, &config(Some(9.0)));
        let out = out.unwrap_or_else(|e| panic!("{name}, --diameter 9: {e}"));
        assert_eq!(out.frames, vec![0, 1, 2], "{name}");
        assert!(
            out.features.frame.is_empty(),
            "{name}: features on a flat frame"
        );
        // Automatic diameter: nothing to estimate it from; the error says so and names the
        // frame and the parameter to give.
        let (out, _) = run(&d, &config(None));
        let err = out.err().map(|e| e.to_string()).unwrap_or_default();
        assert!(
            err.contains("frame 0") && err.contains("--diameter") && err.contains("flat"),
            "{name}, automatic diameter: {err:?}"
        );
    }
}

#[test]
fn grains_clipped_at_full_scale_are_located() {
    for (max, bits) in [(255.0, 8), (65535.0, 16)] {
        let g = grains(5);
        let style = Style {
            background: 0.1 * max,
            grain_level: 1.6 * max, // flat tops: clipped at full scale
            max_value: max,
            noise: 0.01 * max,
            ..Style::clean(W, H)
        };
        let f = render(&style, &g, 0, 9);
        let clipped = f.pixels.iter().filter(|&&v| v == max as f32).count();
        assert!(clipped > 12 * 60, "{bits}-bit: {clipped} clipped pixels");
        let d = scratch(&format!("sat{bits}"));
        if bits == 8 {
            save_png8(&d.join("f0.png"), &f);
        } else {
            save_png16(&d.join("f0.png"), &f);
        }
        let (out, _) = run(&d, &config(None));
        let out = out.unwrap_or_else(|e| panic!("{bits}-bit saturated: {e}"));
        let (recall, precision, rms, _) = score(&truth_xy(&g), &found_xy(&out, 0), 3.0);
        // A flat top has no brightness gradient inside, but its edge is as sharp as any
        // grain's: the fit sits on the edge, so centres stay well under 0.2 px.
        assert!(
            recall == 1.0 && precision == 1.0 && rms < 0.2,
            "{bits}-bit saturated: recall {recall}, precision {precision}, rms {rms} px"
        );
    }
}

#[test]
fn one_frame_gives_one_point_tracks() {
    let g = grains(7);
    let f = render(&Style::grainy(W, H), &g, 0, 3);
    let d = scratch("one");
    save_png8(&d.join("only.png"), &f);
    let (out, _) = run(&d, &config(None));
    let out = out.unwrap();
    assert_eq!(out.frames, vec![0]);
    let (recall, _, _, _) = score(&truth_xy(&g), &found_xy(&out, 0), 3.0);
    assert!(recall >= 0.9, "one frame: recall {recall}");
    let ids: std::collections::BTreeSet<usize> = out.features.particle.iter().copied().collect();
    assert_eq!(ids.len(), out.features.particle.len(), "one id per feature");
}

#[test]
fn mixed_sizes_are_named_or_skipped() {
    let d = scratch("mixed");
    let g = grains(3);
    for k in 0..4 {
        let (w, h) = if k == 2 { (W, H + 8) } else { (W, H) };
        let f = render(&Style::grainy(w, h), &g, k, k as u64);
        save_png8(&d.join(format!("f{k}.png")), &f);
    }
    let (out, _) = run(&d, &config(Some(12.0)));
    let err = out.err().map(|e| e.to_string()).unwrap_or_default();
    assert!(
        err.contains("frame 2")
            && err.contains("f2.png")
            && err.contains(&format!("{W}×{}", H + 8))
            && err.contains(&format!("{W}×{H}")),
        "{err:?}"
    );
    let cfg = TrackConfig {
        skip_bad: true,
        ..config(Some(12.0))
    };
    let (out, warnings) = run(&d, &cfg);
    let out = out.unwrap();
    assert_eq!(out.frames, vec![0, 1, 3], "a gap where the odd frame was");
    assert_eq!(out.bad_frames.len(), 1);
    assert!(
        warnings.len() == 1 && warnings[0].contains("frame 2"),
        "{warnings:?}"
    );
}

/// The frames of a short run, written by `save`, with frame `cut` of them cut to half its bytes.
fn truncated_folder(name: &str, ext: &str, cut: usize) -> PathBuf {
    let d = scratch(name);
    let g = grains(11);
    for k in 0..4 {
        let f = render(&Style::grainy(W, H), &g, k, k as u64);
        let path = d.join(format!("f{k}.{ext}"));
        save_png8(&path, &f); // `image` picks PNG or TIFF from the extension
        if k == cut {
            let bytes = std::fs::read(&path).unwrap();
            std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
        }
    }
    d
}

#[test]
fn truncated_png_and_tiff_are_named_or_skipped() {
    for ext in ["png", "tif"] {
        let d = truncated_folder(&format!("cut-{ext}"), ext, 1);
        let (out, _) = run(&d, &config(Some(12.0)));
        let err = out.err().map(|e| e.to_string()).unwrap_or_default();
        assert!(
            err.contains("frame 1") && err.contains(&format!("f1.{ext}")),
            "{ext}: {err:?}"
        );
        let cfg = TrackConfig {
            skip_bad: true,
            ..config(Some(12.0))
        };
        let (out, warnings) = run(&d, &cfg);
        let out = out.unwrap();
        assert_eq!(out.frames, vec![0, 2, 3], "{ext}");
        assert!(warnings[0].contains("frame 1"), "{ext}: {warnings:?}");
    }
    // A multi-page TIFF cut inside its third page: pages 0 and 1 read, page 2 (and anything
    // after it) is named.
    let d = scratch("cut-stack");
    let path = d.join("stack.tif");
    {
        let file = std::fs::File::create(&path).unwrap();
        let mut enc = tiff::encoder::TiffEncoder::new(file).unwrap();
        for k in 0..4 {
            let f = render(&Style::grainy(W, H), &grains(2), k, k as u64);
            let v: Vec<u8> = f.pixels.iter().map(|&v| v as u8).collect();
            enc.write_image::<tiff::encoder::colortype::Gray8>(W as u32, H as u32, &v)
                .unwrap();
        }
    }
    let bytes = std::fs::read(&path).unwrap();
    let page = bytes.len() / 4;
    std::fs::write(&path, &bytes[..2 * page + page / 2]).unwrap();
    let mut r = FrameReader::open(path.to_str().unwrap(), &InputOptions::default()).unwrap();
    let mut got = Vec::new();
    loop {
        let b = r.next_batch(2);
        if b.is_empty() {
            break;
        }
        got.extend(b);
    }
    assert!(got[0].result.is_ok() && got[1].result.is_ok());
    assert!(got.len() >= 3, "{} pages reported", got.len());
    let e = got[2].result.as_ref().unwrap_err().to_string();
    assert!(e.contains("frame 2") && e.contains("stack.tif"), "{e}");
}

fn cine_frames(n: usize, max: f64) -> (Vec<Vec<u16>>, Vec<Grain>) {
    let g = grains(13);
    let style = Style {
        background: 0.2 * max,
        grain_level: 0.8 * max,
        noise: 0.01 * max,
        max_value: max,
        ..Style::clean(W, H)
    };
    let frames = (0..n)
        .map(|k| {
            render(&style, &g, k, k as u64)
                .pixels
                .iter()
                .map(|&v| v as u16)
                .collect()
        })
        .collect();
    (frames, g)
}

fn write_test_cine(path: &Path, frames: &[Vec<u16>], real_bpp: u32) {
    let n = frames.len();
    write_cine(
        path,
        &CineWrite {
            width: W,
            height: H,
            bit_count: 16,
            real_bpp,
            top_down: false,
            frames,
            timestamps_s: &vec![1.7e9; n],
            exposures_s: &vec![1e-4; n],
        },
    )
    .unwrap();
}

#[test]
fn truncated_cine_is_named_or_skipped() {
    let d = scratch("cut-cine");
    let (frames, _) = cine_frames(4, 4095.0);
    let path = d.join("run.cine");
    write_test_cine(&path, &frames, 12);
    let full = std::fs::read(&path).unwrap();
    // Cut inside image 2: images 0 and 1 read, 2 and 3 are named.
    let image = W * H * 2 + 8;
    std::fs::write(&path, &full[..full.len() - image - image / 2]).unwrap();
    let (out, _) = run(&path, &config(Some(12.0)));
    let err = out.err().map(|e| e.to_string()).unwrap_or_default();
    assert!(
        err.contains("frame 2") && err.contains("run.cine") && err.contains("truncated"),
        "{err:?}"
    );
    let cfg = TrackConfig {
        skip_bad: true,
        ..config(Some(12.0))
    };
    let (out, warnings) = run(&path, &cfg);
    let out = out.unwrap();
    assert_eq!(out.frames, vec![0, 1]);
    assert_eq!(warnings.len(), 2, "{warnings:?}");
    assert!(warnings[0].contains("frame 2") && warnings[1].contains("frame 3"));
    // Cut inside the headers: the file is refused as a whole, by name.
    std::fs::write(&path, &full[..100]).unwrap();
    let (out, _) = run(&path, &config(Some(12.0)));
    let err = out.err().map(|e| e.to_string()).unwrap_or_default();
    assert!(
        err.contains("run.cine") && err.contains("file ends"),
        "{err:?}"
    );
}

#[test]
fn no_grains_is_an_empty_result() {
    // Layers with no grain in them, noisy and with the small grains' texture: nothing to
    // track, and not an error. A grain of 12 px at the synthetic contrast (140 counts) has a
    // mass of about 140 · π · 6² ≈ 16000; a minmass of 2000 sits far above every noise or
    // texture peak and far below every grain (the control below finds them all).
    let styles = [
        (
            "noise",
            Style {
                noise: 6.0,
                ..Style::clean(W, H)
            },
        ),
        ("texture", Style::grainy(W, H)),
    ];
    let with_minmass = |m: Option<f64>| TrackConfig {
        locate: LocateOptions {
            diameter: Some(12.0),
            minmass: m,
            ..LocateOptions::default()
        },
        ..config(None)
    };
    for (name, style) in &styles {
        let d = scratch(&format!("empty-{name}"));
        for k in 0..3 {
            save_png8(
                &d.join(format!("f{k}.png")),
                &render(style, &[], k, k as u64),
            );
        }
        let (out, _) = run(&d, &with_minmass(Some(2000.0)));
        let out = out.unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(out.frames, vec![0, 1, 2]);
        assert!(
            out.features.frame.is_empty(),
            "{name}: {} features on a layer without grains",
            out.features.frame.len()
        );
        // The automatic minmass has no grains to split from the peaks of the layer, so it
        // keeps some of them (README, "The extremes"): still no error.
        let (out, _) = run(&d, &with_minmass(None));
        out.unwrap_or_else(|e| panic!("{name}, automatic minmass: {e}"));
        // Control: the same layer with grains on it, at the same minmass: all found.
        let g = grains(17);
        let d = scratch(&format!("full-{name}"));
        save_png8(&d.join("f0.png"), &render(style, &g, 0, 5));
        let (out, _) = run(&d, &with_minmass(Some(2000.0)));
        let (recall, precision, _, _) = score(&truth_xy(&g), &found_xy(&out.unwrap(), 0), 3.0);
        assert!(
            recall == 1.0 && precision == 1.0,
            "{name} with grains: recall {recall}, precision {precision}"
        );
    }
}

#[test]
fn grains_only_at_the_border() {
    // Half outside the frame: centres on the first and last row and column, and in the corners.
    let r = 6.0;
    let (xm, ym) = ((W - 1) as f64, (H - 1) as f64);
    let g: Vec<Grain> = [
        (0.0, 40.0),
        (xm, 70.0),
        (50.0, 0.0),
        (110.0, ym),
        (0.0, 0.0),
        (xm, ym),
    ]
    .iter()
    .map(|&(x, y)| Grain { x, y, radius: r })
    .collect();
    let f = render(&Style::grainy(W, H), &g, 0, 4);
    let d = scratch("border");
    save_png8(&d.join("f0.png"), &f);
    for refine in [
        RefineMethod::Fit,
        RefineMethod::Radial,
        RefineMethod::Centroid,
    ] {
        let cfg = TrackConfig {
            locate: LocateOptions {
                diameter: Some(2.0 * r),
                refine,
                ..LocateOptions::default()
            },
            ..config(None)
        };
        let (out, _) = run(&d, &cfg);
        let out = out.unwrap_or_else(|e| panic!("{refine:?}: {e}"));
        let found = found_xy(&out, 0);
        for &(x, y) in &found {
            assert!(
                x.is_finite()
                    && y.is_finite()
                    && (-r..=xm + r).contains(&x)
                    && (-r..=ym + r).contains(&y),
                "{refine:?}: feature at ({x}, {y})"
            );
        }
        let (recall, precision, _, _) = score(&truth_xy(&g), &found, 0.5 * r);
        match refine {
            // trackpy's rule (`edges = false`): features within the margin are dropped, so
            // none of the edge grains is reported (the layer's texture peaks inside are).
            RefineMethod::Centroid => assert!(
                recall == 0.0,
                "centroid keeps edge grains: recall {recall}, found {found:?}"
            ),
            // kinkseg's default (`edges = true`): half grains are located, within half a
            // radius of their true centres.
            _ => assert!(
                recall >= 4.0 / 6.0 && precision >= 0.8,
                "{refine:?}: recall {recall}, precision {precision}, found {found:?}"
            ),
        }
    }
}

#[test]
fn twelve_bits_in_sixteen_keep_the_automatic_choices() {
    // The same scene at 8 bits, and at 12 bits stored in a 16-bit PNG and in a .cine
    // (RealBPP 12): the automatic diameter, invert and minmass find the same grains.
    let (frames12, g) = cine_frames(2, 4095.0);
    let d = scratch("12bit");
    let png_dir = d.join("png");
    std::fs::create_dir_all(&png_dir).unwrap();
    for (k, f) in frames12.iter().enumerate() {
        let frame = Frame::new(k, W, H, 65535.0, f.iter().map(|&v| v as f32).collect());
        assert!(frame.pixels.iter().all(|&v| v <= 4095.0));
        save_png16(&png_dir.join(format!("f{k}.png")), &frame);
    }
    let cine = d.join("run.cine");
    write_test_cine(&cine, &frames12, 12);
    let dir8 = d.join("png8");
    std::fs::create_dir_all(&dir8).unwrap();
    for (k, f) in frames12.iter().enumerate() {
        let frame = Frame::new(k, W, H, 255.0, f.iter().map(|&v| (v / 16) as f32).collect());
        save_png8(&dir8.join(format!("f{k}.png")), &frame);
    }
    let mut diameters = Vec::new();
    for input in [&dir8, &png_dir, &cine] {
        let (out, _) = run(input, &config(None));
        let out = out.unwrap_or_else(|e| panic!("{}: {e}", input.display()));
        let p = out.params.as_ref().unwrap();
        assert!(out.diameter_estimated && out.invert_auto && out.minmass_auto);
        assert!(
            !p.invert,
            "{}: bright grains taken as dark",
            input.display()
        );
        diameters.push(p.diameter);
        let (recall, precision, rms, _) = score(&truth_xy(&g), &found_xy(&out, 1), 3.0);
        assert!(
            recall == 1.0 && precision == 1.0 && rms < 0.2,
            "{}: recall {recall}, precision {precision}, rms {rms}",
            input.display()
        );
    }
    // The true diameter is 12 px; the estimate must not depend on the container.
    for d in &diameters {
        assert!((d - 12.0).abs() < 2.0, "diameters {diameters:?}");
        assert!((d - diameters[0]).abs() < 0.3, "diameters {diameters:?}");
    }
}

#[test]
fn cine_claiming_more_bits_than_its_container_is_refused() {
    // RealBPP above the container's bits gave a wrong full scale (24 bits in 16: 2²⁴ − 1, so
    // `invert` mirrored around a value no pixel reaches) and, from 64 bits up, a shift overflow.
    let d = scratch("cine-bits");
    let (frames, _) = cine_frames(1, 4095.0);
    for bits in [17, 24, 64, 200] {
        let path = d.join(format!("b{bits}.cine"));
        write_test_cine(&path, &frames, bits);
        let (out, _) = run(&path, &config(Some(12.0)));
        let err = out.err().map(|e| e.to_string()).unwrap_or_default();
        assert!(
            err.contains(&format!("b{bits}.cine"))
                && err.contains(&format!("RealBPP {bits}"))
                && err.contains("16-bit container"),
            "{bits}: {err:?}"
        );
    }
}
