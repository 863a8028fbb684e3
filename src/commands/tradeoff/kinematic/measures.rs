//! What a set of rendered frames shows the tracker, measured the same way for DEM and kinematic
//! frames: how much of each large grain is visible, the contrast of the two f/2 domains and
//! whether it alternates, the layer's texture and its correlation from frame to frame, and how
//! densely the large grains pack at the kink.
//!
//! Inputs are the frames as written (`frame_NNNNN.png`), the large grains as the renderer drew
//! them ([`Drawn`], px) and the truth kink line's mean column per frame. Units: px, counts.

use std::path::Path;

use anyhow::Context;
use kinkseg_sim::render::Drawn;

/// One frame's pixels (counts) and size.
pub struct Image {
    /// Width (px).
    pub width: usize,
    /// Height (px).
    pub height: usize,
    /// Counts, row-major.
    pub pixels: Vec<f64>,
}

/// Reads `dir/frame_NNNNN.png` for frames 0..n.
pub fn read_frames(dir: &Path, n: usize) -> anyhow::Result<Vec<Image>> {
    (0..n)
        .map(|k| {
            let p = dir.join(format!("frame_{k:05}.png"));
            let img = image::open(&p).with_context(|| format!("reading {}", p.display()))?;
            let (w, h) = (img.width() as usize, img.height() as usize);
            let pixels: Vec<f64> = if img.color() == image::ColorType::L8 {
                img.to_luma8().iter().map(|&v| f64::from(v)).collect()
            } else {
                img.to_luma16().iter().map(|&v| f64::from(v)).collect()
            };
            Ok(Image {
                width: w,
                height: h,
                pixels,
            })
        })
        .collect()
}

/// Visibility of the large grains whose disk lies wholly inside the frame (so that only burial
/// and cover hide them): (mean count per frame, mean visible fraction, fraction partly buried
/// (visible < 0.9), fraction hidden (visible < 0.5, not in the truth)).
pub fn visibility(drawn: &[Vec<Drawn>], width: usize, height: usize) -> (f64, f64, f64, f64) {
    let (mut n, mut vis, mut partly, mut hidden) = (0usize, 0.0, 0usize, 0usize);
    for f in drawn {
        for g in f {
            let inside = g.x_px - g.r_px >= -0.5
                && g.y_px - g.r_px >= -0.5
                && g.x_px + g.r_px <= width as f64 - 0.5
                && g.y_px + g.r_px <= height as f64 - 0.5;
            if !inside {
                continue;
            }
            n += 1;
            vis += g.visible;
            partly += usize::from(g.visible < 0.9);
            hidden += usize::from(g.visible < 0.5);
        }
    }
    let m = n.max(1) as f64;
    (
        n as f64 / drawn.len().max(1) as f64,
        vis / m,
        partly as f64 / m,
        hidden as f64 / m,
    )
}

/// The layer's pixels of one frame: the two domains either side of the kink, each from
/// 3 σ off the kink to 2 σ from the sidewall, with every drawn large grain masked out to
/// r + 2 px. Returns (left indices, right indices).
fn domains(
    img: &Image,
    grains: &[Drawn],
    kink_x: f64,
    px_per_sigma: f64,
) -> (Vec<usize>, Vec<usize>) {
    let (mut left, mut right) = (Vec::new(), Vec::new());
    let (gap, wall) = (3.0 * px_per_sigma, 2.0 * px_per_sigma);
    for r in 0..img.height {
        for c in 0..img.width {
            let (x, y) = (c as f64, r as f64);
            if grains
                .iter()
                .any(|g| (x - g.x_px).powi(2) + (y - g.y_px).powi(2) < (g.r_px + 2.0).powi(2))
            {
                continue;
            }
            let i = r * img.width + c;
            if x < kink_x - gap && x >= wall {
                left.push(i);
            } else if x > kink_x + gap && x <= img.width as f64 - 1.0 - wall {
                right.push(i);
            }
        }
    }
    (left, right)
}

fn mean_std(v: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let n = v.clone().count().max(1) as f64;
    let m = v.clone().sum::<f64>() / n;
    let var = v.map(|x| (x - m).powi(2)).sum::<f64>() / n;
    (m, var.sqrt())
}

/// The layer as the frames show it.
#[derive(Debug, Clone, Copy, Default)]
pub struct Layer {
    /// Mean |left − right| / mean of the two domains' mean counts.
    pub domain_contrast: f64,
    /// Fraction of consecutive frames whose domain contrast changes sign (1: the f/2
    /// alternation every period; 0: fixed).
    pub contrast_flips: f64,
    /// Standard deviation / mean of the counts within a domain (the texture).
    pub texture: f64,
    /// Pearson correlation of the layer's pixels between frames 1 apart.
    pub correlation_lag1: f64,
    /// The same between frames 2 apart (the same f/2 phase when strobed every period).
    pub correlation_lag2: f64,
}

