//! A trapping analysis drawn: trajectories coloured by final state with the kink lines, the
//! distance to the kink against time, the kink position with the trapped count, the MSD of
//! the far grains; and the distance charts that `compare` sets side by side.

use std::path::Path;

use crate::analysis::trapping::{State, Trapping, TrappingParams};
use crate::report::xyplot::{Chart, Mark, PALETTE, Series, chart, panels};

/// The colour of a grain's final state.
fn state_color(s: Option<&State>) -> plotters::style::RGBColor {
    match s {
        Some(State::Trapped) => PALETTE[1],
        Some(State::Approaching) => PALETTE[2],
        Some(State::Leaked) => PALETTE[3],
        _ => PALETTE[0],
    }
}

/// The legend name of a grain's series: its final state's, on the first grain of each state
/// (so that the colours have a key), else empty.
fn state_label(s: Option<&State>, seen: &mut Vec<Option<State>>) -> &'static str {
    let s = s.copied();
    if seen.contains(&s) {
        return "";
    }
    seen.push(s);
    match s {
        Some(State::Trapped) => "final state: trapped",
        Some(State::Approaching) => "final state: approaching",
        Some(State::Leaked) => "final state: leaked",
        Some(State::Diffusing) => "final state: diffusing",
        None => "no state",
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
    if let Some(w) = r.zone_width_m {
        c.guides.push((w.value * 0.5e3, "zone edge".into()));
    }
    let mut seen = Vec::new();
    for g in &r.grains {
        c.series.push(Series::xy(
            state_label(g.state.last(), &mut seen),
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

/// trajectories.png, distance.png, kink_position.png and msd.png of `r` into `out`.
pub fn plots(out: &Path, r: &Trapping, p: &TrappingParams) -> anyhow::Result<()> {
    let t = |s: f64| s / p.period_s;
    // Trajectories over the field, with the kink lines of the first and last frames.
    let mut traj = Chart {
        title: "trajectories, coloured by final state".into(),
        x_label: "x (mm)".into(),
        y_label: "y (mm)".into(),
        ..Chart::default()
    };
    let mut seen = Vec::new();
    for g in &r.grains {
        traj.series.push(Series::xy(
            state_label(g.state.last(), &mut seen),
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
        r.per_frame.iter().map(|f| (t(f.t_s), f.kink_x_m * 1e3)),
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
            .map(|f| (t(f.t_s), f.trapped as f64 / p.kink_length_m * 1e-3)),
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
        r.msd.iter().map(|m| (m.lag_s, m.msd_m2)),
        PALETTE[0],
        Mark::Dots,
    ));
    if let Some(d) = r.diffusion_m2_s.map(|d| d.value) {
        let c0 = r.msd.first().map_or(0.0, |m| m.msd_m2 - 4.0 * d * m.lag_s);
        msd.series.push(Series::xy(
            &format!("4Dt + c, D = {d:.2e} m²/s"),
            r.msd.iter().map(|m| (m.lag_s, 4.0 * d * m.lag_s + c0)),
            PALETTE[1],
            Mark::Line,
        ));
    }
    chart(&out.join("msd.png"), &msd)?;
    Ok(())
}
