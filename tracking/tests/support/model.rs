//! A second, independent frame model for testing the tracker's automatic parameters: written
//! from scratch, sharing no code with `kinkseg_tracking::synth` nor `sim::render`, and drawing
//! what neither draws: an illumination gradient with vignetting, a defocus PSF (a pillbox), motion
//! blur, JPEG-like 8 × 8 block-DCT quantisation, a layer textured by many small bright grains (a
//! random field), dark large grains (optionally each with a small specular highlight), rafts of
//! touching grains, and a curved, moving kink drawn as a brightness step with a bright or dark
//! band along it.
//!
//! Units: px and frames; x = column, y = row down, origin at the centre of pixel (0, 0). Counts
//! are 8-bit (0–255) or 16-bit (0–65535). The truth is each grain's centre at mid-exposure.
#![allow(dead_code)]

use kinkseg_tracking::Frame;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha12Rng;

/// What to draw.
#[derive(Debug, Clone)]
pub struct Model {
    /// Frame size, px.
    pub width: usize,
    pub height: usize,
    /// Large-grain diameter, px.
    pub diameter: f64,
    /// Number of large grains (isolated ones, or raft members with `rafts`).
    pub grains: usize,
    /// Group the grains into rafts of 7 touching grains (a hexagon around one).
    pub rafts: bool,
    /// A specular spot on each grain (glass), counts above the layer.
    pub highlight: f64,
    /// Layer brightness, 8-bit counts.
    pub layer: f64,
    /// How much darker a large grain is than the layer, counts.
    pub contrast: f64,
    /// Peak brightness of the layer's small grains, counts.
    pub texture: f64,
    /// Small grains per px² of layer.
    pub texture_density: f64,
    /// Gaussian read noise, counts.
    pub noise: f64,
    /// Motion blur: grains drift this many px during the exposure.
    pub blur_px: f64,
    /// Pillbox defocus radius, px.
    pub defocus_px: f64,
    /// JPEG-like quantisation step of the DC coefficient (0: none).
    pub jpeg_q: f64,
    /// 16-bit counts (values × 257).
    pub sixteen_bit: bool,
    /// Kink: step in counts across it, and the band's brightness (+ bright, − dark).
    pub kink_step: f64,
    pub kink_band: f64,
    /// How fast the kink moves, px a frame.
    pub kink_speed: f64,
    /// An f/2 layer strobed once a period: the step's sign alternates from frame to frame (the
    /// two domains land in alternate periods) and the layer's small grains are drawn anew in
    /// every frame (the texture changes from period to period); the band does not alternate.
    pub f2_domains: bool,
    pub seed: u64,
}

/// A frame and its truth: (x, y) of every grain centre inside the frame, px.
pub struct Truth {
    pub frame: Frame,
    pub grains: Vec<(f64, f64)>,
    /// Each of `grains`' index among the placed grains (the same grain in every frame).
    pub ids: Vec<usize>,
}

impl Model {
    /// The sparse case: 18 px grains, 36 isolated, on a 400 × 320 px textured layer.
    pub fn sparse(seed: u64) -> Model {
        Model {
            width: 400,
            height: 320,
            diameter: 17.0,
            grains: 36,
            rafts: false,
            highlight: 0.0,
            layer: 150.0,
            contrast: 90.0,
            texture: 40.0,
            texture_density: 0.05,
            noise: 3.0,
            blur_px: 2.0,
            defocus_px: 1.5,
            jpeg_q: 6.0,
            sixteen_bit: false,
            kink_step: 20.0,
            kink_band: 25.0,
            kink_speed: 3.0,
            f2_domains: false,
            seed,
        }
    }
    /// Noise 3 × sparse, half the contrast.
    pub fn noisy(seed: u64) -> Model {
        Model {
            noise: 9.0,
            contrast: 45.0,
            ..Model::sparse(seed)
        }
    }
    /// Rafts of 7 touching grains (35 grains in 5 rafts).
    pub fn rafts(seed: u64) -> Model {
        Model {
            grains: 35,
            rafts: true,
            ..Model::sparse(seed)
        }
    }
    /// Glass grains: a bright specular spot on each, brighter than the layer.
    pub fn glass(seed: u64) -> Model {
        Model {
            highlight: 160.0,
            kink_band: -25.0,
            ..Model::sparse(seed)
        }
    }
    /// The sparse case in 16-bit counts.
    pub fn sixteen(seed: u64) -> Model {
        Model {
            sixteen_bit: true,
            ..Model::sparse(seed)
        }
    }
    /// No large grains: texture, kink, optics only.
    pub fn empty(seed: u64) -> Model {
        Model {
            grains: 0,
            ..Model::sparse(seed)
        }
    }

