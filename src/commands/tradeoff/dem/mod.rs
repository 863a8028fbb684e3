//! `kinkseg tradeoff dem` (issue #8): the DEM's contact time t_c × time step dt, each setting
//! measured against the finest (t_c = 0.0025 τ, dt = t_c/100) on one fixed kinked scene.
//!
//! **Scene**: the built-in `tradeoff-dem` (40 σ × 4 σ, depth 5, 800 bronze grains, a_max =
//! 5.2 g at f = 69 Hz, the paper's e(v) rule, μ = 0.5), driven [`CYCLES`] T. The kinked layer is
//! prepared **once**, at the scene's own (the demo's) contact setting, and every setting starts
//! from that same state: the kink at the same place, the layer at the same phase of its f/2
//! cycle, the same grains (preparing each setting anew removes different grains at the seam
//! and places the kink differently, which would swamp the differences sought). The engine
//! allows it: a world is built from the grains and the clock under any contact model
//! ([`kinkseg_sim::scene::prepare::driven`], as a resume does); contact histories start empty. The first
//! [`SKIP_STROBES`] strobes after the switch are left out of the analysis.
//!
//! **Per setting** (see [`run`](mod@run) for the definitions): error in e (the engine's
//! head-on binary collision, [`unit_head_on`], at that t_c and dt, at the layer's impact speed
//! against the target restitution of the scene's rule), largest overlap, airborne time per T,
//! kink drift, zone width, cost. Errors are relative to the finest run except e: airborne time
//! and zone width as |x − x_ref|/x_ref, the kink drift as |d − d_ref| over the reference zone
//! width (the drift's natural scale: it must stay small against the zone). A further row runs
//! the demo's setting from the same state with one grain moved by 1e-6 σ: its differences from
//! the unmoved run are the chaotic noise floor of the layer observables over this run length.
//!
//! `--quick`: a 24 σ × 4 σ, depth 3 layer, 5 T, two settings (t_c = 0.01 τ at t_c/50 and t_c/20).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context as _;
use clap::Args;
use kinkseg_sim::dem::{Material, Restitution};
use kinkseg_sim::scene::{Scene, SceneFile};
use kinkseg_sim::validate::collisions::unit_head_on;

use super::table::{Cell, Table, error_cost_plot};
use super::table::{load_average, provenance};
use run::{Measured, Outcome, Start, prepare_start, run_setting};

pub mod run;

/// Arguments of `kinkseg tradeoff dem`.
#[derive(Debug, Clone, Args)]
pub struct DemArgs {
    /// Output folder (tables, plot, and one simulation folder per setting under runs/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Production cycles T per setting (default [`CYCLES`]).
    #[arg(long)]
    pub cycles: Option<f64>,
    /// A tiny version (a few hundred grains, 5 T, two settings), for the tests.
    #[arg(long)]
    pub quick: bool,
    /// Worker threads (default: all cores); results do not depend on it, cost does.
    #[arg(long)]
    pub threads: Option<usize>,
}

/// The contact times of the study (τ).
pub const T_C_TAU: [f64; 4] = [0.0025, 0.005, 0.01, 0.02];
/// Steps per contact, t_c/dt.
pub const STEPS_PER_CONTACT: [f64; 3] = [20.0, 50.0, 100.0];
/// The reference setting (t_c in τ, t_c/dt).
pub const REFERENCE: (f64, f64) = (0.0025, 100.0);
/// The demo's setting (t_c in τ, t_c/dt).
pub const DEMO: (f64, f64) = (0.01, 20.0);
/// Production cycles T of each setting.
pub const CYCLES: f64 = 6.0;
/// Production cycles T of `--quick` (5 strobes: the analysis needs 2T pairs with kink lines).
pub const QUICK_CYCLES: f64 = 5.0;
/// Strobes left out of the analysis after the contact model changed.
pub const SKIP_STROBES: usize = 2;
/// How far the noise row moves one grain (σ).
pub const NUDGE_SIGMA: f64 = 1e-6;

/// The table's columns.
pub const COLUMNS: [&str; 25] = [
    "setting",
    "t_c_tau",
    "steps_per_contact",
    "dt_tau",
    "status",
    "reason",
    "against",
    "grains",
    "cycles",
    "v_impact_sqrt_g_sigma",
    "e_target",
    "e_measured",
    "err_e_rel",
    "max_overlap_sigma",
    "airborne_T",
    "err_airborne_rel",
    "kink_drift_sigma",
    "err_drift_per_zone",
    "zone_width_sigma",
    "zone_width_err_sigma",
    "err_zone_rel",
    "max_err",
    "particle_steps_per_s",
    "wall_s_per_cycle",
    "wall_s",
];

