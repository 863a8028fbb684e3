//! `kinkseg tradeoff fidelity` (issue #8): what a scene may leave out. The full model is the
//! built-in `tradeoff-fidelity` (40 σ × 10 σ, depth 5, 8 glass grains of 3 σ on the surface near
//! the kink, μ = 0.5, the demo's contact setting t_c = 0.01 τ, t_c/20); each row takes one thing
//! away and is compared with the row it differs from by that one thing:
//!
//! | row | against | what it leaves out |
//! |---|---|---|
//! | monodisperse, Ly = 10 σ | full | the large grains |
//! | monodisperse, Ly = 4 σ, 2 σ | monodisperse, Ly = 10 σ | y width (a thinner periodic y) |
//! | μ = 0 | full | friction, hence rotation |
//!
//! **Rotation**: the scene has no rotation switch; μ = 0 is how it says "no rotation" (no
//! tangential force, so no torque, and ω stays 0). The engine still runs the same tangential
//! kernel with a zero cap at μ = 0 (it does not skip it), so "rotation on vs off at μ = 0" is
//! the same run by construction and cannot be separated; the row compares μ = 0 with μ = 0.5.
//!
//! Every row is prepared anew (the scenes differ in their grains), so each difference holds the
//! chaotic spread of a fresh preparation as well: `tradeoff dem`'s nudged row measures that
//! floor for the same observables. Measured per row (definitions in [`super::dem::run`](mod@super::dem::run)):
//! cost (particle-steps/s, wall per cycle, and its ratio to the full model's), zone width, kink
//! drift, airborne time, down-flow at the kink. `--quick`: 24 σ × 4 σ, depth 3, 5 T, two rows
//! (the monodisperse layer at μ = 0.5 and μ = 0).

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use kinkseg_sim::scene::SceneFile;

use super::dem::run::{Measured, Outcome, prepare_start, run_setting};
use super::dem::{SKIP_STROBES, rel};
use super::table::{Cell, Table, error_cost_plot};
use super::table::{load_average, provenance};

/// Arguments of `kinkseg tradeoff fidelity`.
#[derive(Debug, Clone, Args)]
pub struct FidelityArgs {
    /// Output folder (tables, plot, and one simulation folder per row under runs/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Production cycles T per row (default: the scene's, 8).
    #[arg(long)]
    pub cycles: Option<f64>,
    /// A tiny version (a few hundred grains, 5 T, two rows), for the tests.
    #[arg(long)]
    pub quick: bool,
    /// Worker threads (default: all cores); results do not depend on it, cost does.
    #[arg(long)]
    pub threads: Option<usize>,
}

/// The table's columns.
pub const COLUMNS: [&str; 25] = [
    "model",
    "ly_sigma",
    "large_grains",
    "friction",
    "rotates",
    "status",
    "reason",
    "against",
    "grains",
    "cycles",
    "particle_steps_per_s",
    "wall_s_per_cycle",
    "cost_vs_full",
    "prepare_s",
    "max_overlap_sigma",
    "airborne_T",
    "d_airborne_rel",
    "kink_drift_sigma",
    "d_drift_per_zone",
    "zone_width_sigma",
    "zone_width_err_sigma",
    "d_zone_rel",
    "downflow_mm_s",
    "d_downflow_rel",
    "max_change",
];

/// One model of the study: what it keeps, and which row it is compared with.
#[derive(Debug, Clone, PartialEq)]
struct Model {
    name: &'static str,
    ly_sigma: f64,
    large: bool,
    friction: f64,
    against: Option<&'static str>,
}

const FULL: &str = "full: Ly = 10 σ, large grains, μ = 0.5";
const MONO10: &str = "monodisperse, Ly = 10 σ";

fn models(quick: bool) -> Vec<Model> {
    let m = |name, ly_sigma, large, friction, against| Model {
        name,
        ly_sigma,
        large,
        friction,
        against,
    };
    if quick {
        return vec![
            m("monodisperse, μ = 0.5", 4.0, false, 0.5, None),
            m(
                "monodisperse, μ = 0",
                4.0,
                false,
                0.0,
                Some("monodisperse, μ = 0.5"),
            ),
        ];
    }
    vec![
        m(FULL, 10.0, true, 0.5, None),
        m(MONO10, 10.0, false, 0.5, Some(FULL)),
        m("monodisperse, Ly = 4 σ", 4.0, false, 0.5, Some(MONO10)),
        m("monodisperse, Ly = 2 σ", 2.0, false, 0.5, Some(MONO10)),
        m("μ = 0 (no rotation)", 10.0, true, 0.0, Some(FULL)),
    ]
}

