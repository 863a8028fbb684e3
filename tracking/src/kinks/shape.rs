//! The shape x(y) of a kink line through the centres that the ramp method finds strip by strip
//! (`--kink-method ramp`, its step 5).
//!
//! Why: kinks in a real layer are curved and move, and a straight line through the strips'
//! centres misses a wavy kink by its amplitude, while a polyline through the raw centres follows
//! the noise of each strip (a strip's fit may latch onto a grain). Here x(y) is a polynomial in
//! y whose degree is chosen by leave-one-out cross-validation over the strips (PRESS, the sum of
//! squared prediction errors of each strip from a fit to the others, exact for least squares
//! through the hat matrix): a curved shape is taken only where it predicts the held-out strips
//! clearly better than the straight line ([`CURVED_GAIN`]), so a straight kink stays straight.
//! One robust pass drops the strips farther than four robust standard deviations from the
//! chosen shape (at least a tolerance the caller gives) and chooses again.
//!
//! Degrees: at most [`MAX_DEGREE`], and at most (strips − 1)/2, so that every curved fit has
//! twice as many strips as coefficients. The variable is y scaled to [−1, 1] over the strips,
//! which keeps the normal equations well conditioned at these degrees.

/// Highest degree of x(y).
pub const MAX_DEGREE: usize = 5;

/// A higher degree is taken when its PRESS is below this fraction of the best lower degree's.
pub const CURVED_GAIN: f64 = 0.7;

/// A polynomial x(y).
#[derive(Debug, Clone, PartialEq)]
pub struct Shape {
    /// Its degree (1: a straight line).
    pub degree: usize,
    /// Coefficients of u⁰ … u^degree, u = (y − y0) / scale.
    coeffs: Vec<f64>,
    y0: f64,
    scale: f64,
}

impl Shape {
    /// x at row y (px). Beyond the first and last strip centres (half a strip at the frame's
    /// edges) x is held at its end value: a polynomial extrapolated runs away.
    pub fn at(&self, y: f64) -> f64 {
        let u = ((y - self.y0) / self.scale).clamp(-1.0, 1.0);
        self.coeffs.iter().rev().fold(0.0, |acc, c| acc * u + c)
    }
}

/// Solves the small symmetric system `a z = b` (row-major, n × n) by Gaussian elimination with
/// partial pivoting; `None` when it is singular.
fn solve(mut a: Vec<f64>, mut b: Vec<f64>, n: usize) -> Option<Vec<f64>> {
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for k in 0..n {
        let p = (k..n).max_by(|&i, &j| a[i * n + k].abs().total_cmp(&a[j * n + k].abs()))?;
        let pivot = a[p * n + k].abs();
        if pivot.is_nan() || pivot <= 1e-12 * scale {
            return None;
        }
        if p != k {
            for c in 0..n {
                a.swap(k * n + c, p * n + c);
            }
            b.swap(k, p);
        }
        for i in k + 1..n {
            let f = a[i * n + k] / a[k * n + k];
            for c in k..n {
                a[i * n + c] -= f * a[k * n + c];
            }
            b[i] -= f * b[k];
        }
    }
    let mut z = vec![0.0; n];
    for k in (0..n).rev() {
        let s: f64 = (k + 1..n).map(|c| a[k * n + c] * z[c]).sum();
        z[k] = (b[k] - s) / a[k * n + k];
    }
    Some(z)
}

/// The least-squares polynomial of `degree` through `pts` (y, x) and its PRESS; `None` when the
/// fit is singular or a point has all the leverage.
fn fit(pts: &[(f64, f64)], degree: usize, y0: f64, scale: f64) -> Option<(Shape, f64)> {
    let m = degree + 1;
    let basis = |y: f64| -> Vec<f64> {
        let u = (y - y0) / scale;
        (0..m)
            .scan(1.0, |p, _| {
                let v = *p;
                *p *= u;
                Some(v)
            })
            .collect()
    };
    let (mut ata, mut atb) = (vec![0.0; m * m], vec![0.0; m]);
    for &(y, x) in pts {
        let phi = basis(y);
        for i in 0..m {
            atb[i] += phi[i] * x;
            for j in 0..m {
                ata[i * m + j] += phi[i] * phi[j];
            }
        }
    }
    let coeffs = solve(ata.clone(), atb, m)?;
    let shape = Shape {
        degree,
        coeffs,
        y0,
        scale,
    };
    let mut press = 0.0;
    for &(y, x) in pts {
        let phi = basis(y);
        let z = solve(ata.clone(), phi.clone(), m)?;
        let h: f64 = phi.iter().zip(&z).map(|(a, b)| a * b).sum();
        if h.is_nan() || h >= 1.0 - 1e-9 {
            return None;
        }
        press += ((x - shape.at(y)) / (1.0 - h)).powi(2);
    }
    Some((shape, press))
}