/// One setting of the study.
#[derive(Debug, Clone, PartialEq)]
struct Setting {
    t_c: f64,
    steps: f64,
    nudged: bool,
}

impl Setting {
    fn label(&self) -> String {
        format!(
            "t_c={} τ, t_c/{}{}",
            self.t_c,
            self.steps,
            if self.nudged { ", nudged" } else { "" }
        )
    }
    fn dir_name(&self) -> String {
        format!(
            "tc{}-n{}{}",
            self.t_c,
            self.steps,
            if self.nudged { "-nudged" } else { "" }
        )
    }
}

/// The settings in run order: the reference first, then the rest from cheap to dear, then the
/// noise row (quick: two settings, the finer first).
fn settings(quick: bool) -> Vec<Setting> {
    let s = |t_c, steps, nudged| Setting { t_c, steps, nudged };
    if quick {
        return vec![s(0.01, 50.0, false), s(0.01, 20.0, false)];
    }
    let mut v = vec![s(REFERENCE.0, REFERENCE.1, false)];
    let mut rest: Vec<Setting> = T_C_TAU
        .iter()
        .flat_map(|&t| STEPS_PER_CONTACT.iter().map(move |&n| s(t, n, false)))
        .filter(|x| (x.t_c, x.steps) != REFERENCE)
        .collect();
    rest.sort_by(|a, b| (a.steps / a.t_c).total_cmp(&(b.steps / b.t_c)));
    v.extend(rest);
    v.push(s(DEMO.0, DEMO.1, true));
    v
}

/// The study's scene file (quick: its tiny version).
pub fn scene_file(quick: bool) -> anyhow::Result<SceneFile> {
    let mut f = crate::io::scenes::load_dem("tradeoff-dem")?;
    if quick {
        f.layer.lx_m = 24.0 * f.layer.sigma_m;
        f.layer.depth = 3.0;
        f.kink.f2_cycles = 4.0;
    }
    Ok(f)
}

/// The scene at one setting.
fn at_setting(base: &SceneFile, s: &Setting) -> anyhow::Result<Result<Scene, String>> {
    let mut f = base.clone();
    let tau =
        kinkseg_sim::units::Scales::from_grain(f.layer.sigma_m, f.layer.density_kg_m3).tau_s();
    f.contact.contact_time_s = Some(s.t_c * tau);
    f.contact.steps_per_contact = s.steps;
    Ok(f.resolve().map_err(|e| e.to_string()))
}

/// The layer's typical impact speed (√(gσ)): that of a completely inelastic ball on the
/// scene's plate ([`inelastic_ball_impact_m_s`]).
pub fn impact_speed(scene: &Scene) -> f64 {
    scene.scales.velocity_to_red(inelastic_ball_impact_m_s(
        scene.drive.gamma(),
        scene.drive.frequency_hz,
        scene.scales.gravity_m_s2,
    ))
}

/// Relative speed (m/s) at which a completely inelastic ball lands on a plate z = A sin ωt at
/// Γ = Aω²/g (frequency `f_hz`, gravity `g` m/s²), in its steady state: the mean of 8 landings
/// after 32 transients of the validate module's exact orbit (f/2 at Γ = 5.2).
pub fn inelastic_ball_impact_m_s(gamma: f64, f_hz: f64, g: f64) -> f64 {
    let tail = kinkseg_sim::validate::plate::inelastic_ball_impacts(gamma, 32, 8);
    tail.iter().sum::<f64>() / tail.len() as f64 * g / (std::f64::consts::TAU * f_hz)
}

/// The restitution the scene's rule asks for at closing speed `v` (√(gσ)).
fn target_e(m: &Material, v: f64) -> f64 {
    match m.restitution {
        Restitution::Constant(e) => e,
        ref r => kinkseg_sim::dem::contact::restitution_at(v, r),
    }
}

/// One finished row before the errors: the setting, its outcome, e.
struct Done {
    setting: Setting,
    dt: f64,
    outcome: Outcome,
    e: Option<f64>,
}

/// Runs `kinkseg tradeoff dem`.
pub fn run(args: &DemArgs) -> anyhow::Result<()> {
    super::on_threads(args.threads, || study(args))
}

