//! Refine (stage 3 of locate): sub-pixel centres from integer starting pixels. Three methods
//! (the third in its own module):
//!
//! - [`centroid`]: trackpy's iterative centre of brightness on the preprocessed image (move the
//!   mask by one pixel while the centroid is more than 0.6 px off, up to `max_iterations`);
//!   compatible with `trackpy.locate` to rounding.
//! - [`radial`]: radial symmetry (Parthasarathy, Nat. Methods 9, 724 (2012)): the point
//!   closest, in weighted least squares, to every line through a pixel corner along the local
//!   brightness gradient; weights |∇I|² over the distance to the gradient centroid.
//! - [`super::disk_fit::fit`]: robust least squares of a soft-edged disk on the raw counts,
//!   neighbours' Voronoi cells left out.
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
