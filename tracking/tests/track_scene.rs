//! The whole pipeline on a kinematic scene with known truth: a curved kink moving across a
//! grainy, noisy layer with a raft of touching grains riding along with it and isolated grains
//! wandering; frames written as PNG, then read, located, linked, kinks found. No ID switches
//! (every true grain keeps one id and every id follows one grain), kink RMS ≤ 1 px with one
//! persistent kink id, and the run is identical for 1 and 2 threads.

use std::path::PathBuf;

use kinkseg_tracking::link::LinkParams;
use kinkseg_tracking::pipeline::{LocateOptions, TrackConfig, track};
use kinkseg_tracking::synth::{Grain, KinkShape, Style, raft, render, scatter};
use kinkseg_tracking::{FrameReader, InputOptions, Invert};
use rand::{RngExt, SeedableRng};

const W: usize = 400;
const H: usize = 256;
const R: f64 = 7.0;
const FRAMES: usize = 24;

struct Scene {
    dir: PathBuf,
    grains: Vec<Vec<Grain>>, // per frame, same order = same grain
    kinks: Vec<KinkShape>,
}

fn scene(name: &str, highlight: f64) -> Scene {
    let dir = std::env::temp_dir().join(format!("kinkseg-scene-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let raft0 = raft(120.0, 80.0, 3, 5, R, 2.0 * R, 0.3, 3);
    let loose0: Vec<Grain> = scatter(W, H, 60, R, 5.0 * R, 2.0 * R, 4)
        .into_iter()
        .filter(|g| g.x > 210.0 || g.x < 90.0)
        .take(14)
        .collect();
    let (mut raft_g, mut loose) = (raft0, loose0);
    let (mut grains, mut kinks) = (Vec::new(), Vec::new());
    let vk = 2.5; // kink speed, px/frame
    for k in 0..FRAMES {
        let kink = KinkShape {
            x0: 150.0 + vk * k as f64,
            amplitude: 6.0,
            wavelength: 180.0,
            phase: 0.3,
        };
        let mut all = raft_g.clone();
        all.extend(loose.iter().copied());
        let style = Style {
            kinks: vec![kink],
            domain_contrast: 40.0,
            highlight,
            ..Style::grainy(W, H)
        };
        let frame = render(&style, &all, k, 500 + k as u64);
        let buf: Vec<u8> = frame.pixels.iter().map(|&v| v as u8).collect();
        image::GrayImage::from_raw(W as u32, H as u32, buf)
            .unwrap()
            .save(dir.join(format!("frame_{k:05}.png")))
            .unwrap();
        grains.push(all);
        kinks.push(kink);
        // The raft rides with the kink; loose grains wander by up to 1.5 px per frame.
        for g in raft_g.iter_mut() {
            g.x += vk;
        }
        for g in loose.iter_mut() {
            g.x = (g.x + 3.0 * (rng.random::<f64>() - 0.5)).clamp(R, W as f64 - R);
            g.y = (g.y + 3.0 * (rng.random::<f64>() - 0.5)).clamp(R, H as f64 - R);
        }
    }
    Scene { dir, grains, kinks }
}

fn config() -> TrackConfig {
    TrackConfig {
        locate: LocateOptions {
            diameter: Some(2.0 * R),
            invert: Invert::Auto,
            ..Default::default()
        },
        link: LinkParams {
            search_range: 6.0,
            memory: 2,
            predict: true,
            max_subnet: 300,
            period_y: None,
            gap_close: 0,
        },
        ..Default::default()
    }
}

fn run(dir: &std::path::Path, cfg: &TrackConfig) -> kinkseg_tracking::TrackOutput {
    let mut reader = FrameReader::open(dir.to_str().unwrap(), &InputOptions::default()).unwrap();
    track(&mut reader, cfg, &mut |_| {}, &mut |w| panic!("{w}")).unwrap()
}

#[test]
fn moving_kink_scene_keeps_ids_and_finds_the_kink() {
    check_scene("plain", 0.0, 0.99, true);
}

/// The same scene with glass highlights of 150 counts (brighter than the layer) on every
/// grain: inside the raft the highlights push the detection maxima off centre and a few fits
/// fail (a known limitation, see the crate docs): 96 % of grain images are found within 2 px
/// and some raft grains change id, which also disturbs the kink line beside the raft; only the
/// isolated grains are held to one id each and the kink is not checked.
#[test]
fn moving_kink_scene_with_glass_highlights() {
    check_scene("highlight", 150.0, 0.95, false);
}

fn check_scene(name: &str, highlight: f64, min_found: f64, raft_ids: bool) {
    let s = scene(name, highlight);
    let out = run(&s.dir, &config());
    assert!(
        out.params.as_ref().unwrap().invert,
        "dark grains detected as such"
    );
    let ft = &out.features;
    // Match each feature to the nearest true grain of its frame.
    let mut id_of_truth: Vec<std::collections::BTreeSet<usize>> =
        vec![Default::default(); s.grains[0].len()];
    let mut truth_of_id: std::collections::BTreeMap<usize, std::collections::BTreeSet<usize>> =
        Default::default();
    let mut matched = 0usize;
    for i in 0..ft.frame.len() {
        let g = &s.grains[ft.frame[i]];
        let (best, d2) = g
            .iter()
            .enumerate()
            .map(|(j, t)| (j, (t.x - ft.f.x[i]).powi(2) + (t.y - ft.f.y[i]).powi(2)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        if d2 < 4.0 {
            matched += 1;
            id_of_truth[best].insert(ft.particle[i]);
            truth_of_id.entry(ft.particle[i]).or_default().insert(best);
        }
    }
    let total: usize = s.grains.iter().map(|g| g.len()).sum();
    eprintln!(
        "matched {matched} of {total} grain images; {} features",
        ft.frame.len()
    );
    assert!(
        matched as f64 >= min_found * total as f64,
        "found {matched} of {total}"
    );
    // The raft's grains come first in the truth (15 of them).
    let first = if raft_ids { 0 } else { 15 };
    let switched: Vec<_> = id_of_truth
        .iter()
        .enumerate()
        .skip(first)
        .filter(|(_, ids)| ids.len() != 1)
        .collect();
    assert!(
        switched.is_empty(),
        "grains with more than one id: {switched:?}"
    );
    if raft_ids {
        assert!(
            truth_of_id.values().all(|t| t.len() == 1),
            "an id that jumps between grains"
        );
    }
    if !raft_ids {
        return; // with highlighted rafts the kink checks are not claimed (see above)
    }
    // Kinks: one line per frame, one id, RMS ≤ 1 px.
    let k = &out.kinks;
    let ids: std::collections::BTreeSet<usize> = k.kink.iter().copied().collect();
    assert_eq!(ids.len(), 1, "one persistent kink id, got {ids:?}");
    let frames: std::collections::BTreeSet<usize> = k.frame.iter().copied().collect();
    assert_eq!(frames.len(), FRAMES, "a kink in every frame");
    let err = |i: usize| k.x[i] - s.kinks[k.frame[i]].x_at(k.y[i]);
    let rms_of = |idx: &[usize]| {
        (idx.iter().map(|&i| err(i).powi(2)).sum::<f64>() / idx.len() as f64).sqrt()
    };
    let all: Vec<usize> = (0..k.frame.len()).collect();
    // The raft (rows 73–135) lies on the kink and hides it; there the line is interpolated.
    let visible: Vec<usize> = all
        .iter()
        .copied()
        .filter(|&i| k.y[i] < 70.0 || k.y[i] > 140.0)
        .collect();
    let per_frame = k.frame.len() as f64 / FRAMES as f64;
    let (rv, ra) = (rms_of(&visible), rms_of(&all));
    eprintln!(
        "kink RMS {rv:.3} px where visible, {ra:.3} px including the rows hidden by the raft; {per_frame:.0} points per frame, one every {:.1} px of y",
        H as f64 / per_frame
    );
    assert!(rv <= 1.0, "kink RMS {rv} px where visible");
    assert!(ra <= 2.0, "kink RMS {ra} px including the raft");
    assert!(
        per_frame >= H as f64 / 8.0,
        "a kink point at least every 8 px of y"
    );
}

#[test]
fn same_output_for_one_and_two_threads() {
    let s = scene("threads", 0.0);
    let a = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| run(&s.dir, &config()));
    let b = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(|| {
            run(
                &s.dir,
                &TrackConfig {
                    batch: 5,
                    ..config()
                },
            )
        });
    assert_eq!(a.features, b.features);
    assert_eq!(a.kinks, b.kinks);
}
