//! DEM scenes: a TOML file in SI (every key carries its unit) resolved into the reduced-unit
//! objects of the engine. Unknown keys are errors that name the key and the allowed ones (serde's
//! `deny_unknown_fields`). A scene models only what it requires: the box, depth, large grains,
//! whether grains rotate and the output cadence are its own choice, and the resolved scene
//! (every default filled in) is written beside every run.
//!
//! Stages: [`SceneFile`] (raw, SI) → [`SceneFile::resolve`] → [`Scene`] (checked, reduced units,
//! with the drive, species and coefficient table the engine takes).
//!
//! | module | job |
//! |---|---|
//! | [`builtin`] | the built-in scene files (DEM and kinematic), embedded from `data/scenes/` |
//! | `large` | a large species' start bands and their checks |
//! | [`layer`] | the engine's flat layer scenes (bench, validation), packing, settling, start files |
//! | [`prepare`] | the kinked layer: deposit, settle, f/2 periods, the kink seeded |
//! | [`reference`] | every scene key with its unit, default and allowed range (docs/scenes.md) |
//! | [`template`] | the keys checked all at once; a commented template of a scene |

pub mod builtin;
pub mod deposit;
mod large;
pub mod layer;
pub mod prepare;
pub mod reference;
pub mod template;

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::dem::{CoeffTable, Material, Restitution, Species};
use crate::drive::{DphiProgram, PlateDrive, Strength};
use crate::units::Scales;

/// Longest box side (σ): the cell list of a longer box cannot be held.
pub const MAX_BOX_SIGMA: f64 = 1e6;

/// Most grains a scene may hold (10⁸, about 80 GB at [`BYTES_PER_GRAIN`]).
pub const MAX_GRAINS: usize = 100_000_000;

/// Memory of one grain in a run, neighbour structures included (measured 745–781 B on
/// `bench-layer` and `paper-fig2`, docs/benchmarks.md), rounded up.
pub const BYTES_PER_GRAIN: usize = 800;

/// The scene key that gave the drive's strength, and its value.
fn strength_field(d: &DriveFile) -> (&'static str, f64) {
    match (d.amplitude_m, d.a_max_g, d.v_max_m_s) {
        (Some(a), _, _) => ("drive.amplitude_m", a),
        (_, Some(g), _) => ("drive.a_max_g", g),
        (_, _, Some(v)) => ("drive.v_max_m_s", v),
        _ => ("drive", f64::NAN),
    }
}

/// Errors of a scene, each naming the field and what is allowed.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// A signal arrived during the preparation (which is not checkpointed).
    #[error("interrupted during the preparation")]
    Interrupted,
    /// The file does not parse, or has an unknown key.
    #[error("scene file: {0}")]
    Parse(String),
    /// A field is out of range.
    #[error("scene field `{field}` = {value}: {allowed}")]
    Field {
        /// Dotted key (`contact.restitution`).
        field: &'static str,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// The drive is invalid.
    #[error("scene drive: {0}")]
    Drive(#[from] crate::drive::DriveError),
    /// The engine refused (a too-large dt, a too-narrow box, an overlap...).
    #[error("engine: {0}")]
    Engine(#[from] crate::dem::DemError),
    /// Preparing the kinked layer failed.
    #[error("preparing the layer: {0}")]
    Prepare(String),
}

fn bad(
    field: &'static str,
    value: impl std::fmt::Display,
    allowed: impl Into<String>,
) -> SceneError {
    // A number printed in full (1e300 as 301 digits) is shown in e-notation.
    let mut value = value.to_string();
    if value.len() > 24
        && let Ok(v) = value.parse::<f64>()
    {
        value = format!("{v:e}");
    }
    SceneError::Field {
        field,
        value,
        allowed: allowed.into(),
    }
}

/// The small grains and the box (SI).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayerFile {
    /// Small-grain diameter σ (m): the length unit.
    pub sigma_m: f64,
    /// Small-grain density (kg/m³).
    pub density_kg_m3: f64,
    /// Box length along x, sidewalls at 0 and lx (m).
    pub lx_m: f64,
    /// Box width along y, periodic (m); ≥ 3 largest diameters.
    pub ly_m: f64,
    /// Layer depth in small-grain layers: N σ² / (Lx Ly).
    pub depth: f64,
}

/// One species of large grains (SI).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LargeFile {
    /// Name (for the resolved scene).
    pub name: String,
    /// Diameter (m).
    pub diameter_m: f64,
    /// Density (kg/m³).
    pub density_kg_m3: f64,
    /// How many.
    pub count: usize,
    /// Where they start: `surface` (on top of the small grains) or `bottom` (on the plate, under them).
    #[serde(default = "default_start")]
    pub start: String,
    /// Left end of the band they start in (m); default the left wall.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_min_m: Option<f64>,
    /// Right end of the band they start in (m); default the right wall.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_max_m: Option<f64>,
    /// Several disjoint bands `[[x_min, x_max], …]` (m) instead of one, all on the species'
    /// own floor: grain n starts in band n mod (number of bands), so the count is dealt out in
    /// turn. Excludes `x_min_m` and `x_max_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bands_m: Option<Vec<[f64; 2]>>,
}

