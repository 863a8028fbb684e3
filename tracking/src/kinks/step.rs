//! Local steps: the crossing method's fallback where one threshold cannot split the frame.
//!
//! Under an illumination gradient or vignetting larger than the domain contrast (a lab's uneven
//! lighting: ±12 % of a 150-count layer is ±18 counts against a 20-count kink step), the two
//! domains' brightness overlaps across the frame and Otsu's split of the whole profile finds no
//! two classes. Locally the step still shows. Per profile row:
//!
//! 1. the step response S(c) = median of the `L` blocks right of column c minus the median of
//!    the `L` blocks left of it (medians: a band along the kink, a grain's rim or a texture
//!    peak covering part of a window does not move them), `L` = [`WINDOW_PX`];
//! 2. its noise σ_S: 1.4826 × the median absolute deviation of S over the whole profile (a kink
//!    moves S over a strip of 2 L around it only: most of the profile is domain);
//! 3. candidates: the extrema of S beyond 0.6 · `min_contrast` · σ_S (3 σ_S by default: a
//!    single row's step is weaker evidence than a frame's two classes, and the chain along y,
//!    at least half the frame high, is what rejects noise), one per 2 L;
//! 4. each candidate refined by least squares on the samples within 2 L of it: a level, a
//!    slope (the illumination), a step tanh((x − x₀)/s) / 2 and a band exp(−((x − x₀)/b)²)
//!    (bright or dark: many lab kinks show one along them) with s = `smooth_px` and
//!    b = 1.5 `smooth_px` (the profile's own smoothing sets both widths), x₀ scanned over the
//!    candidate's window; the x₀ of least residual, interpolated by a parabola, is the
//!    crossing. A midpoint-level crossing would sit on the band's flank, about 4 px off on the
//!    test frames; a sharp step and a narrower band in the model left ±1.6–2.9 px of bias
//!    of the band's sign, these widths ±0.8–1.2 px.
//!
//! The crossings are then chained along y as the threshold crossings are.

use super::{Crossing, Profile};

/// Window of the step response either side of a column, px.
pub const WINDOW_PX: f64 = 24.0;

/// The median of the finite values of `v` (NaN when none).
fn median(v: &mut Vec<f32>) -> f32 {
    v.retain(|x| !x.is_nan());
    if v.is_empty() {
        return f32::NAN;
    }
    v.sort_by(f32::total_cmp);
    v[v.len() / 2]
}

/// The step response of one row: right median minus left median over `l` blocks, NaN where
/// either side has fewer than `l / 2` values.
fn response(row: &[f32], l: usize) -> Vec<f32> {
    let n = row.len();
    let mut s = vec![f32::NAN; n];
    let mut buf = Vec::with_capacity(l);
    for c in l..n.saturating_sub(l) {
        buf.clear();
        buf.extend_from_slice(&row[c - l..c]);
        let left = median(&mut buf);
        let nl = buf.len();
        buf.clear();
        buf.extend_from_slice(&row[c + 1..=c + l]);
        let right = median(&mut buf);
        if 2 * nl >= l && 2 * buf.len() >= l {
            s[c] = right - left;
        }
    }
    s
}

/// Least-squares residual of level + slope + step + band about `x0` (px) over the samples
/// (x, v) given.
fn residual(samples: &[(f64, f64)], x0: f64, step: f64, band: f64) -> f64 {
    // Normal equations of a 4-parameter linear model, solved by Gaussian elimination.
    let mut a = [[0.0f64; 5]; 4];
    for &(x, v) in samples {
        let u = x - x0;
        let f = [1.0, u, 0.5 * (u / step).tanh(), (-(u / band).powi(2)).exp()];
        for i in 0..4 {
            for j in 0..4 {
                a[i][j] += f[i] * f[j];
            }
            a[i][4] += f[i] * v;
        }
    }
    let mut m = a;
    for k in 0..4 {
        let p = (k..4)
            .max_by(|&i, &j| m[i][k].abs().total_cmp(&m[j][k].abs()))
            .unwrap();
        m.swap(k, p);
        if m[k][k].abs() < 1e-12 {
            return f64::INFINITY;
        }
        for i in k + 1..4 {
            let r = m[i][k] / m[k][k];
            for j in k..5 {
                m[i][j] -= r * m[k][j];
            }
        }
    }
    let mut c = [0.0f64; 4];
    for k in (0..4).rev() {
        let s: f64 = (k + 1..4).map(|j| m[k][j] * c[j]).sum();
        c[k] = (m[k][4] - s) / m[k][k];
    }
    samples
        .iter()
        .map(|&(x, v)| {
            let u = x - x0;
            let fit = c[0]
                + c[1] * u
                + c[2] * 0.5 * (u / step).tanh()
                + c[3] * (-(u / band).powi(2)).exp();
            (v - fit).powi(2)
        })
        .sum()
}

