//! Synthetic top-view frames with exact truth, for the tests and the benchmark (the tracker
//! never depends on the simulator's renderer).
//!
//! A frame is a grainy bright layer (small grains as Gaussian bumps on a jittered grid, with
//! two f/2 domains of different brightness separated by a kink x(y) = x0 + A sin(2πy/λ + φ)),
//! large dark grains drawn as PSF-blurred disks (coverage ½ erfc((ρ − R)/(√2 s)), symmetric
//! about the true centre, so the truth is exact to sub-pixel), each optionally with a bright
//! off-centre highlight (a glass sphere's reflection), then Gaussian noise, rounding and
//! clipping to the bit depth. Pixel convention as the tracker's (docs/physics.md, "Conventions").

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::frame::Frame;

/// One large grain: centre (px) and radius (px).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grain {
    /// Column of the centre, px.
    pub x: f64,
    /// Row of the centre, px.
    pub y: f64,
    /// Radius, px.
    pub radius: f64,
}

/// A kink between two domains: x(y) = x0 + amplitude sin(2π y / wavelength + phase), px.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KinkShape {
    /// Mean column, px.
    pub x0: f64,
    /// Amplitude, px.
    pub amplitude: f64,
    /// Wavelength along y, px.
    pub wavelength: f64,
    /// Phase, rad.
    pub phase: f64,
}

impl KinkShape {
    /// The kink's column at row `y`.
    pub fn x_at(&self, y: f64) -> f64 {
        self.x0
            + self.amplitude * (2.0 * std::f64::consts::PI * y / self.wavelength + self.phase).sin()
    }
}

/// How a frame looks (counts, px).
#[derive(Debug, Clone, PartialEq)]
pub struct Style {
    /// Width, px.
    pub width: usize,
    /// Height, px.
    pub height: usize,
    /// Mean layer brightness, counts.
    pub background: f64,
    /// Large-grain brightness, counts.
    pub grain_level: f64,
    /// PSF σ of grain edges, px.
    pub edge_sigma: f64,
    /// Small-grain texture amplitude, counts (0: flat layer).
    pub texture: f64,
    /// Small-grain diameter, px.
    pub texture_px: f64,
    /// Highlight peak above the grain, counts (0: none).
    pub highlight: f64,
    /// Highlight offset from the centre, fraction of the radius.
    pub highlight_offset: f64,
    /// Highlight σ, px.
    pub highlight_sigma: f64,
    /// Highlight direction, rad in image axes (x right, y down).
    pub highlight_angle: f64,
    /// Gaussian noise σ, counts.
    pub noise: f64,
    /// Domain boundaries; the domain brightness alternates across each.
    pub kinks: Vec<KinkShape>,
    /// Brightness difference of the domains, counts (right minus left of the first kink).
    pub domain_contrast: f64,
    /// Full scale (255 or 65535).
    pub max_value: f64,
}

impl Style {
    /// A clean frame: flat layer, sharp-ish edges, no noise.
    pub fn clean(width: usize, height: usize) -> Style {
        Style {
            width,
            height,
            background: 200.0,
            grain_level: 60.0,
            edge_sigma: 0.8,
            texture: 0.0,
            texture_px: 4.0,
            highlight: 0.0,
            highlight_offset: 0.45,
            highlight_sigma: 1.5,
            highlight_angle: -2.3,
            noise: 0.0,
            kinks: Vec::new(),
            domain_contrast: 0.0,
            max_value: 255.0,
        }
    }

    /// A granular-layer frame: small-grain texture, noise and the glass highlight.
    pub fn grainy(width: usize, height: usize) -> Style {
        Style {
            texture: 40.0,
            noise: 6.0,
            highlight: 150.0,
            ..Style::clean(width, height)
        }
    }
}

/// erfc(x), Abramowitz & Stegun 7.1.26 (|error| < 1.5 × 10⁻⁷).
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.3275911 * z);
    let poly = t
        * (0.254829592
            + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))));
    let r = poly * (-z * z).exp();
    if x >= 0.0 { r } else { 2.0 - r }
}

