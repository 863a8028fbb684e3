//! The trapping rules on constructed tracks with known answers.

use super::*;
use rand::{RngExt, SeedableRng};

fn params() -> TrappingParams {
    TrappingParams {
        frame_interval_s: 0.01,
        period_s: 0.01,
        layer_depth_m: 1e-3,
        large_diameter_m: 5e-4,
        trap_distance_m: 5e-4,
        half_window: 3,
        period_y_m: None,
        kink_length_m: 2e-3,
        field_x_m: None,
    }
}

fn straight(x: f64, frames: usize) -> KinkLines {
    let rows: Vec<(u64, u32, f64, f64)> = (0..frames as u64)
        .flat_map(|f| (0..5).map(move |j| (f, 0, j as f64 * 5e-4, x)))
        .collect();
    KinkLines::from_rows(&rows, frames)
}

#[test]
fn distance_to_a_slanted_kink_is_interpolated_and_periodic() {
    let pts = vec![(0.0, 1.0), (1.0, 2.0)];
    let lines = vec![(0, pts)];
    assert!((kink_distance(&lines, 3.0, 0.5, None) - 1.5).abs() < 1e-12);
    assert!((kink_distance(&lines, 3.0, 5.0, None) - 1.0).abs() < 1e-12); // beyond: constant
    // Periodic with period 2: y = 1.5 lies between (1, 2) and (0 + 2, 1): x_k = 1.5.
    assert!((kink_distance(&lines, 3.0, 1.5, Some(2.0)) - 1.5).abs() < 1e-12);
    assert!((kink_distance(&lines, 3.0, 3.5, Some(2.0)) - 1.5).abs() < 1e-12);
    assert!(kink_distance(&[], 1.0, 1.0, None).is_nan());
}

/// Grains inside a zone of half-width 2 mm drift to the kink at 5 mm/s and stay; grains
/// beyond it random-walk with D = 1e-7 m²/s. The analysis finds the zone within one bin,
/// the approach speed within 10 %, every drifting grain trapped, and D within 15 % (400
/// walkers × 100 steps: the MSD's relative error is a few per cent).
#[test]
fn zone_approach_speed_and_diffusion_are_recovered() {
    let p = params();
    let frames = 100;
    let (xk, half, v, d) = (0.01, 2e-3, 5e-3, 1e-7);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut tracks = Vec::new();
    for id in 0..8u64 {
        let x0 = xk + (0.7e-3 + 0.15e-3 * id as f64) * if id % 2 == 0 { 1.0 } else { -1.0 };
        let mut tr = Track {
            id,
            ..Track::default()
        };
        for f in 0..frames as u64 {
            let dist = (x0 - xk).abs() - v * f as f64 * p.frame_interval_s;
            let dist = dist.max(0.2e-3);
            tr.frame.push(f);
            tr.x.push(xk + dist * (x0 - xk).signum());
            tr.y.push(1e-3);
        }
        tracks.push(tr);
    }
    let step = (2.0 * d * p.frame_interval_s).sqrt(); // per coordinate
    for id in 100..500u64 {
        let mut tr = Track {
            id,
            ..Track::default()
        };
        let (mut x, mut y) = (xk + 6e-3 + 1e-3 * rng.random::<f64>(), 1e-3);
        for f in 0..frames as u64 {
            tr.frame.push(f);
            tr.x.push(x);
            tr.y.push(y);
            let g = |r: &mut rand_chacha::ChaCha8Rng| {
                (0..12).map(|_| r.random::<f64>()).sum::<f64>() - 6.0
            };
            x += step * g(&mut rng);
            y += step * g(&mut rng);
        }
        tracks.push(tr);
    }
    let r = analyse(&tracks, &straight(xk, frames), frames, &p).unwrap();
    let w = r.zone_width_m.expect("a zone").value;
    assert!(
        (w / 2.0 - half).abs() <= 1.5 * p.trap_distance_m,
        "half width {}",
        w / 2.0
    );
    let va = r.approach_speed_m_s.unwrap().value;
    assert!((va + v).abs() < 0.1 * v, "approach {va}");
    assert!(r.grains[..8].iter().all(|g| g.time_to_trap_s.is_some()));
    assert_eq!(r.per_frame[frames - 1].trapped, 8);
    // 8 trapped in every late frame: the error is the count's √8 alone, over the length.
    let Estimate { value: n, err } = r.trapped_per_length_per_m;
    assert!((n - 8.0 / p.kink_length_m).abs() < 1e-9, "{n}");
    assert!((err - 8f64.sqrt() / p.kink_length_m).abs() < 1e-9, "{err}");
    let dm = r.diffusion_m2_s.unwrap().value;
    assert!((dm - d).abs() < 0.15 * d, "D = {dm}");
    assert!(r.leak_kink_speeds_m_s.is_empty());
}