/// The scene file of one model.
fn scene_of(base: &SceneFile, m: &Model) -> SceneFile {
    let mut f = base.clone();
    f.layer.ly_m = m.ly_sigma * f.layer.sigma_m;
    if !m.large {
        f.large.clear();
    }
    f.contact.friction = m.friction;
    f
}

/// The full model's file (quick: its tiny version).
fn base_file(quick: bool) -> anyhow::Result<SceneFile> {
    let mut f = crate::io::scenes::load_dem("tradeoff-fidelity")?;
    if quick {
        f.layer.lx_m = 24.0 * f.layer.sigma_m;
        f.layer.depth = 3.0;
        f.kink.f2_cycles = 4.0;
        f.large.clear();
    }
    Ok(f)
}

/// A finished row before the comparisons.
struct Done {
    model: Model,
    outcome: Outcome,
    prepare_s: f64,
}

/// Runs `kinkseg tradeoff fidelity`.
pub fn run(args: &FidelityArgs) -> anyhow::Result<()> {
    super::on_threads(args.threads, || study(args))
}

fn study(args: &FidelityArgs) -> anyhow::Result<()> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| super::default_out("fidelity"));
    let load_before = load_average();
    let started = Instant::now();
    let command = super::command_line("fidelity", args.quick, args.cycles, args.threads);
    let base = base_file(args.quick)?;
    let cycles = args.cycles.unwrap_or(if args.quick {
        super::dem::QUICK_CYCLES
    } else {
        base.cycles
    });
    let skip = if args.quick { 0 } else { SKIP_STROBES };
    let _od = super::claim_out(
        &out,
        &["fidelity.csv", "fidelity.md", "fidelity.png"],
        &["runs"],
    )?;
    let list = models(args.quick);
    let mut done = Vec::new();
    for (k, m) in list.iter().enumerate() {
        eprintln!("[{}/{}] {}", k + 1, list.len(), m.name);
        let row = one(m, &base, &out.join("runs"), cycles, skip)?;
        match &row.outcome {
            Outcome::Ran(r) => eprintln!(
                "  prepared in {:.0} s, ran in {:.0} s: {} grains, {:.3e} particle-steps/s, zone {:.2} σ, airborne {:.3} T",
                row.prepare_s,
                r.wall_s,
                r.grains,
                r.particle_steps_per_s,
                r.zone_width_m / base.layer.sigma_m,
                r.airborne_t
            ),
            Outcome::Refused(why) => eprintln!("  refused: {why}"),
        }
        done.push(row);
        let prov = provenance(&command, &load_before, started.elapsed().as_secs_f64());
        build_table(&done, &base, &prov, cycles).write(&out, "fidelity")?;
    }
    let prov = provenance(&command, &load_before, started.elapsed().as_secs_f64());
    let table = build_table(&done, &base, &prov, cycles);
    table.write(&out, "fidelity")?;
    plot(&out.join("fidelity.png"), &table)?;
    println!(
        "tradeoff fidelity: {} models in {:.0} s; wrote {}/fidelity.csv, fidelity.md, fidelity.png",
        done.len(),
        started.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}

fn one(m: &Model, base: &SceneFile, runs: &Path, cycles: f64, skip: usize) -> anyhow::Result<Done> {
    let t0 = Instant::now();
    let refused = |why: String| Done {
        model: m.clone(),
        outcome: Outcome::Refused(why),
        prepare_s: f64::NAN,
    };
    let scene = match scene_of(base, m).resolve() {
        Ok(s) => s,
        Err(e) => return Ok(refused(e.to_string())),
    };
    let start = match prepare_start(&scene)? {
        Ok(s) => s,
        Err(why) => return Ok(refused(why)),
    };
    let prepare_s = t0.elapsed().as_secs_f64();
    let dir = runs.join(
        m.name
            .replace([' ', ',', '=', ':', 'σ', 'μ'], "")
            .replace('.', "p"),
    );
    let outcome = run_setting(&scene, &start, &dir, cycles, skip)?;
    Ok(Done {
        model: m.clone(),
        outcome,
        prepare_s,
    })
}

