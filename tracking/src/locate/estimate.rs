//! Automatic choices made once, on the first frame of a run, and written to `track.toml`:
//!
//! - **diameter** ([`estimate_diameter`]): the characteristic scale of the strongest blobs. A
//!   disk of radius R answers the scale-normalised Laplacian of Gaussian most strongly at
//!   σ = R/√2, so we take differences of Gaussians at σ = 1.0·1.19ⁱ, score each scale by the mean
//!   of its 10 strongest local responses (of the feature polarity), interpolate the best scale
//!   in log σ, and report d = 2√2·σ. Where the score peaks twice (small grains of the layer and
//!   the large grains), the largest scale peaking at least half as high as the best wins, leaving
//!   out a scale whose blobs sit on the blobs of a smaller peak (a raft of touching grains seen
//!   whole, [`sits_on`]). Maxima within 3 σ of the larger scale of the frame's edge
//!   are left out (the blur pads with zeros). Frames wider than 640 px are box-averaged down
//!   first.
//! - **invert** ([`dark_features`]): dark grains on a bright layer give a negative skew of the
//!   background-subtracted, lightly smoothed frame.
//! - **minmass** ([`auto_minmass`]): the valley of the smoothed log-mass histogram of the
//!   candidate maxima of the first frames (pooled, [`POOLED_FRAMES`]) between the texture's
//!   peaks and the grains' narrow mode ([`super::minmass`], which also reports the evidence and
//!   when the choice is ambiguous).

pub use super::minmass::{
    MinmassEvidence, POOLED_FRAMES, choose_minmass, choose_minmass_pooled, minmass_evidence,
};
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
    let mut maxima = Vec::new();
    for i in 0..sigmas.len() - 1 {
        // −DoG is positive at the centre of a bright blob of the matching scale.
        let d: Vec<f32> = blurred[i]
            .iter()
            .zip(&blurred[i + 1])
            .map(|(a, b)| a - b)
            .collect();
        let mut peaks: Vec<(f32, usize, usize)> = Vec::new();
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
                    peaks.push((v, x, y));
                }
            }
        }
        peaks.sort_by(|a, b| b.0.total_cmp(&a.0));
        let k = peaks.len().min(10);
        let score = if k == 0 {
            0.0
        } else {
            peaks[..k].iter().map(|p| p.0 as f64).sum::<f64>() / k as f64
        };
        scores.push(score);
        maxima.push(peaks);
    }
    let (top, best_score) =
        scores.iter().enumerate().fold(
            (0, f64::MIN),
            |acc, (i, &s)| if s > acc.1 { (i, s) } else { acc },
        );
    // Two populations of blobs (a layer of small grains and the large grains on it, as in
    // `kin-moving`: 10.2 at 4.5 px, 9.9 at 15 px) give two peaks of the score: the tracker
    // wants the large grains, so the largest scale that peaks at least half as high as the best.
    // But a raft of touching grains also answers as one blob, at its own scale (the second
    // model's rafts of 7: 7.5 at 67 px, 5.6 at 28 px, against 6.7 at 14 px for the grains): a
    // peak whose blobs sit on the blobs of a smaller peak is the same objects seen whole, and
    // is left out.
    let diam = |i: usize| 2.0 * std::f64::consts::SQRT_2 * (sigmas[i] * sigmas[i + 1]).sqrt();
    let peaks: Vec<usize> = (0..scores.len())
        .filter(|&i| {
            i == top
                || (i > 0
                    && i + 1 < scores.len()
                    && scores[i] >= scores[i - 1]
                    && scores[i] >= scores[i + 1])
        })
        .collect();
    let composite = |big: usize| {
        peaks
            .iter()
            .filter(|&&j| j < big && scores[j] >= 0.5 * scores[big])
            .any(|&small| {
                sits_on(
                    &maxima[big],
                    &maxima[small],
                    scores[small],
                    0.3 * diam(big),
                    w * h,
                    diam(big) / diam(small),
                )
            })
    };
    let whole: Vec<usize> = peaks.iter().copied().filter(|&i| !composite(i)).collect();
    let whole_best = whole.iter().map(|&i| scores[i]).fold(f64::MIN, f64::max);
    let best = whole
        .iter()
        .rev()
        .find(|&&i| scores[i] >= 0.5 * whole_best)
        .copied()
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

/// Whether the strongest blobs of a larger scale (`big`: up to its 10 strongest maxima, value
/// and position) sit on the blobs of a smaller one: the median count of the smaller scale's
/// strong maxima (at least half its score) within `radius` of each is at least 2 (or 1 where
/// the larger scale is at least 1.8 times the smaller, `scale_ratio`: a group around one
/// grain) and at least 4 times what a uniform scatter of them over the frame (`area` px²)
/// would put there. One smaller blob in a blob not much larger is the same object at two
/// scales (a small grain and its shading on the demo's frames: 3.9 against 5.5 px). Noise and a
/// layer's texture scatter uniformly (ratio about 1 on the test frames) and a uniform large
/// grain holds none; a raft of grains holds several (4 against 0.28 expected on the second
/// model's rafts).
fn sits_on(
    big: &[(f32, usize, usize)],
    small: &[(f32, usize, usize)],
    small_score: f64,
    radius: f64,
    area: usize,
    scale_ratio: f64,
) -> bool {
    let strong: Vec<(f64, f64)> = small
        .iter()
        .filter(|p| p.0 as f64 >= 0.5 * small_score)
        .map(|p| (p.1 as f64, p.2 as f64))
        .collect();
    let mut counts: Vec<usize> = big
        .iter()
        .take(10)
        .map(|p| {
            let (x, y) = (p.1 as f64, p.2 as f64);
            strong
                .iter()
                .filter(|q| (q.0 - x).powi(2) + (q.1 - y).powi(2) <= radius * radius)
                .count()
        })
        .collect();
    if counts.is_empty() {
        return false;
    }
    counts.sort_unstable();
    let median = counts[counts.len() / 2] as f64;
    let chance = strong.len() as f64 * std::f64::consts::PI * radius * radius / area as f64;
    // One smaller blob inside is the same object seen at two scales (a grain and its shading)
    // unless the larger is about twice as large: a group around one grain (a raft's centre).
    let group = median >= 2.0 || (median >= 1.0 && scale_ratio >= 1.8);
    group && median >= 4.0 * chance
}

/// The automatic `minmass` from candidate masses alone ([`super::minmass`], a distribution
/// with no valley taken as grains); a run uses [`choose_minmass`], which also has the frame's
/// reference mass and reports the evidence.
pub fn auto_minmass(masses: &[f64]) -> f64 {
    minmass_evidence(masses, None).cut
}
