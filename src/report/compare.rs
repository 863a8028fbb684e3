//! The comparison drawn: a verdict box (the question, the answer, how strong the test is, each
//! missing value with its reason), the table, one figure of every quantity held against its
//! expectation (compare.png), and the distance-to-kink charts side by side.

use std::path::Path;

use anyhow::anyhow;
use plotters::prelude::*;

use crate::analysis::compare::{Quantity, QuantityRow, Verdict};
use crate::analysis::trapping::{Trapping, TrappingParams};
use crate::report::html::{esc, img};
use crate::report::numbers::{sig3, with_err};
use crate::report::plot::{register_font, save_rgb_png};
use crate::report::trapping::distance_chart;
use crate::report::xyplot::{PALETTE, panels};

/// The question every comparison answers.
pub const QUESTION: &str =
    "Does trapping measured from the video agree with trapping simulated for the same setup?";

/// The verdict rule, as the report states it.
const RULE_HTML: &str = "Verdict: agrees when |m − s| ≤ 2√(σ<sub>m</sub>² + σ<sub>s</sub>²). Each row but one uses the same rule on both sides; the two-rule row (the paper's comparison: grain approach against |u|²) is judged only through the ratio R of the two rules on the simulation, the measured value against R × simulated.";

/// The answer in one sentence, from the rows' verdicts.
pub fn answer(rows: &[QuantityRow]) -> String {
    let judged: Vec<&QuantityRow> = rows
        .iter()
        .filter(|q| matches!(q.verdict, Verdict::Agrees | Verdict::Differs))
        .collect();
    let differ: Vec<&str> = judged
        .iter()
        .filter(|q| q.verdict == Verdict::Differs)
        .map(|q| q.name.as_str())
        .collect();
    let rest = rows.len() - judged.len();
    let unjudged = if rest == 0 {
        String::new()
    } else {
        format!(
            " {rest} of {} quantities have no verdict (below).",
            rows.len()
        )
    };
    if judged.is_empty() {
        return format!(
            "Not answered: no quantity has a value and an error on both sides.{unjudged}"
        );
    }
    let res: Vec<f64> = judged
        .iter()
        .map(|q| q.resolution())
        .filter(|r| r.is_finite())
        .collect();
    let (lo, hi) = res
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &r| (a.min(r), b.max(r)));
    let strength = if res.is_empty() {
        String::new()
    } else {
        format!(
            " The tests resolve differences of {:.0} % (the strongest) to {:.0} % (the weakest) of the value.",
            lo * 100.0,
            hi * 100.0
        )
    };
    if differ.is_empty() {
        format!(
            "Yes, within errors: all {} quantities with values on both sides agree.{strength}{unjudged}",
            judged.len()
        )
    } else {
        format!(
            "No: {} of {} quantities differ beyond two combined standard errors ({}).{strength}{unjudged}",
            differ.len(),
            judged.len(),
            differ.join("; ")
        )
    }
}

/// The verdict box that opens a report: the question, the answer, each quantity's verdict with
/// the smallest difference its test could detect, and each missing value with its reason.
pub fn verdict_box(rows: &[QuantityRow]) -> String {
    let mut s = format!(
        "<div class=\"verdict\"><p><b>Question.</b> {}</p><p><b>Answer.</b> {}</p><table><tr><th>quantity</th><th>verdict</th><th>smallest detectable difference, 2√(σ<sub>m</sub>² + σ<sub>s</sub>²), of the value</th></tr>",
        esc(QUESTION),
        esc(&answer(rows))
    );
    for q in rows {
        let r = q.resolution();
        let strength = if r.is_finite() {
            format!("± {:.0} %", r * 100.0)
        } else {
            "—".into()
        };
        s.push_str(&format!(
            "<tr><td>{}</td><td class=\"{}\">{}</td><td>{strength}</td></tr>",
            esc(&q.name),
            class(q.verdict),
            q.verdict.as_str()
        ));
    }
    s.push_str("</table>");
    let missing: Vec<&QuantityRow> = rows.iter().filter(|q| !q.missing.is_empty()).collect();
    if !missing.is_empty() {
        s.push_str("<p><b>Missing values and what would give them.</b></p><ul>");
        for q in missing {
            s.push_str(&format!("<li>{}: {}</li>", esc(&q.name), esc(&q.missing)));
        }
        s.push_str("</ul>");
    }
    s.push_str("</div>");
    s
}

fn class(v: Verdict) -> &'static str {
    match v {
        Verdict::Agrees => "ok",
        Verdict::Differs => "bad",
        _ => "",
    }
}

