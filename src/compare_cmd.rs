//! `kinkseg compare --measured TRACKDIR --simulated SIMDIR|SWEEPDIR`: measured against
//! simulated trapping, side by side in the same units, with a verdict per quantity.
//!
//! - **Zone width**: measured from where tracked grains start moving towards the kink
//!   ([`crate::trapping`]); simulated from the |u|² profile of `kinkseg analyze SIMDIR` (the
//!   paper's Fig. 4 definition), or from a sweep's fit of width against V_max at the measured
//!   V_max; and, for a SIMDIR, also by the measured rule applied to the simulation's own large
//!   grains (so that the two definitions can be told apart from the two systems).
//! - **Trapped grains per unit kink length** (last fifth of the run) and the monolayer bound.
//! - **Approach speed** towards the kink (mean d|d|/dt inside the zone).
//! - **Kink speed at leak-out** (layer depths per 2T; the paper: about 2).
//!
//! Verdict: *agrees* when |measured − simulated| ≤ 2·√(σ_m² + σ_s²), *differs* otherwise,
//! *not available* when either side lacks the value or its uncertainty (said why).
//! Writes `OUT/compare.json`, `compare.png`, `distance_side_by_side.png` and a self-contained
//! `report.html` (default OUT: `TRACKDIR/compare`).

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Args;
use serde_json::{Value, json};

use crate::analyze_sim::AnalyzeArgs;
use crate::analyze_track::{analyse_dir, distance_chart, write_outputs};
use crate::report::{esc, img};
use crate::trapping::{KinkLines, Track, Trapping, TrappingParams, analyse};
use crate::xyplot::{Chart, Mark, PALETTE, Series, panels};

/// Arguments of `kinkseg compare`.
#[derive(Debug, Clone, Args)]
pub struct CompareArgs {
    /// A track folder (from `kinkseg track`), analysed here if not yet.
    #[arg(long)]
    pub measured: PathBuf,
    /// A simulation folder (from `kinkseg simulate`) or a gathered sweep folder (fit.json).
    #[arg(long)]
    pub simulated: PathBuf,
    /// The measured experiment's V_max (m/s), for a sweep's fit (default: the SIMDIR's, or a
    /// drive sidecar given with --drive).
    #[arg(long)]
    pub v_max_m_s: Option<f64>,
    /// The drive sidecar `<stem>.toml` written by `kinkseg drive` (its v_max_m_s).
    #[arg(long)]
    pub drive: Option<PathBuf>,
    /// Kink lines for the measured side from this CSV (`frame, kink, y, x` px) instead of the
    /// tracker's (as `kinkseg analyze --kinks`).
    #[arg(long, value_name = "CSV")]
    pub kinks: Option<PathBuf>,
    /// Output folder (default: MEASURED/compare).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// One compared quantity: value ± uncertainty on each side, in `unit`.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantity {
    /// What it is.
    pub name: String,
    /// Unit of the numbers.
    pub unit: String,
    /// Measured value and uncertainty (NaN: not available).
    pub measured: (f64, f64),
    /// Simulated value and uncertainty.
    pub simulated: (f64, f64),
    /// Where the simulated value comes from.
    pub simulated_from: String,
}

impl Quantity {
    /// agrees / differs / not available, by the module's rule.
    pub fn verdict(&self) -> &'static str {
        let (m, s) = (self.measured, self.simulated);
        if !(m.0.is_finite() && s.0.is_finite()) {
            return "not available";
        }
        if !(m.1.is_finite() && s.1.is_finite()) {
            return "no uncertainty";
        }
        if (m.0 - s.0).abs() <= 2.0 * (m.1 * m.1 + s.1 * s.1).sqrt() {
            "agrees"
        } else {
            "differs"
        }
    }
}

/// The comparison: the quantities and the analyses behind them.
pub struct Comparison {
    /// The quantities.
    pub quantities: Vec<Quantity>,
    /// The measured analysis.
    pub measured: (Trapping, TrappingParams),
    /// The simulation's own large grains by the same rule (a SIMDIR only).
    pub simulated: Option<(Trapping, TrappingParams)>,
    /// V_max used (m/s).
    pub v_max_m_s: f64,
    /// Measured and simulated folders.
    pub dirs: (PathBuf, PathBuf),
}

fn read_json(path: &Path) -> anyhow::Result<Value> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))
}

fn f(v: &Value, k: &str) -> f64 {
    v.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN)
}

fn analyze_args(dir: &Path, kinks: Option<&Path>) -> AnalyzeArgs {
    AnalyzeArgs {
        kinks: kinks.map(Path::to_path_buf),
        ..AnalyzeArgs::for_dir(dir, 2)
    }
}

