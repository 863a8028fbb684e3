//! No command loses a user's file: the regression tests of the data-loss defects and their
//! siblings (docs/output-folders.md states the rules). Each case runs in under 2 s.
//!
//! - a folder that kinkseg did not write is refused (and `--force` never replaces its files);
//! - every argument is validated before anything on disk is touched;
//! - `--force` removes only what the folder's manifest lists; a stale derived folder
//!   (`analysis/`) is renamed aside, never deleted;
//! - one writer per folder (a lock with host and PID; a stale lock is taken over);
//! - a resume verifies the checkpoint's checksum and every recorded length before it touches a
//!   file, finishes idempotently, and removes stale temporaries.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::common::{kinkseg, rendered_frames, scratch, started_until_checkpoint, text};

use crate::common::TINY_SCENE as TINY;

/// Every file under `dir` with its bytes (the state a refusal must leave as it was), but the
/// writer's lock: a killed run leaves a stale one, which the next writer takes over.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().is_some_and(|n| n != ".kinkseg-lock") {
                out.insert(
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    out
}

/// Fails naming the files that a refused command changed, added or removed.
fn assert_same(
    after: &BTreeMap<PathBuf, Vec<u8>>,
    before: &BTreeMap<PathBuf, Vec<u8>>,
    what: &str,
) {
    let changed: Vec<_> = before
        .keys()
        .chain(after.keys())
        .filter(|k| before.get(*k) != after.get(*k))
        .collect();
    assert!(
        changed.is_empty(),
        "{what}: changed, added or removed: {changed:?}"
    );
}

