//! A simulation's flow from its strobes (all SI): the paper's rolls, |u|² profile and trapping
//! zone (Figs. 2 and 4).
//!
//! - Discrete velocity u(r, t) = (r(t + 2T) − r(t)) / 2T of every grain (strobes at one drive
//!   phase, so both ends are at the same phase of the f/2 cycle), binned at the midpoint on a
//!   (ξ, h) grid of 1 σ, ξ the kink-centred x (below) and h the height above the local layer
//!   bottom (the lowest grain's bottom in the grain's 1 σ column at that strobe), and averaged
//!   over y and time: the two counter-rotating rolls ([`FlowField`]).
//! - The vertically integrated |u|² against x (Fig. 4's inset), read as the paper draws it:
//!   I(ξ) = ∫ φ(ξ, h) |ū(ξ, h)|² dh, ū the mean field (averaged over y and time *before*
//!   squaring: our reading of the paper's "vertically integrated |u|²" of the field its Fig. 2
//!   shows), φ the packing fraction, h the height above the local layer bottom and
//!   ξ = x − x_k(t) + x̄_k the kink-centred x (x_k(t) the kink at each pair of strobes, x̄_k its
//!   mean). Away from the kink the mean field tends to zero, so I(ξ) does too: the grains'
//!   diffusion and the y component, which the old rule's Σ V_i |u_i|² carried as a baseline
//!   (5–9 mm/s rms against a down-flow of 1–11 mm/s), average out ([`FlowField::profile`]).
//! - Trapping zone width, by the rule of [`zone_width`]: the contiguous region around the kink
//!   where I exceeds F + 10 % of (peak − F), its ends interpolated between bins; F, the far
//!   field, is the mean of I over the quiet window: farther than Lx/4 from the kink and at least
//!   12 σ from each wall (the wall rolls reach 9–12 σ in), 0 in a box too short for one. The
//!   widths at 5 % and 20 % are reported too, so that the threshold's weight is visible. Its
//!   uncertainty: the spread of the width over 4 consecutive time blocks, σ_w = std/√4.
//! - Whether a point is resolved ([`resolution`]): a quiet window of ≥ 2 bins, contrast
//!   (peak − F) / sd(far-field bins) ≥ 5, and a kink drift of at most ¼ of the zone over the
//!   run; otherwise the reason. The sweep's fit leaves unresolved points out by this rule only.
//! - The old rule (every grain's own V_i |u_i|² in lab x, median baseline 5 σ from the walls,
//!   whole bins) stays, for comparison only: [`grain_energy_width`],
//!   `zone_width_grain_energy_m` in the summary.
//! - Roll circulation time ≈ the perimeter of a roll (2 × (half zone width + layer height))
//!   over the mean speed |u| inside it: an estimate of the outer streamline's period.
//! - Large grains (species ≥ 1): mean distance to the kink at the first and last strobes.
//!
//! [`analyse`] returns a [`Flow`]: the field, the profile and the typed [`FlowSummary`] (a
//! simulation's `analysis/analysis.json`).

use serde::{Deserialize, Serialize};
use thiserror::Error;

pub mod avalanche;
mod zone;
pub use zone::*;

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
    /// The last instant (s) a pair may reach: the flow of a held kink before a Δφ program
    /// moves it (`analyze --flow-until`); `None`: the whole run.
    pub until_s: Option<f64>,
}

/// Why the flow cannot be analysed.
#[derive(Debug, Error, PartialEq)]
pub enum FlowError {
    /// `--flow-until` ends before the first pair after the skip.
    #[error(
        "--flow-until {until_s} s ends before the first 2T pair after the skip (it ends at {first_end_s} s); allowed: a time after that"
    )]
    EmptyWindow {
        /// The window's end (s).
        until_s: f64,
        /// When the first pair ends (s).
        first_end_s: f64,
    },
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

/// Solid fraction the old rule's profile is scaled to ([`FlowField::grain_energy_profile`]).
pub const PHI_REF: f64 = 0.6;

