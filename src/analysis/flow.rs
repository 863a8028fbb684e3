//! A simulation's flow from its strobes (all SI): the paper's rolls, |u|² profile and trapping
//! zone (Figs. 2 and 4).
//!
//! - Discrete velocity u(r, t) = (r(t + 2T) − r(t)) / 2T of every grain (strobes at one drive
//!   phase, so both ends are at the same phase of the f/2 cycle), binned at the midpoint on an
//!   (x, h) grid of 1 σ, h the height above the local layer bottom (the lowest grain's bottom in
//!   the grain's 1 σ column at that strobe), and averaged over y and time: the two
//!   counter-rotating rolls ([`FlowField`]).
//! - The vertically integrated |u|² against x (Fig. 4's inset): I(x) = ∫ φ(z) |u|² dz / φ₀, the
//!   grains' volume-weighted sum Σ_column V_i |u_i|² / (φ₀ Ly Δx) per pair of strobes, φ₀ = 0.6
//!   (a scale only: the zone rule is relative). No z bins enter, so I(x) does not depend on the
//!   strobe phase: the earlier Σ_z ⟨|u|²⟩_bin Δz over lab-z bins counted a domain in flight
//!   (dilated, more bins) more than a landed one, and the `demo` zone came out 1.32 mm strobed
//!   at phase 0 and 0.66 mm at 2.2 rad.
//! - Trapping zone width, by the rule of [`zone_width`]: the contiguous region around the kink
//!   where I exceeds baseline + 10 % of (peak − baseline); the baseline is the median of I
//!   between Lx/4 from the kink and 5 σ from the walls. Its uncertainty: the spread of the width
//!   over 4 consecutive time blocks, σ_w = std/√4.
//! - Roll circulation time ≈ the perimeter of a roll (2 × (half zone width + layer height))
//!   over the mean speed |u| inside it: an estimate of the outer streamline's period.
//! - Large grains (species ≥ 1): mean distance to the kink at the first and last strobes.
//!
//! [`analyse`] returns a [`Flow`]: the field, the profile and the typed [`FlowSummary`] (a
//! simulation's `analysis/analysis.json`).

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// One strobe: its time and the grains' columns (m, s), in grain order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Strobe {
    /// Time (s).
    pub t_s: f64,
    /// x (m).
    pub x_m: Vec<f64>,
    /// y (m).
    pub y_m: Vec<f64>,
    /// z (m).
    pub z_m: Vec<f64>,
    /// Radius (m).
    pub radius_m: Vec<f64>,
    /// Species (0: the small grains).
    pub species: Vec<u32>,
}

impl Strobe {
    /// The layer's bottom (m) in each of `nx` columns of `dx`: the lowest grain bottom, or
    /// NaN for an empty column.
    fn bottoms(&self, nx: usize, dx: f64) -> Vec<f64> {
        let mut b = vec![f64::NAN; nx];
        for i in 0..self.x_m.len() {
            let ix = column(self.x_m[i], dx, nx);
            let v = self.z_m[i] - self.radius_m[i];
            if b[ix].is_nan() || v < b[ix] {
                b[ix] = v;
            }
        }
        b
    }
}

/// The box and drive the strobes come from (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct FlowParams {
    /// Box length along x (m).
    pub lx_m: f64,
    /// Box length along y (m).
    pub ly_m: f64,
    /// Small-grain diameter σ (m): the grid cell.
    pub sigma_m: f64,
    /// Layer depth (m).
    pub layer_depth_m: f64,
    /// Drive period T (s).
    pub period_s: f64,
    /// Strobes between the two ends of one velocity (2T apart).
    pub lag: usize,
    /// Strobes left out at the start (the transient after the kink is formed).
    pub skip: usize,
    /// The kink x to use where no strobe saw one (m): the scene's seeding x.
    pub kink_x_fallback_m: f64,
    /// V_max of the drive (m/s), carried into the summary.
    pub v_max_m_s: f64,
}