fn default_start() -> String {
    "surface".into()
}

/// The drive (SI): f plus exactly one of A, a_max, V_max.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveFile {
    /// f (Hz).
    pub frequency_hz: f64,
    /// A (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub amplitude_m: Option<f64>,
    /// a_max (g).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_max_g: Option<f64>,
    /// V_max (m/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v_max_m_s: Option<f64>,
    /// r, the subharmonic ratio.
    #[serde(default)]
    pub sub_ratio: f64,
    /// Δφ(t) program (the grammar of `kinkseg drive`); jumps must be placed (docs/drive.md).
    #[serde(default = "default_dphi")]
    pub dphi: String,
}

fn default_dphi() -> String {
    "const:0".into()
}

/// The contact model (SI times, dimensionless ratios).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactFile {
    /// Contact time t_c (s); default 0.005 τ ([`DEFAULT_T_C_TAU`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact_time_s: Option<f64>,
    /// Time steps per contact, t_c/dt; default 50 (MercuryDPM's rule).
    #[serde(default = "default_steps")]
    pub steps_per_contact: f64,
    /// `paper` (e(v) = 1 − B v^{3/4} below √(gσ), ε above) or `constant`.
    #[serde(default = "default_model")]
    pub restitution_model: String,
    /// e (constant) or ε (paper).
    #[serde(default = "default_e")]
    pub restitution: f64,
    /// Coulomb friction μ; 0 means grains never rotate.
    #[serde(default = "default_mu")]
    pub friction: f64,
    /// γ_t / γ_n: ≈ 1 to match Walton's β = 0.35 (the paper's scenes), 0.5 as LAMMPS.
    #[serde(default = "default_gt")]
    pub tangential_damping_ratio: f64,
    /// Largest overlap allowed before the run stops, as a fraction of σ.
    #[serde(default = "default_overlap")]
    pub overlap_limit: f64,
    /// Neighbour-list skin as a fraction of σ: larger rebuilds the list less often but holds
    /// more pairs (a speed knob only; results stay exact, see `kinkseg bench dem`).
    #[serde(default = "default_skin")]
    pub neighbor_skin: f64,
    /// Run with dt above t_c/10 (`steps_per_contact` < 10), which the engine otherwise refuses:
    /// contacts are then resolved in under 10 steps and e, t_c and the overlap drift (what
    /// `kinkseg tradeoff dem` measures). Off by default; written to the resolved scene only
    /// when on.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub force_dt: bool,
}

fn default_skin() -> f64 {
    0.1
}

fn default_steps() -> f64 {
    50.0
}
fn default_model() -> String {
    "paper".into()
}
fn default_e() -> f64 {
    0.7
}
fn default_mu() -> f64 {
    0.5
}
fn default_gt() -> f64 {
    1.0
}
fn default_overlap() -> f64 {
    0.05
}

/// The default contact time (τ), docs/physics.md.
pub const DEFAULT_T_C_TAU: f64 = 5e-3;

/// How the kink is made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KinkFile {
    /// Whether to seed one kink (false: the layer is left as the drive makes it).
    pub seed: bool,
    /// Where (m from the left wall); default the centre.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_m: Option<f64>,
    /// Cycles T driven before the kink is formed, to reach the f/2 state.
    #[serde(default = "default_f2")]
    pub f2_cycles: f64,
}

fn default_f2() -> f64 {
    16.0
}

