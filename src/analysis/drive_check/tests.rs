//! The check against analytic signals and against an independent model of a shaker (a damped
//! resonance integrated in time by RK4, whose transfer at f and f/2 is known in closed form).

use std::f64::consts::PI;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::transfer::{Played, compare};
use super::*;

/// z(t) of the two-tone drive and its second derivative.
fn drive(t: f64, f: f64, a: f64, r: f64, dphi: &dyn Fn(f64) -> f64) -> (f64, f64) {
    let (wf, ws) = (2.0 * PI * f, PI * f);
    let th = ws * t + dphi(t);
    let z = a * ((wf * t).sin() + r * th.sin());
    // Δφ held piecewise: its derivatives are left out (as a file's jump is).
    let acc = a * (-wf * wf * (wf * t).sin() - r * ws * ws * th.sin());
    (z, acc)
}

/// Gaussian noise of RMS `s` (Box–Muller), seeded.
fn noise(n: usize, s: f64, seed: u64) -> Vec<f64> {
    use rand::RngExt;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random::<f64>());
            s * (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
        })
        .collect()
}

const F: f64 = 60.0;
const RATE: f64 = 6000.0;
// Γ = 5: A = 5 g / (2π 60)².
fn amp() -> f64 {
    5.0 * STANDARD_GRAVITY / (2.0 * PI * F).powi(2)
}

#[test]
fn two_tone_acceleration_gives_gamma_r_and_dphi_within_their_noise() {
    let dphi = |_: f64| 1.0;
    let n = (4.0 * RATE) as usize;
    // Noise at 0.1 % of a_max and an offset, as an ICP accelerometer through a DAQ.
    let amax = 5.0 * STANDARD_GRAVITY;
    let e = noise(n, 1e-3 * amax, 1);
    let x: Vec<f64> = (0..n)
        .map(|k| drive(k as f64 / RATE, F, amp(), 0.01, &dphi).1 + e[k] + 0.3)
        .collect();
    let rec = Recording {
        rate_hz: RATE,
        values: &x,
        quantity: Quantity::Acceleration,
    };
    let c = check(&rec, &CheckParams::new(F)).unwrap();
    // Γ: the fundamental's amplitude error is s·√(2/N) ≈ 1e-3·√(2/800) = 5e-5 relative per
    // window; 1e-4 is twice that.
    assert!((c.gamma - 5.0).abs() < 5e-4, "Γ = {}", c.gamma);
    // r: the f/2 line is 2.5e-3 of a_max, its error 5e-5/2.5e-3 = 2 % per window, the median
    // of 119 windows ~ 0.25 %: 1.5 % is six of those.
    assert!((c.sub_ratio - 0.01).abs() < 1.5e-4, "r = {}", c.sub_ratio);
    assert!((c.sub_ratio_recorded - 0.0025).abs() < 4e-5);
    assert!((c.offset - 0.3).abs() < 0.01);
    assert!(c.no_sub_line.is_none());
    // ψ = Δφ modulo π; its per-window error ≈ 0.02 rad.
    for w in c.windows.iter().filter(|w| w.live) {
        let d = wrap(2.0 * (w.psi_rad - 1.0)) / 2.0;
        assert!(d.abs() < 6.0 * w.psi_err_rad.max(0.01), "{w:?}");
    }
    assert!(c.distortion.thd < 2e-4);
}

#[test]
fn a_clock_difference_of_50_ppm_is_measured() {
    let f_true = F * (1.0 + 50e-6);
    let n = (10.0 * RATE) as usize;
    let x: Vec<f64> = (0..n)
        .map(|k| drive(k as f64 / RATE, f_true, amp(), 0.01, &|_| 0.5).1)
        .collect();
    let rec = Recording {
        rate_hz: RATE,
        values: &x,
        quantity: Quantity::Acceleration,
    };
    let c = check(&rec, &CheckParams::new(F)).unwrap();
    assert!(
        (c.frequency_offset_ppm - 50.0).abs() < 1.0,
        "{}",
        c.frequency_offset_ppm
    );
    // ψ stays put although the fundamental's phase drifts by 2π·0.003 Hz·10 s = 0.19 rad.
    let psis: Vec<f64> = c.windows.iter().map(|w| w.psi_rad).collect();
    for p in &psis {
        assert!((wrap(2.0 * (p - 0.5)) / 2.0).abs() < 1e-3, "{p}");
    }
}

#[test]
fn harmonic_distortion_is_read_in_the_recorded_quantity() {
    let n = (2.0 * RATE) as usize;
    let w = 2.0 * PI * F;
    let x: Vec<f64> = (0..n)
        .map(|k| {
            let t = k as f64 / RATE;
            (w * t).sin() + 0.02 * (2.0 * w * t + 0.3).sin() + 0.005 * (3.0 * w * t).sin()
        })
        .collect();
    let rec = Recording {
        rate_hz: RATE,
        values: &x,
        quantity: Quantity::Displacement,
    };
    let c = check(&rec, &CheckParams::new(F)).unwrap();
    assert!((c.distortion.h2 - 0.02).abs() < 1e-9);
    assert!((c.distortion.h3 - 0.005).abs() < 1e-9);
    assert!((c.distortion.thd - 0.02_f64.hypot(0.005)).abs() < 1e-9);
    // No f/2 line at all: said, not measured.
    assert!(c.no_sub_line.is_some());
}