/// The (ξ, h) grid of the u-field, ξ the kink-centred x (module docs) and h the height above
/// the local layer bottom: per cell the plain sums (for the arrows of the u-field plot) and the
/// volume-weighted sums (for the mean field ū and the packing fraction φ); per column the old
/// rule's Σ V_i |u_i|² in lab x.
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
    /// Σ V_i per cell (m³): the packing fraction φ = Σ V / (Ly Δx Δh · pairs).
    pub volume: Vec<f64>,
    /// Σ V_i u_i per cell, [x, y, z] (m³ · m/s): ū = Σ V u / Σ V.
    pub volume_u: Vec<[f64; 3]>,
    /// Σ V_i |u_i|² per cell (m³ · m²/s²) and Σ V_i² (m⁶): the spread of u in the cell, for
    /// the noise bias of |ū|² ([`FlowField::profile`]).
    pub volume_u2: Vec<f64>,
    /// Σ V_i² per cell (m⁶).
    pub volume_sq: Vec<f64>,
    /// Σ V_i |u_i|² per lab-x column (m³ · m²/s²): the old rule only.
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
            volume: vec![0.0; n],
            volume_u: vec![[0.0; 3]; n],
            volume_u2: vec![0.0; n],
            volume_sq: vec![0.0; n],
            u2_volume: vec![0.0; nx],
        })
    }

    /// One grain's u at kink-centred midpoint `xi` and height `h` above the local bottom, of
    /// volume `vol`; `x_lab` (its lab midpoint) for the old rule's column. A `xi` outside the
    /// box (the kink moved the grain's frame past a wall) is left out of the cells.
    pub fn add(&mut self, (xi, x_lab): (f64, f64), h: f64, u: [f64; 3], vol: f64) {
        let u2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        self.u2_volume[column(x_lab, self.dx, self.nx)] += vol * u2;
        if !(0.0..self.nx as f64 * self.dx).contains(&xi) {
            return;
        }
        let ix = column(xi, self.dx, self.nx);
        let iz = ((h / self.dz) as isize).clamp(0, self.nz as isize - 1) as usize;
        let b = iz * self.nx + ix;
        self.ux[b] += u[0];
        self.uz[b] += u[2];
        self.count[b] += 1.0;
        self.volume[b] += vol;
        self.volume_u2[b] += vol * u2;
        self.volume_sq[b] += vol * vol;
        for (s, c) in self.volume_u[b].iter_mut().zip(u) {
            *s += vol * c;
        }
    }

    /// I(ξ) = Σ_h φ(ξ, h) |ū(ξ, h)|² Δh per column (m³/s²), over `pairs` pairs of strobes:
    /// the mean field squared, weighted by the packing fraction (module docs). With
    /// φ = W / (Ly Δx Δh · pairs), W = Σ V, and ū = Σ V u / W, a cell gives W |ū|² / (Ly Δx ·
    /// pairs). |ū|² is the unbiased estimate: the square of a mean of noisy velocities exceeds the
    /// square of the true mean by the variance of the mean, s² Σ V² / W² (s² the cell's weighted
    /// variance of u, reliability weights), which is subtracted (clamped at 0); a cell with one
    /// sample gives nothing. The samples are treated as independent; consecutive pairs share a
    /// strobe, so a part of the noise floor remains.
    pub fn profile(&self, pairs: f64) -> Vec<f64> {
        let area = self.ly * self.dx * pairs.max(1.0);
        (0..self.nx)
            .map(|ix| {
                (0..self.nz)
                    .map(|iz| {
                        let b = iz * self.nx + ix;
                        let (w, w2) = (self.volume[b], self.volume_sq[b]);
                        if self.count[b] < 2.0 || w <= 0.0 {
                            return 0.0;
                        }
                        let [a, c, d] = self.volume_u[b];
                        let mean2 = (a * a + c * c + d * d) / (w * w);
                        let spread = (self.volume_u2[b] - w * mean2).max(0.0);
                        let var = spread / (w - w2 / w);
                        let unbiased = (mean2 - var * w2 / (w * w)).max(0.0);
                        w * unbiased / area
                    })
                    .sum()
            })
            .collect()
    }

    /// The old rule's profile, for comparison only: Σ_column V_i |u_i|² / (φ₀ Ly Δx) per pair
    /// of strobes in lab x, φ₀ = [`PHI_REF`]: every grain's own |u|², so the grains' diffusion
    /// and the y component stand in it as a baseline.
    pub fn grain_energy_profile(&self, pairs: f64) -> Vec<f64> {
        let area = PHI_REF * self.ly * self.dx * pairs.max(1.0);
        self.u2_volume.iter().map(|v| v / area).collect()
    }
}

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
    /// The flow window's end (s, `analyze --flow-until`): the field, the zone and the kink's
    /// drift read only pairs that end by then; NaN: the whole run (and in older summaries).
    #[serde(default = "crate::nan::missing", deserialize_with = "crate::nan::de")]
    pub flow_until_s: f64,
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
    /// |drift| in zone widths.
    #[serde(deserialize_with = "crate::nan::de")]
    pub kink_drift_zone_widths: f64,
    /// Trapping zone width (m), at the rule's 10 %.
    pub zone_width_m: f64,
    /// Its uncertainty from 4 time blocks (m).
    #[serde(deserialize_with = "crate::nan::de")]
    pub zone_width_err_m: f64,
    /// Zone width in σ.
    pub zone_width_sigma: f64,
    /// The width at 5 % of (peak − far field) (m).
    pub zone_width_5pct_m: f64,
    /// The width at 20 % (m).
    pub zone_width_20pct_m: f64,
    /// The old rule's width (every grain's own |u|², lab x, whole bins), for comparison (m).
    #[serde(deserialize_with = "crate::nan::de")]
    pub zone_width_grain_energy_m: f64,
    /// The rule (`ZONE_RULE`).
    pub zone_threshold_rule: String,
    /// Far field F of I (m³/s²).
    pub u2_far_field_m3_s2: f64,
    /// Its bins' standard deviation (m³/s²).
    #[serde(deserialize_with = "crate::nan::de")]
    pub u2_far_field_sd_m3_s2: f64,
    /// Bins in the far-field window.
    pub far_field_bins: usize,
    /// Peak of I (m³/s²).
    pub u2_peak_m3_s2: f64,
    /// (peak − far field) / far-field sd.
    #[serde(deserialize_with = "crate::nan::de")]
    pub zone_contrast: f64,
    /// Contrast ≥ 5, drift ≤ ¼ zone and a quiet window.
    pub zone_resolved: bool,
    /// Why not (empty when resolved).
    pub zone_unresolved_reason: String,
    /// Length of each of the 4 time blocks, in drive periods T.
    pub block_periods: f64,
    /// V_max of the drive (m/s).
    #[serde(deserialize_with = "crate::nan::de")]
    pub v_max_m_s: f64,
    /// Roll circulation time (s).
    pub roll_circulation_time_s: f64,
    /// The same in periods T.
    pub roll_circulation_periods: f64,
    /// Mean u_z within 1.5 σ of the kink (m/s; negative: down).
    pub downflow_at_kink_m_s: f64,
    /// Its uncertainty from the same 4 time blocks as the width's (m/s); NaN in summaries
    /// written before it existed.
    #[serde(default = "crate::nan::missing", deserialize_with = "crate::nan::de")]
    pub downflow_at_kink_err_m_s: f64,
    /// The drift's uncertainty (m), for a kink that wanders like a random walk: the drift is the
    /// sum of its displacements over the 4 time blocks, so its SE is √4 × their SD; NaN in
    /// summaries written before it existed.
    #[serde(default = "crate::nan::missing", deserialize_with = "crate::nan::de")]
    pub kink_drift_err_m: f64,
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
    let used: Vec<usize> = (skip..strobes.len() - lag)
        .filter(|&k| p.until_s.is_none_or(|u| strobes[k + lag].t_s <= u))
        .collect();
    if used.is_empty() {
        return Err(FlowError::EmptyWindow {
            until_s: p.until_s.unwrap_or(f64::NAN),
            first_end_s: strobes[skip + lag].t_s,
        });
    }
    // The last strobe the flow reads: the end of its last pair.
    let last_used = used[used.len() - 1] + lag;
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
    // Kink-centred coordinates: each pair's grains shifted by the mean kink x minus the kink x
    // at that pair (the mean of its two strobes' where both saw it), so that a kink that moves
    // does not smear the zone.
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
    let kink_at = |k: usize| {
        let (a, b) = (kx(k), kx(k + lag));
        match (a.is_finite(), b.is_finite()) {
            (true, true) => 0.5 * (a + b),
            (true, false) => a,
            (false, true) => b,
            (false, false) => xk,
        }
    };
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
        let shift = xk - kink_at(k);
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
            grid.add((xm + shift, xm), hm, u, vol);
            block_grids[n * blocks / used.len()].add((xm + shift, xm), hm, u, vol);
        }
    }
    let pairs = used.len() as f64;
    let prof = grid.profile(pairs);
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
    let old_width = grain_energy_width(&grid.grain_energy_profile(pairs), grid.dx, xk, sigma);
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
    // The same down-flow in each time block, for its uncertainty.
    let block_down: Vec<f64> = block_grids
        .iter()
        .filter_map(|g| {
            let per = pairs / blocks as f64;
            let (mut d, mut n) = (0.0, 0.0);
            for iz in 0..g.nz {
                for ix in 0..g.nx {
                    let b = iz * g.nx + ix;
                    let x = (ix as f64 + 0.5) * g.dx;
                    if g.count[b] > per * 0.05 && (x - xk).abs() < (1.5 * sigma).min(0.5 * width) {
                        d += g.uz[b] / g.count[b];
                        n += 1.0;
                    }
                }
            }
            (n > 0.0).then(|| d / n)
        })
        .collect();
    let down_err = standard_error(&block_down);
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
    let last_kink = (0..=last_used)
        .rev()
        .map(kx)
        .find(|v| v.is_finite())
        .unwrap_or(f64::NAN);
    let drift = last_kink - first_kink;
    // The kink's displacement over each time block (first to last strobe in it that saw it).
    let steps: Vec<f64> = used
        .chunks(used.len().div_ceil(blocks).max(1))
        .filter_map(|c| {
            let seen: Vec<f64> = c.iter().map(|&k| kx(k)).filter(|x| x.is_finite()).collect();
            (seen.len() >= 2).then(|| seen[seen.len() - 1] - seen[0])
        })
        .collect();
    let drift_err = standard_error(&steps) * steps.len() as f64;
    let (resolved, why) = resolution(&zone, drift);
    let summary = FlowSummary {
        simdir: source.to_string(),
        strobes: strobes.len(),
        pairs_used: used.len(),
        flow_until_s: p.until_s.unwrap_or(f64::NAN),
        period_s: p.period_s,
        kink_x_start_m: first_kink,
        kink_x_end_m: last_kink,
        kink_drift_m: drift,
        kink_drift_zone_widths: drift.abs() / width,
        zone_width_m: width,
        zone_width_err_m: err,
        zone_width_sigma: width / sigma,
        zone_width_5pct_m: zone.widths_m[0],
        zone_width_20pct_m: zone.widths_m[2],
        zone_width_grain_energy_m: old_width,
        zone_threshold_rule: ZONE_RULE.into(),
        u2_far_field_m3_s2: zone.far_field,
        u2_far_field_sd_m3_s2: zone.far_sd,
        far_field_bins: zone.far_bins,
        u2_peak_m3_s2: zone.peak,
        zone_contrast: zone.contrast(),
        zone_resolved: resolved,
        zone_unresolved_reason: why,
        block_periods: used.len() as f64 / blocks as f64 * 2.0 / lag as f64,
        v_max_m_s: p.v_max_m_s,
        roll_circulation_time_s: circ,
        roll_circulation_periods: circ / p.period_s,
        downflow_at_kink_m_s: down / dcnt.max(1.0),
        downflow_at_kink_err_m_s: down_err,
        kink_drift_err_m: drift_err,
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
mod tests;

/// The standard error of the mean of `v` (NaN with fewer than 2 values).
fn standard_error(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return f64::NAN;
    }
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt() / n.sqrt()
}
