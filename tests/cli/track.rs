//! `kinkseg track` end to end: trackpy's real frames with trackpy's parameters (the counts of
//! trackpy's answers), a synthetic folder with a camera.toml (estimated diameter, Parquet,
//! overlay, copies), a broken frame (a named error, or a gap with `--skip-bad`), and the kink
//! lines of rendered DEM frames of the demo scene against the render's truth.

use std::path::{Path, PathBuf};

use kinkseg_tracking::synth::{Style, render, scatter};

use crate::common::{kinkseg, scratch, text};

fn real_frames() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/trackpy-image-sequence")
}

fn csv_rows(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

#[test]
fn real_frames_with_trackpys_parameters() {
    let dir = scratch("track-real");
    let out = dir.join("t");
    let o = kinkseg(
        &dir,
        &[
            "track",
            real_frames().to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--refine",
            "centroid",
            "--diameter",
            "9",
            "--minmass",
            "140",
            "--invert",
            "yes",
            "--search-range",
            "5",
            "--memory",
            "2",
            "--no-predict",
            "--no-kinks",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let f = csv_rows(&out.join("features.csv"));
    let per_frame: Vec<usize> = (0..5)
        .map(|k| f.iter().filter(|r| r[0] == k.to_string()).count())
        .collect();
    // trackpy 0.7's answers: 344, 344, 344, 348, 348 features; 379 trajectories.
    for (k, (&n, want)) in per_frame
        .iter()
        .zip([344usize, 344, 344, 348, 348])
        .enumerate()
    {
        assert!(
            (n as f64 - want as f64).abs() <= 0.01 * want as f64,
            "frame {k}: {n} features, trackpy {want}"
        );
    }
    let t = csv_rows(&out.join("tracks.csv"));
    let ids: std::collections::BTreeSet<&str> = t.iter().map(|r| r[1].as_str()).collect();
    assert_eq!(ids.len(), 379, "trajectories");
    let toml = std::fs::read_to_string(out.join("track.toml")).unwrap();
    assert!(
        toml.contains("diameter = 9.0") && toml.contains("refine = \"centroid\""),
        "{toml}"
    );
    let head = std::fs::read_to_string(out.join("tracks.csv")).unwrap();
    assert!(head.starts_with("frame,particle,x,y,mass,size,ecc,signal,raw_mass,ep\n"));
}

fn synthetic_folder(dir: &Path, frames: usize) -> PathBuf {
    let fdir = dir.join("frames");
    std::fs::create_dir_all(&fdir).unwrap();
    let (w, h) = (300, 200);
    let mut g = scatter(w, h, 25, 7.0, 30.0, 10.0, 3);
    for k in 0..frames {
        let f = render(&Style::grainy(w, h), &g, k, 40 + k as u64);
        let buf: Vec<u8> = f.pixels.iter().map(|&v| v as u8).collect();
        image::GrayImage::from_raw(w as u32, h as u32, buf)
            .unwrap()
            .save(fdir.join(format!("frame_{k:05}.png")))
            .unwrap();
        g.iter_mut().for_each(|q| q.x += 1.0);
    }
    std::fs::write(
        fdir.join("camera.toml"),
        "m_per_px = 2.0e-5\nsource = \"test\"\n",
    )
    .unwrap();
    fdir
}

#[test]
fn synthetic_folder_defaults_parquet_overlay_camera() {
    let dir = scratch("track-synth");
    let fdir = synthetic_folder(&dir, 6);
    let out = dir.join("t");
    let overlay = dir.join("overlay.png");
    let o = kinkseg(
        &dir,
        &[
            "track",
            fdir.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--format",
            "parquet",
            "--overlay",
            overlay.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("(estimated)"), "{stdout}");
    for name in [
        "features.parquet",
        "tracks.parquet",
        "kinks.parquet",
        "track.toml",
        "camera.toml",
    ] {
        assert!(out.join(name).is_file(), "{name} missing\n{}", text(&o));
    }
    assert_eq!(
        std::fs::read_to_string(out.join("camera.toml")).unwrap(),
        "m_per_px = 2.0e-5\nsource = \"test\"\n"
    );
    let doc: toml::Table =
        toml::from_str(&std::fs::read_to_string(out.join("track.toml")).unwrap()).unwrap();
    let d = doc["locate"]["diameter"].as_float().unwrap();
    assert!((d - 14.0).abs() < 1.5, "estimated diameter {d} px, true 14");
    assert_eq!(doc["diameter_estimated"].as_bool(), Some(true));
    // A lab's view is not periodic; a simulation's render is, one period high.
    assert!(doc["link"].get("period_y").is_none(), "{doc}");
    std::fs::write(
        fdir.join("camera.toml"),
        "m_per_px = 2.0e-5\nsource = \"dem:sim\"\nheight_px = 200\n",
    )
    .unwrap();
    let out2 = dir.join("t2");
    let o = kinkseg(
        &dir,
        &[
            "track",
            fdir.to_str().unwrap(),
            "--out",
            out2.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let doc2: toml::Table =
        toml::from_str(&std::fs::read_to_string(out2.join("track.toml")).unwrap()).unwrap();
    assert_eq!(doc2["link"]["period_y"].as_float(), Some(200.0), "{doc2}");
    let img = image::open(&overlay).unwrap();
    assert_eq!((img.width(), img.height()), (300, 200));
    // No temporary files left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn broken_frame_is_named_or_skipped() {
    let dir = scratch("track-bad");
    let fdir = synthetic_folder(&dir, 4);
    std::fs::write(fdir.join("frame_00002.png"), b"truncated").unwrap();
    let out = dir.join("t");
    let o = kinkseg(
        &dir,
        &[
            "track",
            fdir.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--diameter",
            "14",
        ],
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("frame 2") && err.contains("frame_00002.png"),
        "{err}"
    );
    let o = kinkseg(
        &dir,
        &[
            "track",
            fdir.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--diameter",
            "14",
            "--skip-bad",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("warning: skipping frame 2"),
        "{}",
        text(&o)
    );
    let f = csv_rows(&out.join("features.csv"));
    let frames: std::collections::BTreeSet<&str> = f.iter().map(|r| r[0].as_str()).collect();
    assert_eq!(
        frames.into_iter().collect::<Vec<_>>(),
        vec!["0", "1", "3"],
        "a gap, numbers kept"
    );
}

/// The demo's kink flags on 20 rendered DEM frames of the `demo` scene
/// (`data/samples/dem-demo-frames/`, one frame per period; the kink's transition is 40–60 px
/// wide with a raft of glass grains on it): the ramp fit finds one kink, with one id, in every
/// frame (the first and last included: the demodulation window is centred and uses what the
/// ends give), and the mean line is within 1 σ = 6 px RMS of the truth (the sim's own detector,
/// itself a few px noisy). Measured 4.8 px; the crossing method (`--kink-periods 8
/// --kink-method crossing`) finds a kink in 1 of these 20 frames, 35 px off.
#[test]
fn dem_frames_kink_lines_within_a_sigma_of_the_truth() {
    let dir = scratch("track-dem-kinks");
    let frames = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/samples/dem-demo-frames");
    let out = dir.join("t");
    // The demo's kink flags, with `--kink-method METHOD` appended when given.
    let track = |to: &Path, method: Option<&str>| {
        let mut words = vec![
            "track",
            frames.to_str().unwrap(),
            "--out",
            to.to_str().unwrap(),
            "--diameter",
            "18",
            "--search-range",
            "12",
            "--kink-period",
            "1",
            "--kink-periods",
            "16",
            "--kink-min-contrast",
            "3",
        ];
        words.extend(method.map(|m| ["--kink-method", m]).into_iter().flatten());
        let o = kinkseg(&dir, &words);
        assert!(o.status.success(), "{}", text(&o));
    };
    track(&out, Some("ramp"));
    let mean_x = |rows: Vec<Vec<String>>, offset: usize| {
        let mut m: std::collections::BTreeMap<
            usize,
            (f64, usize, std::collections::BTreeSet<String>),
        > = Default::default();
        for r in rows {
            let e = m
                .entry(r[0].parse::<usize>().unwrap() + offset)
                .or_default();
            e.0 += r[3].parse::<f64>().unwrap();
            e.1 += 1;
            e.2.insert(r[1].clone());
        }
        m
    };
    let truth = mean_x(csv_rows(&frames.join("truth_kinks.csv")), 0);
    // The tracker numbers the folder's frames 0, 1, …; the sample holds frames 30–49.
    let found = mean_x(csv_rows(&out.join("kinks.csv")), 30);
    assert_eq!(found.len(), 20, "a kink in every frame: {:?}", found.keys());
    let ids: std::collections::BTreeSet<&String> = found.values().flat_map(|v| &v.2).collect();
    assert_eq!(ids.len(), 1, "one kink, one id: {ids:?}");
    let se: f64 = found
        .iter()
        .map(|(k, (sx, n, _))| (sx / *n as f64 - truth[k].0 / truth[k].1 as f64).powi(2))
        .sum();
    let rms = (se / found.len() as f64).sqrt();
    eprintln!(
        "DEM kink lines: RMS {rms:.2} px over {} frames",
        found.len()
    );
    assert!(rms <= 6.0, "kink RMS {rms:.2} px > 1 σ (6 px)");
    // The default, `--kink-method auto`, sees the wide transition and takes the ramp method in
    // every frame: the same lines, and the choice counted in track.toml.
    let auto = dir.join("auto");
    track(&auto, None);
    assert_eq!(
        std::fs::read(auto.join("kinks.csv")).unwrap(),
        std::fs::read(out.join("kinks.csv")).unwrap(),
        "auto gives the ramp method's lines"
    );
    let doc: toml::Table =
        toml::from_str(&std::fs::read_to_string(auto.join("track.toml")).unwrap()).unwrap();
    let by = &doc["kink_frames_found_by"];
    assert_eq!(by["ramp"].as_integer(), Some(20), "{by:?}");
    assert_eq!(by["level"].as_integer(), Some(0), "{by:?}");
}

/// `--gap-close N` on the DEM sample frames (partly buried glass grains, one frame a period):
/// with memory 1 the streaming linker loses grains that gap closing joins again; `track.toml`
/// records the setting and the joins, and the trajectories after are those before less the
/// joins, before being exactly the run without gap closing.
#[test]
fn gap_closing_joins_what_the_linker_lost_and_says_so() {
    let dir = scratch("track-gap-close");
    let frames = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/samples/dem-demo-frames");
    let run = |name: &str, gap: &str| {
        let out = dir.join(name);
        let o = kinkseg(
            &dir,
            &[
                "track",
                frames.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--diameter",
                "18",
                "--search-range",
                "24",
                "--memory",
                "1",
                "--no-predict",
                "--no-kinks",
                "--gap-close",
                gap,
            ],
        );
        assert!(o.status.success(), "{}", text(&o));
        let ids: std::collections::BTreeSet<String> = csv_rows(&out.join("tracks.csv"))
            .into_iter()
            .map(|r| r[1].clone())
            .collect();
        let doc: toml::Table =
            toml::from_str(&std::fs::read_to_string(out.join("track.toml")).unwrap()).unwrap();
        (ids.len(), doc)
    };
    let (plain, plain_doc) = run("plain", "0");
    let (joined, doc) = run("joined", "10");
    assert_eq!(plain_doc["link_stats"]["gap_joins"].as_integer(), Some(0));
    assert_eq!(doc["link"]["gap_close"].as_integer(), Some(10));
    let st = &doc["link_stats"];
    let before = st["trajectories_before_gap_closing"].as_integer().unwrap() as usize;
    let joins = st["gap_joins"].as_integer().unwrap() as usize;
    eprintln!("gap closing on the DEM sample: {plain} trajectories, {joined} after {joins} joins");
    assert_eq!(before, plain, "before gap closing = the plain run");
    assert!(joins > 0, "no join on frames with partly buried grains");
    assert_eq!(joined, before - joins);
}