    /// The sparse case as an f/2 layer strobed once a period (`f2_domains`), the kink moving
    /// 0.25 px a frame.
    pub fn f2(seed: u64) -> Model {
        Model {
            f2_domains: true,
            kink_speed: 0.25,
            ..Model::sparse(seed)
        }
    }

    /// The five cases the tracker is held to, with their seeds: sparse, noisy, rafts, glass
    /// highlights and 16-bit.
    pub fn cases() -> Vec<(&'static str, Model)> {
        vec![
            ("sparse", Model::sparse(1)),
            ("noisy", Model::noisy(2)),
            ("rafts", Model::rafts(3)),
            ("glass", Model::glass(4)),
            ("16-bit", Model::sixteen(5)),
        ]
    }

    /// Grain centres at frame 0 and their velocities, px/frame.
    fn place(&self, rng: &mut ChaCha12Rng) -> Vec<(f64, f64, f64, f64)> {
        let d = self.diameter;
        let (w, h) = (self.width as f64, self.height as f64);
        let mut out: Vec<(f64, f64, f64, f64)> = Vec::new();
        let free = |out: &[(f64, f64, f64, f64)], x: f64, y: f64, gap: f64| {
            out.iter()
                .all(|g| (g.0 - x).powi(2) + (g.1 - y).powi(2) >= gap * gap)
        };
        let mut tries = 0;
        while out.len() < self.grains && tries < 100_000 {
            tries += 1;
            let x = rng.random_range(0.6 * d..w - 0.6 * d);
            let y = rng.random_range(0.6 * d..h - 0.6 * d);
            let (vx, vy) = (rng.random_range(-1.5..1.5), rng.random_range(-1.5..1.5));
            if self.rafts {
                let mut members = vec![(x, y)];
                for k in 0..6 {
                    let a = k as f64 * std::f64::consts::FRAC_PI_3 + 0.2;
                    // Touching: centres one diameter apart.
                    members.push((x + d * a.cos(), y + d * a.sin()));
                }
                let inside = members.iter().all(|&(mx, my)| {
                    mx > 0.6 * d && my > 0.6 * d && mx < w - 0.6 * d && my < h - 0.6 * d
                });
                if inside && members.iter().all(|&(mx, my)| free(&out, mx, my, 1.6 * d)) {
                    out.extend(members.into_iter().map(|(mx, my)| (mx, my, vx, vy)));
                }
            } else if free(&out, x, y, 1.8 * d) {
                out.push((x, y, vx, vy));
            }
        }
        out.truncate(self.grains);
        out
    }

    /// The true kink line at frame `t` (fractional: the mean position over a window): x (px) at
    /// row `y`, a curved line (±12 px) moving `kink_speed` px a frame.
    pub fn kink_x(&self, t: f64, y: f64) -> f64 {
        let (wf, hf) = (self.width as f64, self.height as f64);
        0.45 * wf + self.kink_speed * t + 12.0 * (2.0 * std::f64::consts::PI * y / hf).sin()
    }

    /// Renders `frames` frames with their truth.
    pub fn render(&self, frames: usize) -> Vec<Truth> {
        let mut rng = ChaCha12Rng::seed_from_u64(self.seed);
        let placed = self.place(&mut rng);
        // The layer's small bright grains: a fixed random field (they barely move in a few frames).
        let texture = self.texture_field(&self.small_grains(&mut rng));
        (0..frames)
            .map(|t| {
                let texture = if self.f2_domains && t > 0 {
                    &self.texture_field(&self.small_grains(&mut rng))
                } else {
                    &texture
                };
                self.frame(t, &placed, texture, &mut rng)
            })
            .collect()
    }

    /// The layer's small bright grains: (x, y, radius, peak), px and counts.
    fn small_grains(&self, rng: &mut ChaCha12Rng) -> Vec<(f64, f64, f64, f64)> {
        let n_small = (self.texture_density * (self.width * self.height) as f64) as usize;
        (0..n_small)
            .map(|_| {
                (
                    rng.random_range(-2.0..self.width as f64 + 2.0),
                    rng.random_range(-2.0..self.height as f64 + 2.0),
                    rng.random_range(0.9..1.8),
                    rng.random_range(0.3..1.0) * self.texture,
                )
            })
            .collect()
    }

