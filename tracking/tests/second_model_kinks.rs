//! Kink lines on the second, independent frame model (`support/model.rs`, issue 20): a curved
//! (±12 px), moving (3 px a frame) kink drawn as a brightness step of 20 counts with a band of
//! ±25 counts along it, under a layer texture of 40 counts, optics and compression, with the
//! library's default kink detection (single frames, brightness only) after locating the grains
//! with the diameter only. Target: a kink in ≥ 95 % of the frames, ≤ 2 px RMS over the rows
//! where no grain covers the true line. `--nocapture` prints the table docs/tracking.md quotes.

mod support;

use kinkseg_tracking::kinks::{KinkParams, detect, profile};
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
                    .map(|(y, x)| (x - m.kink_x(t, *y)).abs())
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
            let xt = m.kink_x(t, y);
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
