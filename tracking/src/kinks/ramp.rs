//! Kinks by a domain-model fit (`KinkMethod::Ramp`, `--kink-method ramp`).
//!
//! Why: on DEM frames of a kinked layer the transition between the two f/2 domains is 40–60 px
//! wide (the surface's f/2 motion fades across the kink and a raft of large glass grains, which
//! do not alternate, sits on it), so a threshold crossing of the demodulated profile wanders
//! over the whole transition with the grains' texture, and a plain step fit latches onto the
//! sharper of the transition's two edges. Here the whole profile is modelled instead: two
//! plateaus (the domains, ±δ about a level) joined by a linear ramp whose two edges are free.
//! The kink is the ramp's centre, and every column of both domains weighs in.
//!
//! 1. The profile's column means over its block rows (values present only; weight = rows).
//! 2. [`fit_ramp`]: for every pair of edges e1 ≤ e2 between columns (e2 − e1 ≤ `ramp_max_px`,
//!    each plateau at least `min_domain_px` wide and [`MIN_PLATEAU`] columns or a twentieth of
//!    them: a narrower "domain", such as a grain against a wall, is none) the model
//!    c + d·g(x), g = −1 left of e1, +1 right of e2 and linear between, is fitted by weighted
//!    linear least squares, O(1) per pair from prefix sums; the pair with the least residual
//!    wins (the first, i.e. widest, on a tie). Kink at (e1 + e2)/2; contrast 2|d| over the
//!    residual's RMS, the same measure as the crossing method's class split.
//! 3. Several kinks: candidates are the extrema of a step filter (the difference of the means
//!    either side, over half a domain) of at least half the largest (every domain of one layer
//!    has the same f/2 amplitude) and alternating in sign (domains alternate along x); each is
//!    fitted as in 2 between the midpoints to its neighbours, and kept when the contrast passes
//!    and the jump has its sign. One kink: the fit covers the whole profile.
//! 4. Tilt: strips of `strip_px` rows are fitted with the ramp's width fixed and its centre
//!    free within ± that width, giving one centre per strip.
//! 5. Shape ([`super::shape`]): a polynomial x(y) through the strips' centres, its degree
//!    chosen by leave-one-out cross-validation. A curved shape (degree ≥ 2) is refined once:
//!    each strip's ramp is fitted again starting from the curve, so that the search window
//!    follows the kink, and the shape chosen again; the line is x(y) at every block row. A
//!    straight choice gives the line of step 4's least-squares slope through the
//!    whole-profile fit's position, as this method always did (the same numbers).

use super::{KinkLine, KinkParams, Profile, shape};

/// Least plateau length, columns.
pub const MIN_PLATEAU: usize = 3;

/// One ramp fit, positions in px.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RampFit {
    /// Kink position: the ramp's centre (e1 + e2)/2.
    pub centre: f64,
    /// Left edge of the ramp.
    pub e1: f64,
    /// Right edge of the ramp.
    pub e2: f64,
    /// Mean of the two plateaus.
    pub level: f64,
    /// Half the jump: right plateau − left plateau = 2 × this.
    pub half_jump: f64,
    /// 2|half_jump| over the residual's weighted RMS.
    pub contrast: f64,
    /// Index of the first point of the ramp (left plateau = points before it).
    pub i1: usize,
    /// Index of the first point of the right plateau.
    pub i2: usize,
}

/// Prefix sums of w, w x, w x², w y, w x y, w y² (x relative to `x0`).
struct Prefix {
    s: [Vec<f64>; 6],
}

impl Prefix {
    fn new(x: &[f64], y: &[f64], w: &[f64], x0: f64) -> Prefix {
        let n = x.len();
        let mut s: [Vec<f64>; 6] = std::array::from_fn(|_| Vec::with_capacity(n + 1));
        let mut acc = [0.0f64; 6];
        for v in &mut s {
            v.push(0.0);
        }
        for i in 0..n {
            let (xi, yi, wi) = (x[i] - x0, y[i], w[i]);
            let t = [
                wi,
                wi * xi,
                wi * xi * xi,
                wi * yi,
                wi * xi * yi,
                wi * yi * yi,
            ];
            for k in 0..6 {
                acc[k] += t[k];
                s[k].push(acc[k]);
            }
        }
        Prefix { s }
    }
    /// Sum `k` over points a..b.
    fn sum(&self, k: usize, a: usize, b: usize) -> f64 {
        self.s[k][b] - self.s[k][a]
    }
}

