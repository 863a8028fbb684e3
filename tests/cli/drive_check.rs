//! `kinkseg drive-check` and `kinkseg drive --transfer` end to end, on two signal paths that are
//! not the check's own: a model of a shaker written here (a damped resonance integrated in time,
//! its transfer known in closed form) and sox's biquad low-pass (its transfer from the RBJ
//! cookbook formulas sox implements).

use std::f64::consts::PI;
use std::path::Path;

use crate::common::{kinkseg, read_wav, refused, scratch, text};

const G: f64 = 9.806_65;
const RATE: u32 = 16_000;

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn num(v: &serde_json::Value, path: &[&str]) -> f64 {
    let mut x = v;
    for k in path {
        x = &x[*k];
    }
    x.as_f64().unwrap_or_else(|| panic!("{path:?} = {x}"))
}

fn write_pcm(path: &Path, x: &[f64], bits: u16, rate: u32) {
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: rate,
        bits_per_sample: bits,
        sample_format: hound::SampleFormat::Int,
    };
    let full = f64::from((1i32 << (bits - 1)) - 1);
    let mut w = hound::WavWriter::create(path, spec).unwrap();
    for v in x {
        w.write_sample((v.clamp(-1.0, 1.0) * full).round() as i32)
            .unwrap();
    }
    w.finalize().unwrap();
}

/// The shaker: z'' + 2ζω₀z' + ω₀²z = ω₀²u, u the command in metres (the drive file's samples ×
/// its m_per_full_scale), RK4 at the sample rate with u interpolated linearly at half steps.
/// H(ω) = ω₀²/(ω₀² − ω² + 2iζω₀ω). Returns the plate's acceleration (m/s²).
fn shaker(u: &[f64], rate: f64, f0: f64, zeta: f64) -> Vec<f64> {
    let (w0, dt) = (2.0 * PI * f0, 1.0 / rate);
    let acc = |u: f64, z: f64, v: f64| w0 * w0 * (u - z) - 2.0 * zeta * w0 * v;
    let (mut z, mut v) = (0.0, 0.0);
    let mut out = Vec::with_capacity(u.len());
    for k in 0..u.len() {
        let (u0, u1) = (u[k], *u.get(k + 1).unwrap_or(&u[k]));
        let um = 0.5 * (u0 + u1);
        out.push(acc(u0, z, v));
        let (k1z, k1v) = (v, acc(u0, z, v));
        let (k2z, k2v) = (
            v + 0.5 * dt * k1v,
            acc(um, z + 0.5 * dt * k1z, v + 0.5 * dt * k1v),
        );
        let (k3z, k3v) = (
            v + 0.5 * dt * k2v,
            acc(um, z + 0.5 * dt * k2z, v + 0.5 * dt * k2v),
        );
        let (k4z, k4v) = (v + dt * k3v, acc(u1, z + dt * k3z, v + dt * k3v));
        z += dt / 6.0 * (k1z + 2.0 * k2z + 2.0 * k3z + k4z);
        v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
    out
}

fn model_h(f: f64, f0: f64, zeta: f64) -> (f64, f64) {
    let (w, w0) = (2.0 * PI * f, 2.0 * PI * f0);
    let (re, im) = (w0 * w0 - w * w, 2.0 * zeta * w0 * w);
    (w0 * w0 / re.hypot(im), -im.atan2(re))
}

/// δ modulo π into (−π/2, π/2].
fn half(a: f64) -> f64 {
    let w = (2.0 * a).rem_euclid(2.0 * PI);
    0.5 * if w > PI { w - 2.0 * PI } else { w }
}

/// Plays `drive.wav` (with its sidecar) into the shaker model and records the plate with an
/// accelerometer of 100 mV/g into a 24-bit recorder of 1 V full scale, with noise of 1e-4 of
/// full scale and an offset of 0.01, starting `lead` s before the file.
fn record(dir: &Path, drive: &str, out: &str, lead: f64) -> std::path::PathBuf {
    let side: toml::Table = std::fs::read_to_string(dir.join(drive).with_extension("toml"))
        .unwrap()
        .parse()
        .unwrap();
    let m_per_fs = side["m_per_full_scale"].as_float().unwrap();
    let played = read_wav(&dir.join(drive)).1.remove(0);
    let pad = (lead * f64::from(RATE)) as usize;
    let u: Vec<f64> = std::iter::repeat_n(0.0, pad)
        .chain(played.iter().map(|s| s * m_per_fs))
        .chain(std::iter::repeat_n(0.0, 4000))
        .collect();
    let a = shaker(&u, f64::from(RATE), 40.0, 0.3);
    // Deterministic noise: a sum of incommensurate tones far from the lines would be a
    // distortion, so use a small linear congruential generator.
    let mut state: u64 = 12345;
    let x: Vec<f64> = a
        .iter()
        .map(|a| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let r = ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5;
            a / G * 0.1 / 1.0 + 0.01 + 3.46e-4 * r
        })
        .collect();
    let path = dir.join(out);
    write_pcm(&path, &x, 24, RATE);
    path
}