fn study(args: &DemArgs) -> anyhow::Result<()> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| super::default_out("dem"));
    let load_before = load_average();
    let started = Instant::now();
    let command = super::command_line("dem", args.quick, args.cycles, args.threads);
    let cycles = args
        .cycles
        .unwrap_or(if args.quick { QUICK_CYCLES } else { CYCLES });
    let skip = if args.quick { 0 } else { SKIP_STROBES };
    let base = scene_file(args.quick)?;
    let base_scene = base.resolve().context("the study's scene")?;
    let _od = super::claim_out(&out, &["dem.csv", "dem.md", "dem.png"], &["runs"])?;
    eprintln!(
        "tradeoff dem: preparing the kinked layer once ({} grains, t_c = {:.4} τ, t_c/{})",
        base_scene.grains(),
        base_scene.material.t_c,
        base.contact.steps_per_contact
    );
    let start = match prepare_start(&base_scene)? {
        Ok(s) => s,
        Err(why) => anyhow::bail!("the study's scene could not be prepared: {why}"),
    };
    let v_imp = impact_speed(&base_scene);
    eprintln!(
        "prepared in {:.0} s: {} grains; layer impact speed {:.2} √(gσ) (inelastic ball at Γ = {:.2})",
        started.elapsed().as_secs_f64(),
        start.particles.len(),
        v_imp,
        base_scene.drive.gamma()
    );
    let list = settings(args.quick);
    let mut done: Vec<Done> = Vec::new();
    for (k, s) in list.iter().enumerate() {
        let t0 = Instant::now();
        eprintln!("[{}/{}] {}", k + 1, list.len(), s.label());
        let row = one(s, &base, &start, &out.join("runs"), (cycles, skip, v_imp))?;
        match &row.outcome {
            Outcome::Ran(m) => eprintln!(
                "  {:.0} s: {:.3e} particle-steps/s, overlap {:.2} % σ, airborne {:.3} T, zone {:.2} σ, e {:.4}",
                t0.elapsed().as_secs_f64(),
                m.particle_steps_per_s,
                100.0 * m.max_overlap_sigma,
                m.airborne_t,
                m.zone_width_m / base.layer.sigma_m,
                row.e.unwrap_or(f64::NAN)
            ),
            Outcome::Refused(why) => eprintln!("  refused: {why}"),
        }
        done.push(row);
        let prov = provenance(&command, &load_before, started.elapsed().as_secs_f64());
        let table = build_table(&done, &base, v_imp, &prov, cycles);
        table.write(&out, "dem")?;
    }
    let prov = provenance(&command, &load_before, started.elapsed().as_secs_f64());
    let table = build_table(&done, &base, v_imp, &prov, cycles);
    table.write(&out, "dem")?;
    plot(&out.join("dem.png"), &table)?;
    println!(
        "tradeoff dem: {} settings in {:.0} s; wrote {}/dem.csv, dem.md, dem.png",
        done.len(),
        started.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}

/// Runs one setting: its scene, e from the collision harness, the layer run.
fn one(
    s: &Setting,
    base: &SceneFile,
    start: &Start,
    runs: &Path,
    (cycles, skip, v_imp): (f64, usize, f64),
) -> anyhow::Result<Done> {
    let scene = match at_setting(base, s)? {
        Ok(sc) => sc,
        Err(why) => {
            return Ok(Done {
                setting: s.clone(),
                dt: s.t_c / s.steps,
                outcome: Outcome::Refused(why),
                e: None,
            });
        }
    };
    let e = unit_head_on(scene.material, scene.dt, v_imp)
        .ok()
        .map(|r| r.0);
    let mut from = start.clone();
    if s.nudged {
        from.particles.pos[0].y += NUDGE_SIGMA;
    }
    let outcome = run_setting(&scene, &from, &runs.join(s.dir_name()), cycles, skip)?;
    Ok(Done {
        setting: s.clone(),
        dt: scene.dt,
        outcome,
        e,
    })
}

/// |x − r| / |r| (NaN when either is missing).
pub(super) fn rel(x: f64, r: f64) -> f64 {
    (x - r).abs() / r.abs()
}

