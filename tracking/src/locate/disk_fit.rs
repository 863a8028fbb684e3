//! The `fit` refinement (stage 3 of locate): least squares of a disk with a soft edge,
//! `I = b + a / (1 + exp(−(R − ρ)/k))`, ρ = distance to (cx, cy), six parameters
//! (cx, cy, a, b, R, ln k), by Levenberg-Marquardt, then iteratively reweighted with Tukey's
//! biweight so that pixels the model cannot explain (a glass grain's bright highlight, a
//! neighbour's edge) stop pulling. Pixels nearer to a neighbouring feature than to this one are
//! left out (touching grains in a raft), and so are pixels outside the frame (a grain half out
//! of view still fits).
//!
//! Speed: this is most of the tracker's work (one fit per grain, two for grains in a raft), so
//! the pixel loop runs in f32 over 8 lanes ([`LANES`]) of structure-of-arrays buffers that are
//! reused between fits ([`FitScratch`]), with a branch-free `exp` ([`exp_f32`]), so that the
//! compiler vectorizes it; the model and its Jacobian are computed once per trial point and
//! the normal equations are summed from them in a second, cheap pass. The arithmetic is the
//! same whatever the instruction set (no fused multiply-add, fixed lane order), so results are
//! identical on every x86-64 and for any thread count. The 6 × 6 solve is f64.
//!
//! Positions are px in the image convention (x = column, y = row, origin at the centre of
//! pixel (0, 0)); intensities in raw (inverted) counts.

/// Parameters the reweighted stage still moves: cx, cy, a, b.
const ROBUST_FREE: usize = 4;

/// Lanes of the pixel loop (8 × f32: one AVX register, two SSE ones).
pub const LANES: usize = 8;

/// Settings of the disk fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitSettings {
    /// Starting disk radius, px.
    pub radius: f64,
    /// Levenberg-Marquardt iterations (plain, then reweighted).
    pub iterations: usize,
    /// Hold R at `radius` (grains of known size): a grain in a raft or partly buried shows
    /// only part of its disk, and a free R shrinks onto that part, pulling the centre with it.
    pub fixed_radius: bool,
}

/// What the disk fit gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiskFit {
    /// Centre row, px.
    pub y: f64,
    /// Centre column, px.
    pub x: f64,
    /// Radius, px.
    pub radius: f64,
    /// Contrast (disk − background), counts.
    pub amplitude: f64,
    /// Background, counts.
    pub background: f64,
    /// Edge width k of the logistic profile, px.
    pub edge: f64,
}

/// The model at one parameter point, per pixel: residual and the six Jacobian columns.
#[derive(Debug, Clone, Default)]
struct ModelEval {
    res: Vec<f32>,
    jac: [Vec<f32>; 6],
}

impl ModelEval {
    fn resize(&mut self, n: usize) {
        self.res.resize(n, 0.0);
        for j in self.jac.iter_mut() {
            j.resize(n, 0.0);
        }
    }
}

/// Reusable buffers of one fit (one per worker: `fit` allocates nothing once they are grown).
#[derive(Debug, Clone, Default)]
pub struct FitScratch {
    /// Pixel column minus the start's, px (padded to a multiple of [`LANES`]).
    dx: Vec<f32>,
    /// Pixel row minus the start's, px.
    dy: Vec<f32>,
    /// Raw counts.
    v: Vec<f32>,
    /// Weights (0 for padding and for pixels the biweight rejects).
    w: Vec<f32>,
    /// Absolute residuals as bits (for the median).
    abs: Vec<u32>,
    /// Weighted Jacobian column (normal equations).
    wj: Vec<f32>,
    /// No neighbour's Voronoi cell cuts the last window gathered.
    alone: bool,
    /// Model at the current point and at the trial point.
    cur: ModelEval,
    trial: ModelEval,
}