    fn texture_field(&self, small: &[(f64, f64, f64, f64)]) -> Vec<f64> {
        let (w, h) = (self.width, self.height);
        let mut f = vec![0.0f64; w * h];
        for &(cx, cy, r, a) in small {
            let reach = (2.5 * r).ceil() as i64;
            for y in (cy as i64 - reach).max(0)..=(cy as i64 + reach).min(h as i64 - 1) {
                for x in (cx as i64 - reach).max(0)..=(cx as i64 + reach).min(w as i64 - 1) {
                    let q = ((x as f64 - cx).powi(2) + (y as f64 - cy).powi(2)) / (r * r);
                    // A bright small grain: a rounded cap, saturating where grains overlap.
                    let v = a * (1.0 - q).max(0.0).sqrt();
                    let c = &mut f[y as usize * w + x as usize];
                    *c = c.max(v);
                }
            }
        }
        f
    }

    fn frame(
        &self,
        t: usize,
        placed: &[(f64, f64, f64, f64)],
        texture: &[f64],
        rng: &mut ChaCha12Rng,
    ) -> Truth {
        let (w, h) = (self.width, self.height);
        let (wf, hf) = (w as f64, h as f64);
        let r = 0.5 * self.diameter;
        let kink_x = |y: f64| self.kink_x(t as f64, y);
        let parity = if self.f2_domains && t % 2 == 1 {
            -1.0
        } else {
            1.0
        };
        let mut img = vec![0.0f64; w * h];
        for y in 0..h {
            for x in 0..w {
                let dx = x as f64 - kink_x(y as f64);
                let step = parity * if dx < 0.0 { 0.5 } else { -0.5 } * self.kink_step;
                let band = self.kink_band * (-(dx / 4.0).powi(2)).exp();
                img[y * w + x] = self.layer + step + band + texture[y * w + x];
            }
        }
        // Grains at mid-exposure and their blur, sampled 4 × 4 per pixel over 5 exposure steps.
        let now: Vec<(f64, f64, f64, f64)> = placed
            .iter()
            .map(|&(x, y, vx, vy)| (x + vx * t as f64, y + vy * t as f64, vx, vy))
            .collect();
        for &(gx, gy, vx, vy) in &now {
            let speed = (vx * vx + vy * vy).sqrt().max(1e-9);
            let (ux, uy) = (vx / speed * self.blur_px, vy / speed * self.blur_px);
            let reach = (r + self.blur_px + 2.0).ceil() as i64;
            for y in (gy as i64 - reach).max(0)..=(gy as i64 + reach).min(h as i64 - 1) {
                for x in (gx as i64 - reach).max(0)..=(gx as i64 + reach).min(w as i64 - 1) {
                    let (mut cover, mut spot) = (0.0, 0.0);
                    for s in 0..5 {
                        let f = s as f64 / 4.0 - 0.5;
                        let (cx, cy) = (gx + f * ux, gy + f * uy);
                        for sy in 0..4 {
                            for sx in 0..4 {
                                let px = x as f64 + (sx as f64 + 0.5) / 4.0 - 0.5;
                                let py = y as f64 + (sy as f64 + 0.5) / 4.0 - 0.5;
                                if (px - cx).powi(2) + (py - cy).powi(2) <= r * r {
                                    cover += 1.0;
                                }
                            }
                        }
                        // The highlight: up and left of the centre, 0.3 R off, σ = 0.12 d.
                        let (hx, hy) = (cx - 0.3 * r, cy - 0.3 * r);
                        let s2 = (0.12 * self.diameter).powi(2);
                        spot += (-((x as f64 - hx).powi(2) + (y as f64 - hy).powi(2)) / (2.0 * s2))
                            .exp();
                    }
                    cover /= 80.0;
                    spot /= 5.0;
                    let i = y as usize * w + x as usize;
                    // A dark grain with a faint rim light, hiding the layer where it covers it.
                    let grain = self.layer - self.contrast;
                    img[i] = img[i] * (1.0 - cover) + grain * cover + self.highlight * spot * cover;
                }
            }
        }
        // Illumination: a left-to-right gradient of ±12 % and vignetting of 25 % at the corners.
        let rmax2 = 0.25 * (wf * wf + hf * hf);
        for y in 0..h {
            for x in 0..w {
                let gx = 1.0 + 0.12 * (2.0 * x as f64 / wf - 1.0);
                let r2 = (x as f64 - 0.5 * wf).powi(2) + (y as f64 - 0.5 * hf).powi(2);
                img[y * w + x] *= gx * (1.0 - 0.25 * r2 / rmax2);
            }
        }
        let mut img = pillbox(&img, w, h, self.defocus_px);
        for v in &mut img {
            let u1: f64 = rng.random::<f64>().max(1e-12);
            let u2: f64 = rng.random();
            *v += self.noise * (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos();
        }
        if self.jpeg_q > 0.0 {
            block_dct_quantise(&mut img, w, h, self.jpeg_q);
        }
        let (scale, max) = if self.sixteen_bit {
            (257.0, 65535.0)
        } else {
            (1.0, 255.0)
        };
        let pixels: Vec<f32> = img
            .iter()
            .map(|&v| (v * scale).round().clamp(0.0, max) as f32)
            .collect();
        let inside = |g: &(f64, f64, f64, f64)| {
            g.0 >= -0.5 && g.1 >= -0.5 && g.0 <= wf - 0.5 && g.1 <= hf - 0.5
        };
        let (ids, grains) = now
            .iter()
            .enumerate()
            .filter(|(_, g)| inside(g))
            .map(|(k, g)| (k, (g.0, g.1)))
            .unzip();
        Truth {
            frame: Frame::new(t, w, h, max as f32, pixels),
            grains,
            ids,
        }
    }
}

/// Defocus: convolution with a normalised disk of `radius` px (edges clamped).
fn pillbox(img: &[f64], w: usize, h: usize, radius: f64) -> Vec<f64> {
    if radius <= 0.0 {
        return img.to_vec();
    }
    let k = radius.ceil() as i64;
    let taps: Vec<(i64, i64)> = (-k..=k)
        .flat_map(|dy| (-k..=k).map(move |dx| (dy, dx)))
        .filter(|&(dy, dx)| ((dy * dy + dx * dx) as f64) <= radius * radius)
        .collect();
    let n = taps.len() as f64;
    let mut out = vec![0.0; w * h];
    for y in 0..h as i64 {
        for x in 0..w as i64 {
            let s: f64 = taps
                .iter()
                .map(|&(dy, dx)| {
                    let (yy, xx) = (
                        (y + dy).clamp(0, h as i64 - 1),
                        (x + dx).clamp(0, w as i64 - 1),
                    );
                    img[yy as usize * w + xx as usize]
                })
                .sum();
            out[y as usize * w + x as usize] = s / n;
        }
    }
    out
}

/// JPEG-like artefacts: each 8 × 8 block's DCT coefficients rounded to steps q·(1 + u + v).
fn block_dct_quantise(img: &mut [f64], w: usize, h: usize, q: f64) {
    let c = |k: usize| {
        if k == 0 {
            (1.0f64 / 8.0).sqrt()
        } else {
            (2.0f64 / 8.0).sqrt()
        }
    };
    let basis =
        |k: usize, n: usize| (std::f64::consts::PI * (2 * n + 1) as f64 * k as f64 / 16.0).cos();
    for by in (0..h.saturating_sub(7)).step_by(8) {
        for bx in (0..w.saturating_sub(7)).step_by(8) {
            let mut coef = [[0.0f64; 8]; 8];
            for (u, row) in coef.iter_mut().enumerate() {
                for (v, cv) in row.iter_mut().enumerate() {
                    let mut s = 0.0;
                    for y in 0..8 {
                        for x in 0..8 {
                            s += img[(by + y) * w + bx + x] * basis(u, y) * basis(v, x);
                        }
                    }
                    let step = q * (1.0 + u as f64 + v as f64);
                    *cv = (c(u) * c(v) * s / step).round() * step;
                }
            }
            for y in 0..8 {
                for x in 0..8 {
                    let mut s = 0.0;
                    for (u, row) in coef.iter().enumerate() {
                        for (v, cv) in row.iter().enumerate() {
                            s += c(u) * c(v) * cv * basis(u, y) * basis(v, x);
                        }
                    }
                    img[(by + y) * w + bx + x] = s;
                }
            }
        }
    }
}

/// Precision and recall of `found` (x, y) against `truth` within `reach` px, one-to-one
/// (greedy by distance).
pub fn score(found: &[(f64, f64)], truth: &[(f64, f64)], reach: f64) -> (f64, f64) {
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (i, f) in found.iter().enumerate() {
        for (j, t) in truth.iter().enumerate() {
            let d = ((f.0 - t.0).powi(2) + (f.1 - t.1).powi(2)).sqrt();
            if d <= reach {
                pairs.push((d, i, j));
            }
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (mut uf, mut ut) = (vec![false; found.len()], vec![false; truth.len()]);
    let mut m = 0usize;
    for (_, i, j) in pairs {
        if !uf[i] && !ut[j] {
            uf[i] = true;
            ut[j] = true;
            m += 1;
        }
    }
    let p = if found.is_empty() {
        1.0
    } else {
        m as f64 / found.len() as f64
    };
    let r = if truth.is_empty() {
        1.0
    } else {
        m as f64 / truth.len() as f64
    };
    (p, r)
}
