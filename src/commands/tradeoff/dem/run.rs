//! One run of a study's setting, shared by `tradeoff dem` and `tradeoff fidelity`: a prepared
//! layer driven under a scene's contact model into a simulation folder (the files of
//! `kinkseg simulate`: scene.toml, series.csv, kinks.csv, strobe.parquet), then measured.
//!
//! What is measured, in SI unless named otherwise:
//! - **cost**: particle-steps per second and wall time per cycle T of the driven steps only
//!   (the preparation is not timed);
//! - **largest overlap** over the run (σ), from the engine's own tracking;
//! - **airborne time** per T (in T), from `series.csv`: the layer is airborne while the plate and
//!   sidewalls carry under 10 % of its weight. Grain–grain forces are internal, so the centre
//!   of mass (COM) accelerates at a = −g + F_support/M; with F_support < 0.1 Mg ⇔ a < −0.9 g,
//!   a read from the three-point second difference of com_z at the series' own (uneven) times,
//!   exact for a free-fall parabola. In a kinked layer the two domains land T apart, so this is
//!   the time per T that neither domain touches the plate;
//! - **kink drift, zone width (± its block error), down-flow at the kink**: from the
//!   `kinkseg analyze SIMDIR` code ([`crate::commands::analyze::sim`]) run on the folder, its analysis.json.
//!
//! A setting the engine or the scene refuses (the overlap guard, dt > t_c/10, a box too narrow
//! for the cell list, a kink that cannot be seeded) is an [`Outcome::Refused`] with the reason;
//! every other error (I/O) stops the study.

use std::io::Write as _;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use kinkseg_sim::dem::Particles;
use kinkseg_sim::run::RunState;
use kinkseg_sim::scene::{Scene, SceneError, prepare};

use crate::commands::analyze::AnalyzeArgs;
use crate::io::atomic::write_atomic;
use crate::io::columns::read_columns;
use crate::io::simdir::{SimFiles, finish_strobe};

/// The COM counts as airborne while its acceleration is below this (in g): the supports carry
/// under 10 % of the layer's weight.
pub const AIRBORNE_ACCEL_G: f64 = -0.9;

/// A prepared layer to start runs from (reduced units).
#[derive(Debug, Clone)]
pub struct Start {
    /// The grains.
    pub particles: Particles,
    /// Time (τ) at which the preparation ended: the drive's clock goes on from it.
    pub t0: f64,
}

/// What one run gave.
#[derive(Debug, Clone, PartialEq)]
pub struct Measured {
    /// Grains.
    pub grains: usize,
    /// Production cycles T.
    pub cycles: f64,
    /// Wall time of the driven steps (s).
    pub wall_s: f64,
    /// Particle-steps per second.
    pub particle_steps_per_s: f64,
    /// Largest overlap of the run (σ).
    pub max_overlap_sigma: f64,
    /// Airborne time per period (T), module docs.
    pub airborne_t: f64,
    /// Kink drift over the analysed strobes (m).
    pub kink_drift_m: f64,
    /// Trapping zone width (m).
    pub zone_width_m: f64,
    /// Its block error (m).
    pub zone_width_err_m: f64,
    /// Mean vertical velocity within 1.5 σ of the kink (m/s; < 0: down-flow).
    pub downflow_m_s: f64,
}

/// A run, or why the engine or scene refused it.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// It ran.
    Ran(Measured),
    /// Refused, with the engine's or scene's reason.
    Refused(String),
}

/// Whether an error is a refusal of the setting (the scene's checks, the engine's guards, a
/// failed kink seeding) rather than a failure of the study (I/O).
pub fn refusal(err: &anyhow::Error) -> Option<String> {
    err.chain()
        .find_map(|e| e.downcast_ref::<SceneError>())
        .map(|e| e.to_string())
}

/// Prepares `scene`'s kinked layer (deposition, settling, f/2 state, kink; see
/// [`prepare::prepare`]), or says why it was refused.
pub fn prepare_start(scene: &Scene) -> anyhow::Result<Result<Start, String>> {
    match prepare::prepare(scene) {
        Ok((w, p)) => Ok(Ok(Start {
            particles: w.into_particles(),
            t0: p.t_start,
        })),
        Err(e) => {
            let e = anyhow::Error::new(e);
            refusal(&e).map(Err).ok_or(e)
        }
    }
}