/// The refined crossing near column `c` of `row`, px.
fn refine(row: &[f32], prof: &Profile, c: usize, l: usize, smooth_px: f64) -> Option<f64> {
    let n = row.len();
    let (lo, hi) = (c.saturating_sub(2 * l), (c + 2 * l).min(n - 1));
    let samples: Vec<(f64, f64)> = (lo..=hi)
        .filter(|&i| !row[i].is_nan())
        .map(|i| (prof.x_of(i as f64), row[i] as f64))
        .collect();
    if samples.len() < 8 {
        return None;
    }
    // The profile was smoothed along x by a Gaussian of `smooth_px`: a sharp step of the frame
    // is a ramp of about that half-width in it, and a thin band a bump about 1.5 times as wide.
    let (edge, band) = (smooth_px.max(1.0), 1.5 * smooth_px.max(1.0));
    let step = prof.x_of(1.0) - prof.x_of(0.0);
    let centre = prof.x_of(c as f64);
    let half = (l as f64 / 2.0).ceil() as i64;
    let tries: Vec<(f64, f64)> = (-half..=half)
        .map(|k| {
            let x0 = centre + k as f64 * step;
            (x0, residual(&samples, x0, edge, band))
        })
        .collect();
    let (i, _) = tries
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.1.total_cmp(&b.1.1))?;
    let mut x = tries[i].0;
    if i > 0 && i + 1 < tries.len() {
        let (a, b, d) = (tries[i - 1].1, tries[i].1, tries[i + 1].1);
        let den = a - 2.0 * b + d;
        if den > 0.0 {
            x += 0.5 * (a - d) / den * step;
        }
    }
    Some(x)
}

/// The step crossings of every profile row, or `None` when no row has a step beyond
/// 0.6 · `min_contrast` · σ_S.
pub(super) fn step_crossings(
    prof: &Profile,
    min_contrast: f64,
    smooth_px: f64,
) -> Option<Vec<Vec<Crossing>>> {
    let l = ((WINDOW_PX / prof.block_x as f64).round() as usize).max(2);
    if prof.cols < 4 * l {
        return None;
    }
    let rows: Vec<&[f32]> = (0..prof.rows)
        .map(|r| &prof.v[r * prof.cols..(r + 1) * prof.cols])
        .collect();
    let responses: Vec<Vec<f32>> = rows.iter().map(|row| response(row, l)).collect();
    let mut all: Vec<f32> = responses.iter().flatten().copied().collect();
    let centre = median(&mut all);
    let mut dev: Vec<f32> = all.iter().map(|v| (v - centre).abs()).collect();
    let sigma = 1.4826 * median(&mut dev) as f64;
    if sigma.is_nan() || sigma <= 0.0 {
        return None;
    }
    let cut = 0.6 * min_contrast * sigma;
    let mut any = false;
    let out: Vec<Vec<Crossing>> = rows
        .iter()
        .zip(&responses)
        .map(|(row, s)| {
            let mut picked: Vec<usize> = Vec::new();
            let mut order: Vec<usize> = (0..s.len())
                .filter(|&c| (s[c] as f64 - centre as f64).abs() >= cut)
                .collect();
            order.sort_by(|&a, &b| (s[b] - centre).abs().total_cmp(&(s[a] - centre).abs()));
            for c in order {
                if picked.iter().all(|&q| q.abs_diff(c) >= 2 * l) {
                    picked.push(c);
                }
            }
            picked.sort_unstable();
            let cs: Vec<Crossing> = picked
                .into_iter()
                .filter_map(|c| {
                    refine(row, prof, c, l, smooth_px).map(|x| Crossing {
                        x,
                        rising: s[c] > centre,
                    })
                })
                .collect();
            any |= !cs.is_empty();
            cs
        })
        .collect();
    any.then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A profile of `rows` identical rows: a level with a lighting slope, a step of `step`
    /// counts at `x0` px smoothed as the profile is (a tanh of `smooth` px), and a band of
    /// `band` counts along it; columns are 2 px blocks.
    fn profile(rows: usize, x0: f64, step: f64, band: f64, smooth: f64) -> Profile {
        let cols = 200;
        let mut v = Vec::with_capacity(rows * cols);
        for _ in 0..rows {
            for c in 0..cols {
                let x = 2.0 * c as f64 + 0.5;
                let u = x - x0;
                v.push(
                    (150.0 + 0.09 * x - 0.5 * step * (u / smooth).tanh()
                        + band * (-(u / (1.5 * smooth)).powi(2)).exp()) as f32,
                );
            }
        }
        Profile {
            rows,
            cols,
            v,
            block_x: 2,
            block_y: 4,
        }
    }

    /// The refinement puts the crossing on the step whatever the band's sign, under a
    /// lighting slope (0.09 counts a px, as ±12 % over 400 px of a 150-count layer).
    #[test]
    fn the_refined_crossing_is_the_step_for_either_band() {
        for band in [25.0, 0.0, -25.0] {
            let p = profile(1, 181.3, 20.0, band, 4.0);
            let c = (181.3 / 2.0) as usize;
            let x = refine(&p.v, &p, c + 3, 12, 4.0).unwrap();
            assert!((x - 181.3).abs() < 0.3, "band {band}: {x}");
        }
    }

    /// Rows with no step give no crossings; a step gives one per row, falling (bright left).
    #[test]
    fn a_step_gives_one_crossing_a_row_and_a_flat_profile_none() {
        let flat = profile(20, 181.3, 0.0, 0.0, 4.0);
        assert!(step_crossings(&flat, 5.0, 4.0).is_none());
        // Noise, so that the response has a spread to scale the cut by.
        let mut p = profile(20, 181.3, 20.0, 25.0, 4.0);
        let mut s = 1u32;
        for v in &mut p.v {
            s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            *v += ((s >> 8) as f32 / 16_777_216.0 - 0.5) * 2.0;
        }
        let rows = step_crossings(&p, 5.0, 4.0).expect("a step");
        for r in &rows {
            assert_eq!(r.len(), 1, "{r:?}");
            assert!(!r[0].rising && (r[0].x - 181.3).abs() < 1.0, "{r:?}");
        }
    }
}
