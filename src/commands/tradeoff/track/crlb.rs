//! The Cramér–Rao lower bound on a grain's position, from the noiseless image of the grain.
//!
//! Model: the frame is μ(x₀, y₀) + n, with μ the noiseless mean image (counts, ADU) of a grain
//! centred at (x₀, y₀) on a known background, and n independent Gaussian noise of the same
//! standard deviation s in every pixel (additive white Gaussian noise). The Fisher information
//! of (x₀, y₀) is then F = (1/s²) Σ_pixels ∇μ ∇μᵀ, with ∇μ = (∂μ/∂x₀, ∂μ/∂y₀), and any unbiased
//! estimator has cov(x̂, ŷ) ≥ F⁻¹; for x₀ alone var(x̂) ≥ s² / Σ (∂μ/∂x₀)². We take the
//! derivatives by central differences of two noiseless renders with the grain moved by ±h
//! ([`derivative`]), which keeps everything the renderer does (the anti-aliased edge, shading,
//! the highlight, blur, clipping at full scale) in μ. The bound on the mean squared 2-D error
//! is the trace of F⁻¹ ([`Fisher::crlb_sq`]).
//!
//! Rounding to integer counts adds a variance of 1/12 ADU², which the study adds to s²; clipped
//! pixels carry no derivative and so no information, as they should. Units: px and ADU.

/// Σ over pixels of the outer product of ∇μ (ADU²/px²): the Fisher information times s².
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Fisher {
    /// Σ (∂μ/∂x₀)².
    pub xx: f64,
    /// Σ (∂μ/∂y₀)².
    pub yy: f64,
    /// Σ (∂μ/∂x₀)(∂μ/∂y₀).
    pub xy: f64,
}

impl Fisher {
    /// The bound on var(x̂) (px²) for noise of variance `s2` (ADU²), x₀ alone unknown:
    /// s² / Σ (∂μ/∂x₀)².
    pub fn crlb_x_alone(&self, s2: f64) -> f64 {
        s2 / self.xx
    }

    /// The bound on E[(x̂ − x₀)² + (ŷ − y₀)²] (px²) for noise of variance `s2` (ADU²), both
    /// coordinates unknown: s² · trace(F⁻¹) = s² (Σxx + Σyy) / (Σxx Σyy − Σxy²).
    pub fn crlb_sq(&self, s2: f64) -> f64 {
        let det = self.xx * self.yy - self.xy * self.xy;
        if det <= 0.0 {
            return f64::INFINITY;
        }
        s2 * (self.xx + self.yy) / det
    }
}

/// ∂μ/∂p by central differences: (μ(p + h) − μ(p − h)) / 2h, pixel by pixel.
pub fn derivative(plus: &[f64], minus: &[f64], h: f64) -> Vec<f64> {
    plus.iter()
        .zip(minus)
        .map(|(p, m)| (p - m) / (2.0 * h))
        .collect()
}