/// Why the flow cannot be analysed.
#[derive(Debug, Error, PartialEq)]
pub enum FlowError {
    /// Too few strobes for one pair 2T apart after the skip.
    #[error("{strobes} strobes, need more than --skip {skip} + {lag} for one 2T pair")]
    TooFewStrobes {
        /// Strobes given.
        strobes: usize,
        /// Strobes skipped.
        skip: usize,
        /// Strobes per pair.
        lag: usize,
    },
    /// Two strobes of a pair hold different grain counts.
    #[error("strobes {a} and {b} hold different grain counts")]
    GrainCount {
        /// First strobe.
        a: usize,
        /// Second strobe.
        b: usize,
    },
    /// A position or box size that cannot be binned on σ cells.
    #[error("{name} = {value:e} m: {allowed}")]
    Geometry {
        /// What it is.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        allowed: String,
    },
    /// A grain's |u|² is not a finite number (a position far outside the box).
    #[error(
        "grain {grain} between strobes {strobe} and the next pair end: |u|² = {u2_m2_s2:e} m²/s² is not finite: a position is far outside the box (a corrupt strobe.parquet?)"
    )]
    Velocity {
        /// First strobe of the pair.
        strobe: usize,
        /// The grain (row within the strobe).
        grain: usize,
        /// Its |u|².
        u2_m2_s2: f64,
    },
    /// No |u|² peak near the kink.
    #[error("no |u|² peak near the kink at x = {kink_x_m} m: is there a kink?")]
    NoPeak {
        /// Where the kink was looked for (m).
        kink_x_m: f64,
    },
}

/// Most grid cells along one axis: a layer or box more than this many σ is a unit error, not a
/// granular layer (the paper's box is 120 σ × 10 σ).
pub const MAX_CELLS: usize = 100_000;

/// The column of `x` on `nx` columns of `dx` (clamped to the box).
fn column(x: f64, dx: f64, nx: usize) -> usize {
    ((x / dx) as isize).clamp(0, nx as isize - 1) as usize
}

/// Solid fraction the |u|² profile is scaled to (module docs).
pub const PHI_REF: f64 = 0.6;

/// The (x, h) grid of the u-field (h: height above the local layer bottom) and the
/// volume-weighted |u|² of each x column, summed over the pairs added.
#[derive(Debug, Clone, PartialEq)]
pub struct FlowField {
    /// Columns along x.
    pub nx: usize,
    /// Rows along h.
    pub nz: usize,
    /// Column width (m).
    pub dx: f64,
    /// Row height (m).
    pub dz: f64,
    /// Box length along y (m).
    pub ly: f64,
    /// Σ u_x per cell (m/s), row-major in h.
    pub ux: Vec<f64>,
    /// Σ u_z per cell (m/s).
    pub uz: Vec<f64>,
    /// Velocities added per cell.
    pub count: Vec<f64>,
    /// Σ V_i |u_i|² per x column (m³ · m²/s²).
    pub u2_volume: Vec<f64>,
}

impl FlowField {
    /// An empty grid over `lx` × `h1` (m) in cells of `cell`; refuses more than [`MAX_CELLS`]
    /// along an axis.
    pub fn new(lx: f64, ly: f64, h1: f64, cell: f64) -> Result<Self, FlowError> {
        let cells = |name: &'static str, v: f64, n: f64| {
            if n.is_finite() && n <= MAX_CELLS as f64 {
                Ok(n as usize)
            } else {
                Err(FlowError::Geometry {
                    name,
                    value: v,
                    allowed: format!(
                        "at most {MAX_CELLS} cells of σ = {cell:e} m (a grain this high or a box this long is a unit error)"
                    ),
                })
            }
        };
        let nx = cells("lx", lx, (lx / cell).round())?.max(1);
        let nz = cells("layer height", h1, (h1 / cell).ceil())?.max(1);
        let n = nx * nz;
        Ok(Self {
            nx,
            nz,
            dx: lx / nx as f64,
            dz: cell,
            ly,
            ux: vec![0.0; n],
            uz: vec![0.0; n],
            count: vec![0.0; n],
            u2_volume: vec![0.0; nx],
        })
    }

    /// One grain's u at midpoint x and height h above the local bottom, of volume `vol`.
    pub fn add(&mut self, x: f64, h: f64, u: [f64; 3], vol: f64) {
        let ix = column(x, self.dx, self.nx);
        let iz = ((h / self.dz) as isize).clamp(0, self.nz as isize - 1) as usize;
        let b = iz * self.nx + ix;
        self.ux[b] += u[0];
        self.uz[b] += u[2];
        self.count[b] += 1.0;
        self.u2_volume[ix] += vol * (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    }

    /// I(x) = Σ_column V_i |u_i|² / (φ₀ Ly Δx) per pair of strobes (module docs).
    pub fn profile(&self, pairs: f64) -> Vec<f64> {
        let area = PHI_REF * self.ly * self.dx * pairs.max(1.0);
        self.u2_volume.iter().map(|v| v / area).collect()
    }
}

