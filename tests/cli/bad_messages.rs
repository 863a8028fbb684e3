//! Smaller things users hit (issue "Bad input gets a clear error", class 4): outputs that a
//! refusal left behind, and messages that named the wrong thing.

use crate::common::{TINY_SCENE, kinkseg, refused, scratch};

/// `drive --plot` into a missing folder failed after writing the WAV; now nothing is written.
#[test]
fn a_plot_that_cannot_be_written_leaves_no_drive_file() {
    let dir = scratch("bad-msg-plot");
    let out = kinkseg(
        &dir,
        &[
            "drive",
            "--freq",
            "60",
            "--a-max-g",
            "3",
            "--duration",
            "0.1",
            "--out",
            "a.wav",
            "--plot",
            "nodir/a.png",
        ],
    );
    refused(&out, &["--plot nodir/a.png", "nodir does not exist"]);
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
}

/// `--out` under a file said "Not a directory (os error 20)" with no path.
#[test]
fn an_output_under_a_file_names_the_file() {
    let dir = scratch("bad-msg-under-file");
    std::fs::write(dir.join("afile"), "mine").unwrap();
    std::fs::write(dir.join("tiny.toml"), TINY_SCENE).unwrap();
    std::fs::create_dir(dir.join("fr")).unwrap();
    for args in [
        vec!["simulate", "--scene", "tiny.toml", "--out", "afile/x"],
        vec!["render", "--scene", "kin-still", "--out", "afile/x"],
        vec![
            "drive",
            "--freq",
            "60",
            "--a-max-g",
            "3",
            "--duration",
            "0.1",
            "--out",
            "afile/x.wav",
        ],
    ] {
        let out = kinkseg(&dir, &args);
        refused(&out, &["afile is a file, not a folder"]);
        assert!(!crate::common::text(&out).contains("os error 20"));
    }
    assert_eq!(std::fs::read_to_string(dir.join("afile")).unwrap(), "mine");
}

/// A scene.toml that is not UTF-8 was reported as "no scene.toml".
#[test]
fn a_scene_that_is_not_text_is_named_as_such() {
    let dir = scratch("bad-msg-utf8");
    std::fs::create_dir(dir.join("s")).unwrap();
    std::fs::write(dir.join("s/scene.toml"), b"name = \"\xff\xfe\"\n").unwrap();
    let out = kinkseg(&dir, &["analyze", "s"]);
    refused(&out, &["scene.toml: not UTF-8 text"]);
    assert!(!crate::common::text(&out).contains("no scene.toml"));
    let out = kinkseg(&dir, &["simulate", "--resume", "s"]);
    refused(&out, &["scene.toml: not UTF-8 text"]);
}

/// `track` on a folder without frames printed `FrameReader { input: .. }` (Debug output) and
/// made the empty --out folder.
#[test]
fn track_names_the_input_and_makes_no_folder() {
    let dir = scratch("bad-msg-track");
    std::fs::create_dir(dir.join("km")).unwrap();
    let out = kinkseg(&dir, &["track", "km", "--out", "t"]);
    refused(&out, &["no frames found at km", "PNG/TIFF"]);
    assert!(!crate::common::text(&out).contains("FrameReader"));
    assert!(!dir.join("t").exists());
}
