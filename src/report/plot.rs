//! PNG plots drawn with plotters on a bitmap and encoded by `image`, with DejaVu Sans embedded
//! (no system font library needed: docs/notes.md, "Plots without system fonts").

use std::path::Path;
use std::sync::Once;

use anyhow::{Context, anyhow};
use kinkseg_sim::drive::PlateDrive;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::io::atomic::{finish_atomic, temp_path};

static FONT: Once = Once::new();

/// Registers the embedded font as "sans-serif" (once per process).
pub fn register_font() {
    FONT.call_once(|| {
        // The font is compiled in, so registration cannot fail for want of a file.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// Encodes an RGB buffer as PNG at `path`, atomically.
pub fn save_rgb_png(path: &Path, width: u32, height: u32, rgb: Vec<u8>) -> anyhow::Result<()> {
    let img = image::RgbImage::from_raw(width, height, rgb).ok_or_else(|| anyhow!("bad buffer"))?;
    let tmp = temp_path(path);
    img.save_with_format(&tmp, image::ImageFormat::Png)
        .with_context(|| format!("writing {}", path.display()))?;
    finish_atomic(&tmp, path)
}

/// z(t) (µm) over the first three 2T periods with its subharmonic part magnified, and Δφ(t)
/// (rad) over `duration_s`.
pub fn drive_plot(path: &Path, drive: &PlateDrive, duration_s: f64) -> anyhow::Result<()> {
    register_font();
    let (w, h) = (1000u32, 700u32);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        let (top, bottom) = root.split_vertically(h / 2);
        let span = (3.0 * drive.double_period_s()).min(duration_s);
        let n = 2000;
        let z: Vec<(f64, f64)> = (0..=n)
            .map(|i| {
                let t = span * i as f64 / n as f64;
                (t * 1e3, drive.z(t) * 1e6)
            })
            .collect();
        let zmax = z.iter().map(|p| p.1.abs()).fold(0.0, f64::max) * 1.1;
        let mut c = ChartBuilder::on(&top)
            .caption(
                format!(
                    "plate z(t): f = {} Hz, a_max = {:.3} g, r = {}",
                    drive.frequency_hz,
                    drive.gamma(),
                    drive.sub_ratio
                ),
                ("sans-serif", 20),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..span * 1e3, -zmax..zmax)
            .map_err(|e| anyhow!("{e}"))?;
        c.configure_mesh()
            .x_desc("t (ms)")
            .y_desc("z (µm)")
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        c.draw_series(LineSeries::new(z, &BLUE))
            .map_err(|e| anyhow!("{e}"))?
            .label("z")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
        // The subharmonic part alone, magnified so that its phase can be read off.
        let gain = if drive.sub_ratio > 0.0 {
            (0.5 / drive.sub_ratio).round()
        } else {
            1.0
        };
        let sub: Vec<(f64, f64)> = (0..=n)
            .map(|i| {
                let t = span * i as f64 / n as f64;
                let part = drive.sub_ratio * drive.amplitude_m * drive.sub_phase(t).phi.sin();
                (t * 1e3, gain * part * 1e6)
            })
            .collect();
        let green = RGBColor(0, 150, 0);
        c.draw_series(LineSeries::new(sub, &green))
            .map_err(|e| anyhow!("{e}"))?
            .label(format!("subharmonic part × {gain}"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], green));
        c.configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| anyhow!("{e}"))?;

        let m = 2000;
        let p: Vec<(f64, f64)> = (0..=m)
            .map(|i| {
                let t = duration_s * i as f64 / m as f64;
                (t, drive.dphi.phi(t))
            })
            .collect();
        let lo = p.iter().map(|q| q.1).fold(f64::INFINITY, f64::min);
        let hi = p.iter().map(|q| q.1).fold(f64::NEG_INFINITY, f64::max);
        let pad = ((hi - lo) * 0.1).max(0.1);
        let mut c = ChartBuilder::on(&bottom)
            .caption(
                format!("Δφ(t): {}", drive.dphi.to_program_string()),
                ("sans-serif", 20),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..duration_s, (lo - pad)..(hi + pad))
            .map_err(|e| anyhow!("{e}"))?;
        c.configure_mesh()
            .x_desc("t (s)")
            .y_desc("Δφ (rad)")
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        c.draw_series(LineSeries::new(p, &RED))
            .map_err(|e| anyhow!("{e}"))?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    save_rgb_png(path, w, h, buf)
}