/// Runs `scene` from `start` for `cycles` T into `dir` (replaced), analyses it skipping `skip`
/// strobes (the transient after the contact model changed), and measures it.
pub fn run_setting(
    scene: &Scene,
    start: &Start,
    dir: &Path,
    cycles: f64,
    skip: usize,
) -> anyhow::Result<Outcome> {
    // The study's own earlier run of this setting is replaced (only the files it wrote).
    let mut od = crate::io::outdir::OutputDir::claim(
        dir,
        "tradeoff",
        crate::io::outdir::Existing::Replace,
        false,
    )?;
    od.files([
        "scene.toml",
        "series.csv",
        "kinks.csv",
        crate::io::simdir::SPOOL,
        "strobe.parquet",
        "checkpoint.bin",
    ])?;
    od.subdir("analysis")?;
    let mut file = scene.file.clone();
    file.cycles = cycles;
    let text = file.to_toml();
    write_atomic(&dir.join("scene.toml"), |w| {
        Ok(w.write_all(text.as_bytes())?)
    })?;
    let world = match prepare::driven(scene, start.particles.clone(), start.t0) {
        Ok(w) => w,
        Err(e) => return Ok(Outcome::Refused(e.to_string())),
    };
    let mut state = RunState::start(scene, world, cycles);
    let mut files = SimFiles::open(dir, scene, None)?;
    let stop = AtomicBool::new(false);
    let started = Instant::now();
    let steps0 = state.world.steps;
    if let Err(e) = state.run(scene, &mut files, &stop) {
        return match refusal(&e.0) {
            Some(why) => Ok(Outcome::Refused(why)),
            None => Err(e.0),
        };
    }
    let wall_s = started.elapsed().as_secs_f64();
    files.flush()?;
    drop(files);
    finish_strobe(dir)?;
    let grains = state.world.particles().len();
    let psteps = (state.world.steps - steps0) as f64 * grains as f64;
    let airborne_t = airborne_per_period(&dir.join("series.csv"), scene)?;
    let a = analyse(dir, skip)?;
    Ok(Outcome::Ran(Measured {
        grains,
        cycles,
        wall_s,
        particle_steps_per_s: psteps / wall_s.max(1e-9),
        max_overlap_sigma: state.world.overlap_max,
        airborne_t,
        kink_drift_m: a.kink_drift_m,
        zone_width_m: a.zone_width_m,
        zone_width_err_m: a.zone_width_err_m,
        downflow_m_s: a.downflow_at_kink_m_s,
    }))
}

/// The numbers this study takes from analysis.json (NaN where the analysis found no zone).
#[derive(Debug, Clone, Copy, serde::Deserialize)]
struct Analysis {
    kink_drift_m: f64,
    zone_width_m: f64,
    #[serde(default = "nan")]
    zone_width_err_m: f64,
    downflow_at_kink_m_s: f64,
}

fn nan() -> f64 {
    f64::NAN
}

/// Runs the `kinkseg analyze SIMDIR` code on `dir`; a run too short for it, or without a
/// zone, gives NaNs (and a line on stderr) rather than stopping the study.
fn analyse(dir: &Path, skip: usize) -> anyhow::Result<Analysis> {
    let args = AnalyzeArgs::for_dir(dir, skip);
    if let Err(e) = crate::commands::analyze::run(&args) {
        eprintln!("  analyze {}: {e:#}", dir.display());
        return Ok(Analysis {
            kink_drift_m: f64::NAN,
            zone_width_m: f64::NAN,
            zone_width_err_m: f64::NAN,
            downflow_at_kink_m_s: f64::NAN,
        });
    }
    let a: crate::analysis::flow::FlowSummary =
        crate::io::summary::read(&dir.join("analysis/analysis.json"))?;
    Ok(Analysis {
        kink_drift_m: a.kink_drift_m,
        zone_width_m: a.zone_width_m,
        zone_width_err_m: a.zone_width_err_m,
        downflow_at_kink_m_s: a.downflow_at_kink_m_s,
    })
}

/// The airborne time per period (in T) of the COM series in `series.csv` (module docs).
pub fn airborne_per_period(series: &Path, scene: &Scene) -> anyhow::Result<f64> {
    let mut c = read_columns(series, &["t_s", "com_z_m"])?;
    let (z, t) = (c.pop().unwrap_or_default(), c.pop().unwrap_or_default());
    let g = scene.scales.gravity_m_s2;
    Ok(airborne_fraction(&t, &z, AIRBORNE_ACCEL_G * g))
}

/// The fraction of the time span of (t, z) during which the second difference of z is below
/// `a_limit`: each interior sample stands for the half-intervals either side of it.
pub fn airborne_fraction(t: &[f64], z: &[f64], a_limit: f64) -> f64 {
    let (mut air, mut all) = (0.0, 0.0);
    for i in 1..t.len().saturating_sub(1) {
        let (h0, h1) = (t[i] - t[i - 1], t[i + 1] - t[i]);
        if h0 <= 0.0 || h1 <= 0.0 {
            continue;
        }
        let a = 2.0 * ((z[i + 1] - z[i]) / h1 - (z[i] - z[i - 1]) / h0) / (h0 + h1);
        let w = 0.5 * (h0 + h1);
        all += w;
        if a < a_limit {
            air += w;
        }
    }
    if all > 0.0 { air / all } else { f64::NAN }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ball on a parabola for 0.6 of each unit of time and at rest for 0.4: airborne 0.6,
    /// found from uneven samples (the series' own jitter) to within one sample spacing.
    #[test]
    fn airborne_fraction_of_a_bouncing_ball() {
        let g = 9.81;
        let (mut t, mut z) = (Vec::new(), Vec::new());
        let mut s: f64 = 0.0;
        let mut k = 0u32;
        while s < 10.0 {
            let phase = s - s.floor();
            let h = if phase < 0.6 {
                0.5 * g * phase * (0.6 - phase)
            } else {
                0.0
            };
            t.push(s);
            z.push(h);
            k += 1;
            s = f64::from(k) * 0.005 + 0.001 * f64::from(k % 3);
        }
        let f = airborne_fraction(&t, &z, -0.9 * g);
        assert!((f - 0.6).abs() < 0.01, "{f}");
        // At rest throughout: never airborne.
        let zeros = vec![0.0; t.len()];
        assert_eq!(airborne_fraction(&t, &zeros, -0.9 * g), 0.0);
    }
}
