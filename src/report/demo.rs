//! The demo's `report.html`: one self-contained page (every plot embedded) with the inputs, the
//! drive, the simulation's analysis, the tracker against the truth, trapping measured from the
//! rendered video, the comparison with the simulation, and the command behind each number.

use std::path::Path;

use crate::analysis::compare::CompareSummary;
use crate::analysis::flow::FlowSummary;
use crate::analysis::scoring::{GrainScore, KinkScore};
use crate::analysis::trapping::TrappingSummary;
use crate::io::summary::read;
use crate::report::html::{esc, img, page, table};

/// One stage of the demo: its title and the command line it ran.
pub struct Stage {
    /// What it does.
    pub title: &'static str,
    /// `kinkseg …` as typed.
    pub command: String,
    /// Seconds it took.
    pub seconds: f64,
}

/// What the demo measured besides the files it wrote.
pub struct Facts {
    /// Wall time (s).
    pub wall_s: f64,
    /// Worker threads.
    pub threads: usize,
    /// Tracker's grains against truth.
    pub grains: GrainScore,
    /// Trajectories the tracker wrote.
    pub trajectories: usize,
    /// Large grains in the render's truth.
    pub truth_grains: usize,
    /// Tracker's kink lines against truth.
    pub kinks: KinkScore,
    /// Whether the trapping analysis used the tracker's kink lines (else the truth's).
    pub tracker_kinks_used: bool,
    /// Pixels per σ of the frames.
    pub px_per_sigma: f64,
    /// The tracker's kink lines are used within this many σ of the truth.
    pub kink_tolerance_sigma: f64,
    /// The stages as run.
    pub stages: Vec<Stage>,
}

/// `x` as `shown` writes it, or "not measured" when it is not finite.
fn measured(x: f64, shown: impl FnOnce(f64) -> String) -> String {
    if x.is_finite() {
        shown(x)
    } else {
        "— (not measured)".into()
    }
}

fn val(x: f64, scale: f64, digits: usize, unit: &str) -> String {
    measured(x, |x| format!("{:.*} {unit}", digits, x * scale))
}

/// `x` in e-notation with three significant figures (for values such as a diffusion coefficient
/// of 10⁻⁷ m²/s, which fixed decimals print as 0.000000).
fn val_sci(x: f64, unit: &str) -> String {
    measured(x, |x| format!("{x:.2e} {unit}"))
}

/// `v ± e` (scaled) to the error's significant figures with its unit, or "not measured".
fn val_err(v: f64, e: f64, scale: f64, unit: &str) -> String {
    measured(v, |v| {
        format!(
            "{} {unit}",
            crate::report::numbers::with_err(v * scale, e * scale)
        )
    })
}

fn row(k: &str, v: String) -> (String, String) {
    (k.to_string(), v)
}

