//! The least-squares fit of a few sinusoidal lines and an offset to one window of samples:
//! x(t) ≈ c + Σ_k [a_k sin(ω_k t) + b_k cos(ω_k t)], t the recording's own time, so that the
//! phases of all windows share one origin. Exact for any number of samples in the window (no
//! spectral leakage to correct, no window function), which a DFT bin is only for whole periods.

/// The angular frequencies of the lines, in the order the fit returns them.
pub type Omegas<const K: usize> = [f64; K];

/// One fitted line: x = amplitude · sin(ωt + phase).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    /// Amplitude (the recording's unit).
    pub amplitude: f64,
    /// Phase (rad), in (−π, π].
    pub phase_rad: f64,
}

impl Line {
    /// The line of the coefficients of sin (`a`) and cos (`b`).
    pub fn of(a: f64, b: f64) -> Self {
        Self {
            amplitude: a.hypot(b),
            phase_rad: b.atan2(a),
        }
    }
}

/// A window's fit: the lines, the offset and what is left.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowFit<const K: usize> {
    /// The lines, in the order of the frequencies asked for.
    pub lines: [Line; K],
    /// The constant offset c.
    pub offset: f64,
    /// RMS of the residual (the recording's unit).
    pub residual_rms: f64,
    /// Variance of the samples about their mean.
    pub variance: f64,
    /// Samples in the window.
    pub samples: usize,
}

/// Fits `lines` and an offset to `x`, whose first sample is at `t0_s` and which is sampled
/// every `dt_s`. `None` when the normal equations are singular (a window shorter than the
/// lines can tell apart).
pub fn fit_window<const K: usize>(
    x: &[f64],
    t0_s: f64,
    dt_s: f64,
    omegas: &Omegas<K>,
) -> Option<WindowFit<K>> {
    let n = 2 * K + 1;
    // Normal equations M β = r over the basis [1, sin ω_0 t, cos ω_0 t, …].
    let mut m = vec![0.0; n * n];
    let mut r = vec![0.0; n];
    // sin/cos by rotation from the window's start (exact to ~1e-13 over 10⁵ samples).
    let mut sc: Vec<(f64, f64)> = omegas.iter().map(|w| (w * t0_s).sin_cos()).collect();
    let rot: Vec<(f64, f64)> = omegas.iter().map(|w| (w * dt_s).sin_cos()).collect();
    let mut basis = vec![0.0; n];
    let (mut sum, mut sum2) = (0.0, 0.0);
    for &v in x {
        basis[0] = 1.0;
        for (k, &(s, c)) in sc.iter().enumerate() {
            basis[1 + 2 * k] = s;
            basis[2 + 2 * k] = c;
        }
        for i in 0..n {
            let bi = basis[i];
            r[i] += bi * v;
            for j in i..n {
                m[i * n + j] += bi * basis[j];
            }
        }
        sum += v;
        sum2 += v * v;
        for ((s, c), &(sd, cd)) in sc.iter_mut().zip(&rot) {
            let (s0, c0) = (*s, *c);
            *s = s0 * cd + c0 * sd;
            *c = c0 * cd - s0 * sd;
        }
    }
    for i in 0..n {
        for j in 0..i {
            m[i * n + j] = m[j * n + i];
        }
    }
    let beta = solve(&mut m.clone(), &r, n)?;
    let len = x.len() as f64;
    let rss = (sum2 - beta.iter().zip(&r).map(|(b, r)| b * r).sum::<f64>()).max(0.0);
    let mean = sum / len;
    let lines = std::array::from_fn(|k| Line::of(beta[1 + 2 * k], beta[2 + 2 * k]));
    Some(WindowFit {
        lines,
        offset: beta[0],
        residual_rms: (rss / len).sqrt(),
        variance: (sum2 / len - mean * mean).max(0.0),
        samples: x.len(),
    })
}

/// Solves the symmetric positive system `m x = r` (n × n, row-major) by Cholesky; `None` when
/// it is not positive definite to working precision.
fn solve(m: &mut [f64], r: &[f64], n: usize) -> Option<Vec<f64>> {
    let scale = (0..n).map(|i| m[i * n + i]).fold(0.0_f64, f64::max);
    for j in 0..n {
        let mut d = m[j * n + j];
        for k in 0..j {
            d -= m[j * n + k] * m[j * n + k];
        }
        if d.is_nan() || d <= 1e-12 * scale {
            return None;
        }
        let d = d.sqrt();
        m[j * n + j] = d;
        for i in j + 1..n {
            let mut s = m[i * n + j];
            for k in 0..j {
                s -= m[i * n + k] * m[j * n + k];
            }
            m[i * n + j] = s / d;
        }
    }
    let mut y = vec![0.0; n];
    for i in 0..n {
        let mut s = r[i];
        for k in 0..i {
            s -= m[i * n + k] * y[k];
        }
        y[i] = s / m[i * n + i];
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let mut s = y[i];
        for k in i + 1..n {
            s -= m[k * n + i] * x[k];
        }
        x[i] = s / m[i * n + i];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn recovers_lines_offset_and_noise_free_residual_on_a_partial_period() {
        // 60 Hz and 30 Hz, 1000.3 samples a second: no whole number of periods in the window.
        let (rate, f) = (1000.3, 60.0);
        let w = [PI * f, 2.0 * PI * f];
        let t0 = 12.345;
        let x: Vec<f64> = (0..517)
            .map(|n| {
                let t = t0 + n as f64 / rate;
                0.2 + 1.5 * (w[1] * t + 0.7).sin() + 0.01 * (w[0] * t - 2.0).sin()
            })
            .collect();
        let fit = fit_window(&x, t0, 1.0 / rate, &w).unwrap();
        assert!((fit.lines[1].amplitude - 1.5).abs() < 1e-10);
        assert!((fit.lines[1].phase_rad - 0.7).abs() < 1e-10);
        assert!((fit.lines[0].amplitude - 0.01).abs() < 1e-10);
        assert!((fit.lines[0].phase_rad + 2.0).abs() < 1e-8);
        assert!((fit.offset - 0.2).abs() < 1e-10);
        assert!(fit.residual_rms < 1e-6);
    }

    #[test]
    fn a_window_too_short_to_tell_the_lines_apart_is_refused() {
        let w = [1.0, 1.0 + 1e-9];
        let x = vec![1.0; 50];
        assert!(fit_window(&x, 0.0, 0.01, &w).is_none());
    }
}