/// Measures the layer of `frames` (grains masked with `drawn`, kink columns `kink_x`).
pub fn layer(frames: &[Image], drawn: &[Vec<Drawn>], kink_x: &[f64], px_per_sigma: f64) -> Layer {
    let mut contrasts = Vec::new();
    let mut texture = Vec::new();
    let mut masks = Vec::new();
    for ((img, g), &xk) in frames.iter().zip(drawn).zip(kink_x) {
        let (l, r) = domains(img, g, xk, px_per_sigma);
        let (ml, sl) = mean_std(l.iter().map(|&i| img.pixels[i]));
        let (mr, sr) = mean_std(r.iter().map(|&i| img.pixels[i]));
        contrasts.push((ml - mr) / (0.5 * (ml + mr)).max(1e-9));
        texture.push(0.5 * (sl / ml.max(1e-9) + sr / mr.max(1e-9)));
        let mut both = l;
        both.extend(r);
        masks.push(both);
    }
    let n = contrasts.len().max(1) as f64;
    let flips = contrasts
        .windows(2)
        .filter(|w| w[0].signum() != w[1].signum())
        .count() as f64
        / (contrasts.len().saturating_sub(1)).max(1) as f64;
    let corr = |lag: usize| -> f64 {
        let mut cs = Vec::new();
        for k in lag..frames.len() {
            let (a, b) = (&frames[k - lag], &frames[k]);
            let set: std::collections::BTreeSet<usize> = masks[k - lag].iter().copied().collect();
            let common: Vec<usize> = masks[k]
                .iter()
                .copied()
                .filter(|i| set.contains(i))
                .collect();
            if common.len() < 10 {
                continue;
            }
            cs.push(pearson(
                &common.iter().map(|&i| a.pixels[i]).collect::<Vec<_>>(),
                &common.iter().map(|&i| b.pixels[i]).collect::<Vec<_>>(),
            ));
        }
        cs.iter().sum::<f64>() / cs.len().max(1) as f64
    };
    Layer {
        domain_contrast: contrasts.iter().map(|c| c.abs()).sum::<f64>() / n,
        contrast_flips: flips,
        texture: texture.iter().sum::<f64>() / n,
        correlation_lag1: corr(1),
        correlation_lag2: corr(2),
    }
}

/// Pearson's correlation coefficient of two equally long samples.
pub fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let (ma, sa) = mean_std(a.iter().copied());
    let (mb, sb) = mean_std(b.iter().copied());
    let cov = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - ma) * (y - mb))
        .sum::<f64>()
        / a.len().max(1) as f64;
    cov / (sa * sb).max(1e-12)
}

/// How the visible large grains pack at the kink: (fraction with another visible grain within
/// 1.1 diameters, visible grains within two diameters of the kink per mm of kink).
pub fn rafts(drawn: &[Vec<Drawn>], kink_x: &[f64], kink_length_mm: f64) -> (f64, f64) {
    let (mut n, mut touching, mut near) = (0usize, 0usize, 0usize);
    for (f, &xk) in drawn.iter().zip(kink_x) {
        let seen: Vec<&Drawn> = f
            .iter()
            .filter(|g| g.visible >= kinkseg_sim::render::MIN_VISIBLE)
            .collect();
        for (i, g) in seen.iter().enumerate() {
            n += 1;
            let reach = 2.2 * g.r_px;
            touching += usize::from(seen.iter().enumerate().any(|(j, o)| {
                j != i && (o.x_px - g.x_px).powi(2) + (o.y_px - g.y_px).powi(2) < reach * reach
            }));
            near += usize::from((g.x_px - xk).abs() < 4.0 * g.r_px);
        }
    }
    (
        touching as f64 / n.max(1) as f64,
        near as f64 / drawn.len().max(1) as f64 / kink_length_mm,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pearson_of_a_sample_with_itself_and_its_negative() {
        let a = [1.0, 3.0, 2.0, 7.0, 5.0];
        let b: Vec<f64> = a.iter().map(|x| -2.0 * x + 1.0).collect();
        assert!((pearson(&a, &a) - 1.0).abs() < 1e-12);
        assert!((pearson(&a, &b) + 1.0).abs() < 1e-12);
    }

    /// Two flat domains, 100 and 80 counts, swapping every frame: contrast 0.2/0.9, every
    /// frame flips, no texture.
    #[test]
    fn alternating_flat_domains() {
        let (w, h) = (60, 10);
        let frame = |k: usize| Image {
            width: w,
            height: h,
            pixels: (0..w * h)
                .map(|i| {
                    let left = i % w < 30;
                    if left == (k % 2 == 0) { 100.0 } else { 80.0 }
                })
                .collect(),
        };
        let frames: Vec<Image> = (0..4).map(frame).collect();
        let l = layer(&frames, &vec![Vec::new(); 4], &[29.5; 4], 2.0);
        assert!((l.domain_contrast - 20.0 / 90.0).abs() < 1e-12, "{l:?}");
        assert_eq!(l.contrast_flips, 1.0);
        assert!(l.texture.abs() < 1e-12);
    }
}