/// The trapping analysis of a simulation's own large grains (species ≥ 1) against its own
/// kink lines, with the same rule as for tracks; written to `SIMDIR/analysis/trapping/`.
pub fn sim_trapping(dir: &Path) -> anyhow::Result<(Trapping, TrappingParams)> {
    let text = std::fs::read_to_string(dir.join("scene.toml"))
        .with_context(|| format!("{}: no scene.toml", dir.display()))?;
    let file = kinkseg_sim::scene::SceneFile::from_toml(&text)?;
    let Some(large) = file.large.first() else {
        bail!(
            "{}: the scene has no large grains to compare trapping with",
            dir.display()
        );
    };
    let df = crate::sim_out::read_strobe(dir)?;
    let fcol = |n: &str| -> anyhow::Result<Vec<f64>> {
        Ok(df.column(n)?.f64()?.into_no_null_iter().collect())
    };
    let ucol = |n: &str| -> anyhow::Result<Vec<u32>> {
        Ok(df.column(n)?.u32()?.into_no_null_iter().collect())
    };
    let (frame, id, species) = (ucol("frame")?, ucol("id")?, ucol("species")?);
    let (x, y) = (fcol("x_m")?, fcol("y_m")?);
    let mut order: Vec<usize> = (0..frame.len()).filter(|&i| species[i] >= 1).collect();
    order.sort_by_key(|&i| (id[i], frame[i]));
    let mut tracks: Vec<Track> = Vec::new();
    for i in order {
        if tracks.last().is_none_or(|t| t.id != u64::from(id[i])) {
            tracks.push(Track {
                id: u64::from(id[i]),
                ..Track::default()
            });
        }
        let t = tracks.last_mut().expect("pushed");
        t.frame.push(u64::from(frame[i]));
        t.x.push(x[i]);
        t.y.push(y[i]);
    }
    let frames = frame.iter().copied().max().map_or(0, |m| m as usize + 1);
    let k = crate::analyze_track::read_columns(
        &dir.join("kinks.csv"),
        &["frame", "kink", "y_m", "x_m"],
    )?;
    let rows: Vec<(u64, u32, f64, f64)> = (0..k[0].len())
        .map(|i| (k[0][i] as u64, k[1][i] as u32, k[2][i], k[3][i]))
        .collect();
    let period_s = 1.0 / file.drive.frequency_hz;
    let interval = f64::from(file.output.strobe_every_periods.max(1)) * period_s;
    let params = TrappingParams {
        frame_interval_s: interval,
        period_s,
        layer_depth_m: file.layer.depth * file.layer.sigma_m,
        large_diameter_m: large.diameter_m,
        trap_distance_m: crate::trapping::DEFAULT_TRAP_DIAMETERS * large.diameter_m,
        half_window: ((2.0 * period_s / interval).round() as usize).max(2),
        period_y_m: Some(file.layer.ly_m),
        kink_length_m: file.layer.ly_m,
    };
    let r = analyse(
        &tracks,
        &KinkLines::from_rows(&rows, frames),
        frames,
        &params,
    )
    .with_context(|| format!("trapping of the large grains in {}", dir.display()))?;
    write_outputs(
        &dir.join("analysis/trapping"),
        &format!("simulation: {}", dir.display()),
        &r,
        &params,
    )?;
    Ok((r, params))
}