/// Runs `kinkseg ARGS`, killed after `limit` (a defect could start a long run).
fn kinkseg_within(dir: &Path, args: &[&str], limit: Duration) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_kinkseg"))
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("kinkseg runs");
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > limit {
            let _ = child.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn fails_with(out: &Output, words: &[&str]) {
    let all = text(out);
    assert!(!out.status.success(), "expected a refusal\n{all}");
    for w in words {
        assert!(all.contains(w), "expected `{w}` in the message\n{all}");
    }
    assert!(!all.contains("panicked"), "{all}");
}

/// A user's folder: a report, a table and a thesis chapter.
fn users_folder(dir: &Path) -> PathBuf {
    let d = dir.join("mine");
    std::fs::create_dir_all(d.join("thesis")).unwrap();
    std::fs::write(d.join("report.html"), "<p>my report</p>").unwrap();
    std::fs::write(d.join("measurements.csv"), "t,x\n0,1\n").unwrap();
    std::fs::write(d.join("thesis/chapter1.tex"), "\\chapter{Kinks}").unwrap();
    d
}

/// A finished tiny simulation in `dir/name` (1 cycle).
fn tiny_run(dir: &Path, name: &str) -> PathBuf {
    std::fs::write(dir.join("tiny.toml"), TINY).unwrap();
    let out = kinkseg(
        dir,
        &[
            "simulate",
            "--scene",
            "tiny.toml",
            "--out",
            name,
            "--cycles",
            "1",
            "--threads",
            "1",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    dir.join(name)
}

/// A tiny simulation stopped by SIGKILL after its first checkpoint (mid-run: 40 cycles).
fn interrupted_run(dir: &Path, name: &str) -> PathBuf {
    let mut child = started_until_checkpoint(dir, name, "40");
    child.kill().unwrap();
    assert!(
        !child.wait().unwrap().success(),
        "the run must be cut mid-way"
    );
    assert!(!dir.join(name).join("run.toml").exists());
    dir.join(name)
}

fn this_host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "unknown-host".into())
}

/// A lock file held by `pid` on this host.
fn lock(dir: &Path, pid: u32) {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(
        dir.join(".kinkseg-lock"),
        format!(
            "host = \"{}\"\npid = {pid}\ncommand = \"simulate\"\nstarted = \"2026-12-18T00:00:00Z\"\n",
            this_host()
        ),
    )
    .unwrap();
}

/// A PID that was a process and is gone.
fn dead_pid() -> u32 {
    let mut c = Command::new("true").spawn().unwrap();
    let pid = c.id();
    c.wait().unwrap();
    pid
}

#[test]
fn demo_validates_first_and_refuses_a_folder_it_did_not_write() {
    let dir = scratch("loss-demo");
    let mine = users_folder(&dir);
    let before = snapshot(&mine);
    let bad = kinkseg(&dir, &["demo", "--out", "mine", "--cycles=-1"]);
    fails_with(&bad, &["--cycles"]);
    assert_same(
        &snapshot(&mine),
        &before,
        "a refused demo touched the folder",
    );
    // Valid arguments: still refused, since the folder is not a kinkseg output.
    let valid = kinkseg_within(
        &dir,
        &["demo", "--out", "mine", "--cycles", "0.1"],
        Duration::from_secs(20),
    );
    fails_with(&valid, &["not written by kinkseg"]);
    assert_same(&snapshot(&mine), &before, "");
    let threads = kinkseg(&dir, &["demo", "--out", "fresh", "--threads", "0"]);
    fails_with(&threads, &["--threads"]);
    assert!(
        !dir.join("fresh").exists(),
        "a refusal must not create --out"
    );
}

/// A folder as an earlier `kinkseg simulate` left it: its manifest (docs/output-folders.md)
/// and the files it lists (written by hand: one simulation per test keeps each under 2 s).
fn earlier_simulation(dir: &Path, name: &str) -> PathBuf {
    let d = dir.join(name);
    std::fs::create_dir_all(&d).unwrap();
    let files = [
        "scene.toml",
        "series.csv",
        "kinks.csv",
        "strobe.parquet",
        "checkpoint.bin",
        "run.toml",
    ];
    for f in files {
        std::fs::write(d.join(f), format!("earlier {f}")).unwrap();
    }
    let listed: Vec<String> = files.iter().map(|f| format!("\"{f}\"")).collect();
    std::fs::write(
        d.join(".kinkseg-output"),
        format!(
            "command = \"simulate\"\nversion = \"0.1.0\"\ncreated = \"2026-12-18T00:00:00Z\"\nfiles = [{}]\n",
            listed.join(", ")
        ),
    )
    .unwrap();
    d
}

#[test]
fn simulate_force_sets_a_stale_analysis_aside_and_keeps_the_users_notes() {
    let dir = scratch("loss-sim-analysis");
    std::fs::write(dir.join("tiny.toml"), TINY).unwrap();
    let run = earlier_simulation(&dir, "run");
    std::fs::create_dir_all(run.join("analysis")).unwrap();
    std::fs::write(run.join("analysis/notes.txt"), "seen a roll at 12 σ").unwrap();
    std::fs::write(run.join("lab-notes.txt"), "run on the old shaker").unwrap();
    let refused = kinkseg(
        &dir,
        &[
            "simulate",
            "--scene",
            "tiny.toml",
            "--out",
            "run",
            "--cycles",
            "1",
        ],
    );
    fails_with(&refused, &["--resume", "--force"]);
    let again = kinkseg(
        &dir,
        &[
            "simulate",
            "--scene",
            "tiny.toml",
            "--out",
            "run",
            "--cycles",
            "1",
            "--force",
        ],
    );
    assert!(again.status.success(), "{}", text(&again));
    let stale: Vec<_> = std::fs::read_dir(&run)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("analysis.stale-"))
        .collect();
    assert_eq!(stale.len(), 1, "{stale:?}");
    assert_eq!(
        std::fs::read_to_string(run.join(&stale[0]).join("notes.txt")).unwrap(),
        "seen a roll at 12 σ"
    );
    assert_eq!(
        std::fs::read_to_string(run.join("lab-notes.txt")).unwrap(),
        "run on the old shaker"
    );
    assert!(
        std::fs::read_to_string(run.join("run.toml"))
            .unwrap()
            .contains("grains")
    );
}

#[test]
fn simulate_force_refuses_a_scene_inside_the_folder_it_replaces() {
    let dir = scratch("loss-sim-scene");
    let run = earlier_simulation(&dir, "run");
    std::fs::write(run.join("scene.toml"), TINY).unwrap();
    let before = snapshot(&run);
    let out = kinkseg(
        &dir,
        &[
            "simulate",
            "--scene",
            "run/scene.toml",
            "--out",
            "run",
            "--cycles",
            "1",
            "--force",
        ],
    );
    fails_with(&out, &["scene.toml", "inside"]);
    assert_same(&snapshot(&run), &before, "");
}