/// What is written and how often.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputFile {
    /// Drive phase of the fundamental at each strobe (rad).
    #[serde(default)]
    pub strobe_phase_rad: f64,
    /// Strobe once per this many periods T (1: every T, 2: once per f/2 cycle).
    #[serde(default = "one")]
    pub strobe_every_periods: u32,
    /// Rows of series.csv per period T (≥ 20).
    #[serde(default = "twenty")]
    pub series_per_period: u32,
    /// Checkpoint every this many cycles T.
    #[serde(default = "ten")]
    pub checkpoint_every_cycles: f64,
}

fn one() -> u32 {
    1
}
fn twenty() -> u32 {
    20
}
fn ten() -> f64 {
    10.0
}

/// A scene file (SI).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Name.
    pub name: String,
    /// What it is for.
    #[serde(default)]
    pub description: String,
    /// Master seed.
    #[serde(default = "seed1")]
    pub seed: u64,
    /// Driven cycles T of the production run (after preparation).
    pub cycles: f64,
    /// Small grains and box.
    pub layer: LayerFile,
    /// Large grains (zero or more species).
    #[serde(default)]
    pub large: Vec<LargeFile>,
    /// The drive.
    pub drive: DriveFile,
    /// The contact model.
    #[serde(default = "default_contact")]
    pub contact: ContactFile,
    /// The kink.
    pub kink: KinkFile,
    /// The outputs.
    #[serde(default = "default_output")]
    pub output: OutputFile,
}

fn seed1() -> u64 {
    1
}
fn default_contact() -> ContactFile {
    toml::from_str("").expect("all defaults")
}
fn default_output() -> OutputFile {
    toml::from_str("").expect("all defaults")
}

/// A resolved scene: checked, in reduced units, with what the engine needs.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The file, with every default filled in (written as the resolved scene).
    pub file: SceneFile,
    /// The unit conversion (σ, small-grain mass, g).
    pub scales: Scales,
    /// The drive (SI).
    pub drive: PlateDrive,
    /// Species: 0 the small grains, then each large species.
    pub species: Vec<Species>,
    /// Count of each species.
    pub counts: Vec<usize>,
    /// Coefficients of every pair and wall.
    pub coeffs: CoeffTable,
    /// The material.
    pub material: Material,
    /// Time step (τ).
    pub dt: f64,
    /// Lx, Ly (σ).
    pub lx: f64,
    /// Ly (σ).
    pub ly: f64,
    /// Kink position (σ), when seeded.
    pub kink_x: Option<f64>,
}

impl SceneFile {
    /// Parses TOML text.
    pub fn from_toml(text: &str) -> Result<Self, SceneError> {
        // The keys first, all of them (the unknown and the missing in one message), then the
        // values through serde.
        let table: toml::Table =
            toml::from_str(text).map_err(|e| SceneError::Parse(e.to_string()))?;
        template::check_keys(&table)?;
        toml::from_str(text).map_err(|e| SceneError::Parse(e.to_string()))
    }

