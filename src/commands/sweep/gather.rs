//! `kinkseg sweep gather DIR`: every point's `analysis.json` into `DIR/sweep.csv`, a weighted
//! least-squares line of trapping-zone width against V_max into `DIR/fit.json`, and the
//! paper's Fig. 4 (width against V_max with error bars and the line) as a PNG.
//!
//! Weights: w_i = 1/s_i² with s_i² = err_i² + (σ/√12)², err_i the point's block error from
//! `kinkseg analyze` and σ/√12 a floor of one 1 σ bin's rounding (the zone's ends are
//! interpolated between bins, but four blocks of nearly equal width would otherwise give a
//! point an error near 0 and all the weight). The standard errors come from the weighted
//! normal equations, (XᵀWX)⁻¹; `--error-scale K` multiplies every err_i by K first (the
//! measured ratio of the scatter between seeds to the block errors: four blocks of one run
//! understate a realisation's error, docs/sweeps.md), recorded in `fit.json` as `error_scale`
//! and drawn in the plot's error bars, while `sweep.csv` keeps the analysed errors. A point's
//! relative error is s_i / width_i; `fit.json` gives their median (the upper one of an even
//! count; the issue's second test
//! beside χ²/dof). `*_err_scaled` multiply the standard errors by √max(1, χ²/dof) for when the
//! scatter exceeds the error bars. Points that are missing, not finished or failed are listed
//! in `sweep.csv` (with their status) and in `fit.json`, never silently dropped. A point whose
//! zone the analysis marks unresolved (`zone_resolved = false`: contrast < 5, a kink drift over
//! ¼ zone, or no quiet far field; [`crate::analysis::flow::resolution`]) has status
//! `unresolved` with the reason, keeps its values in `sweep.csv`, is drawn hollow and is left
//! out of the fit: by that stated rule only.

use std::io::Write as _;
use std::path::Path;

use anyhow::{Context, anyhow};
use plotters::prelude::*;
use serde::Serialize;

use super::{State, Sweep, load_dir, point_dir, state};
use crate::analysis::flow::FlowSummary;
use crate::io::atomic::write_atomic;
use crate::report::plot::{register_font, save_rgb_png};

/// The analysis numbers copied into `sweep.csv`, in order, after the drive columns.
pub const ANALYSIS_COLUMNS: [&str; 22] = [
    "zone_width_m",
    "zone_width_err_m",
    "zone_width_sigma",
    "zone_width_5pct_m",
    "zone_width_20pct_m",
    "zone_width_grain_energy_m",
    "u2_far_field_m3_s2",
    "u2_far_field_sd_m3_s2",
    "far_field_bins",
    "u2_peak_m3_s2",
    "zone_contrast",
    "kink_x_start_m",
    "kink_drift_m",
    "kink_drift_zone_widths",
    "block_periods",
    "downflow_at_kink_m_s",
    "roll_circulation_time_s",
    "roll_circulation_periods",
    "large_mean_distance_start_m",
    "large_mean_distance_end_m",
    "strobes",
    "pairs_used",
];

/// A weighted straight line y = slope·x + intercept ([`crate::analysis::stats::fit_line`]).
pub use crate::analysis::stats::LineFit as Line;

/// Weighted least squares of y against x with standard errors `s` (w = 1/s²); None with fewer
/// than two points or a single distinct x.
pub fn weighted_line(x: &[f64], y: &[f64], s: &[f64]) -> Option<Line> {
    crate::analysis::stats::fit_line(x, y, Some(s))
}

/// One gathered row.
struct Row {
    status: &'static str,
    note: String,
    drive: super::file::PointDrive,
    values: Vec<f64>,
    sigma_m: f64,
}

/// `fit.json`.
#[derive(Serialize)]
struct FitJson {
    sweep: String,
    model: &'static str,
    weights: &'static str,
    error_scale: f64,
    median_relative_error: Option<f64>,
    slope_s: Option<f64>,
    slope_err_s: Option<f64>,
    intercept_m: Option<f64>,
    intercept_err_m: Option<f64>,
    cov_slope_intercept_m_s: Option<f64>,
    chi2: Option<f64>,
    dof: Option<usize>,
    chi2_per_dof: Option<f64>,
    slope_err_scaled_s: Option<f64>,
    intercept_err_scaled_m: Option<f64>,
    slope_sigma_per_m_s: Option<f64>,
    sigma_m: f64,
    v_max_range_m_s: [f64; 2],
    points_total: usize,
    points_used: Vec<String>,
    points_not_used: Vec<NotUsed>,
    note: String,
}