/// Step 2: the least-squares ramp through points (x ascending, px; y; weights w > 0), or `None`
/// when there are too few points for two plateaus.
pub fn fit_ramp(
    x: &[f64],
    y: &[f64],
    w: &[f64],
    max_width: f64,
    min_domain: f64,
) -> Option<RampFit> {
    let n = x.len();
    let m = MIN_PLATEAU.max(n / 20);
    if n < 2 * m + 1 {
        return None;
    }
    let (first, last) = (x[0], x[n - 1]);
    let x0 = x[0];
    let p = Prefix::new(x, y, w, x0);
    let (s0, sy, syy) = (p.sum(0, 0, n), p.sum(3, 0, n), p.sum(5, 0, n));
    // Boundary i lies between points i − 1 and i (relative to x0).
    let b = |i: usize| 0.5 * (x[i - 1] + x[i]) - x0;
    let tol = 1e-12 * syy.abs().max(1e-300);
    let mut best: Option<(f64, RampFit)> = None;
    for i1 in m..=n - m {
        let e1 = b(i1);
        if e1 + x0 - first < min_domain {
            continue;
        }
        let (lw, ly) = (p.sum(0, 0, i1), p.sum(3, 0, i1));
        for i2 in i1..=n - m {
            let e2 = b(i2);
            let len = e2 - e1;
            if len > max_width || last - (e2 + x0) < min_domain {
                break;
            }
            let (rw, ry) = (p.sum(0, i2, n), p.sum(3, i2, n));
            let (mut sg, mut sgg, mut sgy) = (rw - lw, rw + lw, ry - ly);
            if i2 > i1 && len > 0.0 {
                let (sw, sx, sx2) = (p.sum(0, i1, i2), p.sum(1, i1, i2), p.sum(2, i1, i2));
                let (smy, sxy) = (p.sum(3, i1, i2), p.sum(4, i1, i2));
                let u1 = (sx - e1 * sw) / len;
                let u2 = (sx2 - 2.0 * e1 * sx + e1 * e1 * sw) / (len * len);
                let uy = (sxy - e1 * smy) / len;
                sg += 2.0 * u1 - sw;
                sgg += 4.0 * u2 - 4.0 * u1 + sw;
                sgy += 2.0 * uy - smy;
            }
            let det = s0 * sgg - sg * sg;
            if det <= 1e-12 * s0 * s0 {
                continue;
            }
            let d = (s0 * sgy - sg * sy) / det;
            let c = (sy - d * sg) / s0;
            let rss = syy - c * sy - d * sgy;
            if best.as_ref().is_none_or(|(r, _)| rss < *r - tol) {
                let sd = (rss.max(0.0) / s0).sqrt();
                best = Some((
                    rss,
                    RampFit {
                        centre: x0 + 0.5 * (e1 + e2),
                        e1: x0 + e1,
                        e2: x0 + e2,
                        level: c,
                        half_jump: d,
                        contrast: 2.0 * d.abs() / sd.max(1e-12 * d.abs().max(1e-300)),
                        i1,
                        i2,
                    },
                ));
            }
        }
    }
    best.map(|(_, f)| f)
}

/// Column means of block rows `r0..r1` of `prof`: (x px, mean, rows present) for the columns
/// with a value.
fn column_means(prof: &Profile, r0: usize, r1: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (mut xs, mut ys, mut ws) = (Vec::new(), Vec::new(), Vec::new());
    for c in 0..prof.cols {
        let (mut s, mut k) = (0.0f64, 0usize);
        for r in r0..r1 {
            let v = prof.v[r * prof.cols + c];
            if !v.is_nan() {
                s += v as f64;
                k += 1;
            }
        }
        if k > 0 {
            xs.push(prof.x_of(c as f64));
            ys.push(s / k as f64);
            ws.push(k as f64);
        }
    }
    (xs, ys, ws)
}

/// The local width (px) of the profile's strongest transition: the median over strips of
/// `strip_px` rows of the width e2 − e1 of the ramp fitted to each strip (step 2), so that a
/// curved sharp kink is not taken for a wide one; `None` when no strip has room for two
/// plateaus. [`super::KinkMethod::Auto`] reads it.
pub fn transition_width(prof: &Profile, p: &KinkParams) -> Option<f64> {
    let strip_rows = ((p.strip_px / prof.block_y as f64).round() as usize).max(1);
    let mut widths: Vec<f64> = (0..prof.rows)
        .step_by(strip_rows)
        .filter_map(|r0| {
            let (x, y, w) = column_means(prof, r0, (r0 + strip_rows).min(prof.rows));
            fit_ramp(&x, &y, &w, p.ramp_max_px, p.min_domain_px).map(|f| f.e2 - f.e1)
        })
        .collect();
    if widths.is_empty() {
        return None;
    }
    widths.sort_by(f64::total_cmp);
    Some(widths[widths.len() / 2])
}