/// Writes `report` for the demo folder `out`.
pub fn write(out: &Path, f: &Facts, report: &Path) -> anyhow::Result<()> {
    let drive: toml::Table = toml::from_str(&std::fs::read_to_string(out.join("drive.toml"))?)?;
    let dn = |k: &str| {
        drive
            .get(k)
            .and_then(toml::Value::as_float)
            .unwrap_or(f64::NAN)
    };
    let sim: FlowSummary = read(&out.join("sim/analysis/analysis.json"))?;
    let trk: TrappingSummary = read(&out.join("tracks/analysis/analysis.json"))?;
    let cmp: CompareSummary = read(&out.join("tracks/compare/compare.json"))?;
    // The scene asks for 10; composing the kink from two instants, clashes at its seam
    // removed, can leave fewer (the analysis counts them).
    let left = format!(", {} of them left after the kink's seam", sim.large_grains);
    let mut b = String::new();
    b.push_str(&format!(
        "<h1>kinkseg demo</h1><p>The whole chain on the built-in <code>demo</code> scene (a kinked bidisperse layer: 48 σ × 10 σ, 5 grains deep, 10 glass grains of 3 σ started on the surface near the kink{left}): drive file, DEM simulation, its analysis, synthetic top-view frames, tracking, trapping measured from the frames, and the comparison with the simulation. {:.0} s on {} threads.</p>",
        f.wall_s, f.threads
    ));
    b.push_str(&crate::report::compare::verdict_box(&cmp.quantities));
    b.push_str("<h2>Drive</h2>");
    b.push_str(&table(&[
        row("frequency f", val(dn("frequency_hz"), 1.0, 1, "Hz")),
        row("a_max", val(dn("a_max_g"), 1.0, 2, "g")),
        row("amplitude A", val(dn("amplitude_m"), 1e6, 1, "µm")),
        row("V_max", val(dn("v_max_m_s"), 1.0, 4, "m/s")),
        row(
            "file",
            "<code>drive.wav</code> (float32; channel 2: the f/2 sync square wave)".into(),
        ),
    ]));
    b.push_str(&img(&out.join("drive.png"), "plate drive z(t)"));
    b.push_str("<h2>Simulation (<code>sim/</code>)</h2>");
    b.push_str(&table(&[
        row(
            "trapping zone width (|u|² rule)",
            format!(
                "{} ({} σ) at V<sub>max</sub> = {} m/s",
                val_err(sim.zone_width_m, sim.zone_width_err_m, 1e3, "mm"),
                crate::report::numbers::sig3(sim.zone_width_sigma),
                crate::report::numbers::sig3(sim.v_max_m_s)
            ),
        ),
        row(
            "kink drift over the run",
            val(sim.kink_drift_m, 1e3, 3, "mm"),
        ),
        row(
            "down-flow at the kink",
            val(sim.downflow_at_kink_m_s, 1e3, 2, "mm/s"),
        ),
        row(
            "roll circulation (estimate)",
            val(sim.roll_circulation_periods, 1.0, 0, "T"),
        ),
        row(
            "large grains' mean distance to the kink",
            format!(
                "{} at the start → {} at the end",
                val(sim.large_mean_distance_start_m, 1e3, 2, "mm"),
                val(sim.large_mean_distance_end_m, 1e3, 2, "mm")
            ),
        ),
    ]));
    b.push_str(&img(&out.join("sim/analysis/u_field.png"), "u field"));
    b.push_str(&img(
        &out.join("sim/analysis/u2_profile.png"),
        "|u|² profile",
    ));
    b.push_str(
        "<h2>Tracking the synthetic frames (<code>frames/</code> → <code>tracks/</code>)</h2>",
    );
    let g = f.grains;
    b.push_str(&table(&[
        row("truth grains (all frames)", g.truth.to_string()),
        row(
            "recall / precision",
            format!("{:.3} / {:.3}", g.recall, g.precision),
        ),
        row("RMS position error", format!("{:.3} px", g.rms_px)),
        row(
            "trajectories",
            format!(
                "{} for {} grains ({} a grain; one grain kept whole would be 1)",
                f.trajectories,
                f.truth_grains,
                crate::report::numbers::sig3(f.trajectories as f64 / f.truth_grains.max(1) as f64)
            ),
        ),
        row(
            "kink lines found",
            format!(
                "in {} of {} frames, mean line RMS {:.1} px ({:.1} σ)",
                f.kinks.found_frames,
                f.kinks.truth_frames,
                f.kinks.rms_px,
                f.kinks.rms_px / f.px_per_sigma
            ),
        ),
        row(
            "kink lines used for trapping",
            if f.tracker_kinks_used {
                format!(
                    "the tracker's (within {} σ of the truth in at least half the frames): the trapping below is measured from the video alone",
                    f.kink_tolerance_sigma
                )
            } else {
                format!(
                    "the render's truth: the tracker's kink lines miss it by more than {} σ, or are found in under half the frames, so the trapping below takes its kink lines from the truth (grains still from the video)",
                    f.kink_tolerance_sigma
                )
            },
        ),
    ]));
    b.push_str(&img(&out.join("tracks/overlay.png"), "tracks over a frame"));
    b.push_str("<h2>Trapping measured from the frames (<code>tracks/analysis/</code>)</h2>");
    b.push_str(&table(&[
        row(
            "trajectories / trapped at the start → end",
            format!(
                "{} / {} → {}",
                trk.grains, trk.trapped_at_start, trk.trapped_at_end
            ),
        ),
        row(
            "trapped per unit kink length (last fifth)",
            val(trk.trapped_per_length_per_m, 1e-3, 2, "per mm"),
        ),
        row(
            "zone width (grain approach)",
            val(trk.zone_width_m, 1e3, 3, "mm"),
        ),
        row(
            "diffusion coefficient of far grains",
            val_sci(trk.diffusion_m2_s, "m²/s"),
        ),
        row(
            "kink speed at leak-out",
            val_err(
                trk.leak_kink_speed_depths_per_2t,
                trk.leak_kink_speed_err_depths_per_2t,
                1.0,
                "layer depths / 2T",
            ),
        ),
    ]));
    b.push_str(&img(
        &out.join("tracks/analysis/kink_position.png"),
        "kink position and trapped grains",
    ));
    b.push_str(&img(
        &out.join("tracks/analysis/trajectories.png"),
        "trajectories",
    ));
    b.push_str("<h2>Measured vs simulated (<code>tracks/compare/</code>)</h2>");
    b.push_str(&crate::report::compare::table(&cmp.quantities));
    b.push_str(&img(
        &out.join("tracks/compare/compare.png"),
        "measured vs simulated",
    ));
    b.push_str(&img(
        &out.join("tracks/compare/distance_side_by_side.png"),
        "distance to the kink, measured and simulated",
    ));
    b.push_str("<h2>Commands</h2><p>Each number above comes from one of these (run from the folder that holds the demo's output):</p><table><tr><th>stage</th><th>command</th><th>s</th></tr>");
    for s in &f.stages {
        b.push_str(&format!(
            "<tr><td>{}</td><td><code>{}</code></td><td>{:.1}</td></tr>",
            esc(s.title),
            esc(&s.command),
            s.seconds
        ));
    }
    b.push_str("</table>");
    crate::report::html::write(report, &page("kinkseg demo", &b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_diffusion_coefficient_is_printed_in_e_notation_not_as_zero() {
        // The demo's far grains diffuse at ~4e-7 m²/s: six fixed decimals printed 0.000000.
        assert_eq!(val_sci(4.4e-7, "m²/s"), "4.40e-7 m²/s");
        assert_eq!(val_sci(f64::NAN, "m²/s"), "— (not measured)");
    }
}