/// Compares `measured` (a track folder) with `simulated` (a SIMDIR or a sweep folder).
pub fn compare(
    measured: &Path,
    simulated: &Path,
    v_max: Option<f64>,
    kinks: Option<&Path>,
) -> anyhow::Result<Comparison> {
    let m = analyse_dir(&analyze_args(measured, kinks))?;
    write_outputs(
        &measured.join("analysis"),
        &format!("tracks: {}", measured.display()),
        &m.0,
        &m.1,
    )?;
    let mj = read_json(&measured.join("analysis/analysis.json"))?;
    let mut q = Vec::new();
    let sim_side;
    let v_used;
    let measured_zone = (
        f(&mj, "zone_width_m") * 1e3,
        f(&mj, "zone_width_err_m") * 1e3,
    );
    if simulated.join("fit.json").exists() {
        let fit = read_json(&simulated.join("fit.json"))?;
        let Some(v) = v_max else {
            bail!(
                "comparing with a sweep needs the measured V_max: give --v-max-m-s or --drive DRIVE.toml"
            );
        };
        let (a, b) = (f(&fit, "slope_s"), f(&fit, "intercept_m"));
        let (sa, sb, cov) = (
            f(&fit, "slope_err_s"),
            f(&fit, "intercept_err_m"),
            f(&fit, "cov_slope_intercept_m_s"),
        );
        let scale = f(&fit, "chi2_per_dof").max(1.0);
        let cov = if cov.is_finite() { cov } else { 0.0 };
        let var = (v * v * sa * sa + sb * sb + 2.0 * v * cov)
            * if scale.is_finite() { scale } else { 1.0 };
        q.push(Quantity {
            name: "trapping zone width".into(),
            unit: "mm".into(),
            measured: measured_zone,
            simulated: ((a * v + b) * 1e3, var.max(0.0).sqrt() * 1e3),
            simulated_from: format!("sweep fit at V_max = {v:.4} m/s ({})", simulated.display()),
        });
        sim_side = None;
        v_used = v;
    } else if simulated.join("scene.toml").exists() {
        let aj = simulated.join("analysis/analysis.json");
        if !aj.exists() {
            crate::analyze_sim::run(&analyze_args(simulated, None))?;
        }
        let sj = read_json(&aj)?;
        v_used = v_max.unwrap_or(f(&sj, "v_max_m_s"));
        q.push(Quantity {
            name: "trapping zone width".into(),
            unit: "mm".into(),
            measured: measured_zone,
            simulated: (
                f(&sj, "zone_width_m") * 1e3,
                f(&sj, "zone_width_err_m") * 1e3,
            ),
            simulated_from: "|u|² profile of the simulation (analyze SIMDIR)".into(),
        });
        let s = sim_trapping(simulated)?;
        let sj = read_json(&simulated.join("analysis/trapping/analysis.json"))?;
        let pairs = [
            (
                "trapping zone width (grain-approach rule)",
                "mm",
                "zone_width_m",
                "zone_width_err_m",
                1e3,
            ),
            (
                "trapped grains per unit kink length",
                "1/mm",
                "trapped_per_length_per_m",
                "trapped_per_length_err_per_m",
                1e-3,
            ),
            (
                "approach speed towards the kink",
                "mm/s",
                "approach_speed_m_s",
                "approach_speed_err_m_s",
                1e3,
            ),
        ];
        for (name, unit, k, ke, scale) in pairs {
            q.push(Quantity {
                name: name.into(),
                unit: unit.into(),
                measured: (f(&mj, k) * scale, f(&mj, ke) * scale),
                simulated: (f(&sj, k) * scale, f(&sj, ke) * scale),
                simulated_from: "the simulation's own large grains, same rule".into(),
            });
        }
        let leak = |r: &Trapping, p: &TrappingParams| {
            let v = &r.leak_kink_speeds_m_s;
            let (mn, se) = crate::trapping::mean_se(v);
            let f2 = 2.0 * p.period_s / p.layer_depth_m;
            (mn * f2, se * f2)
        };
        q.push(Quantity {
            name: "kink speed at leak-out".into(),
            unit: "layer depths / 2T".into(),
            measured: leak(&m.0, &m.1),
            simulated: leak(&s.0, &s.1),
            simulated_from: "the simulation's own large grains, same rule".into(),
        });
        sim_side = Some(s);
    } else {
        bail!(
            "{}: neither a simulation folder (scene.toml) nor a gathered sweep (fit.json; run `kinkseg sweep gather` first)",
            simulated.display()
        );
    }
    Ok(Comparison {
        quantities: q,
        measured: m,
        simulated: sim_side,
        v_max_m_s: v_used,
        dirs: (measured.to_path_buf(), simulated.to_path_buf()),
    })
}

/// The comparison as an HTML section (table, plots embedded from `out`).
pub fn html_section(c: &Comparison, out: &Path) -> String {
    let mut s = format!(
        "<h2>Measured vs simulated</h2><p>Measured: <code>{}</code>; simulated: <code>{}</code>; V<sub>max</sub> = {:.4} m/s. Verdict: agrees when |m − s| ≤ 2√(σ<sub>m</sub>² + σ<sub>s</sub>²).</p><table><tr><th>quantity</th><th>measured</th><th>simulated</th><th>verdict</th><th>simulated from</th></tr>",
        esc(&c.dirs.0.display().to_string()),
        esc(&c.dirs.1.display().to_string()),
        c.v_max_m_s
    );
    let fmt = |v: (f64, f64)| {
        if v.0.is_finite() {
            format!("{:.4} ± {:.4}", v.0, v.1)
        } else {
            "—".into()
        }
    };
    for q in &c.quantities {
        let v = q.verdict();
        let class = if v == "agrees" {
            "ok"
        } else if v == "differs" {
            "bad"
        } else {
            ""
        };
        s.push_str(&format!(
            "<tr><td>{} ({})</td><td>{}</td><td>{}</td><td class=\"{class}\">{v}</td><td>{}</td></tr>",
            esc(&q.name),
            esc(&q.unit),
            fmt(q.measured),
            fmt(q.simulated),
            esc(&q.simulated_from)
        ));
    }
    s.push_str("</table>");
    s.push_str(&img(&out.join("compare.png"), "measured vs simulated"));
    s.push_str(&img(
        &out.join("distance_side_by_side.png"),
        "distance to kink, measured and simulated",
    ));
    s
}