/// e^x in f32 without branches (range reduction to 2^n · e^r, |r| ≤ ln2/2, degree-6
/// polynomial; relative error below 2 × 10⁻⁷ on [−87, 87], inputs clamped there).
#[inline(always)]
pub fn exp_f32(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    const MAGIC: f32 = 12_582_912.0; // 1.5 × 2^23: adding it rounds to an integer
    let x = x.clamp(-87.0, 87.0);
    let t = x * LOG2E + MAGIC;
    let n = t - MAGIC;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (0.166_666_67
                    + r * (0.041_666_668 + r * (0.008_333_334 + r * 0.001_388_889)))));
    let e = (t.to_bits() as i32).wrapping_sub(0x4B40_0000); // the integer n
    p * f32::from_bits(((e + 127) as u32) << 23)
}

/// Solves the symmetric positive system `a · x = b` (6 × 6) by Cholesky; `None` if singular.
/// Only the leading `n` ≤ 6 rows and columns are used; the rest of the solution is 0.
fn solve_spd(a: &[[f64; 6]; 6], b: &[f64; 6], n: usize) -> Option<[f64; 6]> {
    let mut l = [[0.0f64; 6]; 6];
    for i in 0..n {
        for j in 0..=i {
            let mut s = a[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                if s <= 0.0 {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    let mut y = [0.0f64; 6];
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * y[k];
        }
        y[i] = s / l[i][i];
    }
    let mut x = [0.0f64; 6];
    for i in (0..n).rev() {
        let mut s = y[i];
        for k in i + 1..n {
            s -= l[k][i] * x[k];
        }
        x[i] = s / l[i][i];
    }
    Some(x)
}

/// Σ w·r² over 8 lanes.
#[inline]
fn weighted_sq(w: &[f32], r: &[f32]) -> f64 {
    let mut acc = [0.0f32; LANES];
    for (cw, cr) in w.chunks_exact(LANES).zip(r.chunks_exact(LANES)) {
        for l in 0..LANES {
            acc[l] += cw[l] * cr[l] * cr[l];
        }
    }
    acc.iter().map(|&x| x as f64).sum()
}

/// Fills `m` with residuals and Jacobian at `p` = [cx, cy, a, b, R, ln k] (cx, cy relative to
/// the start) and returns the weighted cost Σ w r². One element-wise loop (vectorized).
fn model(s: &FitScratch, p: &[f32; 6], m: &mut ModelEval) -> f64 {
    let n = s.v.len();
    m.resize(n);
    let (cx, cy, a, b, rad) = (p[0], p[1], p[2], p[3], p[4]);
    let inv_k = 1.0 / exp_f32(p[5]);
    let [j0, j1, j2, j3, j4, j5] = &mut m.jac;
    let (dx, dy, v) = (&s.dx[..n], &s.dy[..n], &s.v[..n]);
    let res = &mut m.res[..n];
    let (j0, j1, j2, j3, j4, j5) = (
        &mut j0[..n],
        &mut j1[..n],
        &mut j2[..n],
        &mut j3[..n],
        &mut j4[..n],
        &mut j5[..n],
    );
    for i in 0..n {
        let (ex, ey) = (dx[i] - cx, dy[i] - cy);
        let rho = (ex * ex + ey * ey).sqrt().max(1e-6);
        let u = (rad - rho) * inv_k;
        let sg = 1.0 / (1.0 + exp_f32(-u));
        res[i] = v[i] - (b + a * sg);
        let ds = a * sg * (1.0 - sg);
        let dr = ds * inv_k;
        let inv_rho = 1.0 / rho;
        j0[i] = dr * ex * inv_rho;
        j1[i] = dr * ey * inv_rho;
        j2[i] = sg;
        j3[i] = 1.0;
        j4[i] = dr;
        j5[i] = -ds * u; // d/d(ln k)
    }
    weighted_sq(&s.w, &m.res)
}

/// Σ a·b over 8 lanes (the lanes summed in order at the end, in f64).
#[inline]
fn dot(a: &[f32], b: &[f32]) -> f64 {
    let mut acc = [0.0f32; LANES];
    for (ca, cb) in a.chunks_exact(LANES).zip(b.chunks_exact(LANES)) {
        for l in 0..LANES {
            acc[l] += ca[l] * cb[l];
        }
    }
    acc.iter().map(|&x| x as f64).sum()
}

/// The normal equations Jᵀ W J and Jᵀ W r of `m` under the weights of `s` (`wj` scratch) for
/// the first `free` parameters: (w·j_r)·j_c and (w·j_r)·r summed over 8 lanes, one vectorized
/// dot product each.
fn normal_equations(
    s: &FitScratch,
    m: &ModelEval,
    wj: &mut Vec<f32>,
    free: usize,
) -> ([[f64; 6]; 6], [f64; 6]) {
    let n = s.v.len();
    let mut a = [[0.0f64; 6]; 6];
    let mut g = [0.0f64; 6];
    wj.resize(n, 0.0);
    for r in 0..free {
        for ((o, &w), &j) in wj.iter_mut().zip(&s.w).zip(&m.jac[r]) {
            *o = w * j;
        }
        for c in 0..=r {
            a[r][c] = dot(wj, &m.jac[c]);
            a[c][r] = a[r][c];
        }
        g[r] = dot(wj, &m.res);
    }
    (a, g)
}

/// Tukey biweight from the residuals at the current point, scale from their median absolute
/// value (padding keeps weight 0).
fn reweight(s: &mut FitScratch, valid: usize, amplitude: f32) {
    // |r| as bits: for non-negative floats the integer order is the numeric order, and an
    // integer selection is several times cheaper than a float one.
    s.abs.clear();
    s.abs
        .extend(s.cur.res[..valid].iter().map(|r| r.abs().to_bits()));
    let mid = s.abs.len() / 2;
    s.abs.select_nth_unstable(mid);
    let median = f32::from_bits(s.abs[mid]);
    let sigma = (1.4826 * median).max(1e-6 * amplitude.abs().max(1.0));
    let inv_c = 1.0 / (4.685 * sigma);
    for (w, &r) in s.w[..valid].iter_mut().zip(&s.cur.res[..valid]) {
        let q = r * inv_c;
        *w = if q.abs() < 1.0 {
            let t = 1.0 - q * q;
            t * t
        } else {
            0.0
        };
    }
}

/// Gathers the pixels of the fit window (within `reach` of the start, in the frame, not in a
/// neighbour's Voronoi cell) into `s`; returns how many there are (before padding).
fn gather(
    raw: &[f32],
    (w, h): (usize, usize),
    start: (f64, f64),
    neighbours: &[(f64, f64)],
    reach: f64,
    s: &mut FitScratch,
) -> usize {
    let (y0, x0) = start;
    let (ya, yb) = (
        ((y0 - reach).floor() as i64).max(0),
        ((y0 + reach).ceil() as i64).min(h as i64 - 1),
    );
    let (xa, xb) = (
        ((x0 - reach).floor() as i64).max(0),
        ((x0 + reach).ceil() as i64).min(w as i64 - 1),
    );
    s.dx.clear();
    s.dy.clear();
    s.v.clear();
    // Only neighbours within 2·reach can claim a pixel of the window; a pixel p is theirs when
    // |p − n|² < |p − s|², i.e. 2 p·(s − n) < |s|² − |n|² (relative to the start: s = 0).
    let cut: Vec<(f64, f64, f64)> = neighbours
        .iter()
        .map(|&(ny, nx)| (ny - y0, nx - x0))
        .filter(|&(ey, ex)| ey * ey + ex * ex < 4.0 * reach * reach)
        .map(|(ey, ex)| (ey, ex, 0.5 * (ey * ey + ex * ex)))
        .collect();
    s.alone = cut.is_empty();
    let r2 = reach * reach;
    for y in ya..=yb {
        let ey = y as f64 - y0;
        let row = &raw[y as usize * w..(y as usize + 1) * w];
        for x in xa..=xb {
            let ex = x as f64 - x0;
            if ey * ey + ex * ex > r2 {
                continue;
            }
            if cut.iter().any(|&(ny, nx, half)| ey * ny + ex * nx > half) {
                continue;
            }
            s.dx.push(ex as f32);
            s.dy.push(ey as f32);
            s.v.push(row[x as usize]);
        }
    }
    let n = s.v.len();
    let padded = n.div_ceil(LANES) * LANES;
    s.dx.resize(padded, 0.0);
    s.dy.resize(padded, 0.0);
    s.v.resize(padded, 0.0);
    s.w.clear();
    s.w.resize(n, 1.0);
    s.w.resize(padded, 0.0);
    n
}

/// Fits the soft-edged disk model around `start` (y, x) on the raw image of size (w, h);
/// `neighbours` are the other features' (y, x) nearby, whose Voronoi cells are left out.
/// `None` when the fit fails (too few pixels, singular system, or a centre that ran off by more
/// than a radius).
pub fn fit(
    raw: &[f32],
    size: (usize, usize),
    start: (f64, f64),
    neighbours: &[(f64, f64)],
    settings: &FitSettings,
    s: &mut FitScratch,
) -> Option<DiskFit> {
    let radius = settings.radius;
    let reach = radius + 2.5;
    let n = gather(raw, size, start, neighbours, reach, s);
    // Alone (no neighbour's cell cuts the window) and inside the frame.
    let inside = s.alone
        && start.0 - reach >= 0.0
        && start.1 - reach >= 0.0
        && start.0 + reach <= (size.1 - 1) as f64
        && start.1 + reach <= (size.0 - 1) as f64;
    if n < 12 {
        return None;
    }
    // Start: background from the outer ring, disk level from the core.
    let (mut bs, mut bn, mut is, mut inn) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let (outer, core) = ((radius + 1.0).powi(2), (0.6 * radius).powi(2));
    for i in 0..n {
        let d2 = (s.dx[i] as f64).powi(2) + (s.dy[i] as f64).powi(2);
        if d2 > outer {
            bs += s.v[i] as f64;
            bn += 1.0;
        } else if d2 < core {
            is += s.v[i] as f64;
            inn += 1.0;
        }
    }
    let b0 = if bn > 0.0 { bs / bn } else { 0.0 };
    let i0 = if inn > 0.0 { is / inn } else { b0 + 1.0 };
    let mut p = [
        0.0f32,
        0.0,
        (i0 - b0) as f32,
        b0 as f32,
        radius as f32,
        0.7f32.ln(),
    ];
    let mut cur = std::mem::take(&mut s.cur);
    let mut trial = std::mem::take(&mut s.trial);
    let mut cost = model(s, &p, &mut cur);
    let mut lambda = 1e-3f64;
    let total = settings.iterations.max(2);
    let mut plain = total / 2;
    let mut last_step = f64::MAX;
    let mut robust_done = 0;
    let (lo_k, hi_k) = (0.15f32.ln(), 4.0f32.ln());
    for it in 0..total {
        // Converged: leave the plain stage early, and stop after two reweighted steps that
        // no longer move the centre.
        if it < plain && last_step < 0.05 {
            plain = it;
        }
        if it >= plain && robust_done >= 2 && last_step < 5e-3 {
            break;
        }
        if it >= plain {
            robust_done += 1;
            s.cur = cur;
            reweight(s, n, p[2]);
            cur = std::mem::take(&mut s.cur);
            cost = weighted_sq(&s.w, &cur.res);
        }
        let mut wj = std::mem::take(&mut s.wj);
        // The reweighted steps move only the centre and the two levels: the edge (R, k) is
        // settled by the plain stage, and 14 sums instead of 27 make each step half as dear.
        // Only for a grain alone and inside the frame: at the frame's edge the plain fit
        // leaves R and k loose (measured: RMS 0.01 px → 0.2 px on grains half out of the
        // frame), and in rafts of highlighted grains it lost 6 % of the grains.
        let free = if it >= plain && inside {
            ROBUST_FREE
        } else {
            6
        };
        let (mut a, mut g) = normal_equations(s, &cur, &mut wj, free);
        s.wj = wj;
        if settings.fixed_radius && free > 4 {
            // R's row and column become the identity's, its gradient zero: its step is 0.
            for c in 0..6 {
                a[4][c] = 0.0;
                a[c][4] = 0.0;
            }
            a[4][4] = 1.0;
            g[4] = 0.0;
        }
        let mut improved = false;
        for _ in 0..6 {
            let mut d = a;
            for (r, row) in d.iter_mut().enumerate() {
                row[r] *= 1.0 + lambda;
                row[r] += 1e-12;
            }
            let Some(step) = solve_spd(&d, &g, free) else {
                lambda *= 10.0;
                continue;
            };
            let mut q = p;
            for r in 0..6 {
                q[r] = (q[r] as f64 + step[r]) as f32;
            }
            q[5] = q[5].clamp(lo_k, hi_k);
            let c2 = model(s, &q, &mut trial);
            if c2 <= cost {
                last_step = step[0].abs().max(step[1].abs());
                p = q;
                cost = c2;
                std::mem::swap(&mut cur, &mut trial);
                lambda = (lambda * 0.3).max(1e-7);
                improved = true;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            if it < plain {
                plain = it + 1;
            } else {
                break;
            }
        }
    }
    s.cur = cur;
    s.trial = trial;
    let (cx, cy) = (p[0] as f64, p[1] as f64);
    let moved = (cx * cx + cy * cy).sqrt();
    if !p.iter().all(|v| v.is_finite()) || moved > radius.max(2.0) || p[4] <= 0.5 || p[2] <= 0.0 {
        return None;
    }
    Some(DiskFit {
        y: start.0 + cy,
        x: start.1 + cx,
        radius: p[4] as f64,
        amplitude: p[2] as f64,
        background: p[3] as f64,
        edge: (p[5] as f64).exp(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_is_accurate() {
        let mut worst = 0.0f64;
        for i in -8000..=8000 {
            let x = i as f32 * 0.01;
            let e = exp_f32(x) as f64;
            let t = (x as f64).exp();
            worst = worst.max(((e - t) / t).abs());
        }
        assert!(worst < 3e-7, "relative error {worst}");
    }

    /// A disk of radius 7 px at (x, y) = (20.3, 19.6) with a soft edge (k = 0.5 px) on a
    /// background of 10, contrast 100, whose part right of x = 24.3 is covered (background):
    /// 16 % of the disk hidden, as by small grains heaped on it or a neighbour's rim. The fit
    /// starts at the visible part's centroid. Error of the centre (px).
    fn covered_error(fixed_radius: bool) -> f64 {
        let (w, h) = (40usize, 40usize);
        let (cx, cy, r) = (20.3f64, 19.6f64, 7.0f64);
        let mut raw = vec![10.0f32; w * h];
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
        for y in 0..h {
            for x in 0..w {
                let (fx, fy) = (x as f64, y as f64);
                if fx > cx + 4.0 {
                    continue;
                }
                let rho = ((fx - cx).powi(2) + (fy - cy).powi(2)).sqrt();
                let v = 100.0 / (1.0 + (-(r - rho) / 0.5).exp());
                raw[y * w + x] += v as f32;
                sx += v * fx;
                sy += v * fy;
                n += v;
            }
        }
        let settings = FitSettings {
            radius: r,
            iterations: 8,
            fixed_radius,
        };
        let mut scratch = FitScratch::default();
        let f = fit(&raw, (w, h), (sy / n, sx / n), &[], &settings, &mut scratch)
            .expect("the fit converges");
        ((f.x - cx).powi(2) + (f.y - cy).powi(2)).sqrt()
    }

    /// Holding the radius at the grain's size keeps a covered grain's centre nearer: the free
    /// fit shrinks onto the visible part (R 6.35 px, centre 0.72 px off when measured), the
    /// held one is 0.31 px off. The data are exact and the fit deterministic, so the bounds
    /// are the measured errors with a margin: held under 0.4 px and under half the free error.
    /// (With 24 % covered, the cut 3 px right of the centre, both are a pixel off: holding R
    /// is no cure for a grain largely hidden.)
    #[test]
    fn a_held_radius_keeps_a_covered_grains_centre() {
        let (free, held) = (covered_error(false), covered_error(true));
        assert!(held < 0.4, "held radius: centre {held} px off");
        assert!(held < 0.5 * free, "held {held} px against free {free} px");
    }
}
