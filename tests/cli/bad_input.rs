//! Bad input of the silently-accepted and smaller-things classes (the first cases of the
//! bad-input issue; more classes to come): each refused with the file, field and value named,
//! and nothing written.

use std::process::Command;

use crate::common::{kinkseg, scratch, started_until_checkpoint, text};

use crate::common::TINY_SCENE as TINY;

#[test]
fn scene_values_that_ran_silently_or_forever_are_refused() {
    let dir = scratch("bad-scene-values");
    // (what replaces what in the tiny scene, the field and value the message must name)
    let cases = [
        (
            "checkpoint_every_cycles = 1",
            "checkpoint_every_cycles = 1\nstrobe_phase_rad = nan",
            "output.strobe_phase_rad",
            "NaN",
        ),
        ("f2_cycles = 1", "f2_cycles = -1", "kink.f2_cycles", "-1"),
        ("f2_cycles = 1", "f2_cycles = inf", "kink.f2_cycles", "inf"),
        (
            "checkpoint_every_cycles = 1",
            "checkpoint_every_cycles = 1e-9",
            "output.checkpoint_every_cycles",
            "0.000000001",
        ),
        (
            "checkpoint_every_cycles = 1",
            "checkpoint_every_cycles = inf",
            "output.checkpoint_every_cycles",
            "inf",
        ),
    ];
    for (k, (from, to, field, value)) in cases.iter().enumerate() {
        assert!(TINY.contains(from), "{from}");
        let name = format!("s{k}.toml");
        std::fs::write(dir.join(&name), TINY.replacen(from, to, 1)).unwrap();
        let out = kinkseg(
            &dir,
            &["simulate", "--scene", &name, "--out", "o", "--cycles", "1"],
        );
        let all = text(&out);
        assert!(!out.status.success(), "{to}: accepted\n{all}");
        assert!(
            all.contains(field) && all.contains(value),
            "{to}: the message must name {field} = {value}\n{all}"
        );
        assert!(!all.contains("panicked"), "{all}");
        assert!(!dir.join("o").exists(), "{to}: a refusal wrote --out");
    }
}

#[test]
fn sigterm_checkpoints_and_exits_143() {
    let dir = scratch("bad-sigterm");
    let mut child = started_until_checkpoint(&dir, "run", "8");
    let kill = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(143), "SIGTERM must exit 143 (128 + 15)");
    assert!(
        !dir.join("run/.kinkseg-lock").exists(),
        "the lock is released"
    );
    assert!(!dir.join("run/run.toml").exists());
    // The checkpoint it wrote on the way out resumes.
    let again = kinkseg(&dir, &["simulate", "--resume", "run", "--threads", "1"]);
    assert!(again.status.success(), "{}", text(&again));
}

#[test]
fn track_refuses_numbers_it_cannot_use_before_reading_a_frame() {
    let dir = scratch("bad-track-numbers");
    // No frames needed: the flags are refused before the input is opened.
    std::fs::create_dir_all(dir.join("fr")).unwrap();
    for (flag, value) in [
        ("--minmass", "nan"),
        ("--minmass", "-5"),
        ("--diameter", "1e9"),
        ("--diameter", "10000"),
        ("--diameter", "inf"),
        ("--search-range", "nan"),
        ("--separation", "-1"),
        ("--noise-size", "0"),
    ] {
        let arg = format!("{flag}={value}");
        let out = kinkseg(&dir, &["track", "fr", "--out", "t", &arg]);
        let all = text(&out);
        assert!(!out.status.success(), "{flag} {value}: accepted\n{all}");
        assert!(all.contains(flag), "{flag} {value}: not named\n{all}");
        assert!(
            !dir.join("t").exists(),
            "{flag} {value}: a refusal wrote --out"
        );
    }
}

#[test]
fn a_phase_over_two_pi_without_a_unit_is_warned_about() {
    let dir = scratch("bad-drive-phase");
    let args = |dphi: &str, out: &str| {
        let a = [
            "drive",
            "--freq",
            "60",
            "--a-max-g",
            "3",
            "--duration",
            "0.1",
            "--dphi",
            dphi,
        ];
        let mut v: Vec<String> = a.iter().map(|s| s.to_string()).collect();
        v.extend(["--out".to_string(), out.to_string()]);
        v
    };
    let run = |dphi: &str, out: &str| {
        let v = args(dphi, out);
        let words: Vec<&str> = v.iter().map(String::as_str).collect();
        kinkseg(&dir, &words)
    };
    let step = run("step:0.05,120", "a.wav");
    assert!(step.status.success(), "{}", text(&step));
    assert!(
        String::from_utf8_lossy(&step.stderr).contains("120deg"),
        "{}",
        text(&step)
    );
    for (dphi, out) in [("step:0.05,120deg", "b.wav"), ("const:2.1", "c.wav")] {
        let o = run(dphi, out);
        assert!(o.status.success(), "{}", text(&o));
        assert!(
            !String::from_utf8_lossy(&o.stderr).contains("warning"),
            "{dphi}: {}",
            text(&o)
        );
    }
}
