//! `kinkseg analyze TRACKDIR`: trapping of large grains by the kink, from the tracker's
//! `tracks.csv` and `kinks.csv` (px, frames), calibrated by the `camera.toml` the tracker copied
//! beside them or by flags (SI). The rules are [`crate::trapping`]'s; this module reads,
//! calibrates, and writes `TRACKDIR/analysis/` (analysis.json, grains.csv and four plots).
//! [`write_outputs`] is shared with `kinkseg compare`, which runs the same analysis on a
//! simulation's own large grains.

use std::io::Write as _;
use std::path::Path;

use anyhow::{Context, bail};
use serde_json::json;

use crate::analyze_sim::AnalyzeArgs;
use crate::atomic::write_atomic;
use crate::outdir::{Existing, OutputDir};
use crate::trapping::{KinkLines, State, Track, Trapping, TrappingParams, analyse};
use crate::xyplot::{Chart, Mark, PALETTE, Series, chart, panels};

/// The calibration of a track folder (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// Metres per pixel.
    pub m_per_px: f64,
    /// Position of pixel (0, 0)'s centre (m).
    pub origin_m: [f64; 2],
    /// Time between frames (s).
    pub frame_interval_s: f64,
    /// Drive frequency f (Hz).
    pub drive_frequency_hz: f64,
    /// Layer depth (m).
    pub layer_depth_m: f64,
    /// Large-grain diameter (m).
    pub large_diameter_m: f64,
    /// Field of view height (m): the kink length.
    pub height_m: f64,
    /// Whether y is periodic (frames of a simulation box).
    pub periodic_y: bool,
}

fn num(t: &toml::Table, k: &str) -> Option<f64> {
    t.get(k)
        .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
}

/// Reads `dir/camera.toml` (if any) and applies the flags over it; names every missing value
/// in one message. The frame height (for the kink length) falls back to `track.toml`'s
/// `height_px`, which the tracker always writes.
pub fn calibration(
    dir: &Path,
    args: &AnalyzeArgs,
    tracks_size_px: f64,
) -> anyhow::Result<Calibration> {
    let read = |name: &str| -> anyhow::Result<toml::Table> {
        let path = dir.join(name);
        match std::fs::read_to_string(&path) {
            Ok(text) => toml::from_str(&text).with_context(|| format!("{}", path.display())),
            Err(_) => Ok(toml::Table::new()),
        }
    };
    let cam = read("camera.toml")?;
    let track = read("track.toml")?;
    let mut missing: Vec<String> = Vec::new();
    let mut pick = |flag: Option<f64>, key: &str, name: &str| -> anyhow::Result<f64> {
        match flag.or_else(|| num(&cam, key)) {
            Some(v) if v.is_finite() && v > 0.0 => Ok(v),
            Some(v) => bail!("{key} = {v}: must be a positive number (--{name})"),
            None => {
                missing.push(format!("`{key}` (--{name})"));
                Ok(f64::NAN)
            }
        }
    };
    let m_per_px = pick(args.m_per_px, "m_per_px", "m-per-px")?;
    let frame_interval_s = pick(
        args.frame_interval_s,
        "frame_interval_s",
        "frame-interval-s",
    )?;
    let drive_frequency_hz = pick(args.drive_freq_hz, "drive_frequency_hz", "drive-freq-hz")?;
    let layer_depth_m = pick(args.layer_depth_m, "layer_depth_m", "layer-depth-m")?;
    let height_px = num(&cam, "height_px").or_else(|| num(&track, "height_px"));
    if args.kink_length_m.is_none() && height_px.is_none() {
        missing.push("`height_px` for the kink length (--kink-length-m)".into());
    }
    let large_given = args
        .large_diameter_m
        .or_else(|| num(&cam, "large_diameter_m").filter(|v| *v > 0.0));
    if large_given.is_none() && !(tracks_size_px.is_finite() && tracks_size_px > 0.0) {
        missing.push("`large_diameter_m` (--large-diameter-m)".into());
    }
    if !missing.is_empty() {
        bail!(
            "{}: the calibration lacks {} value{}: {} (no camera.toml here, or it lacks the key{}): give the flag{}",
            dir.display(),
            missing.len(),
            if missing.len() == 1 { "" } else { "s" },
            missing.join(", "),
            if missing.len() == 1 { "" } else { "s" },
            if missing.len() == 1 { "" } else { "s" }
        );
    }
    let origin_m = cam
        .get("origin_m")
        .and_then(|v| v.as_array())
        .map(|a| {
            let f = |i: usize| a.get(i).and_then(|v| v.as_float()).unwrap_or(0.0);
            [f(0), f(1)]
        })
        .unwrap_or([0.0, 0.0]);
    // The large diameter: the flag, camera.toml, or twice the tracker's mean size (its radius
    // of gyration is about a disk radius / √2: a rough estimate, said so).
    let large_diameter_m = match large_given {
        Some(v) => v,
        None => {
            let d = 2.0 * std::f64::consts::SQRT_2 * tracks_size_px * m_per_px;
            eprintln!(
                "analyze: no large_diameter_m in camera.toml: using 2√2 × the mean feature size = {d:.3e} m (give --large-diameter-m)"
            );
            d
        }
    };
    let height_m = match (args.kink_length_m, height_px) {
        (Some(l), _) => l,
        (None, Some(h)) => h * m_per_px,
        (None, None) => unreachable!("named as missing above"),
    };
    Ok(Calibration {
        m_per_px,
        origin_m,
        frame_interval_s,
        drive_frequency_hz,
        layer_depth_m,
        large_diameter_m,
        height_m,
        periodic_y: cam
            .get("source")
            .and_then(|v| v.as_str())
            .is_some_and(|s| s.starts_with("dem:")),
    })
}

