//! Known answers for the kinematic scenes: no overlaps, trapped grains inside the zone, the
//! kink drawn where the truth says, and reproducibility.

use super::*;

const STILL: &str = include_str!("../../../data/scenes/kin-still.toml");
const MOVING: &str = include_str!("../../../data/scenes/kin-moving.toml");
const RAFT: &str = include_str!("../../../data/scenes/kin-raft.toml");

#[test]
fn built_in_scenes_parse_and_unknown_keys_are_named() {
    for text in [STILL, MOVING, RAFT] {
        KinematicScene::from_toml(text).unwrap();
    }
    let e = KinematicScene::from_toml(&STILL.replace("seed = 1", "seed = 1\nsed = 2")).unwrap_err();
    assert!(e.to_string().contains("sed"), "{e}");
    let e = KinematicScene::from_toml(&STILL.replace("count = 60", "count = 100000")).unwrap_err();
    assert!(e.to_string().contains("large.count"), "{e}");
}

#[test]
fn no_two_large_grains_overlap_and_trapped_grains_sit_in_the_zone() {
    for text in [STILL, RAFT, MOVING] {
        let mut scene = KinematicScene::from_toml(text).unwrap();
        scene.frames = scene.frames.min(60);
        let run = scene.run().unwrap();
        for (k, g) in run.frames.iter().enumerate() {
            let o = grains::max_overlap(g);
            assert!(
                o <= grains::OVERLAP_TOLERANCE,
                "{}: frame {k} overlap {o}",
                scene.name
            );
        }
        // After the run, the grains near the kink form a band no wider than the zone allows.
        let last = run.frames.len() - 1;
        let g = &run.frames[last];
        let hw = scene.large.motion.zone_half_width_m;
        let near: Vec<f64> = (0..g.x.len())
            .map(|i| g.x[i] - run.kink.x_at(g.y[i], run.time(last)))
            .filter(|d| d.abs() < hw)
            .collect();
        assert!(!near.is_empty(), "{}: nobody trapped", scene.name);
        if scene.name == "kin-raft" {
            assert!(
                near.len() as f64 >= 0.95 * g.x.len() as f64,
                "{} of {} raft grains stay in the zone",
                near.len(),
                g.x.len()
            );
            // a raft: most grains touch a neighbour
            let d = g.diameter_m;
            let touching = (0..g.x.len())
                .filter(|&i| {
                    (0..g.x.len()).any(|j| {
                        j != i
                            && ((g.x[i] - g.x[j]).powi(2) + (g.y[i] - g.y[j]).powi(2)).sqrt()
                                < 1.05 * d
                    })
                })
                .count();
            assert!(
                touching as f64 > 0.9 * g.x.len() as f64,
                "{touching} of {} touch",
                g.x.len()
            );
        }
    }
}

#[test]
fn the_kink_is_drawn_where_the_truth_says() {
    let mut scene = KinematicScene::from_toml(STILL).unwrap();
    scene.frames = 1;
    scene.large.count = 0;
    scene.sensor = Some(Sensor {
        shot_noise: false,
        read_noise_e: 0.0,
        vignetting: 0.0,
        ..Sensor::lab_8bit()
    });
    let run = scene.run().unwrap();
    let cam = scene.camera();
    let (layer, large) = run.spheres(0);
    let r =
        crate::render::render_frame(&cam, &scene.look(), &scene.sensor(), (&layer, &large), 2, 0)
            .unwrap();
    // Mean brightness of each column band, 8 σ wide, across y: the landed side (x < x_k at
    // parity 0) is brighter; the 50 % crossing between the two plateaus sits on the kink.
    let (w, h) = (cam.width, cam.height);
    let col_mean: Vec<f64> = (0..w)
        .map(|c| {
            (0..h)
                .map(|r0| f64::from(r.frame.data[r0 * w + c]))
                .sum::<f64>()
                / h as f64
        })
        .collect();
    let band = 32;
    let left = col_mean[..band * 4].iter().sum::<f64>() / (band * 4) as f64;
    let right = col_mean[w - band * 4..].iter().sum::<f64>() / (band * 4) as f64;
    assert!(
        left > right * 1.08,
        "landed {left} vs flight {right}: the domains must differ"
    );
    let smooth: Vec<f64> = (0..w)
        .map(|c| {
            let (a, b) = (c.saturating_sub(8), (c + 8).min(w - 1));
            col_mean[a..=b].iter().sum::<f64>() / (b - a + 1) as f64
        })
        .collect();
    // The kink shows as a dark line (the landed grains beside the higher flying domain are
    // shadowed, and the fill changes there): the darkest column between the plateaus.
    let dark = (band * 4..w - band * 4)
        .min_by(|&a, &b| smooth[a].total_cmp(&smooth[b]))
        .unwrap() as f64;
    let (truth_x, _) = cam.to_px(run.kink.centre(0.0), 0.0);
    assert!(
        smooth[dark as usize] < right.min(left) * 0.97,
        "the kink line must be darker than both domains"
    );
    assert!(
        (dark - truth_x).abs() < 6.0,
        "drawn kink at {dark} px, truth {truth_x} px"
    );
}

#[test]
fn frames_are_reproducible_and_independent_of_order() {
    let mut scene = KinematicScene::from_toml(MOVING).unwrap();
    scene.frames = 4;
    let run = scene.run().unwrap();
    let cam = scene.camera();
    let make = |k: usize| {
        let (l, g) = run.spheres(k);
        crate::render::render_frame(&cam, &scene.look(), &scene.sensor(), (&l, &g), 1, k as u64)
            .unwrap()
    };
    let third = make(3);
    let first = make(0);
    assert_eq!(make(3), third);
    assert_ne!(first.frame, third.frame);
    assert_eq!(scene.run().unwrap().frames, run.frames);
}
