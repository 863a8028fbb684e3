//! The optics and the sensor: a Gaussian point-spread function, optional vignetting, then
//! photo-electrons with Poisson shot noise, Gaussian read noise, gain and offset, clipped and
//! quantised to 8 or 16 bits.
//!
//! Units: radiance in the renderer's linear units (1 = full white), electrons (e⁻), counts
//! (ADU). The mean count of radiance I is `offset_adu + gain_adu_per_e · electrons_per_unit · I`;
//! its variance is `gain² · (electrons_per_unit · I + read_noise_e²)` (plus 1/12 from rounding).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::render::RenderError;
use crate::render::raster::Radiance;

/// Optics and sensor settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sensor {
    /// Standard deviation of the Gaussian PSF (px); 0 for none.
    pub psf_sigma_px: f64,
    /// Relative fall of light at the corners, (1 − v·ρ²) with ρ = 1 at a corner; 0 for none.
    pub vignetting: f64,
    /// Photo-electrons collected at radiance 1.
    pub electrons_per_unit: f64,
    /// Gaussian read noise (e⁻ rms); 0 for none.
    pub read_noise_e: f64,
    /// Counts per electron (ADU/e⁻).
    pub gain_adu_per_e: f64,
    /// Counts added to every pixel (ADU).
    pub offset_adu: f64,
    /// Bits per pixel of the output: 8 or 16.
    pub bits: u32,
    /// Whether shot noise is drawn (false: the mean count, for noiseless reference frames).
    pub shot_noise: bool,
}

impl Sensor {
    /// An 8-bit lab camera: a little blur, 4000 e⁻ at radiance 1, 5 e⁻ read noise, and a gain
    /// that puts the flat bronze layer (radiance ≈ 0.4 under a 20° light) near 170 of 255, so
    /// that glass highlights saturate as they do in the lab.
    pub fn lab_8bit() -> Self {
        Self {
            psf_sigma_px: 0.7,
            vignetting: 0.1,
            electrons_per_unit: 4000.0,
            read_noise_e: 5.0,
            gain_adu_per_e: 0.1,
            offset_adu: 4.0,
            bits: 8,
            shot_noise: true,
        }
    }

    /// Checks the settings, naming the first bad one.
    pub fn validate(&self) -> Result<(), RenderError> {
        let bad = |field: &str, value: f64, allowed: &str| {
            Err(RenderError::BadSensor(format!(
                "{field} = {value}: allowed {allowed}"
            )))
        };
        if !(self.psf_sigma_px.is_finite() && (0.0..=20.0).contains(&self.psf_sigma_px)) {
            return bad("psf_sigma_px", self.psf_sigma_px, "0…20");
        }
        if !(self.vignetting.is_finite() && (0.0..1.0).contains(&self.vignetting)) {
            return bad("vignetting", self.vignetting, "0 ≤ v < 1");
        }
        if !(self.electrons_per_unit.is_finite() && self.electrons_per_unit > 0.0) {
            return bad("electrons_per_unit", self.electrons_per_unit, "> 0");
        }
        if !(self.read_noise_e.is_finite() && self.read_noise_e >= 0.0) {
            return bad("read_noise_e", self.read_noise_e, "≥ 0");
        }
        if !(self.gain_adu_per_e.is_finite() && self.gain_adu_per_e > 0.0) {
            return bad("gain_adu_per_e", self.gain_adu_per_e, "> 0");
        }
        if !self.offset_adu.is_finite() {
            return bad("offset_adu", self.offset_adu, "a finite number");
        }
        if self.bits != 8 && self.bits != 16 {
            return bad("bits", f64::from(self.bits), "8 or 16");
        }
        Ok(())
    }

    /// The largest count (ADU).
    pub fn max_count(&self) -> f64 {
        f64::from((1u32 << self.bits) - 1)
    }
}

/// A quantised frame (row-major counts; ≤ 255 when 8-bit).
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Width (px).
    pub width: usize,
    /// Height (px).
    pub height: usize,
    /// Bits per pixel (8 or 16).
    pub bits: u32,
    /// Counts, row-major.
    pub data: Vec<u16>,
}

/// Separable Gaussian blur with kernel radius ⌈3σ⌉, edges clamped.
pub fn blur(img: &Radiance, sigma_px: f64) -> Radiance {
    if sigma_px <= 0.0 {
        return img.clone();
    }
    let rad = (3.0 * sigma_px).ceil() as isize;
    let kernel: Vec<f64> = (-rad..=rad)
        .map(|k| (-(k * k) as f64 / (2.0 * sigma_px * sigma_px)).exp())
        .collect();
    let total: f64 = kernel.iter().sum();
    let kernel: Vec<f64> = kernel.iter().map(|k| k / total).collect();
    let (w, h) = (img.width as isize, img.height as isize);
    let mut tmp = vec![0.0; img.data.len()];
    for r in 0..h {
        for c in 0..w {
            let mut s = 0.0;
            for (j, k) in kernel.iter().enumerate() {
                let cc = (c + j as isize - rad).clamp(0, w - 1);
                s += k * img.data[(r * w + cc) as usize];
            }
            tmp[(r * w + c) as usize] = s;
        }
    }
    let mut out = vec![0.0; img.data.len()];
    for r in 0..h {
        for c in 0..w {
            let mut s = 0.0;
            for (j, k) in kernel.iter().enumerate() {
                let rr = (r + j as isize - rad).clamp(0, h - 1);
                s += k * tmp[(rr * w + c) as usize];
            }
            out[(r * w + c) as usize] = s;
        }
    }
    Radiance {
        width: img.width,
        height: img.height,
        data: out,
    }
}

