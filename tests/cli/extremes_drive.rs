//! `kinkseg drive` at its extremes (issue 8, "The extremes": drive): the subharmonic f/2 at
//! the Nyquist limit (rate = f: refused with the rule) and the smallest allowed rate, 20 f, which
//! must work, also where 20 f is not exactly representable; a Δφ table of one row; and
//! durations of one sample (a WAV and a CSV of one sample, refused with the reason for a
//! Keysight `.arb`, which holds at least 8 points, and for a one-sample wave that is zero).

use std::f64::consts::PI;
use std::path::Path;

use kinkseg_sim::drive::{DphiProgram, PlateDrive, Strength};

use crate::common::{kinkseg, read_wav, scratch, text};

fn sidecar(path: &Path) -> toml::Table {
    std::fs::read_to_string(path).unwrap().parse().unwrap()
}

fn csv_rows(path: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect()
}

/// Amplitude of the line at `freq_hz` (an exact DFT bin over whole periods of it).
fn line_amplitude(x: &[f64], rate_hz: f64, freq_hz: f64) -> f64 {
    let (mut c, mut s) = (0.0, 0.0);
    for (n, v) in x.iter().enumerate() {
        let ph = 2.0 * PI * freq_hz * n as f64 / rate_hz;
        c += v * ph.cos();
        s += v * ph.sin();
    }
    2.0 * (c * c + s * s).sqrt() / x.len() as f64
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn nyquist_rate_is_refused_and_the_smallest_allowed_rate_works() {
    let dir = scratch("extreme-nyquist");
    // rate = f puts f/2 exactly at the Nyquist limit (and f itself beyond it): refused with
    // the rule, and nothing written.
    for rate in ["92", "1839"] {
        let o = kinkseg(
            &dir,
            &[
                "drive",
                "--freq",
                "92",
                "--a-max-g",
                "5",
                "--duration",
                "1",
                "--rate",
                rate,
                "--out",
                "n.wav",
            ],
        );
        assert!(!o.status.success(), "--rate {rate} accepted");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(&format!("--rate {rate} Hz is under 20 f = 1840 Hz")),
            "{err}"
        );
    }
    assert!(files_in(&dir).is_empty(), "{:?}", files_in(&dir));
    // rate = 20 f exactly: a seamless loop of one 2T period, 40 samples, whose spectrum holds
    // the lines at f and f/2 with ratio r (exact DFT bins: float32 rounding only).
    let o = kinkseg(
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
            "--rate",
            "1840",
            "--out",
            "min.wav",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let (spec, ch) = read_wav(&dir.join("min.wav"));
    let rate = spec.sample_rate;
    assert_eq!(rate, 1840);
    assert_eq!(ch[0].len(), 40, "one 2T period at 20 samples per T");
    let side = sidecar(&dir.join("min.toml"));
    assert_eq!(side["loop_periods"].as_integer(), Some(1));
    let ratio = line_amplitude(&ch[0], 1840.0, 46.0) / line_amplitude(&ch[0], 1840.0, 92.0);
    assert!((ratio - 0.01).abs() < 1e-3 * 0.01, "f/2 : f = {ratio}");
    // 20 f that is not exactly representable: 20 × 10.06 is 201.20000000000002 in floating
    // point, yet --rate 201.2 is exactly 20 f and must be taken.
    let o = kinkseg(
        &dir,
        &[
            "drive",
            "--freq",
            "10.06",
            "--amp",
            "1e-3",
            "--duration",
            "1",
            "--rate",
            "201.2",
            "--out",
            "odd.csv",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(csv_rows(&dir.join("odd.csv")).len(), 201);
}

#[test]
fn a_table_of_one_row_is_a_constant_phase() {
    let dir = scratch("extreme-table1");
    std::fs::write(dir.join("one.csv"), "t_s,dphi_rad\n0.05,1.25\n").unwrap();
    let o = kinkseg(
        &dir,
        &[
            "drive",
            "--freq",
            "92",
            "--a-max-g",
            "5",
            "--dphi",
            "table:one.csv",
            "--duration",
            "0.1",
            "--rate",
            "20000",
            "--out",
            "t.csv",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let rows = csv_rows(&dir.join("t.csv"));
    assert_eq!(rows.len(), 2000);
    // Constant outside the knots: Δφ = 1.25 rad before and after the only row, and z, v, a
    // those of `const:1.25` (the rate of a flat program is zero: no dΔφ/dt term).
    let same = PlateDrive::new(
        92.0,
        Strength::AMaxG(5.0),
        0.01,
        DphiProgram::Const { phi_rad: 1.25 },
    )
    .unwrap();
    for r in &rows {
        assert_eq!(r[4], 1.25, "Δφ at t = {}", r[0]);
        assert_eq!(r[1], same.z(r[0]), "z at t = {}", r[0]);
        assert_eq!(r[2], same.v(r[0]), "v at t = {}", r[0]);
        assert_eq!(r[3], same.a(r[0]), "a at t = {}", r[0]);
    }
    // Its one knot is an event (a sync marker); a loop is refused (tables are not periodic).
    let o = kinkseg(
        &dir,
        &[
            "drive",
            "--freq",
            "92",
            "--a-max-g",
            "5",
            "--dphi",
            "table:one.csv",
            "--duration",
            "0.1",
            "--sync",
            "--out",
            "t-sync.wav",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let (_, ch) = read_wav(&dir.join("t-sync.wav"));
    let first_marker = ch[1].iter().position(|&s| s == 1.0).unwrap();
    assert_eq!(first_marker, (0.05f64 * 48_000.0).ceil() as usize);
    assert_eq!(
        ch[1].iter().filter(|&&s| s == 1.0).count(),
        48,
        "one 1 ms marker"
    );
    let o = kinkseg(
        &dir,
        &[
            "drive",
            "--freq",
            "92",
            "--a-max-g",
            "5",
            "--dphi",
            "table:one.csv",
            "--loop",
            "--out",
            "l.wav",
        ],
    );
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("not periodic"));
    // A header and no row: refused, naming the file.
    std::fs::write(dir.join("none.csv"), "t_s,dphi_rad\n").unwrap();
    let o = kinkseg(
        &dir,
        &[
            "drive",
            "--freq",
            "92",
            "--a-max-g",
            "5",
            "--dphi",
            "table:none.csv",
            "--duration",
            "1",
            "--out",
            "x.csv",
        ],
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("none.csv") && err.contains("no data rows"),
        "{err}"
    );
}

#[test]
fn durations_of_one_sample() {
    let dir = scratch("extreme-one-sample");
    let one = format!("{}", 1.0 / 48_000.0);
    // One sample at t = 0, where z = rA sin Δφ: a one-sample WAV at 0.9 of full scale and a
    // one-row CSV equal to the closed form.
    let o = kinkseg(
        &dir,
        &[
            "drive",
            "--freq",
            "92",
            "--a-max-g",
            "5",
            "--dphi",
            "const:0.4",
            "--duration",
            &one,
            "--sync",
            "--out",
            "one.wav",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let (_, ch) = read_wav(&dir.join("one.wav"));
    assert_eq!(ch[0].len(), 1);
    assert!((ch[0][0] - 0.9).abs() < 1e-7, "{}", ch[0][0]);
    assert_eq!(
        ch[1],
        vec![0.5],
        "sync: the subharmonic's phase 0.4 rad has sin > 0"
    );
    let side = sidecar(&dir.join("one.toml"));
    assert_eq!(side["samples"].as_integer(), Some(1));
    let o = kinkseg(
        &dir,
        &[
            "drive",
            "--freq",
            "92",
            "--a-max-g",
            "5",
            "--dphi",
            "const:0.4",
            "--duration",
            &one,
            "--out",
            "one-csv.csv",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let rows = csv_rows(&dir.join("one-csv.csv"));
    let drive = PlateDrive::new(
        92.0,
        Strength::AMaxG(5.0),
        0.01,
        DphiProgram::Const { phi_rad: 0.4 },
    )
    .unwrap();
    assert_eq!(
        rows,
        vec![vec![0.0, drive.z(0.0), drive.v(0.0), drive.a(0.0), 0.4]]
    );
    // Half a sample rounds to one; less than that is no sample.
    let half = format!("{}", 0.5 / 48_000.0);
    let o = kinkseg(
        &dir,
        &[
            "drive",
            "--freq",
            "92",
            "--a-max-g",
            "5",
            "--dphi",
            "const:0.4",
            "--duration",
            &half,
            "--out",
            "half.csv",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(csv_rows(&dir.join("half.csv")).len(), 1);
    let tiny = format!("{}", 0.4 / 48_000.0);
    let refusals: [(&[&str], &str); 3] = [
        (
            &["--dphi", "const:0.4", "--duration", &tiny, "--out", "x.csv"],
            "less than one sample",
        ),
        // A Keysight 33500 arbitrary waveform holds 8 points or more.
        (
            &["--dphi", "const:0.4", "--duration", &one, "--out", "x.arb"],
            "at least 8",
        ),
        // z(0) = 0 with Δφ = 0: nothing to put at 0.9 of full scale; the error says why and
        // what to do.
        (&["--duration", &one, "--out", "x.wav"], "--duration"),
    ];
    for (args, needle) in refusals {
        let mut full = vec!["drive", "--freq", "92", "--a-max-g", "5"];
        full.extend(args);
        let o = kinkseg(&dir, &full);
        assert!(!o.status.success(), "accepted {args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{args:?}: `{needle}` not in {err}");
        assert!(
            !dir.join(args[args.len() - 1]).exists(),
            "{args:?} left a file"
        );
    }
    // With a fixed volt scale the zero sample is a valid file (0 V).
    let o = kinkseg(
        &dir,
        &[
            "drive",
            "--freq",
            "92",
            "--a-max-g",
            "5",
            "--duration",
            &one,
            "--volts-per-m",
            "100",
            "--full-scale-v",
            "1",
            "--out",
            "zero.wav",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(read_wav(&dir.join("zero.wav")).1[0], vec![0.0]);
    // An .arb of exactly 8 points is written.
    let eight = format!("{}", 8.0 / 48_000.0);
    let o = kinkseg(
        &dir,
        &[
            "drive",
            "--freq",
            "92",
            "--a-max-g",
            "5",
            "--dphi",
            "const:0.4",
            "--duration",
            &eight,
            "--out",
            "eight.arb",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let body = std::fs::read_to_string(dir.join("eight.arb")).unwrap();
    assert!(body.contains("Data Points:8\n"), "{body}");
}
