//! The statistics every analysis shares, written once: mean ± standard error, the median, one
//! least-squares straight line (weighted by 1/σ² or, without σ, with its error from the
//! residuals) and one weighted sine law.

use serde::{Deserialize, Serialize};

/// A value and its standard error (NaN: not available).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// The value.
    #[serde(deserialize_with = "crate::nan::de")]
    pub value: f64,
    /// Its standard error.
    #[serde(deserialize_with = "crate::nan::de")]
    pub err: f64,
}

impl Estimate {
    /// Neither value nor error.
    pub const NAN: Self = Self {
        value: f64::NAN,
        err: f64::NAN,
    };

    /// Both scaled by `k` (a unit change).
    pub fn scaled(self, k: f64) -> Self {
        Self {
            value: self.value * k,
            err: self.err * k,
        }
    }
}

/// Mean and standard error (NaN error below two values; both NaN for none).
pub fn mean_se(v: &[f64]) -> Estimate {
    let n = v.len() as f64;
    if v.is_empty() {
        return Estimate::NAN;
    }
    let m = v.iter().sum::<f64>() / n;
    if v.len() < 2 {
        return Estimate {
            value: m,
            err: f64::NAN,
        };
    }
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    Estimate {
        value: m,
        err: (var / n).sqrt(),
    }
}

/// The median (the upper one of an even count); NaN for none.
pub fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// A least-squares straight line y = slope·x + intercept.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LineFit {
    /// Slope.
    pub slope: f64,
    /// Its standard error.
    pub slope_err: f64,
    /// Intercept.
    pub intercept: f64,
    /// Its standard error.
    pub intercept_err: f64,
    /// Covariance of slope and intercept.
    pub cov: f64,
    /// χ² = Σ w (y − line)² (w = 1 without σ: the residual sum of squares).
    pub chi2: f64,
    /// Degrees of freedom, n − 2.
    pub dof: usize,
}

/// The least-squares line through (x, y), in centred sums (mean x, mean y, then the deviations,
/// which keeps the rounding small far from the origin).
///
/// - With `sigma` (standard errors, w = 1/σ²): the weighted fit, its errors from the weights;
///   None below two points or when the x barely vary (Σw(x − x̄)² ≤ 10⁻¹² Σw x²).
/// - Without: every point weighs 1 and the errors come from the residuals,
///   σ_slope² = RSS / (n − 2) / Σ(x − x̄)²; None below three points or for one distinct x.
pub fn fit_line(x: &[f64], y: &[f64], sigma: Option<&[f64]>) -> Option<LineFit> {
    let n = x.len();
    debug_assert_eq!(n, y.len());
    match sigma {
        None => {
            if n < 3 {
                return None;
            }
            let nf = n as f64;
            let (mx, my) = (x.iter().sum::<f64>() / nf, y.iter().sum::<f64>() / nf);
            let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
            let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
            if sxx == 0.0 {
                return None;
            }
            let slope = sxy / sxx;
            let rss: f64 = x
                .iter()
                .zip(y)
                .map(|(a, b)| (b - my - slope * (a - mx)).powi(2))
                .sum();
            let s2 = rss / (nf - 2.0);
            Some(LineFit {
                slope,
                slope_err: (s2 / sxx).sqrt(),
                intercept: my - slope * mx,
                intercept_err: (s2 * (1.0 / nf + mx * mx / sxx)).sqrt(),
                cov: -s2 * mx / sxx,
                chi2: rss,
                dof: n - 2,
            })
        }
        Some(s) => {
            debug_assert_eq!(n, s.len());
            if n < 2 {
                return None;
            }
            let w: Vec<f64> = s.iter().map(|s| 1.0 / (s * s)).collect();
            let sw: f64 = w.iter().sum();
            let mx = w.iter().zip(x).map(|(w, x)| w * x).sum::<f64>() / sw;
            let my = w.iter().zip(y).map(|(w, y)| w * y).sum::<f64>() / sw;
            let sxx: f64 = (0..n).map(|i| w[i] * (x[i] - mx).powi(2)).sum();
            let sxy: f64 = (0..n).map(|i| w[i] * (x[i] - mx) * (y[i] - my)).sum();
            let raw: f64 = (0..n).map(|i| w[i] * x[i] * x[i]).sum();
            if !(sxx.is_finite() && sxx > 1e-12 * raw) {
                return None;
            }
            let slope = sxy / sxx;
            let intercept = my - slope * mx;
            let chi2 = (0..n)
                .map(|i| ((y[i] - slope * x[i] - intercept) / s[i]).powi(2))
                .sum();
            Some(LineFit {
                slope,
                slope_err: (1.0 / sxx).sqrt(),
                intercept,
                intercept_err: (1.0 / sw + mx * mx / sxx).sqrt(),
                cov: -mx / sxx,
                chi2,
                dof: n - 2,
            })
        }
    }
}

/// The steering law v(Δφ) = v₀ + v₁ sin(Δφ − φ₀), fitted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SineLaw {
    /// v₀ (the rows' unit).
    pub v0: f64,
    /// v₁.
    pub v1: f64,
    /// φ₀ (rad, in [0, 2π)).
    pub phi0_rad: f64,
    /// Standard error of v₀ (scaled by √(χ²/dof) when that exceeds 1).
    pub v0_err: f64,
    /// Standard error of v₁.
    pub v1_err: f64,
    /// Standard error of φ₀ (rad).
    pub phi0_err_rad: f64,
    /// χ² per degree of freedom.
    pub chi2_per_dof: f64,
}