/// A zone found on a |u|² profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Zone {
    /// Width (m).
    pub width_m: f64,
    /// Baseline of I (the median far from the kink).
    pub baseline: f64,
    /// Peak of I near the kink.
    pub peak: f64,
}

impl Zone {
    /// The threshold: baseline + 10 % of (peak − baseline).
    pub fn threshold(&self) -> f64 {
        self.baseline + 0.1 * (self.peak - self.baseline)
    }
}

/// The zone of the profile `prof` on bins of `dx` around the kink at `xk` (module docs); None
/// when no bin is far enough from kink and walls for a baseline, or no peak rises above it.
pub fn zone_width(prof: &[f64], dx: f64, xk: f64, sigma: f64) -> Option<Zone> {
    let n = prof.len();
    let lx = n as f64 * dx;
    let centre = |i: usize| (i as f64 + 0.5) * dx;
    let mut far: Vec<f64> = (0..n)
        .filter(|&i| {
            (centre(i) - xk).abs() > lx / 4.0
                && centre(i) > 5.0 * sigma
                && centre(i) < lx - 5.0 * sigma
        })
        .map(|i| prof[i])
        .collect();
    if far.is_empty() {
        return None;
    }
    far.sort_by(f64::total_cmp);
    let base = far[far.len() / 2];
    let ik = ((xk / dx) as usize).min(n - 1);
    let lo_i = ik.saturating_sub((lx / 8.0 / dx) as usize);
    let hi_i = (ik + (lx / 8.0 / dx) as usize).min(n - 1);
    let peak = prof[lo_i..=hi_i].iter().copied().fold(f64::MIN, f64::max);
    if peak <= base {
        return None;
    }
    let thr = base + 0.1 * (peak - base);
    let ip = (lo_i..=hi_i).max_by(|&a, &b| prof[a].total_cmp(&prof[b]))?;
    let (mut a, mut b) = (ip, ip);
    while a > 0 && prof[a - 1] > thr {
        a -= 1;
    }
    while b + 1 < n && prof[b + 1] > thr {
        b += 1;
    }
    Some(Zone {
        width_m: (b - a + 1) as f64 * dx,
        baseline: base,
        peak,
    })
}

/// The zone rule in one line, as written into the summary.
pub const ZONE_RULE: &str = "I(x) = volume-weighted |u|^2 per unit area / 0.6 (no z bins: strobe-phase independent); zone where I > baseline + 10 % of (peak - baseline); baseline = median of I(x) farther than Lx/4 from the kink and 5 sigma from the walls; error = std of 4 time blocks / 2";