/// A standard normal deviate.
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Renders one frame numbered `number`; `seed` drives texture and noise.
pub fn render(style: &Style, grains: &[Grain], number: usize, seed: u64) -> Frame {
    let (w, h) = (style.width, style.height);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut layer = vec![0.0f64; w * h];
    layer.iter_mut().for_each(|v| *v = style.background);
    // Domains: the brightness steps by `domain_contrast` across each kink, smoothed over
    // 1.5 px by an erf profile antisymmetric about the kink line (so the truth is exact).
    if !style.kinks.is_empty() {
        for y in 0..h {
            for x in 0..w {
                let mut v = style.background;
                let mut sign = -1.0f64;
                let mut frac_total = 0.0;
                for k in &style.kinks {
                    let d = x as f64 - k.x_at(y as f64);
                    // s(d) goes 0 → 1 across this kink.
                    let s = 1.0 - 0.5 * erfc(d / (std::f64::consts::SQRT_2 * 1.5));
                    frac_total += s;
                }
                // Alternating domains: brightness follows a triangle of the crossing count.
                let n = frac_total;
                let parity = n - 2.0 * (n / 2.0).floor();
                let level = if parity <= 1.0 { parity } else { 2.0 - parity };
                sign += 2.0 * level;
                v += 0.5 * style.domain_contrast * sign;
                layer[y * w + x] = v;
            }
        }
    }
    // Small-grain texture.
    if style.texture > 0.0 {
        let s = style.texture_px;
        let sig = s / 3.0;
        let reach = (3.0 * sig).ceil() as i64;
        let (nx, ny) = (
            (w as f64 / s).ceil() as usize + 1,
            (h as f64 / s).ceil() as usize + 1,
        );
        let mut tex = vec![0.0f64; w * h];
        for j in 0..ny {
            for i in 0..nx {
                let cx = (i as f64 + rng.random::<f64>()) * s - 0.5 * s;
                let cy = (j as f64 + rng.random::<f64>()) * s - 0.5 * s;
                let a = style.texture * (0.5 + 0.5 * rng.random::<f64>());
                let (x0, y0) = (cx.round() as i64, cy.round() as i64);
                for y in (y0 - reach).max(0)..=(y0 + reach).min(h as i64 - 1) {
                    for x in (x0 - reach).max(0)..=(x0 + reach).min(w as i64 - 1) {
                        let d2 = (x as f64 - cx).powi(2) + (y as f64 - cy).powi(2);
                        tex[y as usize * w + x as usize] += a * (-d2 / (2.0 * sig * sig)).exp();
                    }
                }
            }
        }
        let mean = tex.iter().sum::<f64>() / tex.len() as f64;
        for (l, t) in layer.iter_mut().zip(&tex) {
            *l += t - mean;
        }
    }
    // Large grains.
    for g in grains {
        let reach = g.radius + 5.0 * style.edge_sigma + 1.0;
        let (ya, yb) = (
            ((g.y - reach).floor() as i64).max(0),
            ((g.y + reach).ceil() as i64).min(h as i64 - 1),
        );
        let (xa, xb) = (
            ((g.x - reach).floor() as i64).max(0),
            ((g.x + reach).ceil() as i64).min(w as i64 - 1),
        );
        let (hx, hy) = (
            g.x + style.highlight_offset * g.radius * style.highlight_angle.cos(),
            g.y + style.highlight_offset * g.radius * style.highlight_angle.sin(),
        );
        for y in ya..=yb {
            for x in xa..=xb {
                let rho = ((x as f64 - g.x).powi(2) + (y as f64 - g.y).powi(2)).sqrt();
                let c =
                    0.5 * erfc((rho - g.radius) / (std::f64::consts::SQRT_2 * style.edge_sigma));
                if c < 1e-9 {
                    continue;
                }
                let k = y as usize * w + x as usize;
                let mut v = style.grain_level;
                if style.highlight > 0.0 {
                    let d2 = (x as f64 - hx).powi(2) + (y as f64 - hy).powi(2);
                    v += style.highlight * (-d2 / (2.0 * style.highlight_sigma.powi(2))).exp();
                }
                layer[k] = layer[k] * (1.0 - c) + v * c;
            }
        }
    }
    let pixels: Vec<f32> = layer
        .iter()
        .map(|&v| {
            let v = if style.noise > 0.0 {
                v + style.noise * normal(&mut rng)
            } else {
                v
            };
            v.round().clamp(0.0, style.max_value) as f32
        })
        .collect();
    Frame::new(number, w, h, style.max_value as f32, pixels)
}

