//! A simulation's flow drawn: the u-field as arrows on the (x, h) grid (the two rolls, Fig. 2)
//! and the vertically integrated |u|² against x with the zone (Fig. 4's inset).

use std::path::Path;

use anyhow::anyhow;
use plotters::prelude::*;

use crate::analysis::flow::FlowField;
use crate::report::plot::{register_font, save_rgb_png};

/// What a quiver panel says: its caption and axis labels, and the x (σ) its first column
/// starts at.
#[derive(Debug, Clone, Copy)]
pub struct QuiverLabels<'a> {
    /// Caption above the panel.
    pub caption: &'a str,
    /// x axis.
    pub x_label: &'a str,
    /// y axis.
    pub y_label: &'a str,
    /// x of the grid's left edge on the axis (σ).
    pub x0_sigma: f64,
}

/// The u-field as arrows on the (x, h) grid, the kink line in red.
pub fn quiver_plot(
    path: &Path,
    g: &FlowField,
    pairs: f64,
    xk: f64,
    sigma: f64,
) -> anyhow::Result<()> {
    register_font();
    let (w, h) = (1200u32, 420u32);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        let labels = QuiverLabels {
            caption: "discrete velocity u = (r(t+2T) − r(t))/2T, averaged over y and time",
            x_label: "x (σ)",
            y_label: "height above the local layer bottom (σ)",
            x0_sigma: 0.0,
        };
        draw_quiver(&root, g, pairs, xk, sigma, &labels)?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    save_rgb_png(path, w, h, buf)
}

