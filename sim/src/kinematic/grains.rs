//! Large grains of a kinematic scene: far from the kink they diffuse; inside the trapping zone
//! they drift towards the kink line; at the kink they pack into a raft of touching grains
//! without overlap; a kink faster than the leak speed leaves them behind.
//!
//! Units: m, s. One call of [`advance`] moves every grain over one frame interval.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::kinematic::kink::KinkLine;
use crate::render::sensor::normal;

/// How large grains move.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Motion {
    /// Diffusion coefficient far from the kink (m²/s).
    pub diffusion_m2_s: f64,
    /// Half-width of the trapping zone about the kink line (m).
    pub zone_half_width_m: f64,
    /// Speed of the drift towards the kink inside the zone (m/s).
    pub drift_m_s: f64,
    /// Fastest kink that trapped grains keep up with (m/s).
    pub leak_speed_m_s: f64,
    /// Diffusion inside the zone relative to far away (0…1).
    pub zone_diffusion_factor: f64,
}

/// Positions of the large grains (m) and their diameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Grains {
    /// x (m).
    pub x: Vec<f64>,
    /// y (m).
    pub y: Vec<f64>,
    /// Diameter (m).
    pub diameter_m: f64,
}

/// The box the grains live in: walls at 0 and lx, 0 and ly (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Width along x (m).
    pub lx_m: f64,
    /// Width along y (m).
    pub ly_m: f64,
}

/// Places `count` grains uniformly without overlap (random sequential addition).
pub fn place(
    count: usize,
    diameter_m: f64,
    bounds: Bounds,
    rng: &mut ChaCha8Rng,
) -> Option<Grains> {
    let r = diameter_m / 2.0;
    let mut g = Grains {
        x: Vec::with_capacity(count),
        y: Vec::with_capacity(count),
        diameter_m,
    };
    let mut tries = 0usize;
    while g.x.len() < count {
        tries += 1;
        if tries > 10_000 * (count + 1) {
            return None;
        }
        let x = r + rng.random::<f64>() * (bounds.lx_m - 2.0 * r);
        let y = r + rng.random::<f64>() * (bounds.ly_m - 2.0 * r);
        if g.x
            .iter()
            .zip(&g.y)
            .all(|(a, b)| (a - x).powi(2) + (b - y).powi(2) >= diameter_m * diameter_m)
        {
            g.x.push(x);
            g.y.push(y);
        }
    }
    Some(g)
}

/// Moves the grains from `t_s` to `t_s + dt_s`: follow or lag the kink, drift in the zone,
/// diffuse, then remove overlaps and keep them inside the walls.
pub fn advance(
    g: &mut Grains,
    kink: &KinkLine,
    motion: &Motion,
    bounds: Bounds,
    (t_s, dt_s): (f64, f64),
    rng: &mut ChaCha8Rng,
) {
    let r = g.diameter_m / 2.0;
    let n = g.x.len();
    for i in 0..n {
        let xk0 = kink.x_at(g.y[i], t_s);
        let xk1 = kink.x_at(g.y[i], t_s + dt_s);
        let d = g.x[i] - xk0;
        let inside = d.abs() < motion.zone_half_width_m;
        if inside {
            // Carried with the kink up to the leak speed, then drawn towards it.
            let shift = xk1 - xk0;
            let max_shift = motion.leak_speed_m_s * dt_s;
            g.x[i] += shift.clamp(-max_shift, max_shift);
            let d = g.x[i] - xk1;
            g.x[i] -= d.signum() * (motion.drift_m_s * dt_s).min(d.abs());
        }
        let dcoef = if inside {
            motion.diffusion_m2_s * motion.zone_diffusion_factor
        } else {
            motion.diffusion_m2_s
        };
        let step = (2.0 * dcoef * dt_s).sqrt();
        g.x[i] += step * normal(rng);
        g.y[i] += step * normal(rng);
    }
    separate(g, bounds, r);
}

/// The largest overlap between two grains relative to their diameter (0 when none touch).
pub fn max_overlap(g: &Grains) -> f64 {
    let order = x_order(g);
    let d = g.diameter_m;
    let mut worst: f64 = 0.0;
    for (a, &i) in order.iter().enumerate() {
        for &j in &order[a + 1..] {
            if g.x[j] - g.x[i] >= d {
                break;
            }
            let dist = ((g.x[i] - g.x[j]).powi(2) + (g.y[i] - g.y[j]).powi(2)).sqrt();
            worst = worst.max((d - dist) / d);
        }
    }
    worst
}

fn x_order(g: &Grains) -> Vec<usize> {
    let mut order: Vec<usize> = (0..g.x.len()).collect();
    order.sort_by(|&a, &b| g.x[a].total_cmp(&g.x[b]).then(a.cmp(&b)));
    order
}

/// Overlap tolerance of [`separate`] (fraction of a diameter).
pub const OVERLAP_TOLERANCE: f64 = 1e-4;

/// Pushes overlapping pairs apart (half the overlap each, a little more to converge) and clamps
/// to the walls, in a fixed order, until no overlap exceeds [`OVERLAP_TOLERANCE`].
fn separate(g: &mut Grains, bounds: Bounds, r: f64) {
    let d = 2.0 * r;
    for _ in 0..5000 {
        for i in 0..g.x.len() {
            g.x[i] = g.x[i].clamp(r, bounds.lx_m - r);
            g.y[i] = g.y[i].clamp(r, bounds.ly_m - r);
        }
        let order = x_order(g);
        let mut moved = false;
        for (a, &i) in order.iter().enumerate() {
            for &j in &order[a + 1..] {
                if g.x[j] - g.x[i] >= d {
                    break;
                }
                let (dx, dy) = (g.x[j] - g.x[i], g.y[j] - g.y[i]);
                let dist = (dx * dx + dy * dy).sqrt();
                if dist >= d * (1.0 - OVERLAP_TOLERANCE / 2.0) {
                    continue;
                }
                let (ux, uy) = if dist > 0.0 {
                    (dx / dist, dy / dist)
                } else {
                    (1.0, 0.0)
                };
                let push = 0.5 * (d - dist) * 1.01;
                g.x[i] -= ux * push;
                g.y[i] -= uy * push;
                g.x[j] += ux * push;
                g.y[j] += uy * push;
                moved = true;
            }
        }
        if !moved {
            break;
        }
    }
    for i in 0..g.x.len() {
        g.x[i] = g.x[i].clamp(r, bounds.lx_m - r);
        g.y[i] = g.y[i].clamp(r, bounds.ly_m - r);
    }
}

/// A seeded stream for one purpose of one scene (per-purpose streams from one master seed).
pub fn stream(seed: u64, purpose: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(purpose);
    rng
}