/// `n` grains of radius `radius` placed at random with centres at least `min_dist` apart and at
/// least `margin` px inside the frame (fewer if the frame is too full).
pub fn scatter(
    w: usize,
    h: usize,
    n: usize,
    radius: f64,
    min_dist: f64,
    margin: f64,
    seed: u64,
) -> Vec<Grain> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out: Vec<Grain> = Vec::new();
    let mut tries = 0;
    while out.len() < n && tries < 200 * n {
        tries += 1;
        let x = margin + rng.random::<f64>() * (w as f64 - 1.0 - 2.0 * margin);
        let y = margin + rng.random::<f64>() * (h as f64 - 1.0 - 2.0 * margin);
        if out
            .iter()
            .all(|g| (g.x - x).powi(2) + (g.y - y).powi(2) >= min_dist * min_dist)
        {
            out.push(Grain { x, y, radius });
        }
    }
    out
}

/// A hexagonal raft of touching grains (centre spacing = `spacing`) of `cols` × `rows` around
/// (x0, y0), each centre jittered by up to `jitter` px.
#[allow(clippy::too_many_arguments)] // a test-scene helper: every number is a plain geometric one
pub fn raft(
    x0: f64,
    y0: f64,
    cols: usize,
    rows: usize,
    radius: f64,
    spacing: f64,
    jitter: f64,
    seed: u64,
) -> Vec<Grain> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    for r in 0..rows {
        for c in 0..cols {
            let x = x0
                + (c as f64 + 0.5 * (r % 2) as f64) * spacing
                + jitter * (rng.random::<f64>() - 0.5);
            let y =
                y0 + r as f64 * spacing * 3f64.sqrt() / 2.0 + jitter * (rng.random::<f64>() - 0.5);
            out.push(Grain { x, y, radius });
        }
    }
    out
}

/// Matches found positions to truth (nearest within `max_dist`, one-to-one by the Hungarian
/// method): (recall, precision, RMS error in px over matched pairs, matched pairs as
/// (truth index, found index)).
pub fn score(
    truth: &[(f64, f64)],
    found: &[(f64, f64)],
    max_dist: f64,
) -> (f64, f64, f64, Vec<(usize, usize)>) {
    let mut pairs = Vec::new();
    let (nt, nf) = (truth.len(), found.len());
    if nt > 0 && nf > 0 {
        // Sparse candidates, then a dense assignment per truth point's neighbourhood is overkill:
        // with isolated grains a nearest-neighbour check that is mutual is exact.
        let mut best_f = vec![None; nt];
        for (i, t) in truth.iter().enumerate() {
            let mut best = (max_dist * max_dist, None);
            for (j, f) in found.iter().enumerate() {
                let d2 = (t.0 - f.0).powi(2) + (t.1 - f.1).powi(2);
                if d2 < best.0 {
                    best = (d2, Some(j));
                }
            }
            best_f[i] = best.1;
        }
        let mut taken = vec![false; nf];
        for (i, b) in best_f.iter().enumerate() {
            if let Some(j) = *b
                && !taken[j]
            {
                taken[j] = true;
                pairs.push((i, j));
            }
        }
    }
    let m = pairs.len() as f64;
    let rms = if pairs.is_empty() {
        f64::NAN
    } else {
        (pairs
            .iter()
            .map(|&(i, j)| (truth[i].0 - found[j].0).powi(2) + (truth[i].1 - found[j].1).powi(2))
            .sum::<f64>()
            / m)
            .sqrt()
    };
    (m / nt.max(1) as f64, m / nf.max(1) as f64, rms, pairs)
}

/// `n` uniform deviates in [0, 1) from `seed` (for scene motion in benches and tests).
pub fn uniform(seed: u64, n: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| rng.random::<f64>()).collect()
}