/// Writes compare.json, the plots and report.html into `out`.
pub fn write(c: &Comparison, out: &Path) -> anyhow::Result<()> {
    let mut od =
        crate::outdir::OutputDir::claim(out, "compare", crate::outdir::Existing::Replace, false)?;
    od.files([
        "compare.json",
        "compare.png",
        "distance_side_by_side.png",
        "report.html",
    ])?;
    let js = json!({
        "measured": c.dirs.0.display().to_string(),
        "simulated": c.dirs.1.display().to_string(),
        "v_max_m_s": c.v_max_m_s,
        "rule": "agrees when |m - s| <= 2 sqrt(sm^2 + ss^2)",
        "quantities": c.quantities.iter().map(|q| json!({
            "name": q.name, "unit": q.unit,
            "measured": q.measured.0, "measured_err": q.measured.1,
            "simulated": q.simulated.0, "simulated_err": q.simulated.1,
            "simulated_from": q.simulated_from, "verdict": q.verdict(),
        })).collect::<Vec<_>>(),
    });
    crate::atomic::write_atomic(&out.join("compare.json"), |w| {
        Ok(w.write_all(serde_json::to_string_pretty(&js)?.as_bytes())?)
    })?;
    let charts: Vec<Chart> = c
        .quantities
        .iter()
        .map(|q| Chart {
            title: q.name.clone(),
            x_label: "0: measured, 1: simulated".into(),
            y_label: q.unit.clone(),
            series: vec![
                Series {
                    name: "measured".into(),
                    points: vec![(0.0, q.measured.0, q.measured.1)],
                    color: PALETTE[0],
                    mark: Mark::ErrorBars,
                },
                Series {
                    name: "simulated".into(),
                    points: vec![(1.0, q.simulated.0, q.simulated.1)],
                    color: PALETTE[1],
                    mark: Mark::ErrorBars,
                },
            ],
            ..Chart::default()
        })
        .collect();
    panels(
        &out.join("compare.png"),
        &charts,
        (380 * charts.len().max(1) as u32, 420),
    )?;
    let mut side = vec![distance_chart(
        "measured (tracked frames)",
        &c.measured.0,
        &c.measured.1,
    )];
    if let Some((r, p)) = &c.simulated {
        side.push(distance_chart("simulated (the DEM's large grains)", r, p));
    }
    panels(&out.join("distance_side_by_side.png"), &side, (1500, 600))?;
    let body = format!(
        "<h1>kinkseg compare</h1>{}<p>Reproduce: <code>kinkseg compare --measured {} --simulated {}</code></p>",
        html_section(c, out),
        esc(&c.dirs.0.display().to_string()),
        esc(&c.dirs.1.display().to_string())
    );
    crate::report::write(
        &out.join("report.html"),
        &crate::report::page("kinkseg compare", &body),
    )
}

fn drive_v_max(path: &Path) -> anyhow::Result<f64> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let t: toml::Table = toml::from_str(&text).with_context(|| format!("{}", path.display()))?;
    t.get("v_max_m_s")
        .and_then(toml::Value::as_float)
        .with_context(|| {
            format!(
                "{}: no v_max_m_s (a sidecar written by `kinkseg drive`)",
                path.display()
            )
        })
}

/// Runs `kinkseg compare`.
pub fn run(args: &CompareArgs) -> anyhow::Result<()> {
    let v = match (&args.drive, args.v_max_m_s) {
        (_, Some(v)) => Some(v),
        (Some(p), None) => Some(drive_v_max(p)?),
        _ => None,
    };
    let c = compare(&args.measured, &args.simulated, v, args.kinks.as_deref())?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.measured.join("compare"));
    write(&c, &out)?;
    for q in &c.quantities {
        println!(
            "{:<45} measured {:>10.4} ± {:<8.4} simulated {:>10.4} ± {:<8.4} {}  [{}]",
            format!("{} ({})", q.name, q.unit),
            q.measured.0,
            q.measured.1,
            q.simulated.0,
            q.simulated.1,
            q.verdict(),
            q.unit
        );
    }
    println!("compare: {}", out.join("report.html").display());
    Ok(())
}
