//! `kinkseg render` end to end: frames, truth and camera.toml from the built-in kinematic
//! scenes, read back as a user's script would.

use crate::common::{kinkseg, render, scratch, text};

#[test]
fn kinematic_scene_renders_frames_truth_and_camera() {
    let dir = scratch("render");
    let out = render(&dir, "kin-moving", "3", "f", &[]);
    assert!(out.status.success(), "{}", text(&out));
    let f = dir.join("f");
    for k in 0..3 {
        let img = image::open(f.join(format!("frame_{k:05}.png")))
            .unwrap()
            .to_luma8();
        assert_eq!(
            (img.width(), img.height()),
            (640, 480),
            "non-square, x = columns"
        );
    }
    let cam: toml::Table = std::fs::read_to_string(f.join("camera.toml"))
        .unwrap()
        .parse()
        .unwrap();
    for key in [
        "m_per_px",
        "origin_m",
        "frame_interval_s",
        "drive_frequency_hz",
        "strobe_phase_rad",
        "strobe_parity",
        "layer_depth_m",
        "source",
    ] {
        assert!(cam.contains_key(key), "camera.toml lacks {key}");
    }
    let truth = std::fs::read_to_string(f.join("truth_particles.csv")).unwrap();
    let mut lines = truth.lines();
    assert_eq!(lines.next().unwrap(), "frame,id,x,y,radius,species");
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert!(
        rows.len() >= 3 * 55,
        "about 60 grains a frame: {}",
        rows.len()
    );
    // Each truth grain is dark in its frame (glass on bronze), at its centre.
    let img = image::open(f.join("frame_00002.png")).unwrap().to_luma8();
    let mean = img.pixels().map(|p| f64::from(p.0[0])).sum::<f64>() / (640.0 * 480.0);
    let mut dark = 0;
    let mine: Vec<&Vec<f64>> = rows.iter().filter(|r| r[0] == 2.0).collect();
    for r in &mine {
        let (x, y) = (r[2], r[3]);
        // sample a ring at half the radius, away from the highlight
        let ring: Vec<f64> = (0..8)
            .map(|a| {
                let t = a as f64 * std::f64::consts::PI / 4.0;
                let (px, py) = (
                    (x + 0.5 * r[4] * t.cos()).round(),
                    (y + 0.5 * r[4] * t.sin()).round(),
                );
                if px < 0.0 || py < 0.0 || px > 639.0 || py > 479.0 {
                    mean
                } else {
                    f64::from(img.get_pixel(px as u32, py as u32).0[0])
                }
            })
            .collect();
        ring.iter()
            .filter(|&&v| v < 0.5 * mean)
            .count()
            .ge(&5)
            .then(|| dark += 1);
    }
    assert!(
        dark as f64 > 0.9 * mine.len() as f64,
        "{dark} of {} truth grains are dark disks",
        mine.len()
    );
    let kinks = std::fs::read_to_string(f.join("truth_kinks.csv")).unwrap();
    assert!(kinks.starts_with("frame,kink,y,x\n"));
    // A rerun into the same folder needs --force; bad scenes are named.
    let again = render(&dir, "kin-moving", "1", "f", &[]);
    assert!(!again.status.success() && String::from_utf8_lossy(&again.stderr).contains("--force"));
    let bad = kinkseg(&dir, &["render", "--scene", "kin-nowhere", "--out", "g"]);
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("kin-still"),
        "{}",
        text(&bad)
    );
}

#[test]
fn sixteen_bit_stack_is_a_multipage_tiff() {
    let dir = scratch("render-stack");
    let out = kinkseg(
        &dir,
        &[
            "render", "--scene", "kin-raft", "--frames", "3", "--bits", "16", "--stack",
            "--format", "tiff", "--out", "s",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    let file = std::fs::File::open(dir.join("s/frames.tif")).unwrap();
    let mut dec = tiff::decoder::Decoder::new(std::io::BufReader::new(file)).unwrap();
    let mut pages = 0;
    loop {
        assert_eq!(dec.dimensions().unwrap(), (640, 480));
        match dec.read_image().unwrap() {
            tiff::decoder::DecodingResult::U16(v) => {
                assert!(v.iter().any(|&p| p > 255), "16-bit range used")
            }
            _ => panic!("not 16-bit"),
        }
        pages += 1;
        if !dec.more_images() {
            break;
        }
        dec.next_image().unwrap();
    }
    assert_eq!(pages, 3);
}