#[test]
fn simulate_force_never_removes_a_file_it_did_not_write() {
    let dir = scratch("loss-sim-foreign");
    std::fs::write(dir.join("tiny.toml"), TINY).unwrap();
    std::fs::create_dir_all(dir.join("old")).unwrap();
    std::fs::write(dir.join("old/series.csv"), "my own series").unwrap();
    let before = snapshot(&dir.join("old"));
    let out = kinkseg(
        &dir,
        &[
            "simulate",
            "--scene",
            "tiny.toml",
            "--out",
            "old",
            "--cycles",
            "1",
            "--force",
        ],
    );
    fails_with(&out, &["series.csv", "not written by kinkseg"]);
    assert_eq!(
        std::fs::read_to_string(dir.join("old/series.csv")).unwrap(),
        "my own series"
    );
    let after = snapshot(&dir.join("old"));
    assert_eq!(
        after.get(Path::new("series.csv")),
        before.get(Path::new("series.csv"))
    );
}

#[test]
fn render_refuses_a_folder_holding_a_users_camera_scene_and_truth() {
    let dir = scratch("loss-render");
    let d = dir.join("lab");
    std::fs::create_dir_all(&d).unwrap();
    for f in ["camera.toml", "scene.toml", "truth_particles.csv"] {
        std::fs::write(d.join(f), format!("the lab's own {f}")).unwrap();
    }
    let before = snapshot(&d);
    let out = kinkseg(
        &dir,
        &[
            "render",
            "--scene",
            "kin-still",
            "--frames",
            "1",
            "--out",
            "lab",
        ],
    );
    fails_with(&out, &["not written by kinkseg"]);
    assert_same(&snapshot(&d), &before, "");
    let forced = kinkseg(
        &dir,
        &[
            "render",
            "--scene",
            "kin-still",
            "--frames",
            "1",
            "--out",
            "lab",
            "--force",
        ],
    );
    fails_with(&forced, &["not written by kinkseg"]);
    for f in ["camera.toml", "scene.toml", "truth_particles.csv"] {
        assert_eq!(
            std::fs::read_to_string(d.join(f)).unwrap(),
            format!("the lab's own {f}")
        );
    }
}

#[test]
fn track_refuses_a_simulation_folder_even_with_force() {
    let dir = scratch("loss-track-sim");
    let run = earlier_simulation(&dir, "run");
    rendered_frames(&dir, "fr");
    let before = snapshot(&run);
    let out = kinkseg(&dir, &["track", "fr", "--out", "run", "--diameter", "15"]);
    fails_with(&out, &["run"]);
    assert_same(
        &snapshot(&run),
        &before,
        "track touched a simulation folder",
    );
    let forced = kinkseg(
        &dir,
        &["track", "fr", "--out", "run", "--diameter", "15", "--force"],
    );
    fails_with(&forced, &["simulate"]);
    assert_same(
        &snapshot(&run),
        &before,
        "track --force touched a simulation folder",
    );
}

#[test]
fn track_never_overwrites_a_users_tracks_csv() {
    let dir = scratch("loss-track-foreign");
    rendered_frames(&dir, "fr");
    std::fs::create_dir_all(dir.join("mine")).unwrap();
    std::fs::write(dir.join("mine/tracks.csv"), "frame,particle,x,y\n0,0,1,1\n").unwrap();
    let before = snapshot(&dir.join("mine"));
    let out = kinkseg(&dir, &["track", "fr", "--out", "mine", "--diameter", "15"]);
    fails_with(&out, &["not written by kinkseg"]);
    let forced = kinkseg(
        &dir,
        &[
            "track",
            "fr",
            "--out",
            "mine",
            "--diameter",
            "15",
            "--force",
        ],
    );
    fails_with(&forced, &["tracks.csv"]);
    assert_eq!(
        snapshot(&dir.join("mine")).get(Path::new("tracks.csv")),
        before.get(Path::new("tracks.csv"))
    );
}

#[test]
fn track_force_from_frames_without_a_camera_leaves_no_old_camera() {
    let dir = scratch("loss-track-camera");
    let fr = rendered_frames(&dir, "fr");
    let first = kinkseg(&dir, &["track", "fr", "--out", "tr", "--diameter", "15"]);
    assert!(first.status.success(), "{}", text(&first));
    assert!(dir.join("tr/camera.toml").exists());
    // The same frames without their camera.toml (a lab's own images).
    std::fs::create_dir_all(dir.join("bare")).unwrap();
    for e in std::fs::read_dir(&fr).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "png") {
            std::fs::copy(&p, dir.join("bare").join(p.file_name().unwrap())).unwrap();
        }
    }
    let refused = kinkseg(&dir, &["track", "bare", "--out", "tr", "--diameter", "15"]);
    fails_with(&refused, &["--force"]);
    let second = kinkseg(
        &dir,
        &[
            "track",
            "bare",
            "--out",
            "tr",
            "--diameter",
            "15",
            "--force",
        ],
    );
    assert!(second.status.success(), "{}", text(&second));
    assert!(
        !dir.join("tr/camera.toml").exists(),
        "the old camera.toml would calibrate frames it does not describe"
    );
    let analyze = kinkseg(&dir, &["analyze", "tr"]);
    fails_with(&analyze, &["m_per_px"]);
}

