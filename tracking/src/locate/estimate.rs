//! Automatic choices made once, on the first frame of a run, and written to `track.toml`:
//!
//! - **diameter** ([`estimate_diameter`]): the characteristic scale of the strongest blobs. A
//!   disk of radius R answers the scale-normalised Laplacian of Gaussian most strongly at
//!   σ = R/√2, so we take differences of Gaussians at σ = 1.0·1.19ⁱ, score each scale by the mean
//!   of its 10 strongest local responses (of the feature polarity), interpolate the best scale
//!   in log σ, and report d = 2√2·σ. Where the score peaks twice (small grains of the layer and
//!   the large grains), the largest scale peaking at least half as high as the best wins. Maxima within 3 σ of the larger scale of the frame's edge
//!   are left out (the blur pads with zeros). Frames wider than 640 px are box-averaged down
//!   first.
//! - **invert** ([`dark_features`]): dark grains on a bright layer give a negative skew of the
//!   background-subtracted, lightly smoothed frame.
//! - **minmass** ([`auto_minmass`]): the valley of the smoothed log-mass histogram of the first
//!   frame's candidate maxima between the texture's peaks and the grains' narrow mode
//!   ([`super::minmass`], which also reports the evidence and when the choice is ambiguous).

pub use super::minmass::{MinmassEvidence, choose_minmass, minmass_evidence};
use super::preprocess::{feature_skew, gaussian_blur};
use crate::error::{Result, TrackError};
use crate::frame::Frame;

/// Whether features are darker than the background.
pub fn dark_features(frame: &Frame, diameter: f64) -> bool {
    feature_skew(&frame.pixels, frame.width, frame.height, diameter) < 0.0
}

fn downsample(p: &[f32], w: usize, h: usize) -> (Vec<f32>, usize, usize) {
    let (nw, nh) = (w / 2, h / 2);
    let mut out = vec![0.0f32; nw * nh];
    for y in 0..nh {
        for x in 0..nw {
            let s = p[2 * y * w + 2 * x]
                + p[2 * y * w + 2 * x + 1]
                + p[(2 * y + 1) * w + 2 * x]
                + p[(2 * y + 1) * w + 2 * x + 1];
            out[y * nw + x] = 0.25 * s;
        }
    }
    (out, nw, nh)
}

/// Estimates the grain diameter, px, from the frame; `dark` gives the polarity. A frame with
/// no blob at any scale (flat, or a plain gradient) or whose strongest blobs are under the
/// 3 px the locator needs is refused: the error names the frame and asks for `--diameter`.
pub fn estimate_diameter(frame: &Frame, dark: bool) -> Result<f64> {
    let refuse = |reason: String| TrackError::InvalidParameter {
        name: "--diameter",
        value: "auto".into(),
        reason: format!("frame {} {reason}; give --diameter PX", frame.number),
    };
    let (lo, hi) = frame
        .pixels
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    if lo == hi {
        return Err(refuse(format!(
            "is flat (every pixel is {lo}): there is no blob to estimate the diameter from"
        )));
    }
    let (mut p, mut w, mut h) = (frame.pixels.clone(), frame.width, frame.height);
    if dark {
        p.iter_mut().for_each(|v| *v = frame.max_value - *v);
    }
    let mut factor = 1.0;
    while w.min(h) > 640 {
        let (q, nw, nh) = downsample(&p, w, h);
        p = q;
        w = nw;
        h = nh;
        factor *= 2.0;
    }
    let ratio: f64 = 1.19;
    let max_sigma = (w.min(h) as f64 / 12.0).max(2.0);
    let mut sigmas = vec![0.8];
    while *sigmas.last().unwrap() < max_sigma {
        let s = sigmas.last().unwrap() * ratio;
        sigmas.push(s);
    }
    let blurred: Vec<Vec<f32>> = sigmas.iter().map(|&s| gaussian_blur(&p, w, h, s)).collect();
    let mut scores = Vec::new();
    for i in 0..sigmas.len() - 1 {
        // −DoG is positive at the centre of a bright blob of the matching scale.
        let d: Vec<f32> = blurred[i]
            .iter()
            .zip(&blurred[i + 1])
            .map(|(a, b)| a - b)
            .collect();
        let mut peaks: Vec<f32> = Vec::new();
        // Outside the frame the blur sees zeros: keep 3 σ of the larger kernel from the edge
        // (a margin of 2 σ of the smaller one let the frame's edge answer the smallest scales:
        // 2.9 px on noisy frames of 17 px grains).
        let m = (3.0 * sigmas[i + 1]).ceil() as usize;
        for y in m..h.saturating_sub(m) {
            for x in m..w.saturating_sub(m) {
                let v = d[y * w + x];
                if v <= 0.0 {
                    continue;
                }
                let mut is_max = true;
                'n: for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        if (dy, dx) != (0, 0)
                            && d[(y as i64 + dy) as usize * w + (x as i64 + dx) as usize] > v
                        {
                            is_max = false;
                            break 'n;
                        }
                    }
                }
                if is_max {
                    peaks.push(v);
                }
            }
        }
        peaks.sort_by(|a, b| b.total_cmp(a));
        let k = peaks.len().min(10);
        let score = if k == 0 {
            0.0
        } else {
            peaks[..k].iter().map(|&v| v as f64).sum::<f64>() / k as f64
        };
        scores.push(score);
    }
    let (top, best_score) =
        scores.iter().enumerate().fold(
            (0, f64::MIN),
            |acc, (i, &s)| if s > acc.1 { (i, s) } else { acc },
        );
    // Two populations of blobs (a layer of small grains and the large grains on it, as in
    // `kin-moving`: 10.2 at 4.5 px, 9.9 at 15 px) give two peaks of the score: the tracker
    // wants the large grains, so the largest scale that peaks at least half as high as the best.
    let best = (top + 1..scores.len().saturating_sub(1))
        .rev()
        .find(|&i| {
            scores[i] >= 0.5 * best_score
                && scores[i] >= scores[i - 1]
                && scores[i] >= scores[i + 1]
        })
        .unwrap_or(top);
    if best_score <= 0.0 {
        return Err(refuse(
            "has no blob at any scale to estimate the diameter from".into(),
        ));
    }
    let mid = |i: usize| (sigmas[i] * sigmas[i + 1]).sqrt().ln();
    let mut ls = mid(best);
    if best > 0 && best + 1 < scores.len() {
        let (a, b, c) = (scores[best - 1], scores[best], scores[best + 1]);
        let den = a - 2.0 * b + c;
        if den < 0.0 {
            ls += 0.5 * (a - c) / den * ratio.ln();
        }
    }
    let d = 2.0 * std::f64::consts::SQRT_2 * ls.exp() * factor;
    if d < 3.0 {
        return Err(refuse(format!(
            "gives an estimated diameter of {d:.2} px, under the 3 px the locator needs (no grains, or only noise, in it?)"
        )));
    }
    Ok(d)
}

/// The automatic `minmass` from candidate masses alone ([`super::minmass`], a distribution
/// with no valley taken as grains); a run uses [`choose_minmass`], which also has the frame's
/// reference mass and reports the evidence.
pub fn auto_minmass(masses: &[f64]) -> f64 {
    minmass_evidence(masses, None).cut
}