/// The comparison's table (values to their errors' significant figures).
pub fn table(rows: &[QuantityRow]) -> String {
    let mut s = format!(
        "<p>{RULE_HTML}</p><table><tr><th>quantity</th><th>measured</th><th>simulated</th><th>rules (R)</th><th>verdict</th><th>simulated from</th><th>why a value is missing</th></tr>"
    );
    for q in rows {
        let rules = if q.rules == "two rules" {
            format!("two rules (R = {})", with_err(q.ratio, q.ratio_err))
        } else {
            "same".into()
        };
        s.push_str(&format!(
            "<tr><td>{} ({})</td><td>{}</td><td>{}</td><td>{}</td><td class=\"{}\">{}</td><td>{}</td><td>{}</td></tr>",
            esc(&q.name),
            esc(&q.unit),
            with_err(q.measured, q.measured_err),
            with_err(q.simulated, q.simulated_err),
            esc(&rules),
            class(q.verdict),
            q.verdict.as_str(),
            esc(&q.simulated_from),
            esc(&q.missing)
        ));
    }
    s.push_str("</table>");
    s
}

/// The comparison as an HTML section (verdict box, table, plots embedded from `out`).
pub fn html_section(
    quantities: &[Quantity],
    dirs: (&Path, &Path),
    v_max_m_s: f64,
    out: &Path,
) -> String {
    let rows: Vec<QuantityRow> = quantities.iter().map(QuantityRow::from).collect();
    let mut s = verdict_box(&rows);
    s.push_str(&format!(
        "<h2>Measured vs simulated</h2><p>Measured: <code>{}</code>; simulated: <code>{}</code>; V<sub>max</sub> = {} m/s.</p>",
        esc(&dirs.0.display().to_string()),
        esc(&dirs.1.display().to_string()),
        sig3(v_max_m_s)
    ));
    s.push_str(&table(&rows));
    s.push_str(&img(&out.join("compare.png"), "measured vs simulated"));
    s.push_str(&img(
        &out.join("distance_side_by_side.png"),
        "distance to kink, measured and simulated",
    ));
    s
}

/// compare.png: every quantity in one figure, as measured / expected with a bar of ± the
/// test's resolution 2√(σ_m² + σ_e²)/|e|, so that a row agrees exactly where its bar crosses 1;
/// a row without a verdict says why in place of its bar.
pub fn verdict_plot(path: &Path, rows: &[QuantityRow]) -> anyhow::Result<()> {
    register_font();
    let n = rows.len().max(1);
    let (w, h) = (1100u32, 110 + 70 * n as u32);
    let pts: Vec<Option<(f64, f64)>> = rows
        .iter()
        .map(|q| {
            let e = q.expected();
            let x = q.measured / e.value;
            let bar = q.resolution();
            (x.is_finite() && bar.is_finite()).then_some((x, bar))
        })
        .collect();
    let (mut x0, mut x1) = (1.0f64, 1.0f64);
    for (x, b) in pts.iter().flatten() {
        x0 = x0.min(x - b);
        x1 = x1.max(x + b);
    }
    let pad = ((x1 - x0) * 0.08).max(0.2);
    let (x0, x1) = (x0 - pad, x1 + pad);
    let e = |e: DrawingAreaErrorKind<_>| anyhow!("{e}");
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(e)?;
        let mut c = ChartBuilder::on(&root)
            .caption(
                "measured / simulated, with ± 2 combined standard errors (agrees where the bar crosses 1)",
                ("sans-serif", 18),
            )
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(10)
            .build_cartesian_2d(x0..x1, -0.7..(n as f64 - 0.3))
            .map_err(e)?;
        c.configure_mesh()
            .disable_y_mesh()
            .y_labels(0)
            .x_desc("measured / simulated (for two rules: measured / (R × simulated))")
            .draw()
            .map_err(e)?;
        let grey = RGBColor(110, 110, 110);
        c.draw_series(std::iter::once(PathElement::new(
            vec![(1.0, -0.7), (1.0, n as f64 - 0.3)],
            grey.stroke_width(2),
        )))
        .map_err(e)?
        .label("equal (1)")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], grey.stroke_width(2)));
        let classes = [
            (Verdict::Agrees, PALETTE[2], "agrees"),
            (Verdict::Differs, PALETTE[1], "differs"),
        ];
        for (verdict, col, label) in classes {
            let mine: Vec<(f64, f64, f64)> = rows
                .iter()
                .zip(&pts)
                .enumerate()
                .filter(|(_, (q, _))| q.verdict == verdict)
                .filter_map(|(i, (_, p))| p.map(|(x, b)| ((n - 1 - i) as f64, x, b)))
                .collect();
            if mine.is_empty() {
                continue;
            }
            c.draw_series(mine.iter().map(|&(y, x, b)| {
                PathElement::new(vec![(x - b, y), (x + b, y)], col.stroke_width(3))
            }))
            .map_err(e)?;
            c.draw_series(
                mine.iter()
                    .map(|&(y, x, _)| Circle::new((x, y), 6, col.filled())),
            )
            .map_err(e)?
            .label(label)
            .legend(move |(x, y)| Circle::new((x + 9, y), 5, col.filled()));
        }
        for (i, (q, p)) in rows.iter().zip(&pts).enumerate() {
            let y = (n - 1 - i) as f64;
            let what = match (p, q.verdict) {
                (Some(_), Verdict::Agrees | Verdict::Differs) => {
                    format!("{} ({})", q.name, q.verdict.as_str())
                }
                _ if !q.missing.is_empty() => {
                    format!("{}: {} ({})", q.name, q.verdict.as_str(), q.missing)
                }
                _ => format!("{}: {}", q.name, q.verdict.as_str()),
            };
            let what: String = if what.chars().count() > 120 {
                what.chars().take(117).chain("...".chars()).collect()
            } else {
                what
            };
            c.draw_series(std::iter::once(Text::new(
                what,
                (x0 + (x1 - x0) * 0.01, y + 0.42),
                ("sans-serif", 15).into_font().color(&BLACK),
            )))
            .map_err(e)?;
        }
        c.configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(e)?;
        root.present().map_err(e)?;
    }
    save_rgb_png(path, w, h, buf)
}