/// A simulation's `analysis/analysis.json`, typed (SI). NaN is written as `null` and read back
/// as NaN; a missing key is an error. Field order is the file's key order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowSummary {
    /// The simulation folder.
    pub simdir: String,
    /// Strobes in the run.
    pub strobes: usize,
    /// Pairs 2T apart averaged.
    pub pairs_used: usize,
    /// Drive period T (s).
    pub period_s: f64,
    /// Mean kink x at the first strobe used that saw it (m).
    #[serde(deserialize_with = "crate::nan::de")]
    pub kink_x_start_m: f64,
    /// Mean kink x at the last strobe that saw it (m).
    #[serde(deserialize_with = "crate::nan::de")]
    pub kink_x_end_m: f64,
    /// End minus start (m).
    #[serde(deserialize_with = "crate::nan::de")]
    pub kink_drift_m: f64,
    /// Trapping zone width (m).
    pub zone_width_m: f64,
    /// Its uncertainty from 4 time blocks (m).
    #[serde(deserialize_with = "crate::nan::de")]
    pub zone_width_err_m: f64,
    /// Zone width in σ.
    pub zone_width_sigma: f64,
    /// The rule (`ZONE_RULE`).
    pub zone_threshold_rule: String,
    /// Baseline of I (m³/s²).
    pub u2_baseline_m3_s2: f64,
    /// Peak of I (m³/s²).
    pub u2_peak_m3_s2: f64,
    /// V_max of the drive (m/s).
    #[serde(deserialize_with = "crate::nan::de")]
    pub v_max_m_s: f64,
    /// Roll circulation time (s).
    pub roll_circulation_time_s: f64,
    /// The same in periods T.
    pub roll_circulation_periods: f64,
    /// Mean u_z within 1.5 σ of the kink (m/s; negative: down).
    pub downflow_at_kink_m_s: f64,
    /// Large grains (species ≥ 1).
    pub large_grains: usize,
    /// Their mean |x − kink x| at the first strobe used (m).
    #[serde(deserialize_with = "crate::nan::de")]
    pub large_mean_distance_start_m: f64,
    /// The same at the last strobe (m).
    #[serde(deserialize_with = "crate::nan::de")]
    pub large_mean_distance_end_m: f64,
}

impl FlowSummary {
    /// The zone width (m) and its uncertainty.
    pub fn zone_width(&self) -> crate::Estimate {
        crate::Estimate {
            value: self.zone_width_m,
            err: self.zone_width_err_m,
        }
    }
}

/// What [`analyse`] finds.
#[derive(Debug, Clone, PartialEq)]
pub struct Flow {
    /// The u-field, summed over every pair used.
    pub field: FlowField,
    /// Pairs used.
    pub pairs: f64,
    /// The |u|² profile I(x) on the field's columns (m³/s²).
    pub profile: Vec<f64>,
    /// The kink x the zone was found around (m): the mean over the strobes used.
    pub kink_x_m: f64,
    /// The zone.
    pub zone: Zone,
    /// The summary.
    pub summary: FlowSummary,
}