#[derive(Serialize)]
struct NotUsed {
    point: String,
    status: String,
    why: String,
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\"").replace('\n', " "))
    } else {
        s.to_string()
    }
}

fn read_row(dir: &Path, sweep: &Sweep, i: usize) -> Row {
    let p = &sweep.points[i];
    let sigma_m = p
        .scene
        .get("layer")
        .and_then(|l| l.get("sigma_m"))
        .and_then(|v| v.as_float())
        .unwrap_or(f64::NAN);
    let mut row = Row {
        status: "missing",
        note: String::new(),
        drive: p.drive,
        values: vec![f64::NAN; ANALYSIS_COLUMNS.len()],
        sigma_m,
    };
    match state(dir, p) {
        State::Done => {
            let path = point_dir(dir, p).join("analysis").join("analysis.json");
            // Typed: a missing or misspelt key makes the point unreadable (said so), never a NaN.
            match crate::io::summary::read::<FlowSummary>(&path) {
                Ok(a) => {
                    // Unresolved (by the analysis's stated rule, never by hand): in sweep.csv
                    // with its values and reason, hollow in the plot, out of the fit.
                    if a.zone_resolved {
                        row.status = "ok";
                    } else {
                        row.status = "unresolved";
                        row.note = a.zone_unresolved_reason.clone();
                    }
                    let v = serde_json::to_value(&a).unwrap_or_default();
                    for (k, c) in ANALYSIS_COLUMNS.iter().enumerate() {
                        row.values[k] = v.get(*c).and_then(|x| x.as_f64()).unwrap_or(f64::NAN);
                    }
                    if a.v_max_m_s.is_finite() {
                        row.drive.v_max_m_s = a.v_max_m_s;
                    }
                }
                Err(e) => {
                    row.status = "unreadable";
                    row.note = format!("{e:#}");
                }
            }
        }
        State::Failed(why) => {
            row.status = "failed";
            row.note = why;
        }
        State::Started => {
            row.status = "unfinished";
            row.note = "started, not analysed (running, or interrupted: rerun the sweep)".into();
        }
        State::Missing => row.note = "not run yet".into(),
    }
    row
}

/// Runs `kinkseg sweep gather DIR`; returns the fit (None when fewer than two usable points).
pub fn run(dir: &Path) -> anyhow::Result<Option<Line>> {
    run_with(dir, &[], 1.0)
}

/// An earlier sweep.csv's rows by point name: (status, note, the analysis columns).
type Earlier = std::collections::BTreeMap<String, (String, String, Vec<f64>, (f64, f64, f64))>;

/// Reads an earlier gather's sweep.csv: only its analysed rows (`ok`, `unresolved`).
fn read_earlier(path: &Path, sweep: &Sweep) -> anyhow::Result<Earlier> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("--with {}: cannot read", path.display()))?;
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |name: &str| {
        head.iter().position(|h| *h == name).with_context(|| {
            format!(
                "--with {}: no column `{name}`: not a sweep.csv of kinkseg sweep gather",
                path.display()
            )
        })
    };
    let (ci, cs) = (col("name")?, col("status")?);
    let (ca, cf, cv) = (col("a_max_g")?, col("f_hz")?, col("v_max_m_s")?);
    let cols: Vec<usize> = ANALYSIS_COLUMNS
        .iter()
        .map(|c| col(c))
        .collect::<anyhow::Result<_>>()?;
    let mut out = Earlier::new();
    for (n, line) in lines.enumerate() {
        // The note (last column) may be quoted and hold commas: split the numbers off the front.
        let fields: Vec<&str> = line.splitn(head.len(), ',').collect();
        let get = |i: usize| fields.get(i).copied().unwrap_or("");
        let status = get(cs);
        if status != "ok" && status != "unresolved" {
            continue;
        }
        let name = get(ci).to_string();
        let Some(p) = sweep.points.iter().find(|p| p.name == name) else {
            anyhow::bail!(
                "--with {} line {}: point `{name}` is not a point of this sweep",
                path.display(),
                n + 2
            );
        };
        let f = |i: usize| get(i).parse::<f64>().unwrap_or(f64::NAN);
        let drive = (f(ca), f(cf), f(cv));
        if (drive.0 - p.drive.a_max_g).abs() > 1e-9 || (drive.1 - p.drive.frequency_hz).abs() > 1e-9
        {
            anyhow::bail!(
                "--with {} line {}: point `{name}` has a_max {} g, f {} Hz; this sweep's has {} g, {} Hz",
                path.display(),
                n + 2,
                drive.0,
                drive.1,
                p.drive.a_max_g,
                p.drive.frequency_hz
            );
        }
        let values = cols.iter().map(|&c| f(c)).collect();
        let note = fields
            .last()
            .copied()
            .unwrap_or("")
            .trim_matches('"')
            .to_string();
        out.insert(name, (status.to_string(), note, values, drive));
    }
    Ok(out)
}

