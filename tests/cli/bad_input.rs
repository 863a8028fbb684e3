//! Bad input accepted silently, and signals (issue "Bad input gets a clear error", classes 3
//! and 4; the other classes are in `bad_panics`, `bad_ranges`, `bad_messages`, `bad_classes`):
//! each refused with the file, field and value named, and nothing written.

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
        ("--period-y", "-60"),
        ("--period-y", "nan"),
        ("--fixed-radius --refine", "radial"),
    ] {
        // "--fixed-radius --refine=radial": a switch before the valued flag; the switch is
        // the one the refusal must name.
        let arg = format!("{flag}={value}");
        let mut words = vec!["track", "fr", "--out", "t"];
        words.extend(arg.split_whitespace());
        let out = kinkseg(&dir, &words);
        let all = text(&out);
        let named = flag.split_whitespace().next().unwrap();
        assert!(!out.status.success(), "{flag} {value}: accepted\n{all}");
        assert!(all.contains(named), "{flag} {value}: not named\n{all}");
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
    for (dphi, out) in [("step:0.05,120deg,0.01", "b.wav"), ("const:2.1", "c.wav")] {
        let o = run(dphi, out);
        assert!(o.status.success(), "{}", text(&o));
        assert!(
            !String::from_utf8_lossy(&o.stderr).contains("warning"),
            "{dphi}: {}",
            text(&o)
        );
    }
}

/// Ctrl-C during the preparation (minutes for paper-fig2) waited until the preparation ended;
/// now the run stops within a chunk of steps and exits 130.
#[test]
fn ctrl_c_during_the_preparation_stops_it() {
    let dir = scratch("bad-ctrl-c-prepare");
    let child = Command::new(env!("CARGO_BIN_EXE_kinkseg"))
        .current_dir(&dir)
        .args([
            "simulate",
            "--scene",
            "paper-fig2",
            "--out",
            "p",
            "--threads",
            "1",
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(700));
    let sent = std::time::Instant::now();
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    let waited = sent.elapsed().as_secs_f64();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted during the preparation"), "{err}");
    assert!(waited < 2.0, "took {waited} s to stop after SIGINT");
    assert!(
        !dir.join("p/.kinkseg-lock").exists(),
        "the lock is released"
    );
}