/// A standard normal deviate (Box–Muller).
pub fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// A Poisson deviate of mean `lambda`: Knuth's product method below 30, above it the normal
/// approximation N(λ, λ) rounded (its mean and variance are λ to within 1/12).
pub fn poisson(rng: &mut ChaCha8Rng, lambda: f64) -> f64 {
    if lambda <= 0.0 {
        return 0.0;
    }
    if lambda < 30.0 {
        let limit = (-lambda).exp();
        let (mut k, mut p) = (0.0, 1.0);
        loop {
            p *= rng.random::<f64>();
            if p <= limit {
                return k;
            }
            k += 1.0;
        }
    }
    (lambda + lambda.sqrt() * normal(rng)).round().max(0.0)
}

/// Exposes a radiance image: blur, vignetting, electrons, noise, gain, offset, quantisation.
/// `seed` drives this frame's noise alone (one stream per frame: frames are independent of the
/// order and thread they are made in).
pub fn expose(img: &Radiance, sensor: &Sensor, seed: u64) -> Frame {
    let blurred = blur(img, sensor.psf_sigma_px);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (w, h) = (img.width, img.height);
    let (xc, yc) = ((w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0);
    let corner2 = (xc * xc + yc * yc).max(1e-12);
    let max = sensor.max_count();
    let mut data = Vec::with_capacity(w * h);
    for r in 0..h {
        for c in 0..w {
            let mut i = blurred.data[r * w + c].max(0.0);
            if sensor.vignetting > 0.0 {
                let rho2 = ((c as f64 - xc).powi(2) + (r as f64 - yc).powi(2)) / corner2;
                i *= 1.0 - sensor.vignetting * rho2;
            }
            let mean_e = sensor.electrons_per_unit * i;
            let mut e = if sensor.shot_noise {
                poisson(&mut rng, mean_e)
            } else {
                mean_e
            };
            if sensor.read_noise_e > 0.0 {
                e += sensor.read_noise_e * normal(&mut rng);
            }
            let adu = (sensor.offset_adu + sensor.gain_adu_per_e * e)
                .round()
                .clamp(0.0, max);
            data.push(adu as u16);
        }
    }
    Frame {
        width: w,
        height: h,
        bits: sensor.bits,
        data,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The counts of a flat field have the mean and variance the settings promise.
    #[test]
    fn noise_statistics_match_the_settings() {
        for (level, read) in [(0.5, 5.0), (0.003, 3.0), (0.8, 0.0)] {
            let sensor = Sensor {
                psf_sigma_px: 0.0,
                vignetting: 0.0,
                electrons_per_unit: 4000.0,
                read_noise_e: read,
                gain_adu_per_e: 4.0,
                offset_adu: 100.0,
                bits: 16,
                shot_noise: true,
            };
            let img = Radiance {
                width: 200,
                height: 150,
                data: vec![level; 30_000],
            };
            let f = expose(&img, &sensor, 42);
            let n = f.data.len() as f64;
            let mean = f.data.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
            let var = f
                .data
                .iter()
                .map(|&v| (f64::from(v) - mean).powi(2))
                .sum::<f64>()
                / (n - 1.0);
            let e = 4000.0 * level;
            let want_mean = 100.0 + 4.0 * e;
            let want_var = 16.0 * (e + read * read) + 1.0 / 12.0;
            // 30,000 samples: the mean to 4 standard errors, the variance to 4 × √(2/n) ≈ 3.3 %.
            assert!(
                (mean - want_mean).abs() < 4.0 * (want_var / n).sqrt(),
                "mean {mean} vs {want_mean}"
            );
            assert!(
                (var / want_var - 1.0).abs() < 0.033,
                "variance {var} vs {want_var} at level {level}"
            );
        }
    }

    #[test]
    fn blur_keeps_the_sum_and_frames_are_reproducible() {
        let mut data = vec![0.0; 31 * 21];
        data[10 * 31 + 15] = 1.0;
        let img = Radiance {
            width: 31,
            height: 21,
            data,
        };
        let b = blur(&img, 1.5);
        assert!((b.data.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let s = Sensor::lab_8bit();
        assert_eq!(expose(&img, &s, 9), expose(&img, &s, 9));
        assert_ne!(expose(&b, &s, 9), expose(&b, &s, 10));
        assert!(
            Sensor {
                bits: 12,
                ..Sensor::lab_8bit()
            }
            .validate()
            .is_err()
        );
    }
}