/// `args` is refused while `dir` is locked by a live process and runs once the lock is stale.
fn refuses_a_live_lock_and_takes_over_a_stale_one(dir: &Path, out: &str, args: &[&str]) {
    let live = std::process::id();
    lock(&dir.join(out), live);
    fails_with(&kinkseg(dir, args), &[&format!("pid {live}")]);
    lock(&dir.join(out), dead_pid());
    let ran = kinkseg(dir, args);
    assert!(
        ran.status.success(),
        "a stale lock must be taken over\n{}",
        text(&ran)
    );
    assert!(
        !dir.join(out).join(".kinkseg-lock").exists(),
        "the lock is released"
    );
}

#[test]
fn track_and_render_refuse_a_live_lock_and_take_over_a_stale_one() {
    let dir = scratch("loss-lock-track");
    rendered_frames(&dir, "fr");
    refuses_a_live_lock_and_takes_over_a_stale_one(
        &dir,
        "t",
        &["track", "fr", "--out", "t", "--diameter", "15"],
    );
    refuses_a_live_lock_and_takes_over_a_stale_one(
        &dir,
        "r",
        &[
            "render",
            "--scene",
            "kin-still",
            "--frames",
            "1",
            "--out",
            "r",
        ],
    );
}

#[test]
fn simulate_refuses_a_live_lock_and_takes_over_a_stale_one() {
    let dir = scratch("loss-lock-sim");
    std::fs::write(dir.join("tiny.toml"), TINY).unwrap();
    refuses_a_live_lock_and_takes_over_a_stale_one(
        &dir,
        "s",
        &[
            "simulate",
            "--scene",
            "tiny.toml",
            "--out",
            "s",
            "--cycles",
            "1",
        ],
    );
}

#[test]
fn a_second_resume_of_one_folder_is_refused() {
    let dir = scratch("loss-lock-resume");
    let run = tiny_run(&dir, "run");
    std::fs::remove_file(run.join("run.toml")).unwrap();
    let live = std::process::id();
    lock(&run, live);
    fails_with(
        &kinkseg(&dir, &["simulate", "--resume", "run"]),
        &[&format!("pid {live}")],
    );
    assert!(!run.join("run.toml").exists());
}

#[test]
fn resume_refuses_a_bit_flipped_checkpoint_before_touching_a_file() {
    let dir = scratch("loss-flip");
    let run = interrupted_run(&dir, "run");
    let ckpt = run.join("checkpoint.bin");
    let good = std::fs::read(&ckpt).unwrap();
    let before = snapshot(&run);
    for k in 0..8 {
        let mut bad = good.clone();
        let at = 4 + (good.len() - 5) * k / 7;
        bad[at] ^= 1 << (k % 8);
        std::fs::write(&ckpt, &bad).unwrap();
        let out = kinkseg(&dir, &["simulate", "--resume", "run"]);
        fails_with(&out, &["checkpoint"]);
        std::fs::write(&ckpt, &good).unwrap();
        assert_same(
            &snapshot(&run),
            &before,
            &format!("flip at byte {at} touched the folder"),
        );
    }
}

#[test]
fn resume_refuses_recorded_lengths_that_do_not_fit_the_files() {
    let dir = scratch("loss-lengths");
    let run = interrupted_run(&dir, "run");
    let ckpt = run.join("checkpoint.bin");
    let good = std::fs::read(&ckpt).unwrap();
    let before = snapshot(&run);
    let len = |k: usize| u64::from_le_bytes(good[4 + 8 * k..12 + 8 * k].try_into().unwrap());
    // series cut mid-line, kinks cut mid-line, the spool not a whole number of 88-byte rows.
    for (k, new) in [
        (0, len(0) - 3),
        (1, len(1).saturating_sub(2).max(1)),
        (2, len(2) - 8),
    ] {
        let mut bad = good.clone();
        bad[4 + 8 * k..12 + 8 * k].copy_from_slice(&new.to_le_bytes());
        std::fs::write(&ckpt, &bad).unwrap();
        let out = kinkseg_within(
            &dir,
            &["simulate", "--resume", "run"],
            Duration::from_secs(20),
        );
        fails_with(&out, &["checkpoint"]);
        std::fs::write(&ckpt, &good).unwrap();
        assert_same(
            &snapshot(&run),
            &before,
            &format!("length {k} = {new} touched the folder"),
        );
    }
}