/// A CSV with a header, as named columns of numbers; errors name the file, line and column.
pub fn read_columns(path: &Path, names: &[&str]) -> anyhow::Result<Vec<Vec<f64>>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut lines = text.lines();
    let head: Vec<&str> = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(str::trim)
        .collect();
    let idx: Vec<usize> = names
        .iter()
        .map(|n| {
            head.iter().position(|h| h == n).with_context(|| {
                format!(
                    "{}: no column `{n}` (columns: {})",
                    path.display(),
                    head.join(", ")
                )
            })
        })
        .collect::<anyhow::Result<_>>()?;
    let mut cols = vec![Vec::new(); names.len()];
    for (ln, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split(',').collect();
        for (c, &i) in idx.iter().enumerate() {
            let v: f64 = cells
                .get(i)
                .and_then(|s| s.trim().parse().ok())
                .filter(|v: &f64| v.is_finite())
                .with_context(|| {
                    format!(
                        "{} line {}: column `{}` is `{}`, not a finite number",
                        path.display(),
                        ln + 2,
                        names[c],
                        cells.get(i).unwrap_or(&"")
                    )
                })?;
            cols[c].push(v);
        }
    }
    Ok(cols)
}

/// Runs `kinkseg analyze TRACKDIR`.
pub fn run(args: &AnalyzeArgs) -> anyhow::Result<()> {
    let out = args.dir.join("analysis");
    OutputDir::preflight(&out, "analyze", Existing::Replace, false)?;
    let (result, params) = analyse_dir(args)?;
    let summary = write_outputs(
        &out,
        &format!("tracks: {}", args.dir.display()),
        &result,
        &params,
    )?;
    print_summary(&summary, &out);
    Ok(())
}

/// Reads and analyses the track folder `args.dir`.
pub fn analyse_dir(args: &AnalyzeArgs) -> anyhow::Result<(Trapping, TrappingParams)> {
    let dir = &args.dir;
    let t = read_columns(
        &dir.join("tracks.csv"),
        &["frame", "particle", "x", "y", "size"],
    )?;
    let kink_file = args.kinks.clone().unwrap_or_else(|| dir.join("kinks.csv"));
    let k = read_columns(&kink_file, &["frame", "kink", "y", "x"]).with_context(|| {
        format!(
            "{}: the kink lines are needed (kinkseg track writes kinks.csv; or give --kinks)",
            kink_file.display()
        )
    })?;
    let mean_size = t[4].iter().sum::<f64>() / t[4].len().max(1) as f64;
    let cal = calibration(dir, args, mean_size)?;
    let to_m = |px: f64, axis: usize| cal.origin_m[axis] + px * cal.m_per_px;
    // Tracks by particle id, in frame order.
    let mut order: Vec<usize> = (0..t[0].len()).collect();
    order.sort_by(|&a, &b| {
        t[1][a]
            .total_cmp(&t[1][b])
            .then(t[0][a].total_cmp(&t[0][b]))
    });
    let mut tracks: Vec<Track> = Vec::new();
    for i in order {
        let id = t[1][i] as u64;
        if tracks.last().is_none_or(|tr| tr.id != id) {
            tracks.push(Track {
                id,
                ..Track::default()
            });
        }
        let tr = tracks.last_mut().expect("pushed");
        tr.frame.push(t[0][i] as u64);
        tr.x.push(to_m(t[2][i], 0));
        tr.y.push(to_m(t[3][i], 1));
    }
    let frames = t[0].iter().chain(&k[0]).fold(0.0f64, |a, &b| a.max(b)) as usize + 1;
    let rows: Vec<(u64, u32, f64, f64)> = (0..k[0].len())
        .map(|i| {
            (
                k[0][i] as u64,
                k[1][i] as u32,
                to_m(k[2][i], 1),
                to_m(k[3][i], 0),
            )
        })
        .collect();
    let kinks = KinkLines::from_rows(&rows, frames);
    let period_s = 1.0 / cal.drive_frequency_hz;
    let params = TrappingParams {
        frame_interval_s: cal.frame_interval_s,
        period_s,
        layer_depth_m: cal.layer_depth_m,
        large_diameter_m: cal.large_diameter_m,
        trap_distance_m: args
            .trap_distance_m
            .unwrap_or(crate::trapping::DEFAULT_TRAP_DIAMETERS * cal.large_diameter_m),
        half_window: ((2.0 * period_s / cal.frame_interval_s).round() as usize).max(2),
        period_y_m: cal.periodic_y.then_some(cal.height_m),
        kink_length_m: cal.height_m,
    };
    let result = analyse(&tracks, &kinks, frames, &params)
        .with_context(|| format!("analysing {}", dir.display()))?;
    Ok((result, params))
}

