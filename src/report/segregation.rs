//! How trapping proceeds, drawn ([`crate::analysis::trapping::kinetics`]): the time to trap
//! against the starting distance, and the segregation picture (grains per x bin against time
//! as a grey map with the kink's mean x on it, and the index S(t) below).

use std::path::Path;

use anyhow::anyhow;
use plotters::prelude::*;

use crate::analysis::trapping::kinetics::{Segregation, TrapTime};
use crate::analysis::trapping::{Trapping, TrappingParams};
use crate::report::plot::{register_font, save_rgb_png};
use crate::report::xyplot::{Chart, Mark, PALETTE, Series, chart};

/// `time_to_trap.png`: each trapped grain's time to trap (T) against its starting distance
/// (mm); grains never trapped are drawn at the top, in their own colour.
pub fn time_to_trap_plot(
    path: &Path,
    times: &[TrapTime],
    p: &TrappingParams,
    run_s: f64,
) -> anyhow::Result<()> {
    let t = |s: f64| s / p.period_s;
    let mut c = Chart {
        title: "time to trap against starting distance from the kink".into(),
        x_label: "starting distance |d| (mm)".into(),
        y_label: "time to trap (T)".into(),
        ..Chart::default()
    };
    c.series.push(Series::xy(
        "trapped",
        times
            .iter()
            .filter_map(|g| g.time_to_trap_s.map(|s| (g.start_distance_m * 1e3, t(s)))),
        PALETTE[1],
        Mark::Dots,
    ));
    c.series.push(Series::xy(
        "not trapped by the end (drawn at the run's length)",
        times
            .iter()
            .filter(|g| {
                g.time_to_trap_s.is_none()
                    && g.final_state != crate::analysis::trapping::State::Trapped
            })
            .map(|g| (g.start_distance_m * 1e3, t(run_s))),
        PALETTE[0],
        Mark::Dots,
    ));
    c.guides.push((t(run_s), "end of the run".into()));
    chart(path, &c)
}

/// `segregation.png`: the space–time map of the large grains (grey: grains per bin of one trap
/// distance, darker more; the kink's mean x in red) over the index S(t) with its two bounds.
pub fn segregation_plot(
    path: &Path,
    s: &Segregation,
    r: &Trapping,
    p: &TrappingParams,
) -> anyhow::Result<()> {
    register_font();
    let (w, h) = (1200u32, 900u32);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    let frames = s.map.len();
    let tt = |f: usize| f as f64 * p.frame_interval_s / p.period_s;
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        let (top, bottom) = root.split_vertically(540);
        let (x0, x1) = (s.x_range_m.0 * 1e3, s.x_range_m.1 * 1e3);
        let t1 = tt(frames.max(1));
        let peak = s.map.iter().flatten().copied().max().unwrap_or(0).max(1);
        let mut c = ChartBuilder::on(&top)
            .caption(
                format!(
                    "large grains per {:.2} mm bin (white 0, black {peak}); red: the kink's mean x",
                    s.bin_m * 1e3
                ),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(55)
            .build_cartesian_2d(x0..x1.max(x0 + 1e-9), 0.0..t1.max(1e-9))
            .map_err(|e| anyhow!("{e}"))?;
        c.configure_mesh()
            .disable_mesh()
            .x_desc("x (mm)")
            .y_desc("t (T)")
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        let bw = s.bin_m * 1e3;
        let cells = s.map.iter().enumerate().flat_map(|(f, row)| {
            row.iter()
                .enumerate()
                .filter(|(_, n)| **n > 0)
                .map(move |(b, n)| {
                    let g = (255.0 * (1.0 - f64::from(*n) / f64::from(peak))) as u8;
                    let xa = x0 + b as f64 * bw;
                    Rectangle::new(
                        [(xa, tt(f)), ((xa + bw).min(x1), tt(f + 1))],
                        RGBColor(g, g, g).filled(),
                    )
                })
        });
        c.draw_series(cells).map_err(|e| anyhow!("{e}"))?;
        c.draw_series(std::iter::once(PathElement::new(
            r.per_frame
                .iter()
                .enumerate()
                .filter(|(_, f)| f.kink_x_m.is_finite())
                .map(|(k, f)| (f.kink_x_m * 1e3, tt(k)))
                .collect::<Vec<_>>(),
            RED.stroke_width(2),
        )))
        .map_err(|e| anyhow!("{e}"))?;
        let even_bound = (s.x_range_m.1 - s.x_range_m.0) / (2.0 * s.bin_m);
        let mut si = Chart {
            title: "segregation index S(t): fraction within the trap distance of the kink over that for grains spread evenly".into(),
            x_label: "t (T)".into(),
            y_label: "S".into(),
            ..Chart::default()
        };
        si.series.push(Series::xy(
            "S(t)",
            s.index.iter().enumerate().map(|(f, v)| (tt(f), *v)),
            PALETTE[0],
            Mark::Line,
        ));
        si.guides.push((1.0, "spread evenly (S = 1)".into()));
        si.guides.push((
            even_bound,
            format!("every grain at the kink (S = {even_bound:.1})"),
        ));
        crate::report::xyplot::draw_into(&bottom, &si)?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    save_rgb_png(path, w, h, buf)
}
