//! `kinkseg drive` end to end: the files it writes are read back (hound, sox, plain text) and
//! held against the closed form of the drive.

use std::f64::consts::PI;
use std::path::Path;

use kinkseg_sim::drive::{DphiProgram, PlateDrive, Strength};

use crate::common::{kinkseg, read_wav, scratch, text};

fn sidecar(path: &Path) -> toml::Table {
    std::fs::read_to_string(path).unwrap().parse().unwrap()
}

/// Amplitude of the line at `freq_hz` in `x` sampled at `rate_hz` (an exact DFT bin when the
/// record holds whole periods of it).
fn line_amplitude(x: &[f64], rate_hz: f64, freq_hz: f64) -> f64 {
    let (mut c, mut s) = (0.0, 0.0);
    for (n, v) in x.iter().enumerate() {
        let ph = 2.0 * PI * freq_hz * n as f64 / rate_hz;
        c += v * ph.cos();
        s += v * ph.sin();
    }
    2.0 * (c * c + s * s).sqrt() / x.len() as f64
}

/// The spectrum of a WAV over whole 2T periods has its two lines at f and f/2, amplitude ratio r
/// to 1e-3 (relative), and nothing at 3f/2 or 2f.
#[test]
fn wav_spectrum_has_f_and_f_over_2_at_ratio_r() {
    let dir = scratch("spectrum");
    let out = kinkseg(
        &dir,
        &[
            "drive",
            "--freq",
            "92",
            "--a-max-g",
            "5",
            "--dphi",
            "const:0.4",
            "--loop",
            "--out",
            "loop.wav",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    let (spec, ch) = read_wav(&dir.join("loop.wav"));
    let rate = f64::from(spec.sample_rate);
    let side = sidecar(&dir.join("loop.toml"));
    assert_eq!(
        side["loop_periods"].as_integer().unwrap(),
        23,
        "23 × 2/92 s × 48 kHz = 24000 samples"
    );
    assert_eq!(ch[0].len(), 24_000);
    let a_f = line_amplitude(&ch[0], rate, 92.0);
    let a_sub = line_amplitude(&ch[0], rate, 46.0);
    let ratio = a_sub / a_f;
    assert!((ratio - 0.01).abs() < 1e-3 * 0.01, "ratio {ratio}");
    for other in [138.0, 184.0, 30.0] {
        assert!(
            line_amplitude(&ch[0], rate, other) < 1e-6 * a_f,
            "line at {other} Hz"
        );
    }
}

/// The WAV read back by hound and by sox: rate, channels, length and peak agree with the sidecar.
#[test]
fn wav_reads_back_in_hound_and_sox() {
    let dir = scratch("wav");
    for (name, extra) in [
        ("f32.wav", vec![]),
        ("p16.wav", vec!["--pcm", "16"]),
        ("p24.wav", vec!["--pcm", "24"]),
    ] {
        let mut args = vec![
            "drive",
            "--freq",
            "60",
            "--v-max",
            "0.1",
            "--duration",
            "0.5",
            "--rate",
            "44100",
            "--sync",
            "--dphi",
            "step:0.2,2.0944,0.05",
            "--out",
            name,
        ];
        args.extend(extra.iter());
        let out = kinkseg(&dir, &args);
        assert!(out.status.success(), "{}", text(&out));
        let (spec, ch) = read_wav(&dir.join(name));
        assert_eq!(spec.sample_rate, 44_100);
        assert_eq!(spec.channels, 2);
        assert_eq!(ch[0].len(), 22_050);
        let peak = ch[0].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!((peak - 0.9).abs() < 1e-4, "{name}: peak {peak}");
        // the sync channel: the f/2 square wave at ±0.5 and one marker at full scale at 0.2 s
        let marker: Vec<usize> = (0..ch[1].len()).filter(|&n| ch[1][n] > 0.75).collect();
        assert!(
            !marker.is_empty() && marker[0] == 8820,
            "{name}: marker at {:?}",
            marker.first()
        );
        assert_eq!(marker.len(), 44, "1 ms at 44.1 kHz");
        let edges = (1..ch[1].len())
            .filter(|&n| ch[1][n - 1] < 0.0 && ch[1][n] > 0.0)
            .count();
        assert!(
            (edges as i64 - 15).abs() <= 1,
            "{name}: {edges} rising edges in 0.5 s at 30 Hz"
        );
        let sox = std::process::Command::new("sox")
            .arg("--i")
            .arg(dir.join(name))
            .output();
        let Ok(info) = sox else {
            assert!(
                std::env::var_os("CI").is_none(),
                "CI installs sox, but it is missing"
            );
            eprintln!("sox not installed: skipping its half of the check");
            continue;
        };
        let info = String::from_utf8_lossy(&info.stdout).into_owned();
        assert!(info.contains("Sample Rate    : 44100"), "{info}");
        assert!(info.contains("Channels       : 2"), "{info}");
        assert!(info.contains("= 22050 samples"), "{info}");
        let stat = std::process::Command::new("sox")
            .arg(dir.join(name))
            .args(["-n", "remix", "1", "stat"])
            .output()
            .unwrap();
        let stat = String::from_utf8_lossy(&stat.stderr).into_owned();
        let field = |name: &str| -> f64 {
            stat.lines()
                .find(|l| l.starts_with(name))
                .and_then(|l| l.split(':').nth(1))
                .map(|v| v.trim().parse().unwrap())
                .unwrap_or_else(|| panic!("no {name} in {stat}"))
        };
        let max = field("Maximum amplitude").max(-field("Minimum amplitude"));
        assert!(!stat.contains("WARN"), "sox warns: {stat}");
        assert!((max - 0.9).abs() < 1e-3, "sox peak {max} of {name}");
    }
}

/// CSV columns against the closed form, the loop seam, and the continuous step.
#[test]
fn csv_matches_the_drive_loops_seamlessly_and_steps_continuously() {
    let dir = scratch("csv");
    let out = kinkseg(
        &dir,
        &[
            "drive",
            "--freq",
            "50",
            "--a-max-g",
            "4",
            "--dphi",
            "sine:2,5",
            "--loop",
            "--rate",
            "10000",
            "--out",
            "sine.csv",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    let body = std::fs::read_to_string(dir.join("sine.csv")).unwrap();
    let mut lines = body.lines();
    assert_eq!(lines.next().unwrap(), "t_s,z_m,v_m_s,a_m_s2,dphi_rad");
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let side = sidecar(&dir.join("sine.toml"));
    let n = side["samples"].as_integer().unwrap() as usize;
    assert_eq!(rows.len(), n);
    assert_eq!(
        side["loop_periods"].as_integer().unwrap(),
        5,
        "5 × 2T = 0.2 s = one modulation period"
    );
    let drive = PlateDrive::new(
        50.0,
        Strength::AMaxG(4.0),
        0.01,
        DphiProgram::parse("sine:2,5", None).unwrap(),
    )
    .unwrap();
    for r in rows.iter().step_by(97) {
        assert_eq!(r[1], drive.z(r[0]));
        assert_eq!(r[2], drive.v(r[0]));
        assert_eq!(r[3], drive.a(r[0]));
    }
    // The wave continued one sample past the end equals sample 0.
    let next = n as f64 / 10_000.0;
    assert!(
        (drive.z(next) - rows[0][1]).abs() < 1e-12 * drive.amplitude_m,
        "seam"
    );
    assert!(
        (drive.v(next) - rows[0][2]).abs() < 1e-9 * drive.v_max_m_s(),
        "seam v"
    );

    let out = kinkseg(
        &dir,
        &[
            "drive",
            "--freq",
            "92",
            "--a-max-g",
            "5",
            "--dphi",
            "step:0.05,120deg",
            "--continuous-step",
            "--duration",
            "0.1",
            "--rate",
            "1000000",
            "--out",
            "step.csv",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("continuous step: jump moved from 0.05 s")
    );
    let body = std::fs::read_to_string(dir.join("step.csv")).unwrap();
    let z: Vec<f64> = body
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    let plain = PlateDrive::new(
        92.0,
        Strength::AMaxG(5.0),
        0.01,
        DphiProgram::Const { phi_rad: 0.0 },
    )
    .unwrap();
    let bound = (1..z.len())
        .map(|k| (plain.z(k as f64 * 1e-6) - plain.z((k - 1) as f64 * 1e-6)).abs())
        .fold(0.0, f64::max);
    let worst = (1..z.len())
        .map(|k| (z[k] - z[k - 1]).abs())
        .fold(0.0, f64::max);
    assert!(
        worst <= bound * 1.01,
        "largest sample-to-sample change {worst} vs {bound}"
    );
}

#[test]
fn arb_file_has_the_33500_header_and_full_scale_points() {
    let dir = scratch("arb");
    let out = kinkseg(
        &dir,
        &[
            "drive", "--freq", "40", "--amp", "1e-4", "--loop", "--rate", "100000", "--out",
            "w.arb",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    let body = std::fs::read_to_string(dir.join("w.arb")).unwrap();
    let head: Vec<&str> = body.lines().take(10).collect();
    assert_eq!(head[0], "File Format:1.10");
    assert!(head.contains(&"Data Type:\"short\""));
    assert!(head.contains(&"Filter:\"OFF\""));
    assert!(
        head.contains(&"Data Points:5000"),
        "40 Hz at 100 kS/s loops in one 2T: {head:?}"
    );
    assert!(head.iter().any(|l| l.starts_with("Sample Rate:100000")));
    assert!(
        head.iter().any(|l| l.starts_with("High Level:"))
            && head.iter().any(|l| l.starts_with("Low Level:"))
    );
    let data: Vec<i32> = body
        .lines()
        .skip_while(|l| *l != "Data:")
        .skip(1)
        .map(|l| l.parse().unwrap())
        .collect();
    assert_eq!(data.len(), 5000);
    let peak = data.iter().map(|v| v.abs()).max().unwrap();
    assert_eq!(peak, (0.9f64 * 32767.0).round() as i32);
}

/// Bad input: a clear error naming the value, and no file left behind.
#[test]
fn bad_input_is_refused_and_writes_nothing() {
    let dir = scratch("bad");
    std::fs::write(dir.join("unsorted.csv"), "t_s,dphi_rad\n0,0\n2,1\n1,0\n").unwrap();
    std::fs::write(dir.join("nan.csv"), "0,0\n1,nan\n").unwrap();
    let cases: &[(&[&str], &str)] = &[
        (
            &["--freq", "0", "--a-max-g", "5", "--duration", "1"],
            "f = 0",
        ),
        (
            &["--freq", "-3", "--a-max-g", "5", "--duration", "1"],
            "f = -3",
        ),
        (
            &["--freq", "NaN", "--a-max-g", "5", "--duration", "1"],
            "f = NaN",
        ),
        (&["--freq", "92", "--duration", "1"], "required"),
        (
            &[
                "--freq",
                "92",
                "--a-max-g",
                "5",
                "--v-max",
                "0.1",
                "--duration",
                "1",
            ],
            "cannot be used",
        ),
        (
            &[
                "--freq",
                "92",
                "--a-max-g",
                "5",
                "--duration",
                "1",
                "--rate",
                "1000",
            ],
            "under 20 f",
        ),
        (
            &[
                "--freq",
                "92",
                "--a-max-g",
                "5",
                "--duration",
                "1",
                "--dphi",
                "table:missing.csv",
            ],
            "missing.csv",
        ),
        (
            &[
                "--freq",
                "92",
                "--a-max-g",
                "5",
                "--duration",
                "1",
                "--dphi",
                "table:unsorted.csv",
            ],
            "line 4",
        ),
        (
            &[
                "--freq",
                "92",
                "--a-max-g",
                "5",
                "--duration",
                "1",
                "--dphi",
                "table:nan.csv",
            ],
            "non-finite",
        ),
        (
            &[
                "--freq",
                "92",
                "--a-max-g",
                "5",
                "--loop",
                "--dphi",
                "sine:0.17,0.0917131",
            ],
            "modulation period",
        ),
        (
            &[
                "--freq",
                "92",
                "--a-max-g",
                "5",
                "--loop",
                "--dphi",
                "step:1,2",
            ],
            "not periodic",
        ),
        (
            &[
                "--freq",
                "92",
                "--a-max-g",
                "5",
                "--duration",
                "1",
                "--pcm",
                "16",
                "--volts-per-m",
                "1e4",
                "--full-scale-v",
                "1",
            ],
            "clips",
        ),
        (
            &[
                "--freq",
                "92",
                "--a-max-g",
                "5",
                "--duration",
                "1",
                "--pcm",
                "12",
            ],
            "--pcm 12",
        ),
        (
            &[
                "--freq",
                "92",
                "--a-max-g",
                "5",
                "--duration",
                "1",
                "--dphi",
                "step:1,2,0.1",
                "--continuous-step",
            ],
            "no",
        ),
        (
            &[
                "--freq",
                "92",
                "--a-max-g",
                "5",
                "--duration",
                "1",
                "--dphi",
                "wobble:1",
            ],
            "unknown kind",
        ),
    ];
    for (args, needle) in cases {
        let mut full = vec!["drive", "--out", "bad.wav"];
        full.extend(args.iter());
        let out = kinkseg(&dir, &full);
        assert!(!out.status.success(), "accepted {args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(needle),
            "{args:?}: expected `{needle}` in {err}"
        );
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| !n.ends_with(".csv") || n.starts_with("bad") || n.starts_with('.'))
            .collect();
        assert!(left.is_empty(), "{args:?} left {left:?}");
    }
}

#[test]
fn plot_is_a_png() {
    let dir = scratch("plot");
    let out = kinkseg(
        &dir,
        &[
            "drive",
            "--freq",
            "92",
            "--a-max-g",
            "5",
            "--dphi",
            "sine:0.17,0.1",
            "--duration",
            "20",
            "--rate",
            "4000",
            "--out",
            "s.csv",
            "--plot",
            "s.png",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    let img = image::open(dir.join("s.png")).unwrap();
    assert_eq!((img.width(), img.height()), (1000, 700));
}