#[test]
fn the_shaker_models_transfer_is_measured_and_drive_transfer_delivers_a_step_and_a_sine() {
    let dir = scratch("drive_check_model");
    let (gf, pf) = model_h(60.0, 40.0, 0.3);
    let (gs, ps) = model_h(30.0, 40.0, 0.3);
    let delta = half(ps - 0.5 * pf);
    for (name, dphi, dur) in [
        ("step", "step:3,120deg", "6"),
        ("sine", "sine:0.2,0.25", "8"),
    ] {
        // The step is placed where z stays continuous; a sine has no jump to place.
        let drive = |out: &str, extra: &[&str]| {
            let mut args = vec![
                "drive",
                "--freq",
                "60",
                "--a-max-g",
                "5",
                "--dphi",
                dphi,
                "--duration",
                dur,
                "--rate",
                "16000",
                "--out",
                out,
            ];
            if name == "step" {
                args.push("--continuous-step");
            }
            args.extend_from_slice(extra);
            kinkseg(&dir, &args)
        };
        // The recording through the 100 mV/g accelerometer and 1 V recorder of `record`.
        let check = |rec: &str, played: &str, out: &str| {
            let o = kinkseg(
                &dir,
                &[
                    "drive-check",
                    rec,
                    "--sensitivity",
                    "100mV/g",
                    "--full-scale-v",
                    "1",
                    "--played",
                    played,
                    "--out",
                    out,
                ],
            );
            assert!(o.status.success(), "{}", text(&o));
            json(&dir.join(out).join("drive-check.json"))
        };
        let wav = format!("{name}.wav");
        let o = drive(&wav, &[]);
        assert!(o.status.success(), "{}", text(&o));
        record(&dir, &wav, &format!("{name}-rec.wav"), 0.37);
        let chk = format!("{name}-check");
        let j = check(&format!("{name}-rec.wav"), &format!("{name}.toml"), &chk);
        let t = |k: &str| num(&j, &["played", "transfer", k]);
        // Gains to 0.5 %: each window's line is good to ~1e-4 relative (noise 1e-4 of full
        // scale against a 0.5 full-scale fundamental), the f/2 line to ~4e-3, medians of
        // ~170 windows; the start-up ring (5/(ζω₀) = 66 ms) is in the first window only.
        assert!(
            (t("gain_f") / gf - 1.0).abs() < 5e-3,
            "{name}: G_f {} vs {gf}",
            t("gain_f")
        );
        assert!(
            (t("gain_sub") / gs - 1.0).abs() < 5e-3,
            "{name}: G_sub {} vs {gs}",
            t("gain_sub")
        );
        // δ to 5 mrad: per window ~4e-3 rad, ~170 windows (measured: within 1.3 mrad).
        assert!(
            (half(t("phase_rad") - delta)).abs() < 5e-3,
            "{name}: δ {} vs {delta}",
            t("phase_rad")
        );
        // Γ of the delivered fundamental: 5 g × |H(f)|.
        assert!((num(&j, &["check", "gamma"]) / (5.0 * gf) - 1.0).abs() < 5e-3);
        // The start found to a few ms (the file starts 0.37 s into the recording).
        assert!((num(&j, &["played", "alignment", "offset_s"]) - 0.37).abs() < 0.01);
        assert!(dir.join(&chk).join("dphi.png").is_file());
        assert!(dir.join(&chk).join("windows.csv").is_file());

        // Corrected and played again: the plate gets the request.
        let wav_c = format!("{name}-corrected.wav");
        let transfer = dir.join(&chk).join("drive-check.json");
        let o = drive(&wav_c, &["--transfer", transfer.to_str().unwrap()]);
        assert!(o.status.success(), "{}", text(&o));
        let side: toml::Table = std::fs::read_to_string(dir.join(&wav_c).with_extension("toml"))
            .unwrap()
            .parse()
            .unwrap();
        assert!(side["transfer"]["target_dphi"].as_str().is_some());
        record(&dir, &wav_c, &format!("{name}-rec2.wav"), 0.21);
        let chk2 = format!("{name}-check2");
        let j = check(
            &format!("{name}-rec2.wav"),
            &format!("{name}-corrected.toml"),
            &chk2,
        );
        let tg = |k: &str| num(&j, &["played", "target", k]);
        // The plate's A and r within 0.5 % and 1 % of the request, Δφ(t) within 0.01 rad
        // RMS (0.05 at most) away from the program's events (measured: A 1.00000, r 1.0003 to
        // 1.0022, Δφ 0.0033 to 0.0039 rad RMS, 0.03 at most).
        assert!(
            (tg("delivered_amplitude_over_target") - 1.0).abs() < 5e-3,
            "{name}: A {}",
            tg("delivered_amplitude_over_target")
        );
        assert!(
            (tg("delivered_sub_ratio_over_target") - 1.0).abs() < 0.01,
            "{name}: r {}",
            tg("delivered_sub_ratio_over_target")
        );
        assert!(
            tg("dphi_rms_rad") < 0.01,
            "{name}: Δφ RMS {}",
            tg("dphi_rms_rad")
        );
        assert!(
            tg("dphi_max_rad") < 0.05,
            "{name}: Δφ max {}",
            tg("dphi_max_rad")
        );
    }
}