/// Step 3: where the kinks may be. The difference of the mean values in the `half` px either
/// side of each boundary between points (a step filter) has an extremum at every domain
/// boundary; extrema of at least half the largest (every domain of a layer has the same f/2
/// amplitude), alternating in sign (the domains alternate along x: of two neighbours of one
/// sign the weaker goes), at least `half` apart. Returns (point index, signed step) per
/// candidate.
fn candidates(x: &[f64], y: &[f64], w: &[f64], half: f64) -> Vec<(usize, f64)> {
    let n = x.len();
    if n < 2 {
        return Vec::new();
    }
    let p = Prefix::new(x, y, w, x[0]);
    let mean = |a: usize, b: usize| {
        let sw = p.sum(0, a, b);
        (sw > 0.0).then(|| p.sum(3, a, b) / sw)
    };
    let (mut lo, mut hi) = (0usize, 0usize);
    let mut step = vec![0.0f64; n];
    for i in 1..n {
        let b = 0.5 * (x[i - 1] + x[i]);
        while x[lo] < b - half {
            lo += 1;
        }
        while hi < n && x[hi] < b + half {
            hi += 1;
        }
        if let (Some(l), Some(r)) = (mean(lo, i), mean(i, hi)) {
            step[i] = r - l;
        }
    }
    let top = step.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    if top <= 0.0 {
        return Vec::new();
    }
    // Local extrema of |step| within ± half, of at least half the largest.
    let mut cands: Vec<(usize, f64)> = Vec::new();
    for i in 1..n {
        let v = step[i].abs();
        if v < 0.5 * top {
            continue;
        }
        let b = 0.5 * (x[i - 1] + x[i]);
        let is_max = (1..n).all(|j| {
            let bj = 0.5 * (x[j - 1] + x[j]);
            (bj - b).abs() > half || step[j].abs() < v || (step[j].abs() == v && j >= i)
        });
        if is_max {
            cands.push((i, step[i]));
        }
    }
    alternate(cands)
}

/// Of neighbours with one sign keep the stronger: (point index, signed strength).
fn alternate(cands: Vec<(usize, f64)>) -> Vec<(usize, f64)> {
    let mut out: Vec<(usize, f64)> = Vec::new();
    for c in cands {
        match out.last_mut() {
            Some(last) if last.1 * c.1 > 0.0 => {
                if c.1.abs() > last.1.abs() {
                    *last = c;
                }
            }
            _ => out.push(c),
        }
    }
    out
}

/// Step 3, the fits: each candidate's ramp over the points between the midpoints to its
/// neighbouring candidates (the profile's ends for the outer ones), kept when its contrast
/// passes and its jump has the candidate's sign; candidates that fail are dropped and the
/// others refitted over the wider segments, until all pass (one kink: the whole profile).
fn fit_candidates(x: &[f64], y: &[f64], w: &[f64], p: &KinkParams) -> Vec<RampFit> {
    let mut cands = candidates(x, y, w, p.min_domain_px.max(1.0));
    loop {
        let fits: Vec<Option<RampFit>> = cands
            .iter()
            .enumerate()
            .map(|(k, &(i, sign))| {
                let a = if k == 0 { 0 } else { (cands[k - 1].0 + i) / 2 };
                let b = cands.get(k + 1).map_or(x.len(), |c| (i + c.0) / 2);
                fit_ramp(&x[a..b], &y[a..b], &w[a..b], p.ramp_max_px, p.min_domain_px)
                    .filter(|f| f.contrast >= p.min_contrast && f.half_jump * sign > 0.0)
                    .map(|f| RampFit {
                        i1: f.i1 + a,
                        i2: f.i2 + a,
                        ..f
                    })
            })
            .collect();
        if fits.iter().all(Option::is_some) {
            return fits.into_iter().flatten().collect();
        }
        cands = alternate(
            cands
                .iter()
                .zip(&fits)
                .filter(|(_, f)| f.is_some())
                .map(|(c, _)| *c)
                .collect(),
        );
    }
}

