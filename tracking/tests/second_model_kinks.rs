//! Kink lines on the second, independent frame model (`support/model.rs`, issue 20): a curved
//! (±12 px), moving (3 px a frame) kink drawn as a brightness step of 20 counts with a band of
//! ±25 counts along it, under a layer texture of 40 counts, optics and compression, with the
//! library's default kink detection (single frames, brightness only) after locating the grains
//! with the diameter only. Target: a kink in ≥ 95 % of the frames, ≤ 2 px RMS over the rows
//! where no grain covers the true line. `--nocapture` prints the table docs/tracking.md quotes.
//! The f/2 ramp method (`--kink-method ramp`) is held to the same model drawn as an f/2 layer
//! strobed once a period (`Model::f2`).

mod support;

use kinkseg_tracking::kinks::{
    FoundBy, KinkMethod, KinkParams, Profile, detect, detect_found, profile, ramp,
};
use kinkseg_tracking::locate::estimate::choose_minmass;
use kinkseg_tracking::locate::{LocateParams, RefineMethod, locate};
use support::model::Model;

/// Frames with a kink, frames, RMS over the uncovered rows (px), points counted.
fn kink_score(m: &Model, frames: usize) -> (usize, usize, f64, usize) {
    let truth = m.render(frames);
    let mut p = LocateParams::granular(m.diameter, 0.0, true, RefineMethod::Fit);
    p.minmass = choose_minmass(&truth[0].frame, &p).cut;
    let kp = KinkParams::default();
    let r = 0.5 * m.diameter;
    let (mut found, mut sq, mut n, mut bias) = (0, 0.0, 0, 0.0);
    for (t, tr) in truth.iter().enumerate() {
        let f = locate(&tr.frame, &p);
        let grains: Vec<(f64, f64)> = f.y.iter().copied().zip(f.x.iter().copied()).collect();
        let lines = detect(&profile(&tr.frame, &kp, &grains, r), &kp);
        // The line nearest the true one (a false second line is counted below).
        let Some(line) = lines.iter().min_by(|a, b| {
            let off = |l: &kinkseg_tracking::kinks::KinkLine| {
                l.y.iter()
                    .zip(&l.x)
                    .map(|(y, x)| (x - m.kink_x(t as f64, *y)).abs())
                    .sum::<f64>()
                    / l.y.len().max(1) as f64
            };
            off(a).total_cmp(&off(b))
        }) else {
            continue;
        };
        assert!(
            lines.len() <= 1 || m.grains == 0,
            "{}: frame {t}: {} kink lines, one true",
            m.grains,
            lines.len()
        );
        found += 1;
        for (&y, &x) in line.y.iter().zip(&line.x) {
            let xt = m.kink_x(t as f64, y);
            let covered = tr
                .grains
                .iter()
                .any(|g| (g.0 - xt).hypot(g.1 - y) < r + 2.0);
            if !covered {
                sq += (x - xt).powi(2);
                bias += x - xt;
                n += 1;
            }
        }
    }
    println!("  mean error {:.2} px", bias / n.max(1) as f64);
    (found, frames, (sq / n.max(1) as f64).sqrt(), n)
}

/// Measured (2026-12-24, 10 frames each): a kink in 10/10 frames in every case; RMS sparse
/// 1.46, noisy 1.28, rafts 1.56, glass (dark band) 1.73, 16-bit 1.45 px (mean errors +0.8 to
/// +1.0 px with the bright band, −1.2 px with the dark one). Before the local-step fallback:
/// no kink in any frame (the illumination gradient and vignetting, ±18 and up to 37 counts,
/// exceed the 20-count step, so one threshold cannot split the frame). With no grains, the
/// peaks along the kink pass as grains (docs/tracking.md, Known limits) and hide it: printed,
/// not asserted. With no kink drawn, no line may be found.
#[test]
fn default_kinks_on_the_second_model() {
    for (name, m) in Model::cases() {
        let (found, frames, rms, n) = kink_score(&m, 10);
        println!(
            "second model, {name}: kink in {found}/{frames} frames, RMS {rms:.2} px over {n} uncovered points"
        );
        assert!(
            found as f64 >= 0.95 * frames as f64,
            "{name}: {found}/{frames}"
        );
        assert!(rms <= 2.0, "{name}: RMS {rms:.2} px");
    }
    let (found, frames, rms, _) = kink_score(&Model::empty(7), 10);
    println!("second model, no grains: kink in {found}/{frames} frames, RMS {rms:.2} px");
}