/// The law v(Δφ) = v₀ + a sin Δφ + b cos Δφ = v₀ + v₁ sin(Δφ − φ₀) by weighted least squares
/// over rows (Δφ rad, v, σ_v), weights 1/σ²; None below four rows or for a singular system.
pub fn fit_sine_law(rows: &[(f64, f64, f64)]) -> Option<SineLaw> {
    if rows.len() < 4 {
        return None;
    }
    // Normal equations of the 3-parameter linear model.
    let mut m = [[0.0f64; 3]; 3];
    let mut r = [0.0f64; 3];
    for &(phi, v, e) in rows {
        let w = 1.0 / (e * e).max(1e-300);
        let g = [1.0, phi.sin(), phi.cos()];
        for i in 0..3 {
            r[i] += w * g[i] * v;
            for j in 0..3 {
                m[i][j] += w * g[i] * g[j];
            }
        }
    }
    let inv = invert3(m)?;
    let p: Vec<f64> = (0..3)
        .map(|i| (0..3).map(|j| inv[i][j] * r[j]).sum())
        .collect();
    let chi2: f64 = rows
        .iter()
        .map(|&(phi, v, e)| ((v - p[0] - p[1] * phi.sin() - p[2] * phi.cos()) / e).powi(2))
        .sum();
    let dof = (rows.len() - 3) as f64;
    let scale = (chi2 / dof).max(1.0);
    let (a, b) = (p[1], p[2]);
    let v1 = a.hypot(b);
    // sin(Δφ − φ₀) = sin Δφ cos φ₀ − cos Δφ sin φ₀: a = v₁ cos φ₀, b = −v₁ sin φ₀.
    let phi0 = (-b).atan2(a).rem_euclid(std::f64::consts::TAU);
    let (caa, cbb, cab) = (inv[1][1] * scale, inv[2][2] * scale, inv[1][2] * scale);
    let v1_err = ((a * a * caa + b * b * cbb + 2.0 * a * b * cab) / (v1 * v1).max(1e-300)).sqrt();
    let phi0_err =
        ((b * b * caa + a * a * cbb - 2.0 * a * b * cab) / (v1 * v1).powi(2).max(1e-300)).sqrt();
    Some(SineLaw {
        v0: p[0],
        v1,
        phi0_rad: phi0,
        v0_err: (inv[0][0] * scale).sqrt(),
        v1_err,
        phi0_err_rad: phi0_err,
        chi2_per_dof: chi2 / dof.max(1.0),
    })
}

fn invert3(m: [[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    if det.abs() < 1e-300 {
        return None;
    }
    let c = |i: usize, j: usize| {
        let (r0, r1) = ((i + 1) % 3, (i + 2) % 3);
        let (c0, c1) = ((j + 1) % 3, (j + 2) % 3);
        m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0]
    };
    let mut inv = [[0.0; 3]; 3];
    for (i, row) in inv.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = c(j, i) / det;
        }
    }
    Some(inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_se_and_median_of_known_values() {
        let e = mean_se(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(e.value, 2.5);
        // sample variance 5/3, SE = √(5/3 / 4)
        assert!((e.err - (5.0f64 / 12.0).sqrt()).abs() < 1e-15);
        assert!(mean_se(&[1.0]).err.is_nan());
        assert!(mean_se(&[]).value.is_nan());
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 3.0);
        assert!(median(&[]).is_nan());
    }

    /// y = 2x + 1 with alternating ±0.1: slope and intercept within the noise's reach, a
    /// positive residual error; the weighted fit with equal σ gives the same line, its slope
    /// error σ/√Σ(x − x̄)² from σ alone.
    #[test]
    fn the_line_fit_recovers_a_line_weighted_or_not() {
        let x: Vec<f64> = (0..10).map(f64::from).collect();
        let y: Vec<f64> = x
            .iter()
            .enumerate()
            .map(|(i, v)| 2.0 * v + 1.0 + if i % 2 == 0 { 0.1 } else { -0.1 })
            .collect();
        let u = fit_line(&x, &y, None).unwrap();
        assert!((u.slope - 2.0).abs() < 0.02, "{}", u.slope);
        assert!((u.intercept - 1.0).abs() < 0.1, "{}", u.intercept);
        assert!(u.slope_err > 0.0 && u.slope_err < 0.02);
        let s = vec![0.1; 10];
        let w = fit_line(&x, &y, Some(&s)).unwrap();
        assert!((w.slope - u.slope).abs() < 1e-12);
        assert!((w.intercept - u.intercept).abs() < 1e-12);
        // Weighted errors come from σ alone: σ_slope = σ / √Σ(x − x̄)².
        let sxx: f64 = x.iter().map(|v| (v - 4.5f64).powi(2)).sum();
        assert!((w.slope_err - 0.1 / sxx.sqrt()).abs() < 1e-12);
        assert!(fit_line(&x[..2], &y[..2], None).is_none());
        assert!(fit_line(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0], None).is_none());
        assert!(fit_line(&[1.0, 1.0], &[1.0, 2.0], Some(&[0.1, 0.1])).is_none());
    }

    #[test]
    fn the_sine_law_is_recovered() {
        let rows: Vec<(f64, f64, f64)> = (0..8)
            .map(|k| {
                let phi = k as f64 * std::f64::consts::TAU / 8.0;
                (phi, 0.1 + 2.0 * (phi - 1.0).sin(), 0.05)
            })
            .collect();
        let law = fit_sine_law(&rows).unwrap();
        assert!((law.v0 - 0.1).abs() < 1e-9);
        assert!((law.v1 - 2.0).abs() < 1e-9);
        assert!((law.phi0_rad - 1.0).abs() < 1e-9);
        assert!(fit_sine_law(&rows[..3]).is_none());
    }
}
