//! The comparison drawn: its table as an HTML section, one panel per quantity (measured and
//! simulated with error bars), and the distance-to-kink charts side by side.

use std::path::Path;

use crate::analysis::Estimate;
use crate::analysis::compare::{Quantity, Verdict};
use crate::analysis::trapping::{Trapping, TrappingParams};
use crate::report::html::{esc, img};
use crate::report::trapping::distance_chart;
use crate::report::xyplot::{Chart, Mark, PALETTE, Series, panels};

/// The comparison as an HTML section (table, plots embedded from `out`).
pub fn html_section(
    quantities: &[Quantity],
    dirs: (&Path, &Path),
    v_max_m_s: f64,
    out: &Path,
) -> String {
    let mut s = format!(
        "<h2>Measured vs simulated</h2><p>Measured: <code>{}</code>; simulated: <code>{}</code>; V<sub>max</sub> = {:.4} m/s. Verdict: agrees when |m − s| ≤ 2√(σ<sub>m</sub>² + σ<sub>s</sub>²). Each row but one uses the same rule on both sides; the two-rule row (the paper's comparison: grain approach against |u|²) is judged only through the ratio R of the two rules on the simulation, the measured value against R × simulated.</p><table><tr><th>quantity</th><th>measured</th><th>simulated</th><th>verdict</th><th>simulated from</th><th>why a value is missing</th></tr>",
        esc(&dirs.0.display().to_string()),
        esc(&dirs.1.display().to_string()),
        v_max_m_s
    );
    let fmt = |v: Estimate| {
        if v.value.is_finite() {
            format!("{:.4} ± {:.4}", v.value, v.err)
        } else {
            "—".into()
        }
    };
    for q in quantities {
        let verdict = q.verdict();
        let class = match verdict {
            Verdict::Agrees => "ok",
            Verdict::Differs => "bad",
            _ => "",
        };
        let v = verdict.as_str();
        s.push_str(&format!(
            "<tr><td>{} ({})</td><td>{}</td><td>{}</td><td class=\"{class}\">{v}</td><td>{}</td><td>{}</td></tr>",
            esc(&q.name),
            esc(&q.unit),
            fmt(q.measured),
            fmt(q.simulated),
            esc(&q.simulated_from),
            esc(&q.missing)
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

/// compare.png and distance_side_by_side.png into `out`.
pub fn plots(
    out: &Path,
    quantities: &[Quantity],
    measured: (&Trapping, &TrappingParams),
    simulated: Option<(&Trapping, &TrappingParams)>,
) -> anyhow::Result<()> {
    let charts: Vec<Chart> = quantities
        .iter()
        .map(|q| Chart {
            title: q.name.clone(),
            x_label: "0: measured, 1: simulated".into(),
            y_label: q.unit.clone(),
            series: vec![
                Series {
                    name: "measured".into(),
                    points: vec![(0.0, q.measured.value, q.measured.err)],
                    color: PALETTE[0],
                    mark: Mark::ErrorBars,
                },
                Series {
                    name: "simulated".into(),
                    points: vec![(1.0, q.simulated.value, q.simulated.err)],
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
        measured.0,
        measured.1,
    )];
    if let Some((r, p)) = simulated {
        side.push(distance_chart("simulated (the DEM's large grains)", r, p));
    }
    panels(&out.join("distance_side_by_side.png"), &side, (1500, 600))?;
    Ok(())
}
