//! The bronze layer of a kinematic scene, synthesised anew for each frame: a top layer of small
//! grains on a jittered triangular lattice, kept with a probability (the fill) that is high on
//! the landed domain and lower on the domain in flight (the dilated, looser layer), over a full
//! layer one grain lower that shows through the gaps (darker: occluded). Across the kink the
//! surface height and the fill change smoothly (a tanh over the kink's width).
//!
//! Units: m. Species 0 is bronze.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::kinematic::kink::KinkLine;
use crate::render::Spheres;

/// The look of the two f/2 domains at the strobe phase.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domains {
    /// Small-grain diameter σ (m).
    pub sigma_m: f64,
    /// Layer depth (m) (for camera.toml and the analysis).
    pub depth_m: f64,
    /// Fill of the top layer on the landed (solidified) domain (0…1).
    pub fill_landed: f64,
    /// Fill of the top layer on the domain in flight (0…1).
    pub fill_flight: f64,
    /// Height of the flying domain's surface above the landed one at the strobe (m).
    pub flight_height_m: f64,
    /// Width of the transition across the kink (m).
    pub kink_width_m: f64,
}

/// Which side of the kink is landed: `parity` 0 → the side x < x_k, 1 → x > x_k.
pub fn landed_weight(x_m: f64, x_kink_m: f64, width_m: f64, parity: u8) -> f64 {
    let s = ((x_m - x_kink_m) / width_m.max(1e-12)).tanh();
    let left = 0.5 * (1.0 - s);
    if parity == 0 { left } else { 1.0 - left }
}

/// Surface height (m) above the landed surface at (x, y).
pub fn surface_height(d: &Domains, kink: &KinkLine, (x, y, t): (f64, f64, f64), parity: u8) -> f64 {
    let w = landed_weight(x, kink.x_at(y, t), d.kink_width_m, parity);
    (1.0 - w) * d.flight_height_m
}

/// Small grains for one frame over [0, lx] × [0, ly] (ids from 0; species 0).
pub fn synthesise(
    d: &Domains,
    kink: &KinkLine,
    (lx, ly, t): (f64, f64, f64),
    parity: u8,
    rng: &mut ChaCha8Rng,
) -> Spheres {
    let s = d.sigma_m;
    let row_dy = s * 3f64.sqrt() / 2.0;
    let mut out = Spheres::default();
    let mut id = 0u64;
    for level in 0..2 {
        let mut row = 0usize;
        let mut y = 0.25 * s;
        while y < ly + s {
            let mut x =
                if row % 2 == 0 { 0.0 } else { 0.5 * s } + if level == 1 { 0.25 * s } else { 0.0 };
            while x < lx + s {
                let jx = x + 0.12 * s * (rng.random::<f64>() - 0.5) * 2.0;
                let jy = y + 0.12 * s * (rng.random::<f64>() - 0.5) * 2.0;
                let w = landed_weight(jx, kink.x_at(jy, t), d.kink_width_m, parity);
                let fill = w * d.fill_landed + (1.0 - w) * d.fill_flight;
                let keep = rng.random::<f64>();
                let h = surface_height(d, kink, (jx, jy, t), parity);
                let z = h - level as f64 * 0.8 * s + 0.05 * s * (rng.random::<f64>() - 0.5);
                let radius = 0.5 * s * (1.0 + 0.04 * (rng.random::<f64>() - 0.5));
                if level == 1 || keep < fill {
                    out.push(id, 0, [jx, jy, z], radius);
                }
                id += 1;
                x += s;
            }
            y += row_dy;
            row += 1;
        }
    }
    out
}