    /// The file with every default filled in, as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scene serialises")
    }

    /// Checks every field and builds the reduced-unit scene.
    pub fn resolve(&self) -> Result<Scene, SceneError> {
        let mut file = self.clone();
        let l = file.layer.clone();
        for (field, v) in [
            ("layer.sigma_m", l.sigma_m),
            ("layer.density_kg_m3", l.density_kg_m3),
            ("layer.lx_m", l.lx_m),
            ("layer.ly_m", l.ly_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(field, v, "a finite number > 0"));
            }
        }
        if !(l.depth.is_finite() && l.depth >= 0.0 && l.depth <= 200.0) {
            return Err(bad("layer.depth", l.depth, "0…200 layers"));
        }
        if !(file.cycles.is_finite() && file.cycles >= 0.0) {
            return Err(bad("cycles", file.cycles, "a finite number ≥ 0"));
        }
        let scales = Scales::from_grain(l.sigma_m, l.density_kg_m3);
        let strength = Strength::choose(
            file.drive.amplitude_m,
            file.drive.a_max_g,
            None,
            file.drive.v_max_m_s,
        )?;
        let drive = PlateDrive::new(
            file.drive.frequency_hz,
            strength,
            file.drive.sub_ratio,
            DphiProgram::parse(&file.drive.dphi, None)?,
        )?;
        if let Some((t, dz)) = drive.unplaced_jumps().first() {
            return Err(bad(
                "drive.dphi",
                &file.drive.dphi,
                format!(
                    "its jump at {t} s moves the plate by {dz} m at once; place it where z stays continuous (kinkseg drive --continuous-step prints the instant) or give it a ramp"
                ),
            ));
        }
        let c = file.contact.clone();
        let tau = scales.tau_s();
        let t_c = match c.contact_time_s {
            Some(t) if t.is_finite() && t > 0.0 => t / tau,
            Some(t) => return Err(bad("contact.contact_time_s", t, "a finite number > 0")),
            None => DEFAULT_T_C_TAU,
        };
        file.contact.contact_time_s = Some(t_c * tau);
        if c.force_dt {
            if !(c.steps_per_contact.is_finite() && c.steps_per_contact >= 1.0) {
                return Err(bad(
                    "contact.steps_per_contact",
                    c.steps_per_contact,
                    "≥ 1 even with contact.force_dt (a contact shorter than one step is not resolved at all)",
                ));
            }
        } else if !(c.steps_per_contact.is_finite() && c.steps_per_contact >= 10.0) {
            return Err(bad(
                "contact.steps_per_contact",
                c.steps_per_contact,
                "≥ 10 (t_c/dt; dt above t_c/10 resolves a contact in under 10 steps, the engine refuses it): raise it (the default is 50), or set contact.force_dt = true to run it anyway",
            ));
        }
        if !(c.restitution > 0.0 && c.restitution <= 1.0) {
            return Err(bad("contact.restitution", c.restitution, "0 < e ≤ 1"));
        }
        if !(c.friction.is_finite() && c.friction >= 0.0) {
            return Err(bad("contact.friction", c.friction, "μ ≥ 0"));
        }
        if !(c.tangential_damping_ratio.is_finite() && c.tangential_damping_ratio >= 0.0) {
            return Err(bad(
                "contact.tangential_damping_ratio",
                c.tangential_damping_ratio,
                "≥ 0",
            ));
        }
        if !(c.neighbor_skin > 0.0 && c.neighbor_skin <= 1.0) {
            return Err(bad(
                "contact.neighbor_skin",
                c.neighbor_skin,
                "0 < skin ≤ 1 σ",
            ));
        }
        if !(c.overlap_limit > 0.0 && c.overlap_limit < 0.5) {
            return Err(bad(
                "contact.overlap_limit",
                c.overlap_limit,
                "0 < limit < 0.5 σ",
            ));
        }
        let restitution = match c.restitution_model.as_str() {
            "paper" if c.restitution < 1.0 => Restitution::VelocityDependent {
                eps: c.restitution,
                v0: 1.0,
                e_cap: crate::dem::contact::DEFAULT_E_CAP,
            },
            "paper" => {
                return Err(bad(
                    "contact.restitution",
                    c.restitution,
                    "ε < 1 with the paper's e(v) rule; use restitution_model = \"constant\" for e = 1",
                ));
            }
            "constant" => Restitution::Constant(c.restitution),
            other => {
                return Err(bad(
                    "contact.restitution_model",
                    other,
                    "`paper` or `constant`",
                ));
            }
        };
        let material = Material {
            t_c,
            restitution,
            mu: c.friction,
            kt_ratio: 2.0 / 7.0,
            gamma_t_ratio: c.tangential_damping_ratio,
        };
        // A grain landing on the plate meets it at the plate's speed at least; an undamped
        // contact then compresses by v·t_c/π. Past the overlap limit the engine would stop at
        // the first landing: refused here, with the numbers.
        let impact_overlap = drive.peak_speed_m_s() * t_c * tau / PI / l.sigma_m;
        if impact_overlap > c.overlap_limit {
            let (field, value) = strength_field(&file.drive);
            return Err(bad(
                field,
                value,
                format!(
                    "a plate whose peak speed is {:.4e} m/s (A(ω + rπf), r = {}): a grain landing at that speed compresses a contact by at least v·t_c/π = {:.3} σ, past contact.overlap_limit = {} σ, and the engine would stop at the first landing; lower the drive, or shorten contact.contact_time_s (stiffer grains, {} s now)",
                    drive.peak_speed_m_s(),
                    drive.sub_ratio,
                    impact_overlap,
                    c.overlap_limit,
                    t_c * tau
                ),
            ));
        }
        let (lx, ly) = (scales.length_to_red(l.lx_m), scales.length_to_red(l.ly_m));
        // What cannot fit: the cell list of a box this long, or this many grains.
        for (field, v_m, v) in [("layer.lx_m", l.lx_m, lx), ("layer.ly_m", l.ly_m, ly)] {
            if v > MAX_BOX_SIGMA {
                return Err(bad(
                    field,
                    v_m,
                    format!(
                        "at most {MAX_BOX_SIGMA:e} σ = {:.3e} m: a box {v:.3e} σ long cannot be held (its cell list alone)",
                        MAX_BOX_SIGMA * l.sigma_m
                    ),
                ));
            }
        }
        let small = l.depth * lx * ly;
        if small > MAX_GRAINS as f64 {
            return Err(bad(
                "layer.depth",
                l.depth,
                format!(
                    "a layer of at most {MAX_GRAINS:e} grains: depth · Lx · Ly / σ² = {small:.3e} grains would need about {:.0} GB ({BYTES_PER_GRAIN} B a grain)",
                    small * BYTES_PER_GRAIN as f64 / 1e9
                ),
            ));
        }
        let mut species = vec![Species::UNIT];
        let mut counts = vec![(l.depth * lx * ly).round() as usize];
        for (k, g) in file.large.iter().enumerate() {
            large::check(k, g, l.lx_m)?;
            let d = scales.length_to_red(g.diameter_m);
            let rho = g.density_kg_m3 / l.density_kg_m3 * Species::UNIT.density;
            species.push(Species {
                diameter: d,
                density: rho,
            });
            counts.push(g.count);
        }
        // The engine's rule (`DemError::BoxTooNarrow`): 3 cells of (largest diameter + skin)
        // across the period, checked here so that the error names the field.
        let max_d = species.iter().map(|s| s.diameter).fold(0.0, f64::max);
        let needed = 3.0 * (max_d + c.neighbor_skin);
        if ly < needed {
            return Err(bad(
                "layer.ly_m",
                l.ly_m,
                format!(
                    "≥ 3 × (largest diameter + neighbour skin) = {:.6e} m (the periodic cell list needs 3 cells across y): widen the box or use smaller large grains",
                    needed * l.sigma_m
                ),
            ));
        }
        let total = counts.iter().fold(0usize, |a, &c| a.saturating_add(c));
        if total > MAX_GRAINS {
            return Err(bad(
                "large.count",
                total - counts[0],
                format!(
                    "at most {MAX_GRAINS:e} grains in all: {total} would need about {:.0} GB ({BYTES_PER_GRAIN} B a grain)",
                    total as f64 * BYTES_PER_GRAIN as f64 / 1e9
                ),
            ));
        }
        if counts.iter().sum::<usize>() == 0 {
            return Err(bad(
                "layer.depth",
                l.depth,
                format!(
                    "some grains: depth · Lx · Ly / σ² = {:.3} rounds to 0 small grains and there are no large grains; give depth ≥ {:.3} (one grain) or a [[large]] species",
                    l.depth * lx * ly,
                    0.5 / (lx * ly)
                ),
            ));
        }
        // The fastest contact (the lightest pair) sets dt: every pair has the same t_c here, so
        // dt = t_c / steps_per_contact resolves them all.
        let coeffs = CoeffTable::uniform(&species, &material);
        let dt = t_c / c.steps_per_contact;
        let kink_x = if file.kink.seed {
            let x = file.kink.x_m.unwrap_or(0.5 * l.lx_m);
            if !(x > 0.1 * l.lx_m && x < 0.9 * l.lx_m) {
                return Err(bad(
                    "kink.x_m",
                    x,
                    format!("inside the middle 80 % of the box (0.1–0.9 × {} m)", l.lx_m),
                ));
            }
            // A kink is a few layer depths wide and needs the flat f/2 state on both sides: a
            // layer deeper than the box is long on either side cannot hold one.
            let side = x.min(l.lx_m - x) / l.sigma_m;
            if side < l.depth {
                return Err(bad(
                    "layer.depth",
                    l.depth,
                    format!(
                        "at most {side:.1} layers with a seeded kink at x = {x} m: the layer is deeper than the box is long on one side of the kink; make the box longer (layer.lx_m), the layer shallower, or set kink.seed = false"
                    ),
                ));
            }
            file.kink.x_m = Some(x);
            Some(scales.length_to_red(x))
        } else {
            None
        };
        let o = &file.output;
        if o.series_per_period < 20 {
            return Err(bad(
                "output.series_per_period",
                o.series_per_period,
                "≥ 20 rows per period T",
            ));
        }
        if o.strobe_every_periods == 0 {
            return Err(bad("output.strobe_every_periods", 0, "≥ 1"));
        }
        if !(o.checkpoint_every_cycles.is_finite() && o.checkpoint_every_cycles >= 0.01) {
            return Err(bad(
                "output.checkpoint_every_cycles",
                o.checkpoint_every_cycles,
                "a finite number ≥ 0.01 T (each checkpoint writes the whole state, about 780 B a grain; a value ≥ cycles leaves only the last one)",
            ));
        }
        if !o.strobe_phase_rad.is_finite() {
            return Err(bad(
                "output.strobe_phase_rad",
                o.strobe_phase_rad,
                "a finite phase in rad (it sets every strobe's time; taken mod 2π)",
            ));
        }
        let f2 = file.kink.f2_cycles;
        if !(f2.is_finite() && (0.0..=10_000.0).contains(&f2)) {
            return Err(bad(
                "kink.f2_cycles",
                f2,
                "0 … 10000 cycles T (driven before the kink is formed, during preparation; the f/2 state forms within tens)",
            ));
        }
        Ok(Scene {
            file,
            scales,
            drive,
            species,
            counts,
            coeffs,
            material,
            dt,
            lx,
            ly,
            kink_x,
        })
    }
}