/// Draws the mean velocity of each well-filled cell of `g` as a scaled arrow, a key arrow of a
/// round speed (top right) and the kink line at `xk` (m from the grid's left edge) in red.
/// Cells holding under 30 % of the median filled cell's samples, or under 5 % of `pairs`, are
/// left out (a few grains thrown high).
pub fn draw_quiver(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    g: &FlowField,
    pairs: f64,
    xk: f64,
    sigma: f64,
    labels: &QuiverLabels,
) -> anyhow::Result<()> {
    let x0 = labels.x0_sigma;
    let (x1, z1) = (g.nx as f64 * g.dx / sigma, g.nz as f64 * g.dz / sigma);
    let mut c = ChartBuilder::on(area)
        .caption(labels.caption, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(45)
        .build_cartesian_2d(x0..x0 + x1, 0.0..z1)
        .map_err(|e| anyhow!("{e}"))?;
    // No minor grid: under a field of arrows it only adds noise (and bytes).
    c.configure_mesh()
        .light_line_style(WHITE)
        .x_desc(labels.x_label)
        .y_desc(labels.y_label)
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    let mut vmax: f64 = 0.0;
    let mut arrows = Vec::new();
    let mut filled: Vec<f64> = g.count.iter().copied().filter(|&c| c > 0.0).collect();
    filled.sort_by(f64::total_cmp);
    let dense = 0.3 * filled.get(filled.len() / 2).copied().unwrap_or(0.0);
    for iz in 0..g.nz {
        for ix in 0..g.nx {
            let b = iz * g.nx + ix;
            if g.count[b] > dense.max(pairs * 0.05) {
                let (ux, uz) = (g.ux[b] / g.count[b], g.uz[b] / g.count[b]);
                vmax = vmax.max((ux * ux + uz * uz).sqrt());
                arrows.push((
                    x0 + (ix as f64 + 0.5) * g.dx / sigma,
                    (iz as f64 + 0.5) * g.dz / sigma,
                    ux,
                    uz,
                ));
            }
        }
    }
    // Arrow length: a round speed near the 90th percentile of the bins' speeds spans 0.9
    // of a cell; longer arrows (the few grains thrown high) are clipped at 1.5 cells.
    let mut speeds: Vec<f64> = arrows
        .iter()
        .map(|a| (a.2 * a.2 + a.3 * a.3).sqrt())
        .collect();
    speeds.sort_by(f64::total_cmp);
    let p90 = speeds
        .get(speeds.len() * 9 / 10)
        .copied()
        .unwrap_or(vmax)
        .max(1e-12);
    let key_speed = round_speed(p90);
    let cell = g.dx.min(g.dz) / sigma;
    let scale = 0.9 * cell / key_speed;
    // Pixels per σ on each axis, so that arrowheads are drawn in screen space.
    let (px, pz) = c.plotting_area().get_pixel_range();
    let sx = f64::from(px.end - px.start) / x1;
    let sz = f64::from(pz.end - pz.start) / z1;
    let mut draw_arrow = |x: f64, z: f64, dx: f64, dz: f64, col: RGBColor| -> anyhow::Result<()> {
        let (ex, ez) = (x + dx, z + dz);
        let mut parts = vec![vec![(x, z), (ex, ez)]];
        let (qx, qz) = (dx * sx, dz * sz);
        let len = qx.hypot(qz);
        if len > 1e-9 {
            let head = (0.35 * len).clamp(3.0, 7.0);
            let (ux, uz) = (qx / len, qz / len);
            for s in [-1.0f64, 1.0] {
                let (c0, s0) = (0.42f64.cos(), s * 0.42f64.sin());
                let (wx, wz) = (ux * c0 - uz * s0, ux * s0 + uz * c0);
                parts.push(vec![(ex, ez), (ex - head * wx / sx, ez - head * wz / sz)]);
            }
        }
        c.draw_series(
            parts
                .into_iter()
                .map(|p| PathElement::new(p, col.stroke_width(1))),
        )
        .map_err(|e| anyhow!("{e}"))?;
        Ok(())
    };
    for (x, z, ux, uz) in arrows {
        let len = (ux * ux + uz * uz).sqrt() * scale;
        let clip = if len > 1.5 * cell {
            1.5 * cell / len
        } else {
            1.0
        };
        draw_arrow(x, z, ux * scale * clip, uz * scale * clip, BLUE)?;
    }
    // The key: one arrow of the round speed, top right.
    let (kx, kz) = (x0 + x1 * 0.80, z1 * 0.92);
    draw_arrow(kx, kz, key_speed * scale, 0.0, BLACK)?;
    c.draw_series(std::iter::once(Text::new(
        format!("= {} mm/s", crate::report::numbers::sig3(key_speed * 1e3)),
        (kx + key_speed * scale + 0.6, kz + 0.25 * z1 / 10.0),
        ("sans-serif", 15).into_font().color(&BLACK),
    )))
    .map_err(|e| anyhow!("{e}"))?;
    c.draw_series(std::iter::once(PathElement::new(
        vec![(x0 + xk / sigma, 0.0), (x0 + xk / sigma, z1)],
        RED.stroke_width(2),
    )))
    .map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

/// 1, 2 or 5 × a power of ten, the nearest at or below `v` (the key arrow's speed).
fn round_speed(v: f64) -> f64 {
    let p = 10f64.powf(v.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&r| r <= v)
        .unwrap_or(p)
}

/// The |u|² profile with the zone shaded and the threshold drawn.
pub fn profile_plot(
    path: &Path,
    prof: &[f64],
    dx: f64,
    (xk, width, thr): (f64, f64, f64),
) -> anyhow::Result<()> {
    register_font();
    let (w, h) = (900u32, 400u32);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        let x1 = prof.len() as f64 * dx * 1e3;
        let ymax = prof.iter().copied().fold(0.0, f64::max) * 1.1 * 1e6;
        let mut c = ChartBuilder::on(&root)
            .caption(
                format!(
                    "vertically integrated |u|²; zone width {:.2} mm",
                    width * 1e3
                ),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..x1, 0.0..ymax.max(1e-12))
            .map_err(|e| anyhow!("{e}"))?;
        c.configure_mesh()
            .x_desc("x (mm)")
            .y_desc("∫|u|² dz (mm³/s²)")
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        c.draw_series(LineSeries::new(
            prof.iter()
                .enumerate()
                .map(|(i, v)| ((i as f64 + 0.5) * dx * 1e3, v * 1e6)),
            &BLUE,
        ))
        .map_err(|e| anyhow!("{e}"))?;
        c.draw_series(std::iter::once(PathElement::new(
            vec![(0.0, thr * 1e6), (x1, thr * 1e6)],
            BLACK.mix(0.5),
        )))
        .map_err(|e| anyhow!("{e}"))?;
        let (a, b) = ((xk - width / 2.0) * 1e3, (xk + width / 2.0) * 1e3);
        c.draw_series(std::iter::once(Rectangle::new(
            [(a, 0.0), (b, ymax)],
            RED.mix(0.12).filled(),
        )))
        .map_err(|e| anyhow!("{e}"))?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    save_rgb_png(path, w, h, buf)
}

#[cfg(test)]
mod tests {
    use super::round_speed;

    #[test]
    fn the_key_arrow_takes_a_round_speed() {
        assert_eq!(round_speed(0.0137), 0.01);
        assert!((round_speed(0.0031) - 0.002).abs() < 1e-15);
        assert!((round_speed(0.07) - 0.05).abs() < 1e-15);
        assert_eq!(round_speed(1.0), 1.0);
    }
}