#[test]
fn resume_of_a_finished_run_reports_it_finished() {
    let dir = scratch("loss-finished");
    let run = tiny_run(&dir, "run");
    let before = snapshot(&run);
    let out = kinkseg(&dir, &["simulate", "--resume", "run"]);
    assert!(out.status.success(), "{}", text(&out));
    assert!(text(&out).contains("finished"), "{}", text(&out));
    assert_same(&snapshot(&run), &before, "");
}

#[test]
fn resume_completes_a_run_killed_between_its_strobe_file_and_run_toml() {
    let dir = scratch("loss-finishing");
    let run = tiny_run(&dir, "run");
    let parquet = std::fs::read(run.join("strobe.parquet")).unwrap();
    // Killed after the spool became strobe.parquet and was removed, before run.toml.
    std::fs::remove_file(run.join("run.toml")).unwrap();
    // A temporary left by a writer that is gone.
    let stale = run.join(format!(".run.toml.tmp-{}", dead_pid()));
    std::fs::write(&stale, "half").unwrap();
    let out = kinkseg(&dir, &["simulate", "--resume", "run"]);
    assert!(out.status.success(), "{}", text(&out));
    assert!(run.join("run.toml").exists());
    assert_eq!(std::fs::read(run.join("strobe.parquet")).unwrap(), parquet);
    assert!(!stale.exists(), "a stale temporary is removed on resume");
    // And once more: finished, reported, nothing changed.
    let before = snapshot(&run);
    let again = kinkseg(&dir, &["simulate", "--resume", "run"]);
    assert!(
        again.status.success() && text(&again).contains("finished"),
        "{}",
        text(&again)
    );
    assert_same(&snapshot(&run), &before, "");
}

#[test]
fn analyze_refuses_an_analysis_folder_it_did_not_write() {
    let dir = scratch("loss-analyze");
    let run = tiny_run(&dir, "run");
    std::fs::create_dir_all(run.join("analysis")).unwrap();
    std::fs::write(run.join("analysis/analysis.json"), "{\"mine\": 1}").unwrap();
    let out = kinkseg(&dir, &["analyze", "run"]);
    fails_with(&out, &["analysis"]);
    assert_eq!(
        std::fs::read_to_string(run.join("analysis/analysis.json")).unwrap(),
        "{\"mine\": 1}"
    );
}

#[test]
fn drive_never_overwrites_a_file_it_did_not_write() {
    let dir = scratch("loss-drive");
    // `kinkseg drive` of 0.1 s at 60 Hz, 3 g into `out`, with `extra` flags.
    let drive = |out: &str, extra: &[&str]| {
        let mut args = vec![
            "drive",
            "--freq",
            "60",
            "--a-max-g",
            "3",
            "--duration",
            "0.1",
        ];
        args.extend(["--out", out]);
        args.extend(extra);
        kinkseg(&dir, &args)
    };
    std::fs::write(dir.join("take1.wav"), "a recording").unwrap();
    fails_with(&drive("take1.wav", &[]), &["take1.wav"]);
    fails_with(
        &drive("take1.wav", &["--force"]),
        &["take1.wav", "not written by kinkseg"],
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("take1.wav")).unwrap(),
        "a recording"
    );
    // A sidecar name taken by a user's file, and a plot over a user's picture.
    std::fs::write(dir.join("take2.toml"), "my settings").unwrap();
    fails_with(&drive("take2.wav", &[]), &["take2.toml"]);
    assert_eq!(
        std::fs::read_to_string(dir.join("take2.toml")).unwrap(),
        "my settings"
    );
    assert!(
        !dir.join("take2.wav").exists(),
        "nothing written before the refusal"
    );
    std::fs::write(dir.join("photo.png"), "a photo").unwrap();
    fails_with(
        &drive("take3.wav", &["--plot", "photo.png"]),
        &["photo.png"],
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("photo.png")).unwrap(),
        "a photo"
    );
    assert!(!dir.join("take3.wav").exists());
    // Its own file is replaced with --force, and only then.
    assert!(drive("own.wav", &[]).status.success());
    fails_with(&drive("own.wav", &[]), &["--force"]);
    let out = drive("own.wav", &["--force"]);
    assert!(out.status.success(), "{}", text(&out));
}