impl Scene {
    /// One period T = 1/f (τ).
    pub fn period(&self) -> f64 {
        self.scales.time_to_red(1.0 / self.drive.frequency_hz)
    }

    /// Total grains.
    pub fn grains(&self) -> usize {
        self.counts.iter().sum()
    }

    /// Whether the grains rotate (μ > 0); with μ = 0 no tangential force acts, so torques vanish.
    pub fn rotates(&self) -> bool {
        self.material.mu > 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINI: &str = r#"
name = "mini"
cycles = 1
[layer]
sigma_m = 165e-6
density_kg_m3 = 8300
lx_m = 3.3e-3
ly_m = 1.65e-3
depth = 3
[[large]]
name = "glass"
diameter_m = 495e-6
density_kg_m3 = 2500
count = 3
[drive]
frequency_hz = 69
a_max_g = 5.2
[kink]
seed = false
"#;

    #[test]
    fn a_scene_resolves_with_defaults_filled_in() {
        let s = SceneFile::from_toml(MINI).unwrap().resolve().unwrap();
        assert_eq!(s.counts, vec![600, 3]);
        assert!((s.species[1].diameter - 3.0).abs() < 1e-12);
        assert!((s.dt - 1e-4).abs() < 1e-15, "t_c/50 with t_c = 0.005 τ");
        let resolved = s.file.to_toml();
        assert!(
            resolved.contains("contact_time_s") && resolved.contains("steps_per_contact"),
            "{resolved}"
        );
        let again = SceneFile::from_toml(&resolved).unwrap().resolve().unwrap();
        assert_eq!(again.counts, s.counts);
    }

    #[test]
    fn bad_fields_are_named() {
        let e =
            SceneFile::from_toml(&MINI.replace("depth = 3", "depth = 3\ndepht = 2")).unwrap_err();
        assert!(
            e.to_string().contains("depht") && e.to_string().contains("depth"),
            "{e}"
        );
        let e = SceneFile::from_toml(&MINI.replace("ly_m = 1.65e-3", "ly_m = 1.0e-3"))
            .unwrap()
            .resolve()
            .unwrap_err();
        assert!(e.to_string().contains("layer.ly_m"), "{e}");
        let e = SceneFile::from_toml(&MINI.replace(
            "frequency_hz = 69",
            "frequency_hz = 69\nsub_ratio = 0.01\ndphi = \"step:0.01,2\"",
        ))
        .unwrap()
        .resolve()
        .unwrap_err();
        assert!(e.to_string().contains("continuous"), "{e}");
        let e =
            SceneFile::from_toml(&MINI.replace("a_max_g = 5.2", "a_max_g = 5.2\nv_max_m_s = 0.1"))
                .unwrap()
                .resolve()
                .unwrap_err();
        assert!(e.to_string().contains("exactly one"), "{e}");
    }
}