/// `kinkseg sweep gather DIR --with EARLIER.csv… --error-scale K`.
pub fn run_with(
    dir: &Path,
    with: &[std::path::PathBuf],
    error_scale: f64,
) -> anyhow::Result<Option<Line>> {
    if !(error_scale.is_finite() && error_scale > 0.0) {
        anyhow::bail!(
            "--error-scale {error_scale}: must be a finite number above 0 (1 keeps the block errors)"
        );
    }
    let sweep = load_dir(dir)?;
    let mut earlier = Earlier::new();
    for w in with {
        // A row gathered again from the same file says where it came from once.
        let from = format!("(from {})", w.display());
        for (k, v) in read_earlier(w, &sweep)? {
            let note = if v.1.ends_with(&from) {
                v.1
            } else {
                format!("{} {from}", v.1)
            };
            earlier.entry(k).or_insert((v.0, note, v.2, v.3));
        }
    }
    let rows: Vec<Row> = (0..sweep.points.len())
        .map(|i| {
            let row = read_row(dir, &sweep, i);
            match earlier.get(&sweep.points[i].name) {
                Some((status, note, values, drive))
                    if !matches!(row.status, "ok" | "unresolved") =>
                {
                    Row {
                        status: if status == "ok" { "ok" } else { "unresolved" },
                        note: note.trim_start().to_string(),
                        drive: super::file::PointDrive {
                            v_max_m_s: if drive.2.is_finite() {
                                drive.2
                            } else {
                                row.drive.v_max_m_s
                            },
                            ..row.drive
                        },
                        values: values.clone(),
                        sigma_m: row.sigma_m,
                    }
                }
                _ => row,
            }
        })
        .collect();
    let mut csv = String::from("index,name,status");
    for k in &sweep.keys {
        csv.push_str(&format!(",{k}"));
    }
    csv.push_str(",a_max_g,f_hz,v_max_m_s");
    for c in ANALYSIS_COLUMNS {
        csv.push_str(&format!(",{c}"));
    }
    csv.push_str(",note\n");
    let num = |v: f64| {
        if v.is_finite() {
            v.to_string()
        } else {
            String::new()
        }
    };
    for (p, r) in sweep.points.iter().zip(&rows) {
        csv.push_str(&format!("{},{},{}", p.index, p.name, r.status));
        for (_, v) in &p.values {
            csv.push_str(&format!(",{v}"));
        }
        csv.push_str(&format!(
            ",{},{},{}",
            r.drive.a_max_g, r.drive.frequency_hz, r.drive.v_max_m_s
        ));
        for v in &r.values {
            csv.push_str(&format!(",{}", num(*v)));
        }
        csv.push_str(&format!(",{}\n", csv_field(&r.note)));
    }
    write_atomic(&dir.join("sweep.csv"), |w| Ok(w.write_all(csv.as_bytes())?))?;

    let (mut x, mut y, mut s, mut e, mut used, mut not_used) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    let mut shown: Vec<Shown> = vec![];
    let sigma_m = rows
        .iter()
        .map(|r| r.sigma_m)
        .find(|v| v.is_finite())
        .unwrap_or(f64::NAN);
    for (p, r) in sweep.points.iter().zip(&rows) {
        let (w, err) = (r.values[0], r.values[1] * error_scale);
        if r.status == "unresolved" && w.is_finite() {
            shown.push(Shown {
                v_max_m_s: r.drive.v_max_m_s,
                width_m: w,
                err_m: if err.is_finite() { err } else { 0.0 },
                a_max_g: r.drive.a_max_g,
                resolved: false,
            });
        }
        if r.status != "ok" {
            not_used.push(NotUsed {
                point: p.name.clone(),
                status: r.status.into(),
                why: r.note.clone(),
            });
        } else if !(w.is_finite() && err.is_finite()) {
            not_used.push(NotUsed {
                point: p.name.clone(),
                status: "ok".into(),
                why: "no zone width or no block error in analysis.json".into(),
            });
        } else {
            x.push(r.drive.v_max_m_s);
            y.push(w);
            e.push(err);
            shown.push(Shown {
                v_max_m_s: r.drive.v_max_m_s,
                width_m: w,
                err_m: err,
                a_max_g: r.drive.a_max_g,
                resolved: true,
            });
            s.push((err * err + r.sigma_m * r.sigma_m / 12.0).sqrt());
            used.push(p.name.clone());
        }
    }
    let fit = weighted_line(&x, &y, &s);
    let rel: Vec<f64> = s.iter().zip(&y).map(|(si, yi)| si / yi).collect();
    let median_relative_error = (!rel.is_empty()).then(|| crate::analysis::stats::median(&rel));
    let scale = fit.map(|f| {
        if f.dof > 0 {
            (f.chi2 / f.dof as f64).max(1.0).sqrt()
        } else {
            1.0
        }
    });
    let vmin = x.iter().copied().fold(f64::INFINITY, f64::min);
    let vmax = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let fj = FitJson {
        sweep: sweep.file.name.clone(),
        model: "zone_width_m = slope_s * v_max_m_s + intercept_m",
        weights: "1 / ((error_scale * zone_width_err_m)^2 + sigma_m^2 / 12)",
        error_scale,
        median_relative_error,
        slope_s: fit.map(|f| f.slope),
        slope_err_s: fit.map(|f| f.slope_err),
        intercept_m: fit.map(|f| f.intercept),
        intercept_err_m: fit.map(|f| f.intercept_err),
        cov_slope_intercept_m_s: fit.map(|f| f.cov),
        chi2: fit.map(|f| f.chi2),
        dof: fit.map(|f| f.dof),
        chi2_per_dof: fit.filter(|f| f.dof > 0).map(|f| f.chi2 / f.dof as f64),
        slope_err_scaled_s: fit.zip(scale).map(|(f, k)| f.slope_err * k),
        intercept_err_scaled_m: fit.zip(scale).map(|(f, k)| f.intercept_err * k),
        slope_sigma_per_m_s: fit.map(|f| f.slope / sigma_m),
        sigma_m,
        v_max_range_m_s: if x.is_empty() {
            [f64::NAN; 2]
        } else {
            [vmin, vmax]
        },
        points_total: sweep.points.len(),
        points_used: used.clone(),
        points_not_used: not_used,
        note: if fit.is_some() {
            "width at V: slope*V + intercept, variance slope_err^2 V^2 + 2 cov V + intercept_err^2"
                .into()
        } else {
            let mut v: Vec<f64> = x.clone();
            v.sort_by(f64::total_cmp);
            v.dedup();
            format!(
                "no fit: {} usable point(s) at {} distinct V_max; a line needs at least 2",
                used.len(),
                v.len()
            )
        },
    };
    let json = serde_json::to_string_pretty(&fj)?;
    write_atomic(&dir.join("fit.json"), |w| Ok(w.write_all(json.as_bytes())?))?;
    let plot = dir.join(&sweep.file.output.plot_png);
    let mut footer = format!("{} of {} points", used.len(), sweep.points.len());
    if error_scale != 1.0 {
        footer.push_str(&format!("; error bars: block errors × {error_scale}"));
    }
    for status in [
        "unresolved",
        "failed",
        "unfinished",
        "missing",
        "unreadable",
        "ok",
    ] {
        // Short names (the index part) so that the line fits under the plot.
        let names: Vec<&str> = fj
            .points_not_used
            .iter()
            .filter(|n| n.status == status)
            .map(|n| n.point.split('_').next().unwrap_or(&n.point))
            .collect();
        if !names.is_empty() {
            let what = if status == "ok" { "no width" } else { status };
            footer.push_str(&format!("; {what}: {}", names.join(", ")));
        }
    }
    let title = (sweep.file.name.as_str(), footer.as_str());
    fig4_plot(&plot, title, &shown, fit, sigma_m)?;

    println!(
        "gather {}: {} of {} points analysed",
        dir.display(),
        used.len(),
        sweep.points.len()
    );
    for n in &fj.points_not_used {
        println!("  not used: {} ({}): {}", n.point, n.status, n.why);
    }
    match (fit, fj.chi2_per_dof) {
        (Some(f), c) => println!(
            "zone width = ({:.4} ± {:.4}) s × V_max + ({:.3} ± {:.3}) mm; χ²/dof = {}; median relative error {:.1} %{}",
            f.slope,
            f.slope_err,
            f.intercept * 1e3,
            f.intercept_err * 1e3,
            c.map_or("— (2 points)".into(), |c| format!("{c:.2}")),
            100.0 * median_relative_error.unwrap_or(f64::NAN),
            if error_scale != 1.0 {
                format!(" (block errors × {error_scale})")
            } else {
                String::new()
            }
        ),
        (None, _) => println!("{}", fj.note),
    }
    println!(
        "wrote {}: sweep.csv, fit.json, {}",
        dir.display(),
        sweep.file.output.plot_png
    );
    Ok(fit)
}

