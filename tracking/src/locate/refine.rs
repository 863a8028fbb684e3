//! Refine (stage 3 of locate): sub-pixel centres from integer starting pixels. Three methods:
//!
//! - [`centroid`]: trackpy's iterative centre of brightness on the preprocessed image (move the
//!   mask by one pixel while the centroid is more than 0.6 px off, up to `max_iterations`);
//!   compatible with `trackpy.locate` to rounding.
//! - [`radial`]: radial symmetry (Parthasarathy, Nat. Methods 9, 724 (2012)): the point
//!   closest, in weighted least squares, to every line through a pixel corner along the local
//!   brightness gradient; weights |∇I|² over the distance to the gradient centroid.
//! - [`fit`]: least squares of a disk with a soft edge,
//!   `I = b + a / (1 + exp(−(R − ρ)/k))`, ρ = distance to (cx, cy), six parameters, by
//!   Levenberg-Marquardt, then iteratively reweighted with Tukey's biweight so that pixels the
//!   model cannot explain (a glass grain's bright highlight, a neighbour's edge) stop pulling.
//!   Pixels nearer to a neighbouring feature than to this one are left out (touching grains in a
//!   raft), and so are pixels outside the frame (a grain half out of view still fits).
//!
//! All positions are px in the image convention (x = column, y = row, origin at the centre of
//! pixel (0, 0)).

use super::characterize::Mask;

/// A refined centre: (y, x) in px and the integer pixel whose mask gave it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Refined {
    /// Row, px.
    pub y: f64,
    /// Column, px.
    pub x: f64,
    /// Integer row of the final mask centre.
    pub iy: i64,
    /// Integer column of the final mask centre.
    pub ix: i64,
}

/// trackpy's centre-of-brightness refinement (`_numba_refine_2D_c`). With `clamp` the mask
/// centre stays `radius` px inside the frame (trackpy); without it the mask may hang over the
/// edge and only in-frame pixels count. `None` when the mask holds no brightness.
pub fn centroid(
    image: &[f32],
    w: usize,
    h: usize,
    start: (i64, i64),
    mask: &Mask,
    max_iterations: usize,
    clamp: bool,
) -> Option<Refined> {
    const SHIFT: f64 = 0.6;
    let r = mask.radius;
    let (mut cy, mut cx) = start;
    let mut result = None;
    for _ in 0..max_iterations.max(1) {
        let (mut sy, mut sx, mut m) = (0.0, 0.0, 0.0);
        for i in 0..mask.len() {
            let (y, x) = (cy + mask.dy[i], cx + mask.dx[i]);
            if y < 0 || x < 0 || y >= h as i64 || x >= w as i64 {
                continue;
            }
            let px = image[y as usize * w + x as usize] as f64;
            sy += px * (mask.dy[i] + r) as f64;
            sx += px * (mask.dx[i] + r) as f64;
            m += px;
        }
        if m <= 0.0 {
            return result;
        }
        let (ny, nx) = (sy / m, sx / m);
        let (oy, ox) = (ny - r as f64, nx - r as f64);
        result = Some(Refined {
            y: cy as f64 + oy,
            x: cx as f64 + ox,
            iy: cy,
            ix: cx,
        });
        if oy.abs() < SHIFT && ox.abs() < SHIFT {
            break;
        }
        if oy > SHIFT {
            cy += 1;
        } else if oy < -SHIFT {
            cy -= 1;
        }
        if ox > SHIFT {
            cx += 1;
        } else if ox < -SHIFT {
            cx -= 1;
        }
        if clamp {
            cy = cy.clamp(r, h as i64 - 1 - r);
            cx = cx.clamp(r, w as i64 - 1 - r);
        } else {
            cy = cy.clamp(0, h as i64 - 1);
            cx = cx.clamp(0, w as i64 - 1);
        }
    }
    result
}

