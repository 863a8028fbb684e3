//! `kinkseg analyze SIMDIR`'s Fig. 5 part: the y-averaged instantaneous velocity around the
//! kink in the lab and in the container frame, per parity of the f/2 cycle
//! ([`crate::analysis::flow::avalanche`] gives the rule), written as `analysis/avalanche.png`,
//! `avalanche.csv` and `avalanche.json`. The strobes' phase decides what the picture shows: the
//! paper's Fig. 5 is taken where the plate pushes one side up (`data/paper/fig5/fig5.toml`
//! strobes at 5.2 rad).

use std::io::Write;
use std::path::Path;

use anyhow::Context;
use serde::Serialize;

use crate::analysis::flow::avalanche::{
    Avalanche, AvalancheParams, Side, VelocityStrobe, avalanche,
};
use crate::io::atomic::write_atomic;
use crate::io::simdir::{frame_ranges, read_strobe};

/// The files this part writes into `SIMDIR/analysis/`.
pub const AVALANCHE_FILES: [&str; 3] = ["avalanche.png", "avalanche.csv", "avalanche.json"];

/// Half-width of the window around the kink, in σ.
pub const HALF_WINDOW_SIGMA: f64 = 32.0;

/// `avalanche.json`: what each parity's panels show.
#[derive(Debug, Serialize)]
struct AvalancheJson {
    source: String,
    rule: &'static str,
    strobe_phase_rad: f64,
    kink_x_m: f64,
    half_window_m: f64,
    panels: Vec<PanelJson>,
}

#[derive(Debug, Serialize)]
struct PanelJson {
    parity: u8,
    strobes: usize,
    plate_vz_m_s: f64,
    left_vz_lab_m_s: f64,
    right_vz_lab_m_s: f64,
    left_vz_container_m_s: f64,
    right_vz_container_m_s: f64,
    left_on_plate_fraction: f64,
    right_on_plate_fraction: f64,
    pushed_side: Option<Side>,
}

/// The strobes with their velocities, from `strobe.parquet`.
fn velocity_strobes(dir: &Path) -> anyhow::Result<Vec<VelocityStrobe>> {
    let df = read_strobe(dir)?;
    let path = dir.join("strobe.parquet");
    let col = |n: &str| -> anyhow::Result<Vec<f64>> {
        Ok(df
            .column(n)?
            .f64()
            .with_context(|| format!("{}: column `{n}`", path.display()))?
            .iter()
            .map(|v| v.unwrap_or(f64::NAN))
            .collect())
    };
    let frame: Vec<u32> = df
        .column("frame")?
        .u32()
        .with_context(|| format!("{}: column `frame`", path.display()))?
        .iter()
        .map(|v| v.unwrap_or(0))
        .collect();
    let (t, x, z, r, vx, vz) = (
        col("t_s")?,
        col("x_m")?,
        col("z_m")?,
        col("radius_m")?,
        col("vx_m_s")?,
        col("vz_m_s")?,
    );
    Ok(frame_ranges(&frame)
        .into_iter()
        .map(|(a, b)| VelocityStrobe {
            t_s: t[a],
            x_m: x[a..b].to_vec(),
            z_m: z[a..b].to_vec(),
            radius_m: r[a..b].to_vec(),
            vx_m_s: vx[a..b].to_vec(),
            vz_m_s: vz[a..b].to_vec(),
        })
        .collect())
}

/// Draws and writes the avalanche picture of `dir`'s strobes around `kink_x_m`; returns it.
pub fn write(
    dir: &Path,
    scene: &kinkseg_sim::scene::Scene,
    kink_x_m: f64,
    skip: usize,
) -> anyhow::Result<Avalanche> {
    let file = &scene.file;
    let strobes = velocity_strobes(dir)?;
    let plate: Vec<(f64, f64)> = strobes
        .iter()
        .map(|s| (scene.drive.z(s.t_s), scene.drive.v(s.t_s)))
        .collect();
    let sigma = file.layer.sigma_m;
    let half = (HALF_WINDOW_SIGMA * sigma).min(0.5 * file.layer.lx_m);
    let p = AvalancheParams {
        sigma_m: sigma,
        ly_m: file.layer.ly_m,
        half_window_m: half,
        frequency_hz: file.drive.frequency_hz,
        skip,
    };
    let a = avalanche(&strobes, &plate, kink_x_m, &p)
        .with_context(|| format!("the avalanche picture of {}", dir.display()))?;
    let out = dir.join("analysis");
    crate::report::avalanche::plot(
        &out.join("avalanche.png"),
        &a,
        sigma,
        file.output.strobe_phase_rad,
    )?;
    write_atomic(&out.join("avalanche.csv"), |w| {
        writeln!(
            w,
            "parity,frame,x_from_kink_m,height_above_plate_m,vx_m_s,vz_m_s,samples"
        )?;
        for q in &a.panels {
            for (name, g) in [("lab", &q.lab), ("container", &q.container)] {
                for iz in 0..g.nz {
                    for ix in 0..g.nx {
                        let b = iz * g.nx + ix;
                        if g.count[b] == 0.0 {
                            continue;
                        }
                        writeln!(
                            w,
                            "{},{name},{},{},{},{},{}",
                            q.parity,
                            (ix as f64 + 0.5) * g.dx - half,
                            (iz as f64 + 0.5) * g.dz,
                            g.ux[b] / g.count[b],
                            g.uz[b] / g.count[b],
                            g.count[b]
                        )?;
                    }
                }
            }
        }
        Ok(())
    })?;
    let json = AvalancheJson {
        source: dir.display().to_string(),
        rule: "instantaneous velocity of every grain within the window, averaged over y and over the strobes of one parity (⌊f t⌋ mod 2) on 1 σ cells of (x − x_kink, z − z_plate); container frame v − v_plate ẑ; the pushed side is the one with the larger fraction of its grains (beyond 2 σ of the kink) on the plate (bottom within 0.5 σ of it)",
        strobe_phase_rad: file.output.strobe_phase_rad,
        kink_x_m: a.kink_x_m,
        half_window_m: a.half_window_m,
        panels: a
            .panels
            .iter()
            .map(|q| PanelJson {
                parity: q.parity,
                strobes: q.strobes,
                plate_vz_m_s: q.plate_vz_m_s,
                left_vz_lab_m_s: q.side_vz_lab_m_s[0],
                right_vz_lab_m_s: q.side_vz_lab_m_s[1],
                left_vz_container_m_s: q.side_vz_container_m_s[0],
                right_vz_container_m_s: q.side_vz_container_m_s[1],
                left_on_plate_fraction: q.side_on_plate[0],
                right_on_plate_fraction: q.side_on_plate[1],
                pushed_side: q.pushed,
            })
            .collect(),
    };
    crate::io::summary::write(&out.join("avalanche.json"), &json)?;
    Ok(a)
}
