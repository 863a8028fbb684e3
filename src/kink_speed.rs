//! `kinkseg kink-speed`: the kink's speed against a constant subharmonic phase Δφ (the paper's
//! Fig. 1 steering), measured with the DEM: one run of a base scene per Δφ value (each prepared
//! anew with `dphi = const:Δφ`), the speed from a least-squares line through the mean kink
//! position of every strobe (kinks.csv), with its standard error. Writes `kink_speed.csv`
//! (`dphi_rad, speed_m_s, speed_err_m_s, speed_depths_per_2t, frames`; NaN where the kink was
//! seen in fewer than 3 strobes), which is the kink-speed law kinematic scenes take, and
//! `kink_speed.png`. Resumable: values whose run finished with the same scene are reused.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{anyhow, bail};
use clap::{Args, Parser};
use plotters::prelude::*;

use crate::atomic::write_atomic;
use crate::plot::{register_font, save_rgb_png};

/// Arguments of `kinkseg kink-speed`.
#[derive(Debug, Clone, Args)]
pub struct KinkSpeedArgs {
    /// Base scene (built-in name or TOML file); its drive's `dphi` is replaced.
    #[arg(long, default_value = "demo")]
    pub scene: String,
    /// Number of Δφ values, evenly over [0, 2π).
    #[arg(long, default_value_t = 6)]
    pub values: usize,
    /// Production cycles per value.
    #[arg(long, default_value_t = 30.0)]
    pub cycles: f64,
    /// Subharmonic ratio r for the runs (the base scene's when not given; must be > 0).
    #[arg(long)]
    pub sub_ratio: Option<f64>,
    /// Output folder (one SIMDIR per value, and the table).
    #[arg(long, default_value = "kink-speed")]
    pub out: PathBuf,
}

/// Least-squares slope of y(x) and its standard error.
pub fn fit_slope(x: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    let n = x.len() as f64;
    if x.len() < 3 {
        return None;
    }
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    if sxx == 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let res: f64 = x
        .iter()
        .zip(y)
        .map(|(a, b)| (b - my - slope * (a - mx)).powi(2))
        .sum();
    Some((slope, (res / (n - 2.0) / sxx).sqrt()))
}

/// Runs `kinkseg kink-speed`.
pub fn run(args: &KinkSpeedArgs) -> anyhow::Result<()> {
    if args.values == 0 || args.values > 64 {
        bail!("--values {}: allowed 1…64", args.values);
    }
    let base = crate::simulate_cmd::load_scene(&args.scene)?;
    std::fs::create_dir_all(&args.out)?;
    let mut rows = Vec::new();
    for k in 0..args.values {
        let phi = 2.0 * std::f64::consts::PI * k as f64 / args.values as f64;
        let mut scene = base.clone();
        scene.drive.dphi = format!("const:{phi}");
        if let Some(r) = args.sub_ratio {
            scene.drive.sub_ratio = r;
        }
        if scene.drive.sub_ratio <= 0.0 {
            bail!(
                "scene {}: sub_ratio = {}: the kink only moves with a subharmonic; give --sub-ratio",
                args.scene,
                scene.drive.sub_ratio
            );
        }
        scene.cycles = args.cycles;
        let file = args.out.join(format!("dphi-{k}.toml"));
        std::fs::write(&file, scene.to_toml())?;
        let dir = args.out.join(format!("dphi-{k}"));
        let argv = [
            "kinkseg",
            "simulate",
            "--scene",
            &file.display().to_string(),
            "--out",
            &dir.display().to_string(),
            "--force",
        ]
        .map(String::from);
        // Resumable: a value whose run finished with the same scene is not run again.
        let same =
            std::fs::read_to_string(dir.join("dphi.toml")).is_ok_and(|t| t == scene.to_toml());
        if same && dir.join("run.toml").exists() {
            eprintln!(
                "\nΔφ = {phi:.4} rad ({} of {}): finished earlier, reusing {}",
                k + 1,
                args.values,
                dir.display()
            );
        } else {
            eprintln!("\nΔφ = {phi:.4} rad ({} of {})", k + 1, args.values);
            crate::cli::run(crate::cli::Cli::try_parse_from(&argv)?)?;
            std::fs::write(dir.join("dphi.toml"), scene.to_toml())?;
        }
        let kinks = crate::sim_out::mean_kink_x(&dir)?;
        let (t, x): (Vec<f64>, Vec<f64>) = kinks.iter().map(|k| (k.1, k.2)).unzip();
        let Some((speed, err)) = fit_slope(&t, &x) else {
            println!(
                "Δφ = {phi:.4} rad: the kink was seen in {} strobes only (it left the layer or faded): no speed",
                t.len()
            );
            rows.push((phi, f64::NAN, f64::NAN, f64::NAN, t.len()));
            continue;
        };
        let depth = scene.layer.depth * scene.layer.sigma_m;
        let per_2t = speed * 2.0 / scene.drive.frequency_hz / depth;
        println!(
            "Δφ = {phi:.4} rad: kink speed {speed:.3e} ± {err:.1e} m/s = {per_2t:.4} layer depths per 2T ({} strobes)",
            t.len()
        );
        rows.push((phi, speed, err, per_2t, t.len()));
    }
    write_atomic(&args.out.join("kink_speed.csv"), |w| {
        writeln!(
            w,
            "dphi_rad,speed_m_s,speed_err_m_s,speed_depths_per_2t,frames"
        )?;
        for r in &rows {
            writeln!(w, "{},{},{},{},{}", r.0, r.1, r.2, r.3, r.4)?;
        }
        Ok(())
    })?;
    register_font();
    let (w, h) = (800u32, 450u32);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        let vmax = rows
            .iter()
            .filter(|r| r.1.is_finite())
            .map(|r| r.1.abs() + r.2)
            .fold(1e-9, f64::max)
            * 1.2
            * 1e3;
        let mut c = ChartBuilder::on(&root)
            .caption(
                format!("kink speed against Δφ ({})", args.scene),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..2.0 * std::f64::consts::PI, -vmax..vmax)
            .map_err(|e| anyhow!("{e}"))?;
        c.configure_mesh()
            .x_desc("Δφ (rad)")
            .y_desc("kink speed (mm/s)")
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        for r in rows.iter().filter(|r| r.1.is_finite()) {
            let (x, y, e) = (r.0, r.1 * 1e3, r.2 * 1e3);
            c.draw_series(std::iter::once(PathElement::new(
                vec![(x, y - e), (x, y + e)],
                BLACK,
            )))
            .map_err(|e| anyhow!("{e}"))?;
            c.draw_series(std::iter::once(Circle::new((x, y), 4, BLUE.filled())))
                .map_err(|e| anyhow!("{e}"))?;
        }
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    save_rgb_png(&args.out.join("kink_speed.png"), w, h, buf)?;
    println!(
        "wrote {}/kink_speed.csv and kink_speed.png",
        args.out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn slope_of_a_line_with_noise() {
        let x: Vec<f64> = (0..10).map(f64::from).collect();
        let y: Vec<f64> = x
            .iter()
            .enumerate()
            .map(|(i, v)| 2.0 * v + 1.0 + if i % 2 == 0 { 0.1 } else { -0.1 })
            .collect();
        let (s, e) = super::fit_slope(&x, &y).unwrap();
        assert!((s - 2.0).abs() < 0.03 && e > 0.0 && e < 0.05, "{s} ± {e}");
        assert!(super::fit_slope(&x[..2], &y[..2]).is_none());
    }
}