/// Prints the headline numbers of an analysis.json value.
pub fn print_summary(s: &serde_json::Value, out: &Path) {
    let f = |k: &str| s.get(k).and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
    println!(
        "trapping: {} grains, {} trapped at the end ({:.0} per m of kink; monolayer bound {:.0} per m); zone width {:.3} ± {:.3} mm; approach {:.3} mm/s; D = {:.2e} m²/s; kink speed at leak-out {:.2} layer depths/2T ({} leaks); {}",
        s.get("grains").and_then(|v| v.as_u64()).unwrap_or(0),
        s.get("trapped_at_end")
            .and_then(|v| v.as_u64())
            .unwrap_or(0),
        f("trapped_per_length_per_m"),
        f("monolayer_bound_per_m"),
        f("zone_width_m") * 1e3,
        f("zone_width_err_m") * 1e3,
        f("approach_speed_m_s") * 1e3,
        f("diffusion_m2_s"),
        f("leak_kink_speed_depths_per_2t"),
        s.get("leak_events").and_then(|v| v.as_u64()).unwrap_or(0),
        out.display()
    );
}

fn nan_null(v: f64) -> serde_json::Value {
    if v.is_finite() {
        json!(v)
    } else {
        serde_json::Value::Null
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The files of a trapping analysis folder.
pub const TRAPPING_FILES: [&str; 6] = [
    "analysis.json",
    "grains.csv",
    "trajectories.png",
    "distance.png",
    "kink_position.png",
    "msd.png",
];

/// Writes analysis.json, grains.csv and the plots of `r` into `out` (claimed as `analyze`
/// output: an earlier analysis there is replaced, a folder kinkseg did not write refused);
/// returns the JSON.
pub fn write_outputs(
    out: &Path,
    source: &str,
    r: &Trapping,
    p: &TrappingParams,
) -> anyhow::Result<serde_json::Value> {
    let mut od = OutputDir::claim(out, "analyze", Existing::Replace, false)?;
    od.files(TRAPPING_FILES)?;
    let per_2t = 2.0 * p.period_s / p.layer_depth_m; // m/s → layer depths per 2T
    let leak = median(r.leak_kink_speeds_m_s.clone());
    let times: Vec<f64> = r.grains.iter().filter_map(|g| g.time_to_trap_s).collect();
    let last = r.per_frame.last().map_or(0, |f| f.1);
    let kx: Vec<f64> = r
        .per_frame
        .iter()
        .map(|f| f.2)
        .filter(|v| v.is_finite())
        .collect();
    let opt = |o: Option<(f64, f64)>| o.map_or((f64::NAN, f64::NAN), |v| v);
    let (zw, zwe) = opt(r.zone_width_m);
    let (va, vae) = opt(r.approach_speed_m_s);
    let (dd, dde) = opt(r.diffusion_m2_s);
    let bound = r.monolayer_bound_per_m.unwrap_or(f64::NAN);
    let count = |s: State| {
        r.grains
            .iter()
            .filter(|g| g.state.last() == Some(&s))
            .count()
    };
    let summary = json!({
        "source": source,
        "units": "SI: m, s; speeds m/s; *_depths_per_2t in layer depths per 2T",
        "rules": "crate::trapping module docs: trapped |d| <= trap distance, leaked beyond 2x once trapped; zone edge = outer edge of the contiguous |d| bins (width = trap distance) whose mean d|d|/dt < -2 SE; MSD of diffusing stretches fitted by 4Dt + c",
        "frames": r.per_frame.len(),
        "frame_interval_s": p.frame_interval_s,
        "period_s": p.period_s,
        "layer_depth_m": p.layer_depth_m,
        "large_diameter_m": p.large_diameter_m,
        "trap_distance_m": p.trap_distance_m,
        "kink_length_m": p.kink_length_m,
        "grains": r.grains.len(),
        "final_states": {"trapped": count(State::Trapped), "approaching": count(State::Approaching), "diffusing": count(State::Diffusing), "leaked": count(State::Leaked)},
        "trapped_at_start": r.per_frame.iter().find(|f| f.2.is_finite()).map_or(0, |f| f.1),
        "trapped_at_end": last,
        "trapped_per_length_per_m": nan_null(r.trapped_per_length_per_m.0),
        "trapped_per_length_err_per_m": nan_null(r.trapped_per_length_per_m.1),
        "monolayer_bound_per_m": nan_null(bound),
        "trapped_fraction_of_bound": nan_null(r.trapped_per_length_per_m.0 / bound),
        "zone_width_m": nan_null(zw),
        "zone_width_err_m": nan_null(zwe),
        "approach_speed_m_s": nan_null(va),
        "approach_speed_err_m_s": nan_null(vae),
        "time_to_trap_median_s": nan_null(median(times.clone())),
        "time_to_trap_median_periods": nan_null(median(times) / p.period_s),
        "diffusion_m2_s": nan_null(dd),
        "diffusion_err_m2_s": nan_null(dde),
        "kink_x_start_m": nan_null(kx.first().copied().unwrap_or(f64::NAN)),
        "kink_x_end_m": nan_null(kx.last().copied().unwrap_or(f64::NAN)),
        "kink_speed_max_m_s": nan_null(r.per_frame.iter().map(|f| f.3.abs()).filter(|v| v.is_finite()).fold(f64::NAN, f64::max)),
        "leak_events": r.leak_kink_speeds_m_s.len(),
        "leak_kink_speed_m_s": nan_null(leak),
        "leak_kink_speed_depths_per_2t": nan_null(leak * per_2t),
        "max_held_kink_speed_m_s": r.max_held_kink_speed_m_s,
        "max_held_kink_speed_depths_per_2t": r.max_held_kink_speed_m_s * per_2t,
        "approach_profile": r.approach_profile.iter().map(|b| json!({"distance_m": b.0, "radial_speed_m_s": nan_null(b.1), "err_m_s": nan_null(b.2), "points": b.3})).collect::<Vec<_>>(),
        "msd": r.msd.iter().map(|m| json!({"lag_s": m.0, "msd_m2": m.1, "pairs": m.2})).collect::<Vec<_>>(),
    });
    write_atomic(&out.join("analysis.json"), |w| {
        Ok(w.write_all(serde_json::to_string_pretty(&summary)?.as_bytes())?)
    })?;
    write_atomic(&out.join("grains.csv"), |w| {
        writeln!(w, "particle,t_s,x_m,y_m,distance_m,radial_speed_m_s,state")?;
        for g in &r.grains {
            for i in 0..g.t_s.len() {
                let st = serde_json::to_value(g.state[i])?;
                writeln!(
                    w,
                    "{},{},{},{},{},{},{}",
                    g.id,
                    g.t_s[i],
                    g.x_m[i],
                    g.y_m[i],
                    g.distance_m[i],
                    g.radial_speed_m_s[i],
                    st.as_str().unwrap_or("")
                )?;
            }
        }
        Ok(())
    })?;
    plots(out, r, p)?;
    Ok(summary)
}

/// The colour of a grain's final state.
fn state_color(s: Option<&State>) -> plotters::style::RGBColor {
    match s {
        Some(State::Trapped) => PALETTE[1],
        Some(State::Approaching) => PALETTE[2],
        Some(State::Leaked) => PALETTE[3],
        _ => PALETTE[0],
    }
}

/// The distance-to-kink chart (|d| in mm against t in T), also used side by side by compare.
pub fn distance_chart(title: &str, r: &Trapping, p: &TrappingParams) -> Chart {
    let mut c = Chart {
        title: title.to_string(),
        x_label: "t (T)".into(),
        y_label: "|distance to kink| (mm)".into(),
        guides: vec![(p.trap_distance_m * 1e3, "trap distance".into())],
        ..Chart::default()
    };
    if let Some((w, _)) = r.zone_width_m {
        c.guides.push((w * 0.5e3, "zone edge".into()));
    }
    for g in &r.grains {
        c.series.push(Series::xy(
            "",
            g.t_s
                .iter()
                .zip(&g.distance_m)
                .map(|(t, d)| (t / p.period_s, d.abs() * 1e3)),
            state_color(g.state.last()),
            Mark::Line,
        ));
    }
    c
}

fn plots(out: &Path, r: &Trapping, p: &TrappingParams) -> anyhow::Result<()> {
    let t = |s: f64| s / p.period_s;
    // Trajectories over the field, with the kink lines of the first and last frames.
    let mut traj = Chart {
        title: "trajectories (colour: final state; kink: first frame black, last orange)".into(),
        x_label: "x (mm)".into(),
        y_label: "y (mm)".into(),
        ..Chart::default()
    };
    for g in &r.grains {
        traj.series.push(Series::xy(
            "",
            g.x_m.iter().zip(&g.y_m).map(|(x, y)| (x * 1e3, y * 1e3)),
            state_color(g.state.last()),
            Mark::Line,
        ));
    }
    let frame_lines = |f: usize| -> Vec<(f64, f64)> {
        r.grains
            .iter()
            .flat_map(|g| g.t_s.iter().zip(&g.x_m).zip(&g.y_m).zip(&g.distance_m))
            .filter(|(((ts, _), _), _)| ((**ts) / p.frame_interval_s).round() as usize == f)
            .map(|(((_, x), y), d)| ((x - d) * 1e3, y * 1e3))
            .collect()
    };
    let last = r.per_frame.len().saturating_sub(1);
    traj.series.push(Series::xy(
        "kink (at grains), first",
        frame_lines(0),
        PALETTE[6],
        Mark::Dots,
    ));
    traj.series.push(Series::xy(
        "kink (at grains), last",
        frame_lines(last),
        PALETTE[4],
        Mark::Dots,
    ));
    chart(&out.join("trajectories.png"), &traj)?;
    chart(
        &out.join("distance.png"),
        &distance_chart("distance to the kink (colour: final state)", r, p),
    )?;
    // Kink position with the trapped grains; trapped count per unit length with the bound.
    let mut kink = Chart {
        title: "kink position (line) and trapped grains (dots)".into(),
        x_label: "t (T)".into(),
        y_label: "x (mm)".into(),
        ..Chart::default()
    };
    kink.series.push(Series::xy(
        "kink mean x",
        r.per_frame.iter().map(|f| (t(f.0), f.2 * 1e3)),
        PALETTE[6],
        Mark::Line,
    ));
    let trapped_pts: Vec<(f64, f64)> = r
        .grains
        .iter()
        .flat_map(|g| {
            (0..g.t_s.len())
                .filter(|&i| g.state[i] == State::Trapped)
                .map(move |i| (t(g.t_s[i]), g.x_m[i] * 1e3))
        })
        .collect();
    kink.series.push(Series::xy(
        "trapped grains",
        trapped_pts,
        PALETTE[1],
        Mark::Dots,
    ));
    let mut count = Chart {
        title: "trapped grains per unit kink length".into(),
        x_label: "t (T)".into(),
        y_label: "trapped per mm of kink".into(),
        ..Chart::default()
    };
    if let Some(b) = r.monolayer_bound_per_m {
        count
            .guides
            .push((b * 1e-3, "monolayer bound over the zone".into()));
    }
    count.series.push(Series::xy(
        "trapped",
        r.per_frame
            .iter()
            .map(|f| (t(f.0), f.1 as f64 / p.kink_length_m * 1e-3)),
        PALETTE[1],
        Mark::Line,
    ));
    panels(&out.join("kink_position.png"), &[kink, count], (1500, 600))?;
    let mut msd = Chart {
        title: "MSD of far (diffusing) grains".into(),
        x_label: "lag (s)".into(),
        y_label: "MSD (m²)".into(),
        log: true,
        ..Chart::default()
    };
    msd.series.push(Series::xy(
        "MSD",
        r.msd.iter().map(|m| (m.0, m.1)),
        PALETTE[0],
        Mark::Dots,
    ));
    if let Some((d, _)) = r.diffusion_m2_s {
        let c0 = r.msd.first().map_or(0.0, |m| m.1 - 4.0 * d * m.0);
        msd.series.push(Series::xy(
            &format!("4Dt + c, D = {d:.2e} m²/s"),
            r.msd.iter().map(|m| (m.0, 4.0 * d * m.0 + c0)),
            PALETTE[1],
            Mark::Line,
        ));
    }
    chart(&out.join("msd.png"), &msd)?;
    Ok(())
}