#[test]
fn bad_recordings_are_refused_with_the_reason() {
    let x: Vec<f64> = (0..600)
        .map(|k| (2.0 * PI * F * k as f64 / RATE).sin())
        .collect();
    fn rec(values: &[f64], rate_hz: f64) -> Recording<'_> {
        Recording {
            rate_hz,
            values,
            quantity: Quantity::Displacement,
        }
    }
    // 0.1 s is shorter than 8T = 0.133 s.
    let e = check(&rec(&x, RATE), &CheckParams::new(F)).unwrap_err();
    assert!(matches!(e, DriveCheckError::TooShort { .. }), "{e}");
    let e = check(&rec(&x, 400.0), &CheckParams::new(F)).unwrap_err();
    assert!(e.to_string().contains("too low"), "{e}");
    // A wrong f: 45 Hz where 60 Hz plays.
    let long: Vec<f64> = (0..12000)
        .map(|k| (2.0 * PI * F * k as f64 / RATE).sin())
        .collect();
    let e = check(&rec(&long, RATE), &CheckParams::new(45.0)).unwrap_err();
    assert!(matches!(e, DriveCheckError::NoFundamental { .. }), "{e}");
    // A file whose rate is labelled 2 % wrong: the fundamental seems 2 % off (±1 % is allowed
    // as a clock difference).
    let e = check(&rec(&long, RATE * 1.02), &CheckParams::new(F)).unwrap_err();
    assert!(
        matches!(e, DriveCheckError::FrequencyMismatch { .. }),
        "{e}"
    );
    let mut nan = long.clone();
    nan[77] = f64::NAN;
    let e = check(&rec(&nan, RATE), &CheckParams::new(F)).unwrap_err();
    assert!(e.to_string().contains("sample 77"), "{e}");
}

/// The shaker model: z'' + 2ζω₀z' + ω₀²z = ω₀²u(t), u the played waveform, integrated by RK4 at
/// the sample rate with u evaluated exactly at the half steps. Its transfer is
/// H(ω) = ω₀² / (ω₀² − ω² + 2iζω₀ω). Returns the plate's acceleration.
fn shaker(u: &dyn Fn(f64) -> f64, n: usize, f0: f64, zeta: f64) -> Vec<f64> {
    let w0 = 2.0 * PI * f0;
    let dt = 1.0 / RATE;
    let rhs = |t: f64, z: f64, v: f64| (v, w0 * w0 * (u(t) - z) - 2.0 * zeta * w0 * v);
    let (mut z, mut v) = (0.0, 0.0);
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 * dt;
        out.push(rhs(t, z, v).1);
        let (k1z, k1v) = rhs(t, z, v);
        let (k2z, k2v) = rhs(t + 0.5 * dt, z + 0.5 * dt * k1z, v + 0.5 * dt * k1v);
        let (k3z, k3v) = rhs(t + 0.5 * dt, z + 0.5 * dt * k2z, v + 0.5 * dt * k2v);
        let (k4z, k4v) = rhs(t + dt, z + dt * k3z, v + dt * k3v);
        z += dt / 6.0 * (k1z + 2.0 * k2z + 2.0 * k3z + k4z);
        v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
    out
}

/// |H| and arg H of the model at `f` Hz.
fn model_h(f: f64, f0: f64, zeta: f64) -> (f64, f64) {
    let (w, w0) = (2.0 * PI * f, 2.0 * PI * f0);
    let (re, im) = (w0 * w0 - w * w, 2.0 * zeta * w0 * w);
    // H = w0² / (re + i im)
    let mag = w0 * w0 / re.hypot(im);
    (mag, -im.atan2(re))
}

/// The played waveform of a step program (0 until 3 s, then `to`), its amplitudes scaled by the
/// correction factors.
fn step_program(to: f64, offset: f64) -> impl Fn(f64) -> f64 {
    move |t: f64| if t < 3.0 { offset } else { to + offset }
}