/// Step 4: the centre of a ramp of the given edges shifted by s (|s| ≤ `reach`, steps of
/// `step` px) that fits points best, or `None` when the best fit has the wrong sign.
fn shifted_centre(
    x: &[f64],
    y: &[f64],
    w: &[f64],
    f: &RampFit,
    reach: f64,
    step: f64,
) -> Option<f64> {
    let len = f.e2 - f.e1;
    let n_steps = (reach / step).ceil() as i64;
    let mut best: Option<(f64, f64)> = None;
    for k in -n_steps..=n_steps {
        let s = k as f64 * step;
        let (e1, e2) = (f.e1 + s, f.e2 + s);
        let (mut s0, mut sg, mut sgg, mut sy, mut sgy, mut syy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..x.len() {
            let g = if x[i] < e1 {
                -1.0
            } else if x[i] >= e2 || len <= 0.0 {
                1.0
            } else {
                2.0 * (x[i] - e1) / len - 1.0
            };
            s0 += w[i];
            sg += w[i] * g;
            sgg += w[i] * g * g;
            sy += w[i] * y[i];
            sgy += w[i] * g * y[i];
            syy += w[i] * y[i] * y[i];
        }
        let det = s0 * sgg - sg * sg;
        if det <= 1e-12 * s0 * s0 {
            continue;
        }
        let d = (s0 * sgy - sg * sy) / det;
        let c = (sy - d * sg) / s0;
        let rss = syy - c * sy - d * sgy;
        if d * f.half_jump > 0.0 && best.is_none_or(|(r, _)| rss < r) {
            best = Some((rss, 0.5 * (e1 + e2)));
        }
    }
    best.map(|(_, c)| c)
}

/// The kinks of a (demodulated) profile by the ramp fit, as lines with a point per block row
/// (straight, or curved where the strips show it: step 5), ordered by x.
pub fn detect_ramp(prof: &Profile, p: &KinkParams) -> Vec<KinkLine> {
    if prof.rows == 0 {
        return Vec::new();
    }
    let (x, y, w) = column_means(prof, 0, prof.rows);
    let fits = fit_candidates(&x, &y, &w, p);
    let strip_rows = ((p.strip_px / prof.block_y as f64).round() as usize).max(1);
    let strips: Vec<(usize, usize)> = (0..prof.rows)
        .step_by(strip_rows)
        .map(|r0| (r0, (r0 + strip_rows).min(prof.rows)))
        .filter(|(a, b)| 2 * (b - a) >= strip_rows)
        .collect();
    let ys: Vec<f64> = (0..prof.rows).map(|r| prof.y_of(r)).collect();
    let y_mean = ys.iter().sum::<f64>() / ys.len() as f64;
    let strip_means: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> = strips
        .iter()
        .map(|&(a, b)| column_means(prof, a, b))
        .collect();
    fits.iter()
        .map(|f| {
            let reach = (f.e2 - f.e1).max(2.0 * prof.block_x as f64);
            let step = 0.25 * prof.block_x as f64;
            // Strip centres, each strip's ramp started `offset(y)` px off the whole-profile fit.
            let centres = |offset: &dyn Fn(f64) -> f64| -> Vec<(f64, f64)> {
                strips
                    .iter()
                    .zip(&strip_means)
                    .filter_map(|(&(a, b), (sx, sy, sw))| {
                        let yc = 0.5 * (prof.y_of(a) + prof.y_of(b - 1));
                        let d = offset(yc);
                        let g = RampFit {
                            centre: f.centre + d,
                            e1: f.e1 + d,
                            e2: f.e2 + d,
                            ..*f
                        };
                        shifted_centre(sx, sy, sw, &g, reach, step).map(|c| (yc, c))
                    })
                    .collect()
            };
            let pts = centres(&|_| 0.0);
            let tol = prof.block_x as f64;
            let curved = shape::kink_shape(&pts, tol)
                .filter(|s| s.degree >= 2)
                .and_then(|s| shape::kink_shape(&centres(&|y| s.at(y) - f.centre), tol))
                .filter(|s| s.degree >= 2);
            if let Some(s) = curved {
                return KinkLine {
                    y: ys.clone(),
                    x: ys.iter().map(|&yy| s.at(yy)).collect(),
                };
            }
            let slope = if pts.len() >= 2 {
                let my = pts.iter().map(|q| q.0).sum::<f64>() / pts.len() as f64;
                let mx = pts.iter().map(|q| q.1).sum::<f64>() / pts.len() as f64;
                let (sxy, syy) = pts.iter().fold((0.0, 0.0), |(a, b), q| {
                    (a + (q.0 - my) * (q.1 - mx), b + (q.0 - my).powi(2))
                });
                if syy > 0.0 { sxy / syy } else { 0.0 }
            } else {
                0.0
            };
            KinkLine {
                y: ys.clone(),
                x: ys
                    .iter()
                    .map(|yy| f.centre + slope * (yy - y_mean))
                    .collect(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two plateaus ±δ joined by a ramp from 100 to 160 px: the fit returns the edges and the
    /// centre exactly (noise-free data; the model is exact).
    #[test]
    fn exact_ramp_is_recovered() {
        let x: Vec<f64> = (0..144).map(|c| 2.0 * c as f64 + 0.5).collect();
        let g = |x: f64| ((x - 100.0) / 60.0 * 2.0 - 1.0).clamp(-1.0, 1.0);
        let y: Vec<f64> = x.iter().map(|&x| 3.0 + 8.0 * g(x)).collect();
        let w = vec![1.0; x.len()];
        let f = fit_ramp(&x, &y, &w, 200.0, 0.0).unwrap();
        // Edges fall between columns (2 px apart): within one column of the truth.
        assert!((f.centre - 130.0).abs() <= 1.0, "{f:?}");
        assert!(
            (f.e1 - 100.0).abs() <= 2.0 && (f.e2 - 160.0).abs() <= 2.0,
            "{f:?}"
        );
        assert!(
            (f.half_jump - 8.0).abs() < 0.3 && (f.level - 3.0).abs() < 0.3,
            "{f:?}"
        );
    }

    /// A transition with a dead middle (0 between the plateaus, as under a raft that does not
    /// alternate) has its centre in the middle of the dead zone.
    #[test]
    fn dead_zone_is_centred() {
        let x: Vec<f64> = (0..144).map(|c| 2.0 * c as f64 + 0.5).collect();
        let y: Vec<f64> = x
            .iter()
            .map(|&x| {
                if x < 120.0 {
                    -8.0
                } else if x < 180.0 {
                    0.0
                } else {
                    8.0
                }
            })
            .collect();
        let f = fit_ramp(&x, &y, &vec![1.0; x.len()], 200.0, 0.0).unwrap();
        assert!((f.centre - 150.0).abs() <= 1.0, "{f:?}");
    }

    /// A uniform pseudo-random sequence in [−1, 1) (64-bit LCG, Knuth's constants).
    fn noise(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 52) as f64 - 1.0
            })
            .collect()
    }

    fn profile_of(v: &[f64], rows: usize) -> Profile {
        let cols = v.len() / rows;
        Profile {
            rows,
            cols,
            v: v.iter().map(|&x| x as f32).collect(),
            block_x: 2,
            block_y: 4,
        }
    }

    /// Noise with no domains, smoothed along x as profiles are (a 5-column running mean, so
    /// neighbouring columns correlate): over 20 seeds the best ramp's contrast stays well
    /// below the default threshold of 5, and no kink is reported.
    #[test]
    fn noise_alone_gives_no_kink() {
        let p = KinkParams {
            method: super::super::KinkMethod::Ramp,
            ..KinkParams::default()
        };
        let (rows, cols) = (15, 144);
        let mut worst: f64 = 0.0;
        for seed in 0..20 {
            let raw = noise(rows * cols, seed + 1);
            let mut v = vec![0.0; rows * cols];
            for r in 0..rows {
                for c in 0..cols {
                    let (a, b) = (c.saturating_sub(2), (c + 2).min(cols - 1));
                    v[r * cols + c] =
                        (a..=b).map(|k| raw[r * cols + k]).sum::<f64>() / (b - a + 1) as f64;
                }
            }
            let prof = profile_of(&v, rows);
            let (x, y, w) = column_means(&prof, 0, rows);
            let f = fit_ramp(&x, &y, &w, p.ramp_max_px, p.min_domain_px).unwrap();
            worst = worst.max(f.contrast);
            assert!(detect_ramp(&prof, &p).is_empty(), "seed {seed}: {f:?}");
        }
        eprintln!("largest noise-only contrast {worst:.2}");
        assert!(worst < 0.8 * p.min_contrast, "{worst}");
    }

    /// Three domains (−δ, +δ, −δ) with kinks at 90 and 210 px and noise: both kinks, with
    /// alternating jumps, each within 2 px; a tilted line comes back with its slope.
    #[test]
    fn two_alternating_kinks_and_a_tilt() {
        let p = KinkParams {
            method: super::super::KinkMethod::Ramp,
            min_contrast: 3.0,
            ..KinkParams::default()
        };
        let (rows, cols) = (15, 144);
        let slope = 0.1; // px of x per px of y
        let raw = noise(rows * cols, 7);
        let mut v = vec![0.0; rows * cols];
        for r in 0..rows {
            let y = r as f64 * 4.0 + 1.5;
            for c in 0..cols {
                let x = c as f64 * 2.0 + 0.5;
                let (k1, k2) = (90.0 + slope * (y - 29.5), 210.0 + slope * (y - 29.5));
                let g = |x: f64, k: f64| ((x - k) / 10.0).clamp(-1.0, 1.0);
                v[r * cols + c] = 8.0 * (g(x, k1) - g(x, k2) - 1.0) + 4.0 * raw[r * cols + c];
            }
        }
        let lines = detect_ramp(&profile_of(&v, rows), &p);
        assert_eq!(lines.len(), 2, "{lines:?}");
        for (l, want) in lines.iter().zip([90.0, 210.0]) {
            let n = l.x.len() as f64;
            let mx = l.x.iter().sum::<f64>() / n;
            assert!((mx - want).abs() < 2.0, "mean {mx}, want {want}");
            let s = (l.x[l.x.len() - 1] - l.x[0]) / (l.y[l.y.len() - 1] - l.y[0]);
            assert!((s - slope).abs() < 0.05, "slope {s}, want {slope}");
        }
    }

    /// A profile of 64 block rows (256 px) with one kink, ramp ±10 px, noise of half the
    /// plateau height: `kink(y)` drawn, the detected line returned with its RMS error.
    fn tall_kink(kink: &dyn Fn(f64) -> f64, seed: u64) -> (Vec<KinkLine>, f64) {
        let p = KinkParams {
            method: super::super::KinkMethod::Ramp,
            ..KinkParams::default()
        };
        let (rows, cols) = (64, 144);
        let raw = noise(rows * cols, seed);
        let mut v = vec![0.0; rows * cols];
        for r in 0..rows {
            let y = r as f64 * 4.0 + 1.5;
            for c in 0..cols {
                let x = c as f64 * 2.0 + 0.5;
                v[r * cols + c] =
                    8.0 * ((x - kink(y)) / 10.0).clamp(-1.0, 1.0) + 4.0 * raw[r * cols + c];
            }
        }
        let lines = detect_ramp(&profile_of(&v, rows), &p);
        let rms = lines.first().map_or(f64::INFINITY, |l| {
            let ss: f64 =
                l.y.iter()
                    .zip(&l.x)
                    .map(|(&y, &x)| (x - kink(y)).powi(2))
                    .sum();
            (ss / l.x.len() as f64).sqrt()
        });
        (lines, rms)
    }

    /// A wavy kink, one period of ±12 px over the 256 px frame (the straight line misses it by
    /// 8.5 px RMS, the amplitude over √2): followed within 2 px RMS over five noise seeds. A
    /// tilted straight kink on the same frames stays an exact straight line within 1 px RMS.
    #[test]
    fn a_curved_kink_is_followed_and_a_straight_one_stays_straight() {
        let wavy = |y: f64| 144.0 + 12.0 * (2.0 * std::f64::consts::PI * y / 256.0).sin();
        let tilted = |y: f64| 130.0 + 0.1 * y;
        for seed in 1..=5 {
            let (lines, rms) = tall_kink(&wavy, seed);
            eprintln!("seed {seed}: wavy kink RMS {rms:.2} px");
            assert_eq!(lines.len(), 1, "seed {seed}: {lines:?}");
            assert!(rms < 2.0, "seed {seed}: wavy RMS {rms:.2} px");
            let (lines, rms) = tall_kink(&tilted, seed);
            assert_eq!(lines.len(), 1, "seed {seed}");
            assert!(rms < 1.0, "seed {seed}: tilted RMS {rms:.2} px");
            let x = &lines[0].x;
            let d: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
            assert!(
                d.iter().all(|&s| (s - d[0]).abs() < 1e-9),
                "seed {seed}: a straight kink came back curved"
            );
        }
    }
}