/// The degree chosen by PRESS (see the module doc) and its fit.
fn choose_degree(pts: &[(f64, f64)]) -> Option<Shape> {
    let (lo, hi) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
    let (y0, scale) = (0.5 * (lo + hi), (0.5 * (hi - lo)).max(1e-9));
    let top = MAX_DEGREE.min(pts.len().saturating_sub(1) / 2).max(1);
    let (mut best, mut best_press) = fit(pts, 1, y0, scale)?;
    for d in 2..=top {
        if let Some((s, p)) = fit(pts, d, y0, scale)
            && p < CURVED_GAIN * best_press
        {
            (best, best_press) = (s, p);
        }
    }
    Some(best)
}

/// The shape through the strips' centres `pts` (y, x), px: at least three points; strips more
/// than four robust standard deviations (and more than `tol_px`) from the first choice are
/// dropped once and the degree chosen again.
pub fn kink_shape(pts: &[(f64, f64)], tol_px: f64) -> Option<Shape> {
    if pts.len() < 3 {
        return None;
    }
    let first = choose_degree(pts)?;
    let dev: Vec<f64> = pts.iter().map(|p| (p.1 - first.at(p.0)).abs()).collect();
    let mut sorted = dev.clone();
    sorted.sort_by(f64::total_cmp);
    let cut = (4.0 * 1.4826 * sorted[sorted.len() / 2]).max(tol_px);
    let kept: Vec<(f64, f64)> = pts
        .iter()
        .zip(&dev)
        .filter(|(_, d)| **d <= cut)
        .map(|(p, _)| *p)
        .collect();
    if kept.len() == pts.len() || kept.len() < 3 {
        return Some(first);
    }
    choose_degree(&kept).or(Some(first))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on a straight line with small noise: the line is chosen, and it is the line.
    #[test]
    fn a_straight_kink_stays_straight() {
        let pts: Vec<(f64, f64)> = (0..40)
            .map(|k| {
                let y = 10.0 + 20.0 * k as f64;
                (
                    y,
                    300.0 + 0.05 * y + 0.3 * ((k * 7919 % 13) as f64 / 6.0 - 1.0),
                )
            })
            .collect();
        let s = kink_shape(&pts, 2.0).unwrap();
        assert_eq!(s.degree, 1, "{s:?}");
        assert!((s.at(400.0) - 320.0).abs() < 0.2, "{}", s.at(400.0));
    }

    /// One period of a ±12 px sine over 800 px of strips with ±0.5 px noise and one strip 40 px
    /// off: a curved shape within 1.5 px of the sine everywhere (a polynomial of degree ≤ 5
    /// approximates one period of a sine to about 1 % of its amplitude), the outlier dropped.
    #[test]
    fn a_wavy_kink_is_followed_and_an_outlier_dropped() {
        let truth = |y: f64| 200.0 + 12.0 * (2.0 * std::f64::consts::PI * y / 800.0).sin();
        let mut pts: Vec<(f64, f64)> = (0..40)
            .map(|k| {
                let y = 10.0 + 20.0 * k as f64;
                (y, truth(y) + 0.5 * ((k * 7919 % 13) as f64 / 6.0 - 1.0))
            })
            .collect();
        pts[17].1 += 40.0;
        let s = kink_shape(&pts, 2.0).unwrap();
        assert!(s.degree >= 3, "{s:?}");
        let worst = (0..800)
            .map(|y| (s.at(y as f64) - truth(y as f64)).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1.5, "worst {worst}");
    }

    /// Too few strips for a curve: a line, as the ramp method always gave.
    #[test]
    fn three_strips_give_a_line() {
        let pts = [(10.0, 5.0), (30.0, 9.0), (50.0, 5.0)];
        assert_eq!(kink_shape(&pts, 1.0).unwrap().degree, 1);
    }
}