/// compare.png and distance_side_by_side.png into `out`.
pub fn plots(
    out: &Path,
    quantities: &[Quantity],
    measured: (&Trapping, &TrappingParams),
    simulated: Option<(&Trapping, &TrappingParams)>,
) -> anyhow::Result<()> {
    let rows: Vec<QuantityRow> = quantities.iter().map(QuantityRow::from).collect();
    verdict_plot(&out.join("compare.png"), &rows)?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::Estimate;
    use crate::analysis::compare::Rules;

    fn row(name: &str, m: (f64, f64), s: (f64, f64), missing: &str) -> QuantityRow {
        let q = Quantity {
            name: name.into(),
            unit: "mm".into(),
            measured: Estimate {
                value: m.0,
                err: m.1,
            },
            simulated: Estimate {
                value: s.0,
                err: s.1,
            },
            simulated_from: "t".into(),
            rules: Rules::Same,
            missing: missing.into(),
        };
        QuantityRow::from(&q)
    }

    /// The answer follows the verdicts: all agree → yes with the resolutions (2√(0.1² +
    /// 0.1²)/1.2 = 24 %, 2√(0.5² + 0.5²)/10 = 14 %); one differs → no, naming it; nothing
    /// judged → not answered; each missing reason appears in the box.
    #[test]
    fn the_verdict_box_answers_from_the_verdicts() {
        let agree = row("zone", (1.0, 0.1), (1.2, 0.1), "");
        let agree2 = row("count", (10.5, 0.5), (10.0, 0.5), "");
        let differ = row("speed", (1.0, 0.1), (2.0, 0.1), "");
        let gone = row(
            "leak",
            (f64::NAN, f64::NAN),
            (1.0, 0.1),
            "measured: no leak event",
        );
        let a = answer(&[agree.clone(), agree2.clone()]);
        assert!(a.starts_with("Yes, within errors: all 2"), "{a}");
        assert!(a.contains("14 %") && a.contains("24 %"), "{a}");
        let a = answer(&[agree.clone(), differ, gone.clone()]);
        assert!(
            a.starts_with("No: 1 of 2 quantities differ") && a.contains("(speed)"),
            "{a}"
        );
        assert!(a.contains("1 of 3 quantities have no verdict"), "{a}");
        assert!(answer(std::slice::from_ref(&gone)).starts_with("Not answered"));
        let b = verdict_box(&[agree, gone]);
        assert!(
            b.contains("measured: no leak event") && b.contains("± 24 %"),
            "{b}"
        );
        assert!(b.contains(&esc(QUESTION)));
    }

    #[test]
    fn the_verdict_plot_draws_every_row() {
        let dir = std::env::temp_dir().join(format!("kinkseg-vplot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let rows = [
            row("zone", (1.0, 0.1), (1.2, 0.1), ""),
            row("speed", (1.0, 0.1), (2.0, 0.1), ""),
            row(
                "leak",
                (f64::NAN, f64::NAN),
                (1.0, 0.1),
                "measured: no leak event",
            ),
        ];
        let path = dir.join("v.png");
        verdict_plot(&path, &rows).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        assert_eq!(img.height(), 110 + 70 * 3);
        // Both verdict colours are drawn.
        for col in [PALETTE[2], PALETTE[1]] {
            assert!(
                img.pixels().any(|p| p.0 == [col.0, col.1, col.2]),
                "no {col:?} in the plot"
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