fn build_table(done: &[Done], base: &SceneFile, v_imp: f64, prov: &str, cycles: f64) -> Table {
    let sigma = base.layer.sigma_m;
    let find = |t_c: f64, steps: f64, nudged: bool| {
        done.iter().find_map(|d| match &d.outcome {
            Outcome::Ran(m)
                if d.setting.t_c == t_c
                    && d.setting.steps == steps
                    && d.setting.nudged == nudged =>
            {
                Some((d.setting.label(), m.clone()))
            }
            _ => None,
        })
    };
    let reference = done
        .first()
        .and_then(|d| find(d.setting.t_c, d.setting.steps, false));
    let material = base.resolve().map(|s| s.material).ok();
    let e_target = material.map_or(f64::NAN, |m| target_e(&m, v_imp));
    let mut t = Table::new(&COLUMNS, prov);
    for d in done {
        let s = &d.setting;
        let against: Option<(String, Measured)> = if s.nudged {
            find(s.t_c, s.steps, false)
        } else {
            reference.clone()
        };
        let mut row: Vec<Cell> = vec![s.label().into(), s.t_c.into(), s.steps.into(), d.dt.into()];
        let err_e = d.e.map_or(f64::NAN, |e| rel(e, e_target));
        match &d.outcome {
            Outcome::Refused(why) => {
                row.extend([
                    Cell::from("refused"),
                    why.as_str().into(),
                    "".into(),
                    Cell::Num(f64::NAN),
                    cycles.into(),
                    v_imp.into(),
                    e_target.into(),
                    d.e.unwrap_or(f64::NAN).into(),
                    err_e.into(),
                ]);
                row.extend((0..COLUMNS.len() - row.len()).map(|_| Cell::Num(f64::NAN)));
            }
            Outcome::Ran(m) => {
                let (name, r) = match &against {
                    Some((n, r)) => (n.clone(), Some(r)),
                    None => (String::new(), None),
                };
                let err_air = r.map_or(f64::NAN, |r| rel(m.airborne_t, r.airborne_t));
                let err_drift = r.map_or(f64::NAN, |r| {
                    (m.kink_drift_m - r.kink_drift_m).abs() / r.zone_width_m
                });
                let err_zone = r.map_or(f64::NAN, |r| rel(m.zone_width_m, r.zone_width_m));
                let errs = [err_e, err_air, err_drift, err_zone];
                let max_err = if errs.iter().any(|e| e.is_nan()) {
                    f64::NAN
                } else {
                    errs.into_iter().fold(0.0, f64::max)
                };
                row.extend([
                    Cell::from("ran"),
                    "".into(),
                    name.into(),
                    (m.grains as f64).into(),
                    m.cycles.into(),
                    v_imp.into(),
                    e_target.into(),
                    d.e.unwrap_or(f64::NAN).into(),
                    err_e.into(),
                    m.max_overlap_sigma.into(),
                    m.airborne_t.into(),
                    err_air.into(),
                    (m.kink_drift_m / sigma).into(),
                    err_drift.into(),
                    (m.zone_width_m / sigma).into(),
                    (m.zone_width_err_m / sigma).into(),
                    err_zone.into(),
                    max_err.into(),
                    m.particle_steps_per_s.into(),
                    (m.wall_s / m.cycles).into(),
                    m.wall_s.into(),
                ]);
            }
        }
        t.push(row);
    }
    t
}

/// Largest error against wall time per cycle, one series per t_c (the noise row apart).
fn plot(path: &Path, t: &Table) -> anyhow::Result<()> {
    let (tc, cost, err) = (
        t.column("t_c_tau"),
        t.column("wall_s_per_cycle"),
        t.column("max_err"),
    );
    let labels: Vec<String> = t
        .rows
        .iter()
        .map(|r| match &r[0] {
            Cell::Text(s) => s.clone(),
            Cell::Num(v) => v.to_string(),
        })
        .collect();
    let points: Vec<(String, f64, f64)> = (0..t.rows.len())
        .filter_map(|i| {
            let (c, e) = (cost[i]?, err[i]?);
            let group = if labels[i].contains("nudged") {
                "noise floor (nudged)".to_string()
            } else {
                format!("t_c = {} τ", tc[i]?)
            };
            Some((group, c, e))
        })
        .collect();
    error_cost_plot(
        path,
        "DEM: largest error (e, airborne time, kink drift, zone width) against cost",
        "wall time per cycle T (s)",
        "largest relative error",
        &points,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// At Γ = √(1 + π²) the inelastic ball flies exactly one period: it leaves at sin φ0 = 1/Γ
    /// with the plate's speed v0 = Aω cos φ0 = gT/2 and lands one T later on the plate moving
    /// at v0 again, so it hits at |v0 − gT − v0| = gT (analytic; the solver's root search is
    /// good to 1e-4). At the study's Γ = 5.2 (f/2, a longer flight) it lands faster than gT.
    #[test]
    fn impact_speed_of_the_one_period_ball_is_g_t() {
        let (f, g) = (69.0, 9.81);
        let gamma = (1.0 + std::f64::consts::PI.powi(2)).sqrt();
        let v = inelastic_ball_impact_m_s(gamma, f, g);
        assert!((v / (g / f) - 1.0).abs() < 1e-3, "{v} vs {}", g / f);
        assert!(inelastic_ball_impact_m_s(5.2, f, g) > g / f);
    }

    #[test]
    fn settings_start_with_the_reference_and_end_with_the_noise_row() {
        let s = settings(false);
        assert_eq!(s.len(), 13);
        assert_eq!((s[0].t_c, s[0].steps), REFERENCE);
        assert!(s[12].nudged && (s[12].t_c, s[12].steps) == DEMO);
        assert!(settings(true).len() == 2);
    }
}
