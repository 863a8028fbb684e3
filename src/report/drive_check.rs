//! The plot of `kinkseg drive-check`: the delivered Δφ(t) against the played one (and the
//! played one shifted by the shaker's δ), and the delivered r window by window.

use std::path::Path;

use kinkseg_analysis::drive_check::DriveCheck;
use kinkseg_analysis::drive_check::transfer::Comparison;

use crate::report::xyplot::{Chart, Mark, PALETTE, Series, panels};

/// Draws dphi.png.
pub fn plot(path: &Path, c: &DriveCheck, cmp: Option<&Comparison>) -> anyhow::Result<()> {
    let live = || c.windows.iter().filter(|w| w.live);
    let mut dphi = Chart {
        title: "Δφ(t), delivered and played".into(),
        x_label: "t (s, the recording's)".into(),
        y_label: "Δφ (rad)".into(),
        ..Chart::default()
    };
    match cmp {
        Some(cmp) => {
            let d = cmp.transfer.phase_rad;
            dphi.series.push(Series::xy(
                "played",
                cmp.rows.iter().map(|r| (r.t_s, r.played_rad)),
                PALETTE[6],
                Mark::Line,
            ));
            if d.is_finite() {
                dphi.series.push(Series::xy(
                    &format!("played + δ ({d:.3} rad)"),
                    cmp.rows.iter().map(|r| (r.t_s, r.played_rad + d)),
                    PALETTE[1],
                    Mark::Line,
                ));
            }
            dphi.series.push(Series::xy(
                "delivered",
                cmp.rows
                    .iter()
                    .filter(|r| r.delivered_rad.is_finite())
                    .map(|r| (r.t_s, r.delivered_rad)),
                PALETTE[0],
                Mark::Dots,
            ));
        }
        None => {
            dphi.title = "Δφ(t) delivered (modulo π: no --played)".into();
            dphi.series.push(Series::xy(
                "delivered ψ",
                live().map(|w| (w.t_s, w.psi_rad)),
                PALETTE[0],
                Mark::Dots,
            ));
        }
    }
    let mut r = Chart {
        title: "subharmonic ratio r, delivered".into(),
        x_label: "t (s, the recording's)".into(),
        y_label: "r".into(),
        ..Chart::default()
    };
    r.series.push(Series::xy(
        "delivered r",
        live().map(|w| (w.t_s, w.sub.amplitude / w.fundamental.amplitude)),
        PALETTE[2],
        Mark::Dots,
    ));
    r.guides
        .push((c.sub_ratio, format!("median {:.4}", c.sub_ratio)));
    panels(path, &[dphi, r], (1400, 560))
}