#[test]
fn no_kink_drawn_finds_none() {
    for (name, m) in [("sparse", Model::sparse(11)), ("noisy", Model::noisy(12))] {
        let m = Model {
            kink_step: 0.0,
            kink_band: 0.0,
            ..m
        };
        let (found, frames, _, _) = kink_score(&m, 10);
        println!("second model, {name}, no kink: a kink in {found}/{frames} frames");
        assert_eq!(found, 0, "{name}: false kinks");
    }
}

/// The f/2 layer's cases: sparse, noisy (noise × 3, half the grain contrast) and rafts.
fn f2_cases() -> [(&'static str, Model); 3] {
    [
        ("sparse", Model::f2(21)),
        (
            "noisy",
            Model {
                noise: 9.0,
                contrast: 45.0,
                ..Model::f2(22)
            },
        ),
        (
            "rafts",
            Model {
                grains: 35,
                rafts: true,
                ..Model::f2(23)
            },
        ),
    ]
}

/// The profiles (grains left in) of `truth`'s frames demodulated over `kp.periods` periods
/// centred on each frame that has a full window (M + 1 profiles, the ends at half weight), as
/// `kinkseg track --kink-period 1` forms them for the ramp and the automatic method (whatever
/// `kp.method`): (frame, the window's mean time in frames, profile).
fn demodulated(
    m: &Model,
    truth: &[support::model::Truth],
    kp: &KinkParams,
) -> Vec<(usize, f64, Profile)> {
    let centred = KinkParams {
        method: KinkMethod::Ramp,
        ..kp.clone()
    };
    let (back, ahead) = centred.window();
    let profiles: Vec<Profile> = truth
        .iter()
        .map(|tr| profile(&tr.frame, kp, &[], 0.5 * m.diameter))
        .collect();
    (back..truth.len() - ahead)
        .map(|t| {
            let set: Vec<(i64, f32, &Profile)> = (-(back as i64)..=ahead as i64)
                .map(|j| (j, centred.end_weight(j), &profiles[(t as i64 + j) as usize]))
                .collect();
            let mid = t as f64 + 0.5 * (ahead as f64 - back as f64);
            (t, mid, Profile::demodulate_weighted(&set).unwrap())
        })
        .collect()
}

/// The ramp method's lines on the model's f/2 layer, as `kinkseg track --kink-period 1
/// --kink-method ramp --kink-periods 8` computes them (profiles with the grains left in,
/// demodulated over the 8 periods centred on each frame): (frames with a kink, frames with a
/// full window, RMS against the true line at the window's mean time over all rows and over the
/// rows where no grain covers the line in the frame itself, px).
fn ramp_score(m: &Model, frames: usize) -> (usize, usize, f64, f64) {
    f2_score(m, frames, KinkMethod::Ramp)
}

/// [`ramp_score`] by `method` (the crossing method too on the centred window and unmasked
/// profiles, as `--kink-method auto` runs it).
fn f2_score(m: &Model, frames: usize, method: KinkMethod) -> (usize, usize, f64, f64) {
    let truth = m.render(frames);
    let kp = KinkParams {
        method,
        period_frames: 1,
        periods: 8,
        ..KinkParams::default()
    };
    let r = 0.5 * m.diameter;
    let (mut found, mut full, mut sq, mut n, mut sq_free, mut n_free) = (0, 0, 0.0, 0, 0.0, 0);
    for (t, tm, prof) in demodulated(m, &truth, &kp) {
        full += 1;
        let lines = detect(&prof, &kp);
        assert!(
            lines.len() <= 1,
            "frame {t}: {} lines, one true",
            lines.len()
        );
        let Some(line) = lines.first() else { continue };
        found += 1;
        for (&y, &x) in line.y.iter().zip(&line.x) {
            let xt = m.kink_x(tm, y);
            sq += (x - xt).powi(2);
            n += 1;
            if !truth[t]
                .grains
                .iter()
                .any(|g| (g.0 - xt).hypot(g.1 - y) < r + 2.0)
            {
                sq_free += (x - xt).powi(2);
                n_free += 1;
            }
        }
    }
    let rms = |s: f64, n: usize| (s / n.max(1) as f64).sqrt();
    (found, full, rms(sq, n), rms(sq_free, n_free))
}

/// Measured (2026-12-25, 24 frames, 16 with a full window of 9 profiles, a kink in all 16):
/// RMS over all rows / where no grain covers the line: sparse 1.32 / 1.33, noisy 1.20 / 1.21,
/// rafts 1.61 / 1.47 px (a raft on the line, which does not alternate, pulls the ramp); with
/// the 8 profiles of before (2026-12-24, 17 full windows): 1.32 / 1.33, 1.27 / 1.26, 2.18 /
/// 1.85 px. The bound, 2 px where
/// no grain covers the line, is the default method's on single frames above. With the straight
/// lines the method gave before its lines could curve: 5.43 px on the sparse case.
#[test]
fn ramp_kinks_on_the_second_model_f2_layer() {
    for (name, m) in f2_cases() {
        let (found, full, rms, rms_free) = ramp_score(&m, 24);
        println!(
            "second model, f/2 layer, {name}: ramp kink in {found}/{full} frames, RMS {rms:.2} px over all rows, {rms_free:.2} px where no grain covers the line"
        );
        assert!(found as f64 >= 0.95 * full as f64, "{name}: {found}/{full}");
        assert!(rms_free <= 2.0, "{name}: RMS {rms_free:.2} px");
    }
}

/// `--kink-method auto` on the model's f/2 layer (a sharp step blurred by the optics): the
/// crossing method is chosen in every frame, by the median strip ramp width (printed) under
/// the 24 px limit, and its lines are those of the crossing method on the same window.
/// Measured 2026-12-25 on the sparse case, the same centred window (9 profiles, the ends at
/// half weight) and unmasked profiles: crossing RMS 0.48 px (0.94 px with the 8 profiles of
/// before), the ramp's 1.33 px where no grain covers the line.
#[test]
fn auto_chooses_crossings_on_the_second_models_sharp_f2_step() {
    for (name, m) in f2_cases().into_iter().take(2) {
        let truth = m.render(12);
        let kp = KinkParams {
            period_frames: 1,
            periods: 8,
            ..KinkParams::default()
        };
        assert_eq!(kp.method, KinkMethod::Auto, "auto is the default");
        for (t, _, prof) in demodulated(&m, &truth, &kp) {
            let width = ramp::transition_width(&prof, &kp).unwrap();
            let (lines, by) = detect_found(&prof, &kp);
            println!(
                "second model, f/2 layer, {name}, frame {t}: transition {width:.1} px, {by:?}"
            );
            assert_eq!(by, FoundBy::Level, "{name}, frame {t}: width {width:.1} px");
            let crossing = KinkParams {
                method: KinkMethod::Crossing,
                ..kp.clone()
            };
            assert_eq!(lines, detect(&prof, &crossing), "{name}, frame {t}");
        }
    }
    let (found, full, _, free) = f2_score(&Model::f2(21), 24, KinkMethod::Crossing);
    println!("second model, f/2 layer, sparse, crossing: {found}/{full} frames, {free:.2} px");
    assert!(free <= 2.0);
}