/// The sums of [`Fisher`] over the pixels within `radius` px of (`cx`, `cy`) of row-major
/// derivative images `dx`, `dy` of width `width`.
pub fn fisher(dx: &[f64], dy: &[f64], width: usize, (cx, cy): (f64, f64), radius: f64) -> Fisher {
    let height = dx.len() / width.max(1);
    let c0 = (cx - radius).floor().max(0.0) as usize;
    let c1 = ((cx + radius).ceil() as usize).min(width.saturating_sub(1));
    let r0 = (cy - radius).floor().max(0.0) as usize;
    let r1 = ((cy + radius).ceil() as usize).min(height.saturating_sub(1));
    let mut f = Fisher::default();
    for r in r0..=r1 {
        for c in c0..=c1 {
            if (c as f64 - cx).powi(2) + (r as f64 - cy).powi(2) > radius * radius {
                continue;
            }
            let (a, b) = (dx[r * width + c], dy[r * width + c]);
            f.xx += a * a;
            f.yy += b * b;
            f.xy += a * b;
        }
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// A normal deviate (Box–Muller), for the Monte Carlo check.
    fn normal(rng: &mut ChaCha8Rng) -> f64 {
        use rand::RngExt;
        let u1: f64 = 1.0 - rng.random::<f64>();
        let u2: f64 = rng.random::<f64>();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }

    fn image(w: usize, h: usize, f: impl Fn(f64, f64) -> f64) -> Vec<f64> {
        (0..w * h)
            .map(|i| f((i % w) as f64, (i / w) as f64))
            .collect()
    }

    fn spot(a: f64, width: f64, (x0, y0): (f64, f64)) -> impl Fn(f64, f64) -> f64 {
        move |c, r| a * (-((c - x0).powi(2) + (r - y0).powi(2)) / (2.0 * width * width)).exp()
    }

    /// By hand: a ramp μ = g (c − x₀) over a 10 × 5 image has ∂μ/∂x₀ = −g in each of the
    /// N = 50 pixels, so var(x̂) ≥ s² / (N g²) = 1 / (50 · 4) = 0.005 px² for g = 2, s = 1;
    /// μ does not depend on y₀, so the 2-D bound is infinite.
    #[test]
    fn ramp_bound_is_s2_over_n_g2() {
        let (g, h) = (2.0, 0.01);
        let ramp = |x0: f64| image(10, 5, move |c, _| g * (c - x0));
        let dx = derivative(&ramp(3.0 + h), &ramp(3.0 - h), h);
        let dy = vec![0.0; dx.len()];
        let f = fisher(&dx, &dy, 10, (4.5, 2.0), 100.0);
        assert!((f.xx - 200.0).abs() < 1e-9, "{f:?}");
        assert!((f.crlb_x_alone(1.0) - 0.005).abs() < 1e-12);
        assert!(f.crlb_sq(1.0).is_infinite());
    }

    /// By hand: for a Gaussian spot A exp(−r²/2w²), Σ (∂μ/∂x₀)² ≈ ∫∫ A² u²/w⁴ e^{−(u²+v²)/w²}
    /// du dv = A² (√π w³/2)(√π w)/w⁴ = π A²/2, so var(x̂) ≥ 2 s²/(π A²) for each axis and the
    /// 2-D bound is twice that. On a unit grid with w = 2 px the sum equals the integral to
    /// far better than 0.1 % (Poisson summation: the error is of order e^{−π²w²}).
    #[test]
    fn gaussian_spot_bound_is_2s2_over_pi_a2() {
        let (a, w, s, h) = (100.0, 2.0, 3.0, 1e-4);
        let at = |x0: f64, y0: f64| image(41, 37, spot(a, w, (x0, y0)));
        let (x0, y0) = (20.3, 17.6);
        let dx = derivative(&at(x0 + h, y0), &at(x0 - h, y0), h);
        let dy = derivative(&at(x0, y0 + h), &at(x0, y0 - h), h);
        let f = fisher(&dx, &dy, 41, (x0, y0), 12.0);
        let want = 2.0 * s * s / (std::f64::consts::PI * a * a);
        assert!((f.crlb_x_alone(s * s) / want - 1.0).abs() < 1e-3, "{f:?}");
        assert!(f.xy.abs() < 1e-6 * f.xx, "symmetric spot: no cross term");
        assert!((f.crlb_sq(s * s) / (2.0 * want) - 1.0).abs() < 1e-3);
    }

    /// The bound is reached: least squares on a known Gaussian spot (x₀ unknown, Gauss–Newton)
    /// is efficient at high signal to noise, so over 2,000 noisy frames var(x̂) matches
    /// 2 s²/(π A²). The sample variance of 2,000 draws has a relative standard error of
    /// √(2/2000) = 3.2 %; the tolerance is 12 % (nearly 4 standard errors).
    #[test]
    fn least_squares_on_a_spot_reaches_the_bound() {
        let (a, w, s) = (100.0, 2.0, 5.0);
        let (x0, y0) = (15.4, 14.8);
        let truth = image(31, 29, spot(a, w, (x0, y0)));
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let trials = 2000;
        let mut est = Vec::with_capacity(trials);
        for _ in 0..trials {
            let data: Vec<f64> = truth.iter().map(|m| m + s * normal(&mut rng)).collect();
            let mut x = x0 + 0.3;
            for _ in 0..6 {
                let (mut num, mut den) = (0.0, 0.0);
                for (i, d) in data.iter().enumerate() {
                    let (c, r) = ((i % 31) as f64, (i / 31) as f64);
                    let m = spot(a, w, (x, y0))(c, r);
                    let j = m * (c - x) / (w * w); // ∂μ/∂x₀
                    num += j * (d - m);
                    den += j * j;
                }
                x += num / den;
            }
            est.push(x);
        }
        let mean = est.iter().sum::<f64>() / trials as f64;
        let var = est.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (trials as f64 - 1.0);
        let want = 2.0 * s * s / (std::f64::consts::PI * a * a);
        assert!(
            (mean - x0).abs() < 4.0 * (want / trials as f64).sqrt(),
            "bias {mean}"
        );
        assert!((var / want - 1.0).abs() < 0.12, "var {var} vs bound {want}");
    }
}