fn build_table(done: &[Done], base: &SceneFile, prov: &str, cycles: f64) -> Table {
    let sigma = base.layer.sigma_m;
    let ran = |name: &str| {
        done.iter().find_map(|d| match &d.outcome {
            Outcome::Ran(m) if d.model.name == name => Some(m.clone()),
            _ => None,
        })
    };
    let full: Option<Measured> = done.first().and_then(|d| ran(d.model.name));
    let large_count = |m: &Model| -> f64 {
        if m.large {
            base.large.iter().map(|g| g.count as f64).sum()
        } else {
            0.0
        }
    };
    let mut t = Table::new(&COLUMNS, prov);
    for d in done {
        let m = &d.model;
        let mut row: Vec<Cell> = vec![
            m.name.into(),
            m.ly_sigma.into(),
            large_count(m).into(),
            m.friction.into(),
            if m.friction > 0.0 { "yes" } else { "no" }.into(),
        ];
        match &d.outcome {
            Outcome::Refused(why) => {
                row.extend([
                    Cell::from("refused"),
                    why.as_str().into(),
                    m.against.unwrap_or("").into(),
                    Cell::Num(f64::NAN),
                    cycles.into(),
                ]);
                row.extend((0..COLUMNS.len() - row.len()).map(|_| Cell::Num(f64::NAN)));
            }
            Outcome::Ran(r) => {
                let against = m.against.map_or_else(|| ran(m.name), ran);
                let wall_pc = r.wall_s / r.cycles;
                let d_air = against
                    .as_ref()
                    .map_or(f64::NAN, |a| rel(r.airborne_t, a.airborne_t));
                let d_drift = against.as_ref().map_or(f64::NAN, |a| {
                    (r.kink_drift_m - a.kink_drift_m).abs() / a.zone_width_m
                });
                let d_zone = against
                    .as_ref()
                    .map_or(f64::NAN, |a| rel(r.zone_width_m, a.zone_width_m));
                let d_down = against
                    .as_ref()
                    .map_or(f64::NAN, |a| rel(r.downflow_m_s, a.downflow_m_s));
                let changes = [d_air, d_drift, d_zone, d_down];
                let max_change = if changes.iter().any(|c| c.is_nan()) {
                    f64::NAN
                } else {
                    changes.into_iter().fold(0.0, f64::max)
                };
                row.extend([
                    Cell::from("ran"),
                    "".into(),
                    m.against.unwrap_or(m.name).into(),
                    (r.grains as f64).into(),
                    r.cycles.into(),
                    r.particle_steps_per_s.into(),
                    wall_pc.into(),
                    full.as_ref()
                        .map_or(f64::NAN, |f| wall_pc / (f.wall_s / f.cycles))
                        .into(),
                    d.prepare_s.into(),
                    r.max_overlap_sigma.into(),
                    r.airborne_t.into(),
                    d_air.into(),
                    (r.kink_drift_m / sigma).into(),
                    d_drift.into(),
                    (r.zone_width_m / sigma).into(),
                    (r.zone_width_err_m / sigma).into(),
                    d_zone.into(),
                    (r.downflow_m_s * 1e3).into(),
                    d_down.into(),
                    max_change.into(),
                ]);
            }
        }
        t.push(row);
    }
    t
}

/// Largest change against wall time per cycle, one point per model.
fn plot(path: &Path, t: &Table) -> anyhow::Result<()> {
    let (cost, change) = (t.column("wall_s_per_cycle"), t.column("max_change"));
    let points: Vec<(String, f64, f64)> = t
        .rows
        .iter()
        .enumerate()
        .filter_map(|(i, r)| {
            let name = match &r[0] {
                Cell::Text(s) => s.clone(),
                Cell::Num(v) => v.to_string(),
            };
            Some((name, cost[i]?, change[i]?))
        })
        .collect();
    error_cost_plot(
        path,
        "scene fidelity: largest change (zone, drift, airborne time, down-flow) against cost",
        "wall time per cycle T (s)",
        "largest relative change",
        &points,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each model differs from the one it is compared with in exactly one thing.
    #[test]
    fn each_model_changes_one_thing_from_its_reference() {
        for quick in [false, true] {
            let list = models(quick);
            for m in &list {
                let Some(a) = m.against else { continue };
                let r = list.iter().find(|x| x.name == a).expect("reference listed");
                let diffs = [
                    m.ly_sigma != r.ly_sigma,
                    m.large != r.large,
                    m.friction != r.friction,
                ];
                assert_eq!(
                    diffs.iter().filter(|&&d| d).count(),
                    1,
                    "{} vs {}",
                    m.name,
                    a
                );
            }
        }
    }
}