/// The sub-pixel top of a local maximum at (`y`, `x`): a parabola through the 3 pixels along
/// each axis (offsets limited to ±0.5 px).
pub fn peak_parabola(image: &[f32], w: usize, h: usize, y: usize, x: usize) -> Refined {
    let at = |yy: usize, xx: usize| image[yy * w + xx] as f64;
    let c = at(y, x);
    let off = |a: f64, b: f64| {
        let den = a - 2.0 * c + b;
        if den < 0.0 {
            (0.5 * (a - b) / den).clamp(-0.5, 0.5)
        } else {
            0.0
        }
    };
    let oy = if y > 0 && y + 1 < h {
        off(at(y - 1, x), at(y + 1, x))
    } else {
        0.0
    };
    let ox = if x > 0 && x + 1 < w {
        off(at(y, x - 1), at(y, x + 1))
    } else {
        0.0
    };
    Refined {
        y: y as f64 + oy,
        x: x as f64 + ox,
        iy: y as i64,
        ix: x as i64,
    }
}

/// Radial-symmetry centre from the raw image in a square of half-side `half` px around the
/// start (pixels outside the frame are left out). `None` when the window has no gradient.
pub fn radial(raw: &[f32], w: usize, h: usize, start: (f64, f64), half: i64) -> Option<(f64, f64)> {
    let (y0, x0) = (start.0.round() as i64, start.1.round() as i64);
    let (ya, yb) = ((y0 - half).max(0), (y0 + half).min(h as i64 - 1));
    let (xa, xb) = ((x0 - half).max(0), (x0 + half).min(w as i64 - 1));
    let (ny, nx) = ((yb - ya) as usize, (xb - xa) as usize); // corners between pixels
    if ny < 3 || nx < 3 {
        return None;
    }
    let at = |y: i64, x: i64| raw[y as usize * w + x as usize] as f64;
    let mut gx = vec![0.0; ny * nx];
    let mut gy = vec![0.0; ny * nx];
    for j in 0..ny {
        for i in 0..nx {
            let (y, x) = (ya + j as i64, xa + i as i64);
            let (a, b, c, d) = (at(y, x), at(y, x + 1), at(y + 1, x), at(y + 1, x + 1));
            gx[j * nx + i] = 0.5 * ((b + d) - (a + c));
            gy[j * nx + i] = 0.5 * ((c + d) - (a + b));
        }
    }
    // 3×3 box smoothing of the gradient (as in the paper's code).
    let smooth = |g: &[f64]| {
        let mut out = vec![0.0; ny * nx];
        for j in 0..ny {
            for i in 0..nx {
                let (mut s, mut c) = (0.0, 0.0);
                for dj in -1i64..=1 {
                    for di in -1i64..=1 {
                        let (jj, ii) = (j as i64 + dj, i as i64 + di);
                        if jj >= 0 && ii >= 0 && jj < ny as i64 && ii < nx as i64 {
                            s += g[jj as usize * nx + ii as usize];
                            c += 1.0;
                        }
                    }
                }
                out[j * nx + i] = s / c;
            }
        }
        out
    };
    let (gx, gy) = (smooth(&gx), smooth(&gy));
    let (mut sw, mut cxm, mut cym) = (0.0, 0.0, 0.0);
    for j in 0..ny {
        for i in 0..nx {
            let m2 = gx[j * nx + i].powi(2) + gy[j * nx + i].powi(2);
            sw += m2;
            cxm += m2 * (xa as f64 + i as f64 + 0.5);
            cym += m2 * (ya as f64 + j as f64 + 0.5);
        }
    }
    if sw <= 0.0 {
        return None;
    }
    let (cxm, cym) = (cxm / sw, cym / sw);
    // Normal equations of Σ w ((c − p)·n)², n ⟂ gradient.
    let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for j in 0..ny {
        for i in 0..nx {
            let (gxv, gyv) = (gx[j * nx + i], gy[j * nx + i]);
            let m2 = gxv * gxv + gyv * gyv;
            if m2 <= 0.0 {
                continue;
            }
            let (px, py) = (xa as f64 + i as f64 + 0.5, ya as f64 + j as f64 + 0.5);
            let d = ((px - cxm).powi(2) + (py - cym).powi(2)).sqrt().max(1e-3);
            let wgt = m2 / d;
            let m = m2.sqrt();
            let (nxv, nyv) = (-gyv / m, gxv / m);
            a11 += wgt * nxv * nxv;
            a12 += wgt * nxv * nyv;
            a22 += wgt * nyv * nyv;
            let pn = px * nxv + py * nyv;
            b1 += wgt * nxv * pn;
            b2 += wgt * nyv * pn;
        }
    }
    let det = a11 * a22 - a12 * a12;
    if det.abs() < 1e-12 * (a11 * a22).max(1e-300) {
        return None;
    }
    let x = (a22 * b1 - a12 * b2) / det;
    let y = (a11 * b2 - a12 * b1) / det;
    Some((y, x))
}