/// One point of the Fig. 4 plot.
struct Shown {
    v_max_m_s: f64,
    width_m: f64,
    err_m: f64,
    a_max_g: f64,
    /// Filled when resolved (and fitted), hollow when not.
    resolved: bool,
}

/// Marker colours, one per a_max (in the order the a_max values first appear, sorted).
const AMAX_COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(23, 190, 207),
];

fn fig4_plot(
    path: &Path,
    (name, footer): (&str, &str),
    shown: &[Shown],
    fit: Option<Line>,
    sigma_m: f64,
) -> anyhow::Result<()> {
    register_font();
    let (w, h) = (800u32, 600u32);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    // One marker colour and shape per a_max, as the paper's Fig. 4 has.
    let mut a_maxes: Vec<f64> = shown.iter().map(|p| p.a_max_g).collect();
    a_maxes.sort_by(f64::total_cmp);
    a_maxes.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    let group = |a: f64| {
        a_maxes
            .iter()
            .position(|v| (v - a).abs() < 1e-9)
            .unwrap_or(0)
    };
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        let (mut x0, mut x1) = shown
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
                (a.0.min(p.v_max_m_s), a.1.max(p.v_max_m_s))
            });
        if !x0.is_finite() {
            (x0, x1) = (0.08, 0.16);
        }
        let pad = ((x1 - x0) * 0.1).max(0.005);
        let (x0, x1) = ((x0 - pad).max(0.0), x1 + pad);
        let ymax = shown
            .iter()
            .map(|p| (p.width_m + p.err_m) * 1e3)
            .fold(0.5, f64::max)
            * 1.15;
        let caption = match fit {
            Some(f) => format!(
                "{name}: width = ({:.1} ± {:.1}) mm/(m/s) · V_max + ({:.2} ± {:.2}) mm",
                f.slope * 1e3,
                f.slope_err * 1e3,
                f.intercept * 1e3,
                f.intercept_err * 1e3
            ),
            None => format!("{name}: trapping-zone width (no fit)"),
        };
        let (main, foot) = root.split_vertically(h - 40);
        let foot_text: String = footer.chars().take(150).collect();
        foot.draw(&Text::new(foot_text, (12, 12), ("sans-serif", 12)))
            .map_err(|e| anyhow!("{e}"))?;
        let mut c = ChartBuilder::on(&main)
            .caption(caption, ("sans-serif", 17))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .right_y_label_area_size(55)
            .build_cartesian_2d(x0..x1, 0.0..ymax)
            .map_err(|e| anyhow!("{e}"))?
            .set_secondary_coord(x0..x1, 0.0..ymax / (sigma_m * 1e3).max(1e-9));
        c.configure_mesh()
            .x_desc("V_max (m/s)")
            .y_desc("trapping zone width (mm)")
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        c.configure_secondary_axes()
            .y_desc("width (σ)")
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        if let Some(f) = fit {
            c.draw_series(LineSeries::new(
                [x0, x1].map(|v| (v, (f.slope * v + f.intercept) * 1e3)),
                RED.stroke_width(2),
            ))
            .map_err(|e| anyhow!("{e}"))?;
        }
        let cap = (x1 - x0) * 0.008;
        for p in shown {
            let v = p.v_max_m_s;
            let (lo, hi) = ((p.width_m - p.err_m) * 1e3, (p.width_m + p.err_m) * 1e3);
            for seg in [
                vec![(v, lo), (v, hi)],
                vec![(v - cap, lo), (v + cap, lo)],
                vec![(v - cap, hi), (v + cap, hi)],
            ] {
                c.draw_series(std::iter::once(PathElement::new(seg, BLACK)))
                    .map_err(|e| anyhow!("{e}"))?;
            }
        }
        // Markers per a_max, each with its legend entry; unresolved points hollow (module docs).
        for (k, &a) in a_maxes.iter().enumerate() {
            let colour = AMAX_COLOURS[k % AMAX_COLOURS.len()];
            let style = |resolved: bool| {
                if resolved {
                    colour.filled()
                } else {
                    colour.stroke_width(2)
                }
            };
            // plotters fills a triangle marker whatever the style and a cross is lines either
            // way, so an unresolved point of any a_max is a hollow ring in its colour.
            let marker =
                move |x: f64, y: f64, resolved: bool| -> DynElement<BitMapBackend, (f64, f64)> {
                    let st = style(resolved);
                    match (k % 3, resolved) {
                        (_, false) => Circle::new((x, y), 7, st).into_dyn(),
                        (0, true) => Circle::new((x, y), 5, st).into_dyn(),
                        (1, true) => TriangleMarker::new((x, y), 6, st).into_dyn(),
                        _ => Cross::new((x, y), 5, st.stroke_width(2)).into_dyn(),
                    }
                };
            c.draw_series(
                shown
                    .iter()
                    .filter(|p| group(p.a_max_g) == k)
                    .map(|p| marker(p.v_max_m_s, p.width_m * 1e3, p.resolved)),
            )
            .map_err(|e| anyhow!("{e}"))?
            .label(format!("a_max = {a} g"))
            .legend(move |(x, y)| -> DynElement<BitMapBackend, (i32, i32)> {
                let st = colour.filled();
                match k % 3 {
                    0 => Circle::new((x, y), 5, st).into_dyn(),
                    1 => TriangleMarker::new((x, y), 6, st).into_dyn(),
                    _ => Cross::new((x, y), 5, st.stroke_width(2)).into_dyn(),
                }
            });
        }
        c.configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    save_rgb_png(path, w, h, buf).with_context(|| format!("plot {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every gathered column is a number field of the typed summary (a misspelt column would
    /// silently read NaN).
    #[test]
    fn every_column_is_a_field_of_the_summary() {
        let a = FlowSummary {
            simdir: "s".into(),
            strobes: 1,
            pairs_used: 1,
            flow_until_s: f64::NAN,
            period_s: 1.0,
            kink_x_start_m: 1.0,
            kink_x_end_m: 1.0,
            kink_drift_m: 1.0,
            kink_drift_zone_widths: 1.0,
            zone_width_m: 1.0,
            zone_width_err_m: 1.0,
            zone_width_sigma: 1.0,
            zone_width_5pct_m: 1.0,
            zone_width_20pct_m: 1.0,
            zone_width_grain_energy_m: 1.0,
            zone_threshold_rule: "r".into(),
            u2_far_field_m3_s2: 1.0,
            u2_far_field_sd_m3_s2: 1.0,
            far_field_bins: 1,
            u2_peak_m3_s2: 1.0,
            zone_contrast: 1.0,
            zone_resolved: true,
            zone_unresolved_reason: String::new(),
            block_periods: 1.0,
            v_max_m_s: 1.0,
            roll_circulation_time_s: 1.0,
            roll_circulation_periods: 1.0,
            downflow_at_kink_m_s: 1.0,
            downflow_at_kink_err_m_s: 1.0,
            kink_drift_err_m: 1.0,
            large_grains: 1,
            large_mean_distance_start_m: 1.0,
            large_mean_distance_end_m: 1.0,
        };
        let v = serde_json::to_value(&a).unwrap();
        for c in ANALYSIS_COLUMNS {
            assert!(v.get(c).and_then(|x| x.as_f64()).is_some(), "{c}");
        }
    }

    #[test]
    fn weighted_line_recovers_a_line_and_its_errors() {
        let x = [1.0, 2.0, 3.0, 4.0];
        let y = [3.0, 5.0, 7.0, 9.0];
        let s = [0.5; 4];
        let f = weighted_line(&x, &y, &s).unwrap();
        assert!((f.slope - 2.0).abs() < 1e-12 && (f.intercept - 1.0).abs() < 1e-12);
        assert!(f.chi2 < 1e-20 && f.dof == 2);
        // Unweighted closed form: var(slope) = s² / Σ(x − x̄)² = 0.25 / 5.
        assert!((f.slope_err - (0.25f64 / 5.0).sqrt()).abs() < 1e-12);
        // A point with a huge error bar barely moves the line.
        let f2 = weighted_line(&[1.0, 2.0, 3.0], &[3.0, 5.0, 100.0], &[0.1, 0.1, 1e6]).unwrap();
        assert!((f2.slope - 2.0).abs() < 1e-6, "{f2:?}");
        assert!(weighted_line(&[1.0, 1.0], &[1.0, 2.0], &[1.0, 1.0]).is_none());
        assert!(weighted_line(&[1.0], &[1.0], &[1.0]).is_none());
    }
}
