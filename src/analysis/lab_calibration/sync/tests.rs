//! The sync square wave and the trigger pulses on synthetic recordings made the way `kinkseg
//! drive --sync` makes its channel 2 (high while sin θ ≥ 0, markers to full scale).

use super::*;

const F: f64 = 92.0;
const RATE: f64 = 48_000.0;

/// The sync channel for `seconds` with a constant Δφ, markers (1 ms) at `markers`, and
/// `silence_s` of zeros before it (a recording started before the drive).
fn sync(seconds: f64, dphi: f64, markers: &[f64], silence_s: f64) -> Vec<f32> {
    let n = (seconds * RATE) as usize;
    let quiet = (silence_s * RATE) as usize;
    let mut out = vec![0.0f32; quiet];
    out.extend((0..n).map(|i| {
        let t = i as f64 / RATE;
        let th = PI * F * t + dphi;
        if th.sin() >= 0.0 { 0.5f32 } else { -0.5 }
    }));
    for &m in markers {
        let start = quiet + (m * RATE).ceil() as usize;
        for s in out.iter_mut().skip(start).take(48) {
            *s = 1.0;
        }
    }
    out
}

/// A pulse train: `width_s` pulses of `high` on `low` starting at each of `times`.
fn pulse_train(len: usize, times: &[f64], width_s: f64, low: f32, high: f32) -> Vec<f32> {
    (0..len)
        .map(|i| {
            let t = i as f64 / RATE;
            if times.iter().any(|&a| t >= a && t < a + width_s) {
                high
            } else {
                low
            }
        })
        .collect()
}

const UNIFORM: Times<'static> = Times::Uniform {
    rate_hz: RATE,
    start_s: 0.0,
};

/// Exposure instants at the fundamental's phase `phi` in period `parity` of the f/2 cycle,
/// once per 2T, from the drive's t = 0 plus `offset_s` (s).
fn exposures(phi: f64, parity: u8, count: usize, offset_s: f64) -> Vec<f64> {
    (2..2 + count)
        .map(|k| offset_s + (2.0 * k as f64 + f64::from(parity) + phi / TAU) / F)
        .collect()
}

fn psi(wave: &SyncWave, t: &[f64], dphi: f64) -> Vec<f64> {
    t.iter()
        .map(|&t| (wave.theta_at(t).unwrap() - dphi).rem_euclid(TAU))
        .collect()
}

#[test]
fn phase_and_parity_come_back_for_both_parities() {
    let samples = sync(1.0, 0.0, &[], 0.0);
    let wave = read_sync(&samples, &UNIFORM).unwrap();
    assert!(
        (wave.half_period_s - 1.0 / F).abs() < 2.0 / RATE,
        "{}",
        wave.half_period_s
    );
    assert!((wave.sub_frequency_hz() - F / 2.0).abs() < 1e-3);
    for parity in [0u8, 1] {
        for phi in [0.3, 2.2, 3.2, 5.9] {
            let t = exposures(phi, parity, 30, 0.0);
            let s = strobe(&psi(&wave, &t, 0.0), &t).unwrap();
            assert_eq!(s.parity, parity, "φ = {phi}");
            // half a sample of timing: π f / RATE = 0.006 rad of ψ, twice that of 2πft
            assert!(circ_dist(s.phase_rad, phi) < 0.015, "φ = {phi}: {s:?}");
            assert_eq!((s.count, s.minority), (30, 0));
            assert!(s.spread_rad < 0.01);
        }
    }
}

#[test]
fn a_constant_dphi_is_undone_and_silence_and_markers_do_not_matter() {
    let dphi = 1.0;
    // A marker inside a low half, one inside a high half, one across an edge (at θ = π:
    // t = (π − Δφ)/(πf)).
    let across = (PI - dphi) / (PI * F) + 10.0 / F - 0.5e-3;
    let markers = [0.1013, 0.2042, across];
    let silence = 0.137;
    let samples = sync(1.0, dphi, &markers, silence);
    let wave = read_sync(&samples, &UNIFORM).unwrap();
    assert_eq!(wave.markers_s.len(), 3);
    assert!(wave.masked_edges >= 1, "{wave:?}");
    let mut sorted = markers;
    sorted.sort_by(f64::total_cmp);
    for (m, r) in wave.markers_s.iter().zip(sorted) {
        assert!((m - silence - r).abs() < 2.0 / RATE, "{m} vs {r}");
    }
    for parity in [0u8, 1] {
        let phi = 1.9;
        let t = exposures(phi, parity, 40, silence);
        let s = strobe(&psi(&wave, &t, dphi), &t).unwrap();
        assert_eq!(s.parity, parity);
        assert!(circ_dist(s.phase_rad, phi) < 0.015, "{s:?}");
        // Without undoing Δφ the phase is off by 2Δφ.
        let raw = strobe(&psi(&wave, &t, 0.0), &t).unwrap();
        assert!(
            circ_dist(raw.phase_rad, phi + 2.0 * dphi) < 0.015,
            "{raw:?}"
        );
    }
}

