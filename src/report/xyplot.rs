//! One generic x–y chart (lines, points, error bars, horizontal guides) for the analysis and
//! comparison plots, so that each plot is a description rather than drawing code. Panels side
//! by side share one PNG ([`panels`]).

use std::path::Path;

use anyhow::anyhow;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::report::plot::{register_font, save_rgb_png};

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mark {
    /// A polyline.
    Line,
    /// Dots.
    Dots,
    /// Dots with vertical error bars (the third value of each point).
    ErrorBars,
}

/// One series: name (legend; empty for none), points (x, y, y error), colour, mark.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend entry; empty: no entry.
    pub name: String,
    /// (x, y, error of y).
    pub points: Vec<(f64, f64, f64)>,
    /// Colour.
    pub color: RGBColor,
    /// Mark.
    pub mark: Mark,
}

impl Series {
    /// A series from (x, y) points.
    pub fn xy(
        name: &str,
        pts: impl IntoIterator<Item = (f64, f64)>,
        color: RGBColor,
        mark: Mark,
    ) -> Self {
        Self {
            name: name.to_string(),
            points: pts.into_iter().map(|(x, y)| (x, y, 0.0)).collect(),
            color,
            mark,
        }
    }
}

/// One chart.
#[derive(Debug, Clone, Default)]
pub struct Chart {
    /// Title.
    pub title: String,
    /// x axis label.
    pub x_label: String,
    /// y axis label.
    pub y_label: String,
    /// Series.
    pub series: Vec<Series>,
    /// Horizontal guide lines (y, label).
    pub guides: Vec<(f64, String)>,
    /// Logarithmic axes.
    pub log: bool,
}

/// A qualitative palette, colour-blind safe (Okabe–Ito).
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];

fn range(vals: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return if log { (1.0, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        // Whole decades: plotters labels a log axis from the first power of ten inside it, so
        // a range that starts between two would leave its lower part unlabelled.
        let decade_lo = 10f64.powf(lo.log10().floor());
        let decade_hi = 10f64.powf(hi.log10().ceil());
        let hi = if decade_hi > decade_lo {
            decade_hi
        } else {
            decade_lo * 10.0
        };
        return (decade_lo, hi);
    }
    let pad = ((hi - lo) * 0.08).max(1e-12 + lo.abs() * 0.05);
    (lo - pad, hi + pad)
}

/// Draws `c` into a part of a larger picture.
pub fn draw_into(area: &DrawingArea<BitMapBackend<'_>, Shift>, c: &Chart) -> anyhow::Result<()> {
    draw_chart(area, c)
}

fn draw_chart(area: &DrawingArea<BitMapBackend<'_>, Shift>, c: &Chart) -> anyhow::Result<()> {
    let e = |e: DrawingAreaErrorKind<_>| anyhow!("{e}");
    let xs = c.series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let ys = c.series.iter().flat_map(|s| {
        s.points
            .iter()
            .flat_map(|p| [p.1 - p.2.abs(), p.1 + p.2.abs()])
    });
    let (x0, x1) = range(xs, c.log);
    let (y0, y1) = range(ys.chain(c.guides.iter().map(|g| g.0)), c.log);
    let mut b = ChartBuilder::on(area);
    b.caption(&c.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70);
    macro_rules! body {
        ($chart:expr) => {{
            let mut ch = $chart;
            ch.configure_mesh()
                .x_desc(c.x_label.as_str())
                .y_desc(c.y_label.as_str())
                .draw()
                .map_err(e)?;
            for (gy, label) in &c.guides {
                let grey = RGBColor(120, 120, 120);
                ch.draw_series(LineSeries::new(
                    [(x0, *gy), (x1, *gy)],
                    grey.stroke_width(1),
                ))
                .map_err(e)?
                .label(label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], grey));
            }
            let mut legend = false;
            for s in &c.series {
                let col = s.color;
                let pts: Vec<(f64, f64)> = s
                    .points
                    .iter()
                    .filter(|p| p.0.is_finite() && p.1.is_finite())
                    .map(|p| (p.0, p.1))
                    .collect();
                let anno = match s.mark {
                    Mark::Line => ch
                        .draw_series(LineSeries::new(pts, col.stroke_width(2)))
                        .map_err(e)?,
                    Mark::Dots => ch
                        .draw_series(pts.into_iter().map(|p| Circle::new(p, 2, col.filled())))
                        .map_err(e)?,
                    Mark::ErrorBars => {
                        // A vertical bar from y − err to y + err (caps are the dot's width).
                        ch.draw_series(
                            s.points
                                .iter()
                                .filter(|p| p.1.is_finite() && p.2.is_finite())
                                .map(|p| {
                                    PathElement::new(
                                        vec![(p.0, p.1 - p.2), (p.0, p.1 + p.2)],
                                        col.stroke_width(2),
                                    )
                                }),
                        )
                        .map_err(e)?;
                        ch.draw_series(pts.into_iter().map(|p| Circle::new(p, 4, col.filled())))
                            .map_err(e)?
                    }
                };
                if !s.name.is_empty() {
                    legend = true;
                    anno.label(s.name.as_str()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(2))
                    });
                }
            }
            if legend || !c.guides.is_empty() {
                ch.configure_series_labels()
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .draw()
                    .map_err(e)?;
            }
        }};
    }
    if c.log {
        body!(
            b.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
                .map_err(e)?
        );
    } else {
        body!(b.build_cartesian_2d(x0..x1, y0..y1).map_err(e)?);
    }
    Ok(())
}

/// Draws `charts` side by side (one row) into a PNG of `width × height` px.
pub fn panels(path: &Path, charts: &[Chart], (width, height): (u32, u32)) -> anyhow::Result<()> {
    register_font();
    let mut buf = vec![0u8; (width * height * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        let areas = root.split_evenly((1, charts.len().max(1)));
        for (a, c) in areas.iter().zip(charts) {
            draw_chart(a, c)?;
        }
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    save_rgb_png(path, width, height, buf)
}

/// Draws one chart into a PNG of 900 × 600 px.
pub fn chart(path: &Path, c: &Chart) -> anyhow::Result<()> {
    panels(path, std::slice::from_ref(c), (900, 600))
}

#[cfg(test)]
mod tests {
    use super::range;

    #[test]
    fn log_ranges_cover_whole_decades() {
        assert_eq!(range([1.5, 52.0].into_iter(), true), (1.0, 100.0));
        assert_eq!(range([10.0].into_iter(), true), (10.0, 100.0));
        let (lo, hi) = range([0.002, 0.03, -1.0, f64::NAN].into_iter(), true);
        assert!(
            (lo - 1e-3).abs() < 1e-15 && (hi - 0.1).abs() < 1e-12,
            "{lo} {hi}"
        );
        assert_eq!(range(std::iter::empty(), true), (1.0, 10.0));
    }
}