#[test]
fn sox_lowpass_is_measured_as_its_rbj_biquad() {
    let dir = scratch("drive_check_sox");
    let o = kinkseg(
        &dir,
        &[
            "drive",
            "--freq",
            "60",
            "--a-max-g",
            "5",
            "--dphi",
            "step:3,120deg",
            "--continuous-step",
            "--duration",
            "6",
            "--rate",
            "8000",
            "--out",
            "d.wav",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let sox = std::process::Command::new("sox")
        .current_dir(&dir)
        .args(["d.wav", "lp.wav", "lowpass", "150", "gain", "-3"])
        .status()
        .expect("sox is needed (apt-get install sox; .ci/run installs it)");
    assert!(sox.success());
    let o = kinkseg(
        &dir,
        &[
            "drive-check",
            "lp.wav",
            "--quantity",
            "signal",
            "--played",
            "d.toml",
            "--out",
            "chk",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    // sox's `lowpass 150` is the RBJ cookbook biquad with Q = 1/√2 at the file's rate.
    let (fs, fc, q) = (8000.0_f64, 150.0_f64, 0.5_f64.sqrt());
    let w0 = 2.0 * PI * fc / fs;
    let (al, c) = (w0.sin() / (2.0 * q), w0.cos());
    let (b, a) = (
        [(1.0 - c) / 2.0, 1.0 - c, (1.0 - c) / 2.0],
        [1.0 + al, -2.0 * c, 1.0 - al],
    );
    let h = |f: f64| {
        let w = 2.0 * PI * f / fs;
        let z = |k: f64| ((-k * w).cos(), (-k * w).sin());
        let (n_re, n_im) = (
            b[0] + b[1] * z(1.0).0 + b[2] * z(2.0).0,
            b[1] * z(1.0).1 + b[2] * z(2.0).1,
        );
        let (d_re, d_im) = (
            a[0] + a[1] * z(1.0).0 + a[2] * z(2.0).0,
            a[1] * z(1.0).1 + a[2] * z(2.0).1,
        );
        let g = 10f64.powf(-3.0 / 20.0);
        (
            g * n_re.hypot(n_im) / d_re.hypot(d_im),
            n_im.atan2(n_re) - d_im.atan2(d_re),
        )
    };
    let ((gf, pf), (gs, ps)) = (h(60.0), h(30.0));
    let j = json(&dir.join("chk/drive-check.json"));
    let t = |k: &str| num(&j, &["played", "transfer", k]);
    // Noise-free but for sox's float rounding: 0.1 % and 1 mrad.
    assert!(
        (t("gain_f") / gf - 1.0).abs() < 1e-3,
        "{} vs {gf}",
        t("gain_f")
    );
    assert!(
        (t("gain_sub") / gs - 1.0).abs() < 1e-3,
        "{} vs {gs}",
        t("gain_sub")
    );
    assert!((half(t("phase_rad") - (ps - 0.5 * pf))).abs() < 1e-3);
    // The played signal recorded beside it (sox -M: channel 1 the file, 2 the filtered one)
    // gives the filter's own phases at f and f/2.
    let sox = std::process::Command::new("sox")
        .current_dir(&dir)
        .args(["-M", "d.wav", "lp.wav", "two.wav"])
        .status()
        .unwrap();
    assert!(sox.success());
    let o = kinkseg(
        &dir,
        &[
            "drive-check",
            "two.wav",
            "--channel",
            "2",
            "--reference-channel",
            "1",
            "--quantity",
            "signal",
            "--freq",
            "60",
            "--out",
            "chk2",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let j = json(&dir.join("chk2/drive-check.json"));
    let wrap = |a: f64| {
        let w = a.rem_euclid(2.0 * PI);
        if w > PI { w - 2.0 * PI } else { w }
    };
    assert!(
        wrap(num(&j, &["phases", "phase_f_rad"]) - pf).abs() < 1e-3,
        "{j}"
    );
    assert!(
        wrap(num(&j, &["phases", "phase_sub_rad"]) - ps).abs() < 1e-3,
        "{j}"
    );
}

#[test]
fn bad_recordings_are_refused_or_flagged_with_the_reason() {
    let dir = scratch("drive_check_bad");
    let o = kinkseg(
        &dir,
        &[
            "drive",
            "--freq",
            "60",
            "--a-max-g",
            "5",
            "--duration",
            "2",
            "--rate",
            "8000",
            "--out",
            "d.wav",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let x = read_wav(&dir.join("d.wav")).1.remove(0);
    // Clipped: the signal at 3× into a 16-bit file.
    let clipped: Vec<f64> = x.iter().map(|v| 3.0 * v).collect();
    write_pcm(&dir.join("clipped.wav"), &clipped, 16, 8000);
    let o = kinkseg(
        &dir,
        &[
            "drive-check",
            "clipped.wav",
            "--quantity",
            "signal",
            "--freq",
            "60",
            "--out",
            "c1",
        ],
    );
    refused(&o, &["clipped", "--allow-clipped"]);
    assert!(!dir.join("c1").exists());
    // Too short for the window: 0.1 s against 8T = 0.133 s.
    write_pcm(&dir.join("short.wav"), &x[..800], 16, 8000);
    let o = kinkseg(
        &dir,
        &[
            "drive-check",
            "short.wav",
            "--quantity",
            "signal",
            "--freq",
            "60",
            "--out",
            "c2",
        ],
    );
    refused(&o, &["shorter than one analysis window"]);
    // The wrong rate in the header: 8000 Hz samples labelled 8400 Hz.
    write_pcm(&dir.join("rate.wav"), &x, 16, 8400);
    let o = kinkseg(
        &dir,
        &[
            "drive-check",
            "rate.wav",
            "--quantity",
            "signal",
            "--freq",
            "60",
            "--out",
            "c3",
        ],
    );
    refused(&o, &["sample rate"]);
    // No sensitivity for an accelerometer.
    let o = kinkseg(
        &dir,
        &["drive-check", "d.wav", "--freq", "60", "--out", "c4"],
    );
    refused(&o, &["--sensitivity"]);
    // No f/2 line (r = 0): flagged, and its transfer cannot correct a drive.
    let o = kinkseg(
        &dir,
        &[
            "drive",
            "--freq",
            "60",
            "--a-max-g",
            "5",
            "--sub-ratio",
            "0",
            "--duration",
            "2",
            "--rate",
            "8000",
            "--out",
            "r0.wav",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = kinkseg(
        &dir,
        &[
            "drive-check",
            "r0.wav",
            "--quantity",
            "signal",
            "--played",
            "r0.toml",
            "--out",
            "c5",
        ],
    );
    refused(&o, &["r = 0"]);
    let o = kinkseg(
        &dir,
        &[
            "drive-check",
            "r0.wav",
            "--quantity",
            "signal",
            "--freq",
            "60",
            "--out",
            "c6",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("no f/2 line"), "{}", text(&o));
    // A transfer file without a transfer.
    let o = kinkseg(
        &dir,
        &[
            "drive",
            "--freq",
            "60",
            "--a-max-g",
            "5",
            "--duration",
            "2",
            "--rate",
            "8000",
            "--out",
            "t.wav",
            "--transfer",
            "c6/drive-check.json",
        ],
    );
    refused(&o, &["played.transfer"]);
    assert!(!dir.join("t.wav").exists());
}