#[test]
fn trigger_pulses_of_either_polarity() {
    let t = exposures(2.2, 1, 20, 0.0);
    let len = RATE as usize / 2;
    let t: Vec<f64> = t.into_iter().filter(|&a| a < 0.45).collect();
    let p = pulses(&pulse_train(len, &t, 2e-4, 0.0, 3.3), &UNIFORM, true).unwrap();
    assert_eq!(p.times_s.len(), t.len());
    for (a, b) in p.times_s.iter().zip(&t) {
        assert!((a - b).abs() <= 1.0 / RATE, "{a} vs {b}");
    }
    assert!((p.width_s.unwrap() - 2e-4).abs() <= 1.5 / RATE);
    // Active low: falling edges are the triggers.
    let p = pulses(&pulse_train(len, &t, 2e-4, 5.0, 0.2), &UNIFORM, false).unwrap();
    assert_eq!(p.times_s.len(), t.len());
    assert!((p.times_s[0] - t[0]).abs() <= 1.0 / RATE);
    assert!(matches!(
        pulses(&vec![0.3; 1000], &UNIFORM, true),
        Err(SyncError::NoPulses { .. })
    ));
}

#[test]
fn what_is_not_a_sync_square_wave_is_refused() {
    let sine: Vec<f32> = (0..48_000)
        .map(|i| (TAU * 46.0 * i as f64 / RATE).sin() as f32)
        .collect();
    let e = read_sync(&sine, &UNIFORM).unwrap_err();
    assert!(matches!(e, SyncError::NotSquare { .. }), "{e}");
    assert!(e.to_string().contains("not a square wave"), "{e}");
    let train = pulse_train(48_000, &exposures(1.0, 0, 40, 0.0), 2e-4, 0.0, 1.0);
    let e = read_sync(&train, &UNIFORM).unwrap_err();
    assert!(matches!(e, SyncError::Duty { .. }), "{e}");
    assert!(matches!(
        read_sync(&[0.0; 500], &UNIFORM),
        Err(SyncError::Flat { .. })
    ));
    assert!(matches!(
        read_sync(&[0.0, f32::NAN, 1.0, 0.0], &UNIFORM),
        Err(SyncError::NotFinite { index: 1 })
    ));
    // Shorter than one cycle.
    let short = sync(0.012, 0.0, &[], 0.0);
    assert!(matches!(
        read_sync(&short, &UNIFORM),
        Err(SyncError::TooFewEdges { .. })
    ));
}

#[test]
fn instants_outside_or_in_a_dropout_are_refused() {
    let mut samples = sync(1.0, 0.0, &[], 0.0);
    // a 0.1 s drop-out (the cable pulled: zeros, between the levels)
    for s in samples.iter_mut().skip(24_000).take(4_800) {
        *s = 0.0;
    }
    let wave = read_sync(&samples, &UNIFORM).unwrap();
    assert!(matches!(wave.theta_at(0.55), Err(SyncError::Gap { .. })));
    assert!(wave.theta_at(0.45).is_ok());
    let e = wave.theta_at(1.5).unwrap_err();
    assert!(matches!(e, SyncError::Outside { .. }), "{e}");
    assert!(e.to_string().contains("t = 1.5 s"), "{e}");
    assert!(matches!(
        wave.theta_at(-0.1),
        Err(SyncError::Outside { .. })
    ));
}

#[test]
fn listed_sample_times_are_used_as_given() {
    // A DAQ's CSV at 10 kHz starting at t = 12 s.
    let rate = 10_000.0;
    let t: Vec<f64> = (0..10_000).map(|i| 12.0 + i as f64 / rate).collect();
    let s: Vec<f32> = t
        .iter()
        .map(|&t| if (PI * F * t).sin() >= 0.0 { 2.5 } else { 0.0 })
        .collect();
    let wave = read_sync(&s, &Times::Listed(&t)).unwrap();
    let ex: Vec<f64> = exposures(4.0, 0, 30, 0.0)
        .iter()
        .map(|x| x + 12.0 - 12.0 % (2.0 / F))
        .collect();
    let st = strobe(&psi(&wave, &ex, 0.0), &ex).unwrap();
    assert_eq!(st.parity, 0);
    assert!(circ_dist(st.phase_rad, 4.0) < 0.06, "{st:?}");
}

#[test]
fn exposures_not_locked_or_in_both_periods_are_refused() {
    let t: Vec<f64> = (0..50).map(|k| k as f64 * 0.0213).collect();
    // Free-running: phases all round the circle.
    let free: Vec<f64> = (0..50).map(|k| (k as f64 * 2.4).rem_euclid(TAU)).collect();
    assert!(matches!(
        strobe(&free, &t),
        Err(SyncError::NotLocked { count: 50, .. })
    ));
    // Once per T: the two periods alternate.
    let alt: Vec<f64> = (0..50)
        .map(|k| 1.0 + if k % 2 == 1 { PI } else { 0.0 })
        .collect();
    let e = strobe(&alt, &t).unwrap_err();
    assert!(
        matches!(
            e,
            SyncError::MixedParity {
                period0: 25,
                period1: 25,
                first_change: 1,
                ..
            }
        ),
        "{e}"
    );
    // One glitch in 60 is tolerated and reported.
    let mut one: Vec<f64> = vec![4.0; 60];
    one[17] = 4.0 - PI;
    let t60: Vec<f64> = (0..60).map(|k| k as f64).collect();
    let s = strobe(&one, &t60).unwrap();
    assert_eq!((s.parity, s.minority, s.count), (1, 1, 59));
    assert!(circ_dist(s.phase_rad, 8.0) < 1e-9);
    assert!((s.margin_rad - (4.0 - PI)).abs() < 1e-9, "{s:?}");
    assert!(matches!(strobe(&[], &[]), Err(SyncError::NoTriggers)));
}