#[test]
fn the_shaker_models_transfer_is_recovered_and_its_correction_delivers_the_request() {
    let (f0, zeta) = (40.0, 0.3);
    let (a, r) = (amp(), 0.01);
    let n = (6.0 * RATE) as usize;
    let (gf, pf) = model_h(F, f0, zeta);
    let (gs, ps) = model_h(F / 2.0, f0, zeta);
    let delta_true = 0.5 * wrap(2.0 * (ps - 0.5 * pf));

    // Play a step of 2π/3 at 3 s into the model; start the recording 0.37 s before the file.
    let lead = 0.37;
    let prog = step_program(2.0 * PI / 3.0, 0.0);
    let u = |t: f64| {
        let tf = t - lead;
        if tf < 0.0 {
            0.0
        } else {
            drive(tf, F, a, r, &prog).0
        }
    };
    let e = noise(n, 2e-4 * 5.0 * STANDARD_GRAVITY, 7);
    let x: Vec<f64> = shaker(&u, n, f0, zeta)
        .iter()
        .zip(&e)
        .map(|(a, e)| a + e)
        .collect();
    let rec = Recording {
        rate_hz: RATE,
        values: &x,
        quantity: Quantity::Acceleration,
    };
    let c = check(&rec, &CheckParams::new(F)).unwrap();
    let events = [3.0];
    let played = Played {
        fundamental: a,
        sub: r * a,
        dphi: &prog,
        duration_s: 6.0 - lead,
        looped: false,
        events_s: &events,
    };
    let cmp = compare(&c, &played).unwrap();
    // τ to a tenth of a quarter hop (0.8 ms) and a bit: the step's window position.
    assert!(
        (cmp.alignment.offset_s - lead).abs() < 0.01,
        "{:?}",
        cmp.alignment
    );
    // Gains to 0.5 % (the median of ~80 windows, each good to ~0.1 %: the start-up transient's
    // 5/(ζω₀) = 66 ms sits in the first window only).
    assert!(
        (cmp.transfer.gain_f / gf - 1.0).abs() < 5e-3,
        "{} {gf}",
        cmp.transfer.gain_f
    );
    assert!(
        (cmp.transfer.gain_sub / gs - 1.0).abs() < 5e-3,
        "{} {gs}",
        cmp.transfer.gain_sub
    );
    // δ to 0.01 rad (per-window error ~0.01 rad, ~80 windows).
    assert!(
        (wrap(2.0 * (cmp.transfer.phase_rad - delta_true)) / 2.0).abs() < 0.01,
        "δ = {} against {delta_true}",
        cmp.transfer.phase_rad
    );
    assert!(cmp.tracking_rms_rad < 0.02, "{}", cmp.tracking_rms_rad);

    // Corrected: the model delivers the request.
    let corr = cmp.transfer.correction();
    let prog_c = step_program(2.0 * PI / 3.0, corr.phase_offset_rad);
    let (ac, rc) = (a * corr.amplitude_factor, r * corr.sub_ratio_factor);
    let uc = |t: f64| {
        let tf = t - lead;
        if tf < 0.0 {
            0.0
        } else {
            drive(tf, F, ac, rc, &prog_c).0
        }
    };
    let xc: Vec<f64> = shaker(&uc, n, f0, zeta)
        .iter()
        .zip(&e)
        .map(|(a, e)| a + e)
        .collect();
    let cc = check(
        &Recording {
            rate_hz: RATE,
            values: &xc,
            quantity: Quantity::Acceleration,
        },
        &CheckParams::new(F),
    )
    .unwrap();
    assert!(
        (cc.amplitude / a - 1.0).abs() < 5e-3,
        "{}",
        cc.amplitude / a
    );
    assert!(
        (cc.sub_ratio / r - 1.0).abs() < 0.01,
        "{}",
        cc.sub_ratio / r
    );
    let played_c = Played {
        fundamental: ac,
        sub: rc * ac,
        dphi: &prog_c,
        duration_s: 6.0 - lead,
        looped: false,
        events_s: &events,
    };
    let cmpc = compare(&cc, &played_c).unwrap();
    let target = step_program(2.0 * PI / 3.0, 0.0);
    let (_, rms, max) = transfer::against_target(&cmpc, &target);
    assert!(rms < 0.02 && max < 0.06, "rms {rms} max {max}");
}

#[test]
fn a_reference_channel_gives_the_shakers_own_phases_at_f_and_f2() {
    let (f0, zeta) = (40.0, 0.3);
    let n = (4.0 * RATE) as usize;
    let prog = |_: f64| 0.7;
    let u = |t: f64| drive(t, F, amp(), 0.01, &prog).0;
    let plate = shaker(&u, n, f0, zeta);
    let reference: Vec<f64> = (0..n).map(|k| u(k as f64 / RATE)).collect();
    let p = check(
        &Recording {
            rate_hz: RATE,
            values: &plate,
            quantity: Quantity::Acceleration,
        },
        &CheckParams::new(F),
    )
    .unwrap();
    let r = check_at(
        &Recording {
            rate_hz: RATE,
            values: &reference,
            quantity: Quantity::Signal,
        },
        &CheckParams::new(F),
        p.frequency_hz,
    )
    .unwrap();
    let ph = absolute_phases(&p, &r);
    let (_, pf) = model_h(F, f0, zeta);
    let (_, ps) = model_h(F / 2.0, f0, zeta);
    // Noise-free: the start-up ring sits in the first window, the median-like circular mean
    // of ~119 windows is within a few mrad of the closed form.
    assert!(
        wrap(ph.phase_f_rad - pf).abs() < 5e-3,
        "{} vs {pf}",
        ph.phase_f_rad
    );
    assert!(
        wrap(ph.phase_sub_rad - ps).abs() < 5e-3,
        "{} vs {ps}",
        ph.phase_sub_rad
    );
}