/// A trapped grain stays put while the kink runs away at 0.1 m/s: it leaks, and the leak
/// speed is the kink's.
#[test]
fn a_grain_left_behind_by_a_fast_kink_leaks_at_the_kink_speed() {
    let p = params();
    let frames = 60;
    let rows: Vec<(u64, u32, f64, f64)> = (0..frames as u64)
        .flat_map(|f| {
            let x = if f < 20 {
                0.01
            } else {
                0.01 + 0.1 * (f - 20) as f64 * 0.01
            };
            (0..5).map(move |j| (f, 0, j as f64 * 5e-4, x))
        })
        .collect();
    let kinks = KinkLines::from_rows(&rows, frames);
    let tr = Track {
        id: 1,
        frame: (0..frames as u64).collect(),
        x: vec![0.0102; frames],
        y: vec![1e-3; frames],
    };
    let r = analyse(&[tr], &kinks, frames, &p).unwrap();
    assert!(r.grains[0].state[0] == State::Trapped);
    assert!(r.grains[0].state[frames - 1] == State::Leaked);
    assert_eq!(r.leak_kink_speeds_m_s.len(), 1);
    assert!(
        (r.leak_kink_speeds_m_s[0] - 0.1).abs() < 0.02,
        "{:?}",
        r.leak_kink_speeds_m_s
    );
}

#[test]
fn bad_input_is_refused() {
    let mut p = params();
    let tr = Track {
        id: 1,
        frame: vec![0],
        x: vec![0.0],
        y: vec![0.0],
    };
    assert_eq!(
        analyse(std::slice::from_ref(&tr), &KinkLines::default(), 1, &p),
        Err(TrappingError::NoKinks)
    );
    p.frame_interval_s = 0.0;
    assert!(matches!(
        analyse(&[tr], &straight(0.0, 1), 1, &p),
        Err(TrappingError::Parameter {
            name: "frame_interval_s",
            ..
        })
    ));
}

/// Grains carried in from 2.5–3.5 mm at 5 mm/s, and as many that were trapped and then leave
/// outwards at 5 mm/s through the same distances (a kink that moved away): bins mixing both
/// would average to no approach. Only the points before a grain is first trapped enter the
/// approach profile, so the zone reaches out to where the incoming grains started.
#[test]
fn grains_leaving_a_moving_kink_do_not_hide_the_zone_of_those_coming_in() {
    let p = params();
    let frames = 100;
    let (xk, v) = (0.01, 5e-3);
    let mut tracks = Vec::new();
    for id in 0..12u64 {
        let side = if id % 2 == 0 { 1.0 } else { -1.0 };
        let incoming = id < 6;
        let start = 2.5e-3 + 0.2e-3 * (id % 6) as f64;
        let mut tr = Track {
            id,
            ..Track::default()
        };
        for f in 0..frames as u64 {
            let t = f as f64 * p.frame_interval_s;
            let dist = if incoming {
                (start - v * t).max(0.2e-3)
            } else {
                0.2e-3 + v * t
            };
            tr.frame.push(f);
            tr.x.push(xk + side * dist);
            tr.y.push(1e-3);
        }
        tracks.push(tr);
    }
    let r = analyse(&tracks, &straight(xk, frames), frames, &p).unwrap();
    let w = r
        .zone_width_m
        .expect("a zone from the incoming grains")
        .value;
    // The incoming grains start at 2.5–3.5 mm: the run of approaching bins reaches their start
    // to within one bin (0.5 mm).
    assert!(
        w / 2.0 >= 2.5e-3 - p.trap_distance_m,
        "half width {}",
        w / 2.0
    );
    let va = r.approach_speed_m_s.unwrap().value;
    assert!((va + v).abs() < 0.1 * v, "approach {va}");
    assert!(
        r.grains[6..]
            .iter()
            .all(|g| g.state.last() == Some(&State::Leaked))
    );
}
