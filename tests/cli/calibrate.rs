//! `kinkseg calibrate` end to end: on a render's frames, whose camera.toml is known, a copy
//! without it is calibrated from the box's walls, two points of its geometry, walls found in
//! padded frames and a given frame rate; the strobe's phase and parity from a recording made of
//! `kinkseg drive --sync`'s channel 2 and a synthetic trigger train, for both parities and a
//! Δφ ≠ 0; the readers accept the file. Refusals and bad input: [`refusals`].

use std::f64::consts::{FRAC_PI_2, TAU};
use std::path::{Path, PathBuf};

use crate::common::{kinkseg, refused, scratch, text};

mod refusals;

const F: f64 = 92.0;

fn table(path: &Path) -> toml::Table {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .parse()
        .unwrap()
}

fn num(t: &toml::Table, k: &str) -> f64 {
    let v = t.get(k).unwrap_or_else(|| panic!("no {k} in {t:?}"));
    v.as_float()
        .or_else(|| v.as_integer().map(|i| i as f64))
        .unwrap()
}

/// Two noiseless frames of kin-still at 2 px per σ (320 × 240 px, the box 0.0264 × 0.0198 m:
/// a whole number of pixels each way) in `dir/fr`, and a copy of the frames alone in `dir/lab`.
fn frames(dir: &Path) -> (toml::Table, PathBuf) {
    let out = kinkseg(
        dir,
        &[
            "render",
            "--scene",
            "kin-still",
            "--frames",
            "2",
            "--px-per-sigma",
            "2",
            "--noiseless",
            "--out",
            "fr",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    let lab = dir.join("lab");
    std::fs::create_dir_all(&lab).unwrap();
    for k in 0..2 {
        let name = format!("frame_{k:05}.png");
        std::fs::copy(dir.join("fr").join(&name), lab.join(&name)).unwrap();
    }
    (table(&dir.join("fr/camera.toml")), lab)
}

fn ok(dir: &Path, args: &[&str]) -> String {
    let out = kinkseg(dir, args);
    assert!(out.status.success(), "{}", text(&out));
    text(&out)
}

/// The scale from the box's walls (the frame's outer pixel boundaries) and from two opposite
/// corners of the box, and the interval from --frame-rate, against the render's camera.toml.
///
/// Tolerance: the render makes the frame round(Lx / m_per_px) px wide, so walls at −0.5 and
/// w − 0.5 give Lx / w, within 0.5 / w of m_per_px in general; kin-still at 2 px per σ is a
/// whole 320 × 240 px, so here both ways agree to rounding (1e-9 relative is asserted).
#[test]
fn the_renders_scale_and_interval_come_back() {
    let dir = scratch("calibrate-scale");
    let (truth, _) = frames(&dir);
    let m = num(&truth, "m_per_px");
    let dt = num(&truth, "frame_interval_s");
    let (lx, ly): (f64, f64) = (0.0264, 0.0198);
    let rate = format!("{}", 1.0 / dt);
    let inner = lx.to_string();
    ok(
        &dir,
        &[
            "calibrate",
            "lab",
            "--wall-columns",
            "-0.5,319.5",
            "--inner-width-m",
            &inner,
            "--frame-rate",
            &rate,
            "--freq",
            "92",
            "--layer-depth-m",
            "1.65e-3",
        ],
    );
    let cam = table(&dir.join("lab/camera.toml"));
    assert!((num(&cam, "m_per_px") / m - 1.0).abs() < 1e-9, "{cam:?}");
    assert!((num(&cam, "frame_interval_s") / dt - 1.0).abs() < 1e-12);
    let origin = cam["origin_m"].as_array().unwrap();
    let x0 = origin[0].as_float().unwrap();
    assert!(
        (x0 - m / 2.0).abs() < 1e-12,
        "x0 = {x0}, the render's {m}/2"
    );
    assert_eq!(num(&cam, "width_px"), 320.0);
    assert_eq!(num(&cam, "height_px"), 240.0);
    assert_eq!(num(&cam, "frames"), 2.0);
    assert_eq!(num(&cam, "bits"), 8.0);
    assert_eq!(cam["source"].as_str(), Some("lab:lab"));
    let prov = cam["provenance"].as_table().unwrap();
    assert_eq!(prov["written_by"].as_str(), Some("kinkseg calibrate"));
    for key in [
        "m_per_px",
        "origin_m",
        "frame_interval_s",
        "drive_frequency_hz",
    ] {
        assert!(prov.contains_key(key), "no provenance for {key}: {prov:?}");
    }
    assert!(
        prov["m_per_px"]
            .as_str()
            .unwrap()
            .contains("320.00 px apart"),
        "{prov:?}"
    );
    // The analysis reads it (extra keys ignored), as it reads the render's.
    let cal = kinkseg::io::trackdir::calibration(
        &dir.join("lab"),
        &kinkseg::io::trackdir::CalibrationFlags::default(),
        3.0,
    )
    .unwrap();
    assert!((cal.m_per_px / m - 1.0).abs() < 1e-9);
    assert!((cal.recording.kink_length_m - ly).abs() < 1e-12);
    assert!((cal.recording.frame_interval_s / dt - 1.0).abs() < 1e-12);
    // Two opposite corners of the box, √(Lx² + Ly²) apart.
    let diag = lx.hypot(ly).to_string();
    ok(
        &dir,
        &[
            "calibrate",
            "lab",
            "--points",
            "-0.5,-0.5,319.5,239.5",
            "--distance-m",
            &diag,
            "--frame-interval-s",
            &dt.to_string(),
            "--freq",
            "92",
            "--out",
            "lab/points.toml",
        ],
    );
    let cam = table(&dir.join("lab/points.toml"));
    assert!((num(&cam, "m_per_px") / m - 1.0).abs() < 1e-9, "{cam:?}");
    assert!(
        cam["provenance"]["origin_m"]
            .as_str()
            .unwrap()
            .contains("not measured")
    );
}

/// Every key render writes, and no other, when every value is given.
#[test]
fn the_keys_are_the_renders() {
    let dir = scratch("calibrate-keys");
    let (truth, _) = frames(&dir);
    ok(
        &dir,
        &[
            "calibrate",
            "lab",
            "--m-per-px",
            "8.25e-5",
            "--origin-m",
            "4.125e-5,4.125e-5",
            "--frame-rate",
            "46",
            "--freq",
            "92",
            "--strobe-phase-deg",
            "90",
            "--strobe-parity",
            "0",
            "--layer-depth-m",
            "1.65e-3",
            "--sigma-m",
            "165e-6",
            "--large-diameter-m",
            "650e-6",
        ],
    );
    let cam = table(&dir.join("lab/camera.toml"));
    let mine: Vec<&String> = cam.keys().filter(|k| *k != "provenance").collect();
    let theirs: Vec<&String> = truth.keys().collect();
    assert_eq!(mine, theirs);
    assert!((num(&cam, "strobe_phase_rad") - num(&truth, "strobe_phase_rad")).abs() < 1e-12);
    let prov = cam["provenance"].as_table().unwrap();
    for k in theirs {
        assert!(prov.contains_key(k.as_str()), "no provenance for {k}");
    }
}

/// The render's frames padded with dark walls either side (24 and 20 px): the walls found.
///
/// Tolerance: each wall lands within 0.3 px of the padding's boundary (the centroid of the
/// step, which the layer's texture in the first column moves a little), so m_per_px within
/// 0.6 / 320 ≈ 0.19 % (0.25 % asserted) and x0 within 0.3 px.
#[test]
fn walls_are_found_in_padded_frames() {
    let dir = scratch("calibrate-walls");
    let (truth, lab) = frames(&dir);
    let m = num(&truth, "m_per_px");
    let padded = dir.join("padded");
    std::fs::create_dir_all(&padded).unwrap();
    for k in 0..2 {
        let name = format!("frame_{k:05}.png");
        let img = image::open(lab.join(&name)).unwrap().to_luma8();
        let (w, h) = img.dimensions();
        let mut out = image::GrayImage::from_pixel(w + 44, h, image::Luma([12u8]));
        image::imageops::overlay(&mut out, &img, 24, 0);
        out.save(padded.join(&name)).unwrap();
    }
    ok(
        &dir,
        &[
            "calibrate",
            "padded",
            "--find-walls",
            "--inner-width-m",
            "0.0264",
            "--frame-rate",
            "46",
            "--freq",
            "92",
        ],
    );
    let cam = table(&padded.join("camera.toml"));
    let mp = num(&cam, "m_per_px");
    assert!((mp / m - 1.0).abs() < 2.5e-3, "{mp} vs {m}");
    let x0 = cam["origin_m"][0].as_float().unwrap();
    assert!((x0 - (-23.5 * m)).abs() < 0.3 * m, "x0 = {x0}");
    assert!(
        cam["provenance"]["m_per_px"]
            .as_str()
            .unwrap()
            .contains("walls found at columns 23.")
    );
    // Shot and read noise on the layer (kin-moving, its kink off-centre) and a textured wall
    // (25 ± 10 counts), 30 and 17 px wide.
    ok(
        &dir,
        &[
            "render",
            "--scene",
            "kin-moving",
            "--frames",
            "3",
            "--px-per-sigma",
            "2",
            "--out",
            "noisy",
        ],
    );
    let textured = dir.join("textured");
    std::fs::create_dir_all(&textured).unwrap();
    let mut seed = 12345u64;
    for k in 0..3 {
        let name = format!("frame_{k:05}.png");
        let img = image::open(dir.join("noisy").join(&name))
            .unwrap()
            .to_luma8();
        let (w, h) = img.dimensions();
        let mut out = image::GrayImage::from_fn(w + 47, h, |_, _| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            image::Luma([15 + ((seed >> 59) * 20 / 31) as u8])
        });
        image::imageops::overlay(&mut out, &img, 30, 0);
        out.save(textured.join(&name)).unwrap();
    }
    ok(
        &dir,
        &[
            "calibrate",
            "textured",
            "--find-walls",
            "--inner-width-m",
            "0.0264",
            "--frame-rate",
            "46",
            "--freq",
            "92",
        ],
    );
    let cam = table(&textured.join("camera.toml"));
    let mp = num(&cam, "m_per_px");
    assert!((mp / m - 1.0).abs() < 2.5e-3, "noisy: {mp} vs {m}");
    let x0 = cam["origin_m"][0].as_float().unwrap();
    assert!((x0 - (-29.5 * m)).abs() < 0.3 * m, "noisy: x0 = {x0}");
    // The unpadded frames end inside the walls: refused, saying why.
    let out = kinkseg(
        &dir,
        &[
            "calibrate",
            "lab",
            "--find-walls",
            "--inner-width-m",
            "0.0264",
            "--frame-rate",
            "46",
            "--freq",
            "92",
        ],
    );
    refused(
        &out,
        &["--find-walls", "no wall in the", "--wall-columns L,R"],
    );
    assert!(!lab.join("camera.toml").exists());
}

/// The drive's sync channel (channel 2 of `kinkseg drive --sync`) read back.
fn sync_of(path: &Path) -> (u32, Vec<f32>, Vec<f32>) {
    let mut r = hound::WavReader::open(path).unwrap();
    let spec = r.spec();
    assert_eq!(spec.channels, 2);
    let s: Vec<f32> = r.samples::<f32>().map(|s| s.unwrap()).collect();
    let z = s.iter().step_by(2).copied().collect();
    let sync = s.iter().skip(1).step_by(2).copied().collect();
    (spec.sample_rate, z, sync)
}

/// A two-channel recording: `first` then trigger pulses (0.2 ms, 0 → 1) at the drive's
/// fundamental phase `phi` in period `parity`, once per 2T, both after `lead_s` of silence.
fn recording(path: &Path, rate: u32, first: &[f32], phi: f64, parity: u8, lead_s: f64) {
    let lead = (lead_s * f64::from(rate)) as usize;
    let n = first.len();
    let dur = n as f64 / f64::from(rate);
    let times: Vec<f64> = (1..)
        .map(|k| (2.0 * k as f64 + f64::from(parity) + phi / TAU) / F)
        .take_while(|t| *t < dur - 0.02)
        .collect();
    let spec = hound::WavSpec {
        channels: 2,
        sample_rate: rate,
        bits_per_sample: 32,
        sample_format: hound::SampleFormat::Float,
    };
    let mut w = hound::WavWriter::create(path, spec).unwrap();
    let mut next = 0usize;
    for i in 0..lead + n {
        let (a, t) = if i < lead {
            (0.0, f64::NAN)
        } else {
            (first[i - lead], (i - lead) as f64 / f64::from(rate))
        };
        while next < times.len() && t >= times[next] + 2e-4 {
            next += 1;
        }
        let b = if next < times.len() && t >= times[next] && t < times[next] + 2e-4 {
            1.0
        } else {
            0.0
        };
        w.write_sample(a).unwrap();
        w.write_sample(b as f32).unwrap();
    }
    w.finalize().unwrap();
}

fn circ(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(TAU);
    d.min(TAU - d)
}

/// Phase and parity from the drive's sync channel and a trigger train, for both parities,
/// with Δφ = 0 (no sidecar) and Δφ = 1 rad (the sidecar undoes it).
///
/// Tolerance 0.02 rad: each sync edge and each trigger is timed to half a sample (10 µs at
/// 48 kHz), 2π·92 Hz × 10 µs = 0.006 rad of the fundamental each.
#[test]
fn strobe_phase_and_parity_from_a_sync_recording() {
    let dir = scratch("calibrate-sync");
    let (_, _) = frames(&dir);
    for (dphi, name) in [("const:0", "d0.wav"), ("const:1.0", "d1.wav")] {
        ok(
            &dir,
            &[
                "drive",
                "--freq",
                "92",
                "--a-max-g",
                "5",
                "--dphi",
                dphi,
                "--duration",
                "1.2",
                "--sync",
                "--out",
                name,
            ],
        );
        let (rate, _, sync) = sync_of(&dir.join(name));
        for (parity, phi) in [(0u8, FRAC_PI_2), (1, FRAC_PI_2), (0, 5.0), (1, 0.4)] {
            let rec = format!("rec-{name}-{parity}-{phi}.wav");
            recording(&dir.join(&rec), rate, &sync, phi, parity, 0.05);
            let out_name = format!("lab/cam-{name}-{parity}-{phi}.toml");
            let side = name.replace(".wav", ".toml");
            let mut args = vec![
                "calibrate",
                "lab",
                "--wall-columns",
                "-0.5,319.5",
                "--inner-width-m",
                "0.0264",
                "--frame-rate",
                "46",
                "--sync",
                &rec,
                "--sync-channel",
                "1",
                "--trigger-channel",
                "2",
                "--out",
                &out_name,
            ];
            if dphi == "const:0" {
                args.extend(["--freq", "92"]);
            } else {
                args.extend(["--drive-sidecar", &side]);
            }
            ok(&dir, &args);
            let cam = table(&dir.join(&out_name));
            assert_eq!(
                num(&cam, "strobe_parity"),
                f64::from(parity),
                "{dphi} {phi}"
            );
            let p = num(&cam, "strobe_phase_rad");
            assert!(circ(p, phi) < 0.02, "{dphi}, parity {parity}: {p} vs {phi}");
            assert_eq!(num(&cam, "drive_frequency_hz"), 92.0);
            let prov = cam["provenance"].as_table().unwrap();
            assert!(
                prov["strobe_parity"]
                    .as_str()
                    .unwrap()
                    .starts_with(&format!("period {parity}"))
            );
            if dphi != "const:0" {
                assert!(
                    prov["strobe_phase_rad"]
                        .as_str()
                        .unwrap()
                        .contains("Δφ = 1 rad undone")
                );
            }
        }
    }
}

/// A Δφ step during the recording: the sync's edges move by Δφ/(πf) at the step, the exposures
/// (locked to the fundamental) do not; the sidecar's program, placed by the step's marker
/// pulse (or by --drive-start-s), undoes it. Without the sidecar the exposures look unlocked.
#[test]
fn a_dphi_step_is_undone_by_the_sidecar_and_its_marker() {
    let dir = scratch("calibrate-step");
    let (_, _) = frames(&dir);
    ok(
        &dir,
        &[
            "drive",
            "--freq",
            "92",
            "--a-max-g",
            "5",
            "--dphi",
            "step:0.5,2.0944",
            "--continuous-step",
            "--duration",
            "1.2",
            "--sync",
            "--out",
            "step.wav",
        ],
    );
    let (rate, _, sync) = sync_of(&dir.join("step.wav"));
    recording(&dir.join("rec.wav"), rate, &sync, 2.2, 1, 0.05);
    let base = [
        "calibrate",
        "lab",
        "--m-per-px",
        "8.25e-5",
        "--frame-rate",
        "46",
        "--sync",
        "rec.wav",
    ];
    for (extra, out) in [
        (vec!["--drive-sidecar", "step.toml"], "lab/marker.toml"),
        (
            vec!["--drive-sidecar", "step.toml", "--drive-start-s", "0.05"],
            "lab/start.toml",
        ),
    ] {
        ok(&dir, &[&base[..], &extra, &["--out", out]].concat());
        let cam = table(&dir.join(out));
        assert_eq!(num(&cam, "strobe_parity"), 1.0, "{out}");
        assert!(
            circ(num(&cam, "strobe_phase_rad"), 2.2) < 0.02,
            "{out}: {cam:?}"
        );
        let why = cam["provenance"]["strobe_phase_rad"]
            .as_str()
            .unwrap()
            .to_string();
        assert!(why.contains("its t = 0 at 0.05"), "{why}");
    }
    refused(
        &kinkseg(&dir, &[&base[..], &["--freq", "92"]].concat()),
        &["not locked to the drive"],
    );
}

/// A .cine's time stamps give the interval; a dropped frame is reported.
#[test]
fn a_cine_gives_its_interval_and_its_dropped_frames() {
    use kinkseg_tracking::frame_cine::{CineWrite, write_cine};
    let dir = scratch("calibrate-cine");
    let dt = 2.0 / F;
    let frames: Vec<Vec<u16>> = (0..6).map(|k| vec![100 + k as u16; 64 * 48]).collect();
    // frames 0..=6 but the fifth (k = 4) missing
    let stamps: Vec<f64> = [0, 1, 2, 3, 5, 6]
        .iter()
        .map(|&k| 1.7e9 + f64::from(k) * dt)
        .collect();
    write_cine(
        &dir.join("run.cine"),
        &CineWrite {
            width: 64,
            height: 48,
            bit_count: 16,
            real_bpp: 12,
            top_down: true,
            frames: &frames,
            timestamps_s: &stamps,
            exposures_s: &[1e-4; 6],
        },
    )
    .unwrap();
    let out = kinkseg(
        &dir,
        &[
            "calibrate",
            "run.cine",
            "--m-per-px",
            "1e-4",
            "--freq",
            "92",
        ],
    );
    let t = text(&out);
    assert!(out.status.success(), "{t}");
    assert!(
        t.contains("1 frame(s) dropped (the first gap before frame 4)"),
        "{t}"
    );
    let cam = table(&dir.join("camera.toml"));
    assert!(
        (num(&cam, "frame_interval_s") / dt - 1.0).abs() < 1e-5,
        "{cam:?}"
    );
    assert_eq!((num(&cam, "frames"), num(&cam, "bits")), (6.0, 16.0));
    assert_eq!(cam["source"].as_str(), Some("lab:run.cine"));
    assert!(
        cam["provenance"]["frame_interval_s"]
            .as_str()
            .unwrap()
            .contains("the median of the 5 differences of the .cine's time stamps")
    );
}
