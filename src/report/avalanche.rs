//! The paper's Fig. 5 drawn: per parity of the f/2 cycle, the y-averaged instantaneous velocity
//! around the kink in the lab frame and in the container frame, as scaled arrows with a key
//! ([`crate::report::flow::draw_quiver`]), the kink line in red.

use std::path::Path;

use anyhow::anyhow;
use plotters::prelude::*;

use crate::analysis::flow::avalanche::{Avalanche, Side};
use crate::report::flow::{QuiverLabels, draw_quiver};
use crate::report::numbers::sig3;
use crate::report::plot::{register_font, save_rgb_png};

/// Four panels, top to bottom: parity 0 lab, parity 0 container, parity 1 lab, parity 1
/// container.
pub fn plot(path: &Path, a: &Avalanche, sigma: f64, strobe_phase_rad: f64) -> anyhow::Result<()> {
    register_font();
    let (w, h) = (1200u32, 1560u32);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        let areas = root.split_evenly((4, 1));
        let x_label = "x − x_kink (σ)";
        let y_label = "height above the plate (σ)";
        for (k, q) in a.panels.iter().enumerate() {
            let pushed = match q.pushed {
                Some(Side::Left) => "left side pushed by the plate",
                Some(Side::Right) => "right side pushed by the plate",
                None => "no strobes of this parity",
            };
            let parity = if q.parity == 0 { "even" } else { "odd" };
            for (j, (frame, g)) in [
                ("lab frame, v", &q.lab),
                ("container frame, v − v_plate", &q.container),
            ]
            .into_iter()
            .enumerate()
            {
                let caption = format!(
                    "{parity} periods, {pushed}: {frame} ({} strobes at {} rad, plate v_z {} mm/s)",
                    q.strobes,
                    sig3(strobe_phase_rad),
                    sig3(q.plate_vz_m_s * 1e3)
                );
                let labels = QuiverLabels {
                    caption: &caption,
                    x_label,
                    y_label,
                    x0_sigma: -a.half_window_m / sigma,
                };
                draw_quiver(
                    &areas[2 * k + j],
                    g,
                    q.strobes as f64,
                    a.half_window_m,
                    sigma,
                    &labels,
                )?;
            }
        }
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    save_rgb_png(path, w, h, buf)
}