/// The flow of `strobes` (module docs); `kink_x_m[k]` is strobe k's mean kink x (NaN where
/// none was seen); `source` names the run in the summary.
pub fn analyse(
    strobes: &[Strobe],
    kink_x_m: &[f64],
    p: &FlowParams,
    source: &str,
) -> Result<Flow, FlowError> {
    let (skip, lag) = (p.skip, p.lag);
    if strobes.len() <= skip + lag {
        return Err(FlowError::TooFewStrobes {
            strobes: strobes.len(),
            skip,
            lag,
        });
    }
    let kx = |k: usize| kink_x_m.get(k).copied().unwrap_or(f64::NAN);
    let sigma = p.sigma_m;
    let used: Vec<usize> = (skip..strobes.len() - lag).collect();
    let (lx, ly) = (p.lx_m, p.ly_m);
    for (name, v) in [("lx_m", lx), ("ly_m", ly), ("sigma_m", sigma)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(FlowError::Geometry {
                name,
                value: v,
                allowed: "must be a positive number".into(),
            });
        }
    }
    if let Some(z) = strobes
        .iter()
        .flat_map(|s| s.z_m.iter().chain(&s.x_m))
        .find(|v| !v.is_finite())
    {
        return Err(FlowError::Geometry {
            name: "a grain's x_m or z_m",
            value: *z,
            allowed: "must be a finite number".into(),
        });
    }
    let nx = FlowField::new(lx, ly, sigma, sigma)?.nx;
    let dx = lx / nx as f64;
    // Each grain's height above its column's bottom, per strobe.
    let heights: Vec<Vec<f64>> = strobes
        .iter()
        .map(|s| {
            let b = s.bottoms(nx, dx);
            (0..s.x_m.len())
                .map(|i| s.z_m[i] - b[column(s.x_m[i], dx, nx)])
                .collect()
        })
        .collect();
    let h1 = used
        .iter()
        .flat_map(|&k| heights[k].iter())
        .copied()
        .fold(0.0, f64::max)
        + 0.5 * sigma;
    let mut grid = FlowField::new(lx, ly, h1, sigma)?;
    let blocks = 4usize;
    let mut block_grids: Vec<FlowField> = (0..blocks)
        .map(|_| FlowField::new(lx, ly, h1, sigma))
        .collect::<Result<_, _>>()?;
    for (n, &k) in used.iter().enumerate() {
        let (a, b) = (&strobes[k], &strobes[k + lag]);
        if a.x_m.len() != b.x_m.len() {
            return Err(FlowError::GrainCount { a: k, b: k + lag });
        }
        let dt = b.t_s - a.t_s;
        let (ha, hb) = (&heights[k], &heights[k + lag]);
        for i in 0..a.x_m.len() {
            let u = [
                (b.x_m[i] - a.x_m[i]) / dt,
                (b.y_m[i] - a.y_m[i]) / dt,
                (b.z_m[i] - a.z_m[i]) / dt,
            ];
            let u2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
            if !u2.is_finite() {
                return Err(FlowError::Velocity {
                    strobe: k,
                    grain: i,
                    u2_m2_s2: u2,
                });
            }
            let (xm, hm) = (0.5 * (a.x_m[i] + b.x_m[i]), 0.5 * (ha[i] + hb[i]));
            let vol = 4.0 / 3.0 * std::f64::consts::PI * a.radius_m[i].powi(3);
            grid.add(xm, hm, u, vol);
            block_grids[n * blocks / used.len()].add(xm, hm, u, vol);
        }
    }
    let pairs = used.len() as f64;
    let prof = grid.profile(pairs);
    let valid: Vec<f64> = used
        .iter()
        .map(|&k| kx(k))
        .filter(|v| v.is_finite())
        .collect();
    let xk = if valid.is_empty() {
        p.kink_x_fallback_m
    } else {
        valid.iter().sum::<f64>() / valid.len() as f64
    };
    let zone = zone_width(&prof, grid.dx, xk, sigma).ok_or(FlowError::NoPeak { kink_x_m: xk })?;
    let width = zone.width_m;
    let widths: Vec<f64> = block_grids
        .iter()
        .filter_map(|g| {
            zone_width(&g.profile(pairs / blocks as f64), g.dx, xk, sigma).map(|w| w.width_m)
        })
        .collect();
    let mean_w = widths.iter().sum::<f64>() / widths.len().max(1) as f64;
    let err = if widths.len() > 1 {
        (widths.iter().map(|w| (w - mean_w).powi(2)).sum::<f64>() / (widths.len() - 1) as f64)
            .sqrt()
            / (widths.len() as f64).sqrt()
    } else {
        f64::NAN
    };
    // Roll speed and down-flow at the kink.
    let (mut speed, mut cnt, mut down, mut dcnt) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for iz in 0..grid.nz {
        for ix in 0..grid.nx {
            let b = iz * grid.nx + ix;
            let x = (ix as f64 + 0.5) * grid.dx;
            if grid.count[b] > pairs * 0.05 && (x - xk).abs() < 0.5 * width {
                let (ux, uz) = (grid.ux[b] / grid.count[b], grid.uz[b] / grid.count[b]);
                speed += (ux * ux + uz * uz).sqrt();
                cnt += 1.0;
                if (x - xk).abs() < 1.5 * sigma {
                    down += uz;
                    dcnt += 1.0;
                }
            }
        }
    }
    let mean_speed = speed / cnt.max(1.0);
    let circ = 2.0 * (0.5 * width + p.layer_depth_m) / mean_speed.max(1e-12);
    let large: Vec<usize> = (0..strobes[0].x_m.len())
        .filter(|&i| strobes[0].species[i] > 0)
        .collect();
    let dist = |k: usize| -> f64 {
        if large.is_empty() {
            return f64::NAN;
        }
        let xk = if kx(k).is_finite() { kx(k) } else { xk };
        large
            .iter()
            .map(|&i| (strobes[k].x_m[i] - xk).abs())
            .sum::<f64>()
            / large.len() as f64
    };
    let first_kink = used
        .iter()
        .map(|&k| kx(k))
        .find(|v| v.is_finite())
        .unwrap_or(f64::NAN);
    let last_kink = (0..strobes.len())
        .rev()
        .map(kx)
        .find(|v| v.is_finite())
        .unwrap_or(f64::NAN);
    let summary = FlowSummary {
        simdir: source.to_string(),
        strobes: strobes.len(),
        pairs_used: used.len(),
        period_s: p.period_s,
        kink_x_start_m: first_kink,
        kink_x_end_m: last_kink,
        kink_drift_m: last_kink - first_kink,
        zone_width_m: width,
        zone_width_err_m: err,
        zone_width_sigma: width / sigma,
        zone_threshold_rule: ZONE_RULE.into(),
        u2_baseline_m3_s2: zone.baseline,
        u2_peak_m3_s2: zone.peak,
        v_max_m_s: p.v_max_m_s,
        roll_circulation_time_s: circ,
        roll_circulation_periods: circ / p.period_s,
        downflow_at_kink_m_s: down / dcnt.max(1.0),
        large_grains: large.len(),
        large_mean_distance_start_m: dist(used[0]),
        large_mean_distance_end_m: dist(strobes.len() - 1),
    };
    Ok(Flow {
        field: grid,
        pairs,
        profile: prof,
        kink_x_m: xk,
        zone,
        summary,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A constructed profile: baseline 1 everywhere, a plateau of 5 over bins 20..=29 (10 bins
    /// of 0.1 mm) around the kink at 2.5 mm: the rule gives exactly 1 mm, baseline 1, peak 5.
    #[test]
    fn zone_width_of_a_constructed_profile() {
        let dx = 1e-4;
        let mut prof = vec![1.0; 100];
        for v in &mut prof[20..30] {
            *v = 5.0;
        }
        let z = zone_width(&prof, dx, 2.5e-3, 1e-4).unwrap();
        assert!((z.width_m - 1e-3).abs() < 1e-12, "{}", z.width_m);
        assert_eq!((z.baseline, z.peak), (1.0, 5.0));
        assert!((z.threshold() - 1.4).abs() < 1e-12);
        // A flat profile has no zone.
        assert!(zone_width(&[1.0; 100], dx, 2.5e-3, 1e-4).is_none());
    }

    /// A grain at z = 1e80 m would ask for 10⁸⁴ grid rows: refused with the value named, not
    /// allocated (it was a `capacity overflow` panic).
    #[test]
    fn refuses_a_grid_too_tall_to_allocate() {
        let s = Strobe {
            t_s: 0.0,
            x_m: vec![1e-3, 1.02e-3], // one column: the high grain is 1e80 m above its bottom
            y_m: vec![0.0; 2],
            z_m: vec![0.0, 1e80],
            radius_m: vec![1e-4; 2],
            species: vec![0; 2],
        };
        let p = FlowParams {
            lx_m: 4e-3,
            ly_m: 1e-3,
            sigma_m: 1e-4,
            layer_depth_m: 5e-4,
            period_s: 0.01,
            lag: 1,
            skip: 0,
            kink_x_fallback_m: 2e-3,
            v_max_m_s: 0.1,
        };
        let e = analyse(&[s.clone(), s.clone(), s], &[f64::NAN; 3], &p, "t").unwrap_err();
        assert!(
            matches!(
                e,
                FlowError::Geometry {
                    name: "layer height",
                    ..
                }
            ),
            "{e}"
        );
    }

    /// A grain that moves 1e160 m between two strobes has |u|² = inf (the profile plot then
    /// spun in plotters): refused, naming the strobe and the grain, before anything is made.
    #[test]
    fn refuses_a_velocity_that_is_not_finite() {
        let s = |y: f64, t: f64| Strobe {
            t_s: t,
            x_m: vec![1e-3, 3e-3],
            y_m: vec![0.0, y],
            z_m: vec![1e-4; 2],
            radius_m: vec![5e-5; 2],
            species: vec![0; 2],
        };
        let p = FlowParams {
            lx_m: 4e-3,
            ly_m: 1e-3,
            sigma_m: 1e-4,
            layer_depth_m: 5e-4,
            period_s: 0.01,
            lag: 1,
            skip: 0,
            kink_x_fallback_m: 2e-3,
            v_max_m_s: 0.1,
        };
        let e = analyse(
            &[s(0.0, 0.0), s(1e160, 0.02), s(0.0, 0.04)],
            &[f64::NAN; 3],
            &p,
            "t",
        )
        .unwrap_err();
        assert!(matches!(e, FlowError::Velocity { grain: 1, .. }), "{e}");
    }
}