/// Settings of the disk fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitSettings {
    /// Starting disk radius, px.
    pub radius: f64,
    /// Levenberg-Marquardt iterations (plain, then reweighted).
    pub iterations: usize,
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

#[inline]
fn logistic(u: f64) -> f64 {
    1.0 / (1.0 + (-u).exp())
}

/// Solves the symmetric positive system `a · x = b` (n ≤ 6) by Cholesky; `None` if singular.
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

/// Fits the soft-edged disk model around `start` (y, x) on the raw image; `neighbours` are the
/// other features' (y, x) nearby, whose Voronoi cells are left out. `None` when the fit fails
/// (too few pixels, singular system, or a centre that ran off by more than a radius).
pub fn fit(
    raw: &[f32],
    w: usize,
    h: usize,
    start: (f64, f64),
    neighbours: &[(f64, f64)],
    s: &FitSettings,
) -> Option<DiskFit> {
    let reach = s.radius + 2.5;
    let (y0, x0) = start;
    let (ya, yb) = (
        ((y0 - reach).floor() as i64).max(0),
        ((y0 + reach).ceil() as i64).min(h as i64 - 1),
    );
    let (xa, xb) = (
        ((x0 - reach).floor() as i64).max(0),
        ((x0 + reach).ceil() as i64).min(w as i64 - 1),
    );
    let mut px: Vec<(f64, f64, f64)> =
        Vec::with_capacity(((yb - ya + 1) * (xb - xa + 1)).max(0) as usize);
    for y in ya..=yb {
        for x in xa..=xb {
            let (fy, fx) = (y as f64, x as f64);
            let d2 = (fy - y0).powi(2) + (fx - x0).powi(2);
            if d2 > reach * reach {
                continue;
            }
            if neighbours
                .iter()
                .any(|&(ny, nx)| (fy - ny).powi(2) + (fx - nx).powi(2) < d2)
            {
                continue;
            }
            px.push((fy, fx, raw[y as usize * w + x as usize] as f64));
        }
    }
    if px.len() < 12 {
        return None;
    }
    // Start: background from the outer ring, disk level from the core.
    let (mut bs, mut bn, mut is, mut inn) = (0.0, 0.0, 0.0, 0.0);
    for &(y, x, v) in &px {
        let d = ((y - y0).powi(2) + (x - x0).powi(2)).sqrt();
        if d > s.radius + 1.0 {
            bs += v;
            bn += 1.0;
        } else if d < 0.6 * s.radius {
            is += v;
            inn += 1.0;
        }
    }
    let b0 = if bn > 0.0 { bs / bn } else { 0.0 };
    let i0 = if inn > 0.0 { is / inn } else { b0 + 1.0 };
    // p = [cx, cy, a, b, R, ln k]
    let mut p = [x0, y0, i0 - b0, b0, s.radius, (0.7f64).ln()];
    let mut weights = vec![1.0; px.len()];
    let mut lambda = 1e-3;
    let eval =
        |p: &[f64; 6], weights: &[f64], jtj: Option<(&mut [[f64; 6]; 6], &mut [f64; 6])>| -> f64 {
            let k = p[5].exp();
            let mut cost = 0.0;
            let mut acc = jtj;
            for (i, &(y, x, v)) in px.iter().enumerate() {
                let wi = weights[i];
                if wi == 0.0 {
                    continue;
                }
                let (dx, dy) = (x - p[0], y - p[1]);
                let rho = (dx * dx + dy * dy).sqrt().max(1e-9);
                let u = (p[4] - rho) / k;
                let sg = logistic(u);
                let model = p[3] + p[2] * sg;
                let res = v - model;
                cost += wi * res * res;
                if let Some((a, g)) = acc.as_mut() {
                    let ds = sg * (1.0 - sg);
                    let j = [
                        p[2] * ds / k * dx / rho,
                        p[2] * ds / k * dy / rho,
                        sg,
                        1.0,
                        p[2] * ds / k,
                        -p[2] * ds * u, // d/d(ln k)
                    ];
                    for r in 0..6 {
                        g[r] += wi * j[r] * res;
                        for c in 0..=r {
                            a[r][c] += wi * j[r] * j[c];
                        }
                    }
                }
            }
            cost
        };
    let total = s.iterations.max(2);
    let mut plain = total / 2;
    let mut last_step = f64::MAX;
    let mut robust_done = 0;
    for it in 0..total {
        // Converged: leave the plain stage early, and stop after two reweighted steps that
        // no longer move the centre.
        if it < plain && last_step < 0.02 {
            plain = it;
        }
        if it >= plain && robust_done >= 2 && last_step < 1e-3 {
            break;
        }
        if it >= plain {
            robust_done += 1;
            // Tukey biweight on the current residuals, scale from their median absolute value.
            let k = p[5].exp();
            let mut res: Vec<f64> = px
                .iter()
                .map(|&(y, x, v)| {
                    let rho = ((x - p[0]).powi(2) + (y - p[1]).powi(2)).sqrt();
                    v - (p[3] + p[2] * logistic((p[4] - rho) / k))
                })
                .collect();
            let mut abs: Vec<f64> = res.iter().map(|r| r.abs()).collect();
            let mid = abs.len() / 2;
            abs.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
            let sigma = (1.4826 * abs[mid]).max(1e-6 * p[2].abs().max(1.0));
            let c = 4.685 * sigma;
            for (wi, r) in weights.iter_mut().zip(res.iter_mut()) {
                let q = *r / c;
                *wi = if q.abs() < 1.0 {
                    (1.0 - q * q).powi(2)
                } else {
                    0.0
                };
            }
        }
        let mut a = [[0.0f64; 6]; 6];
        let mut g = [0.0f64; 6];
        let cost = eval(&p, &weights, Some((&mut a, &mut g)));
        for r in 0..6 {
            for c in r + 1..6 {
                a[r][c] = a[c][r];
            }
        }
        let mut improved = false;
        for _ in 0..6 {
            let mut d = a;
            for (r, row) in d.iter_mut().enumerate() {
                row[r] *= 1.0 + lambda;
                row[r] += 1e-12;
            }
            let Some(step) = solve_spd(&d, &g, 6) else {
                lambda *= 10.0;
                continue;
            };
            let mut q = p;
            for r in 0..6 {
                q[r] += step[r];
            }
            q[5] = q[5].clamp((0.15f64).ln(), (4.0f64).ln());
            let c2 = eval(&q, &weights, None);
            if c2 <= cost {
                last_step = step[0].abs().max(step[1].abs());
                p = q;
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
    let moved = ((p[0] - x0).powi(2) + (p[1] - y0).powi(2)).sqrt();
    if !p.iter().all(|v| v.is_finite()) || moved > s.radius.max(2.0) || p[4] <= 0.5 || p[2] <= 0.0 {
        return None;
    }
    Some(DiskFit {
        y: p[1],
        x: p[0],
        radius: p[4],
        amplitude: p[2],
        background: p[3],
        edge: p[5].exp(),
    })
}
