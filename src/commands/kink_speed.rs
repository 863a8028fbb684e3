//! `kinkseg kink-speed`: the kink's speed against a constant subharmonic phase Δφ (the paper's
//! Fig. 1 steering), measured with the DEM, and kink-position traces of steering runs.
//!
//! One run of a base scene per Δφ value (each prepared anew with `dphi = const:Δφ`). The kink
//! is followed by its id in the sim's `kinks.csv` (the one seeded, seen at the first strobe
//! nearest the seeding x), so that a second kink, if one forms, does not mix into its position;
//! its speed is the least-squares slope of its mean x against time, from strobe `--skip` until
//! it comes within `--wall-margin-sigma` of a sidewall (where it stops) or vanishes, with the
//! slope's standard error. Writes `kink_speed.csv` (`dphi_rad, speed_m_s, speed_err_m_s,
//! speed_depths_per_2t, frames, extra_kink_frames, fate`; NaN where fewer than 3 strobes fit),
//! the law v(Δφ) = v₀ + v₁ sin(Δφ − φ₀) fitted by weighted least squares (`kink_speed_fit.json`;
//! v₀ is what the kink does with no preferred side: by the symmetry Δφ → Δφ + π, which is the
//! drive shifted by T and so swaps the two domains, v(Δφ + π) = −v(Δφ) and v₀ should vanish),
//! and `kink_speed.png`. Resumable: values whose run finished with the same scene are reused.
//!
//! `--trace SIMDIR…` runs nothing: it writes each run's kink position and Δφ against time
//! (`SIMDIR/analysis/kink_trace.csv`, `kink_trace.png`), for the step and sine steering demos.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail};
use clap::Args;
use kinkseg_sim::scene::SceneFile;
use plotters::prelude::*;

use crate::analysis::kink_speed::{KinkTrack, follow_seeded, kink_speed};
use crate::analysis::stats::{SineLaw, fit_sine_law};
use crate::io::atomic::write_atomic;
use crate::report::plot::{register_font, save_rgb_png};
use crate::report::xyplot::{Chart, Mark, PALETTE, Series, panels};

/// Arguments of `kinkseg kink-speed`.
#[derive(Debug, Clone, Args)]
pub struct KinkSpeedArgs {
    /// Base scene (built-in name or TOML file); its drive's `dphi` is replaced.
    #[arg(long, default_value = "kink-steer")]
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
    /// Strobes left out at the start of each run (the kink settling after seeding).
    #[arg(long, default_value_t = 2)]
    pub skip: usize,
    /// The kink's positions closer than this to a sidewall (σ) are left out: it stops there.
    #[arg(long, default_value_t = 6.0)]
    pub wall_margin_sigma: f64,
    /// Run only these value indices (0 … values − 1, comma-separated), so that values can run
    /// in parallel processes on one folder; a later run without it reuses them all.
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<usize>,
    /// Output folder (one SIMDIR per value, and the table).
    #[arg(long, default_value = "kink-speed")]
    pub out: PathBuf,
    /// Run nothing: plot the kink position and Δφ against time of these simulation folders.
    #[arg(long, value_name = "SIMDIR", num_args = 1..)]
    pub trace: Vec<PathBuf>,
}

/// One measured value: Δφ, speed ± error (m/s), per 2T in layer depths, the track.
struct Measured {
    phi: f64,
    speed: f64,
    err: f64,
    per_2t: f64,
    track: KinkTrack,
}

/// Runs `kinkseg kink-speed`.
pub fn run(args: &KinkSpeedArgs) -> anyhow::Result<()> {
    if !args.trace.is_empty() {
        for dir in &args.trace {
            trace(dir, args.wall_margin_sigma)?;
        }
        return Ok(());
    }
    if args.values == 0 || args.values > 64 {
        bail!("--values {}: allowed 1…64", args.values);
    }
    if let Some(k) = args.only.iter().find(|&&k| k >= args.values) {
        bail!(
            "--only {k}: allowed 0…{} (--values {})",
            args.values - 1,
            args.values
        );
    }
    let base = crate::io::scenes::load_dem(&args.scene)?;
    let r = args.sub_ratio.unwrap_or(base.drive.sub_ratio);
    if !r.is_finite() || r <= 0.0 {
        bail!(
            "scene {}: sub_ratio = {r}: the kink only moves with a subharmonic; give --sub-ratio R with R > 0",
            args.scene
        );
    }
    let scenes: Vec<(usize, f64, SceneFile)> = (0..args.values)
        .filter(|k| args.only.is_empty() || args.only.contains(k))
        .map(|k| {
            let phi = 2.0 * std::f64::consts::PI * k as f64 / args.values as f64;
            let mut scene = base.clone();
            scene.drive.dphi = format!("const:{phi}");
            scene.drive.sub_ratio = r;
            scene.cycles = args.cycles;
            (k, phi, scene)
        })
        .collect();
    // Resumable: an earlier kink-speed output here is kept and reused value by value. With
    // --only the folder is held just long enough to name this process's files (each value's
    // run then holds its own folder), so that several processes share it; without it, the
    // whole run holds it and writes the table.
    let mut od = claim(&args.out, !args.only.is_empty())?;
    od.files(["kink_speed.csv", "kink_speed_fit.json", "kink_speed.png"])?;
    let mut runs = Vec::new();
    for (k, phi, scene) in scenes {
        let file = od.file(&format!("dphi-{k}.toml"))?;
        let text = scene.to_toml();
        write_atomic(&file, |w| Ok(w.write_all(text.as_bytes())?))?;
        let dir = od.subdir(&format!("dphi-{k}"))?;
        runs.push((k, phi, scene, file, dir));
    }
    // Held to the end without --only; with it, released here.
    let held = args.only.is_empty().then_some(od);
    let mut rows = Vec::new();
    for (k, phi, scene, file, dir) in runs {
        let (scene_arg, out_arg) = (file.display().to_string(), dir.display().to_string());
        let words = [
            "simulate", "--scene", &scene_arg, "--out", &out_arg, "--force",
        ];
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
            crate::commands::words::run(&words)?;
            let text = scene.to_toml();
            write_atomic(
                &dir.join("dphi.toml"),
                |w| Ok(w.write_all(text.as_bytes())?),
            )?;
        }
        let m = measure(&dir, &scene, phi, args)?;
        match m.speed.is_finite() {
            true => println!(
                "Δφ = {phi:.4} rad: kink speed {:.3e} ± {:.1e} m/s = {:.4} layer depths per 2T ({} strobes; {}; {} strobes with another kink)",
                m.speed,
                m.err,
                m.per_2t,
                m.track.points.len(),
                m.track.fate,
                m.track.extra_kink_frames
            ),
            false => println!(
                "Δφ = {phi:.4} rad: the kink was seen in {} strobes only ({}): no speed",
                m.track.points.len(),
                m.track.fate
            ),
        }
        rows.push(m);
    }
    match held {
        Some(_od) => write_table(args, &base, &rows),
        None => {
            eprintln!(
                "\n--only: no table written (another process may be running other values); run the same command without --only to reuse every finished value and write {}",
                args.out.join("kink_speed.csv").display()
            );
            Ok(())
        }
    }
}

/// Claims the output folder; with `wait`, a folder held by another kink-speed process (which
/// holds it only while naming its files) is waited for, up to a minute.
fn claim(dir: &Path, wait: bool) -> anyhow::Result<crate::io::outdir::OutputDir> {
    use crate::io::outdir::{Existing, OutDirError, OutputDir};
    let start = std::time::Instant::now();
    loop {
        match OutputDir::claim(dir, "kink-speed", Existing::Continue, false) {
            Err(OutDirError::Locked { .. })
                if wait && start.elapsed() < std::time::Duration::from_secs(60) =>
            {
                std::thread::sleep(std::time::Duration::from_millis(200));
            }
            r => return Ok(r?),
        }
    }
}

fn measure(
    dir: &Path,
    scene: &SceneFile,
    phi: f64,
    args: &KinkSpeedArgs,
) -> anyhow::Result<Measured> {
    let sigma = scene.layer.sigma_m;
    let lx = scene.layer.lx_m;
    let x_seed = scene.kink.x_m.unwrap_or(0.5 * lx);
    let track = follow_seeded(
        &crate::io::simdir::read_kink_frames(dir)?,
        x_seed,
        lx,
        args.wall_margin_sigma * sigma,
    );
    let v = kink_speed(&track, args.skip, lx, args.wall_margin_sigma * sigma);
    let (speed, err) = (v.value, v.err);
    let depth = scene.layer.depth * sigma;
    let per_2t = speed * 2.0 / scene.drive.frequency_hz / depth;
    Ok(Measured {
        phi,
        speed,
        err,
        per_2t,
        track,
    })
}

fn write_table(args: &KinkSpeedArgs, base: &SceneFile, rows: &[Measured]) -> anyhow::Result<()> {
    write_atomic(&args.out.join("kink_speed.csv"), |w| {
        writeln!(
            w,
            "dphi_rad,speed_m_s,speed_err_m_s,speed_depths_per_2t,frames,extra_kink_frames,fate"
        )?;
        for r in rows {
            writeln!(
                w,
                "{},{},{},{},{},{},\"{}\"",
                r.phi,
                r.speed,
                r.err,
                r.per_2t,
                r.track.points.len(),
                r.track.extra_kink_frames,
                r.track.fate
            )?;
        }
        Ok(())
    })?;
    let ok: Vec<(f64, f64, f64)> = rows
        .iter()
        .filter(|r| r.speed.is_finite() && r.err > 0.0)
        .map(|r| (r.phi, r.speed, r.err))
        .collect();
    let law = fit_sine_law(&ok);
    let r = args.sub_ratio.unwrap_or(base.drive.sub_ratio);
    let depth_per_2t = base.layer.depth * base.layer.sigma_m * base.drive.frequency_hz / 2.0;
    let json = match law {
        Some(p) => serde_json::json!({
            "law": "v = v0 + v1 sin(dphi - phi0)",
            "v0_m_s": p.v0, "v0_err_m_s": p.v0_err,
            "v1_m_s": p.v1, "v1_err_m_s": p.v1_err,
            "phi0_rad": p.phi0_rad, "phi0_err_rad": p.phi0_err_rad,
            "v1_depths_per_2t": p.v1 / depth_per_2t,
            "chi2_per_dof": p.chi2_per_dof,
            "values_used": ok.len(),
            "sub_ratio": r,
            "scene": args.scene,
        }),
        None => {
            serde_json::json!({"law": "not fitted: fewer than 4 values with a speed", "values_used": ok.len()})
        }
    };
    let text = serde_json::to_string_pretty(&json)?;
    write_atomic(&args.out.join("kink_speed_fit.json"), |w| {
        Ok(w.write_all(text.as_bytes())?)
    })?;
    if let Some(p) = law {
        println!(
            "law: v = ({:.2} ± {:.2}) mm/s + ({:.2} ± {:.2}) mm/s · sin(Δφ − ({:.2} ± {:.2}) rad), χ²/dof = {:.2}",
            p.v0 * 1e3,
            p.v0_err * 1e3,
            p.v1 * 1e3,
            p.v1_err * 1e3,
            p.phi0_rad,
            p.phi0_err_rad,
            p.chi2_per_dof
        );
    }
    speed_plot(&args.out.join("kink_speed.png"), &args.scene, r, rows, law)?;
    println!(
        "wrote {}/kink_speed.csv, kink_speed_fit.json and kink_speed.png",
        args.out.display()
    );
    Ok(())
}

fn speed_plot(
    path: &Path,
    scene: &str,
    r: f64,
    rows: &[Measured],
    law: Option<SineLaw>,
) -> anyhow::Result<()> {
    register_font();
    let (w, h) = (800u32, 450u32);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    let e = |e: DrawingAreaErrorKind<_>| anyhow!("{e}");
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(e)?;
        let vmax = rows
            .iter()
            .filter(|r| r.speed.is_finite())
            .map(|r| r.speed.abs() + r.err)
            .fold(1e-9, f64::max)
            * 1.2
            * 1e3;
        let tau = std::f64::consts::TAU;
        let mut c = ChartBuilder::on(&root)
            .caption(
                format!("kink speed against Δφ ({scene}, r = {r})"),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..tau, -vmax..vmax)
            .map_err(e)?;
        c.configure_mesh()
            .x_desc("Δφ (rad)")
            .y_desc("kink speed (mm/s)")
            .draw()
            .map_err(e)?;
        if let Some(p) = law {
            c.draw_series(LineSeries::new(
                (0..=200).map(|i| {
                    let x = tau * f64::from(i) / 200.0;
                    (x, (p.v0 + p.v1 * (x - p.phi0_rad).sin()) * 1e3)
                }),
                PALETTE[1],
            ))
            .map_err(e)?;
        }
        c.draw_series(std::iter::once(PathElement::new(
            vec![(0.0, 0.0), (tau, 0.0)],
            BLACK.mix(0.3),
        )))
        .map_err(e)?;
        for r in rows.iter().filter(|r| r.speed.is_finite()) {
            let (x, y, er) = (r.phi, r.speed * 1e3, r.err * 1e3);
            c.draw_series(std::iter::once(PathElement::new(
                vec![(x, y - er), (x, y + er)],
                BLACK,
            )))
            .map_err(e)?;
            c.draw_series(std::iter::once(Circle::new((x, y), 4, PALETTE[0].filled())))
                .map_err(e)?;
        }
        root.present().map_err(e)?;
    }
    save_rgb_png(path, w, h, buf)
}

/// `--trace SIMDIR`: the followed kink's x and Δφ against time, CSV and plot.
fn trace(dir: &Path, margin_sigma: f64) -> anyhow::Result<()> {
    let text = crate::io::scenes::read_scene_toml(&dir.join("scene.toml"))?;
    let file = SceneFile::from_toml(&text)?;
    let scene = file.resolve()?;
    let (sigma, lx) = (file.layer.sigma_m, file.layer.lx_m);
    let frames = crate::io::simdir::read_kink_frames(dir)?;
    let track = follow_seeded(
        &frames,
        file.kink.x_m.unwrap_or(0.5 * lx),
        lx,
        margin_sigma * sigma,
    );
    let dphi = |t: f64| scene.drive.dphi.state(t).phi;
    let out = dir.join("analysis");
    // Beside an `analyze` output, if there is one: its files are kept, these two added.
    let mut od = crate::io::outdir::OutputDir::claim(
        &out,
        "analyze",
        crate::io::outdir::Existing::Continue,
        false,
    )?;
    od.files(["kink_trace.csv", "kink_trace.png"])?;
    write_atomic(&out.join("kink_trace.csv"), |w| {
        writeln!(w, "t_s,kink_x_m,kinks_seen,dphi_rad")?;
        for f in &frames {
            let x = track
                .points
                .iter()
                .find(|p| p.0 == f.t)
                .map_or(f64::NAN, |p| p.1);
            writeln!(w, "{},{},{},{}", f.t, x, f.kinks.len(), dphi(f.t))?;
        }
        Ok(())
    })?;
    let (t0, t1) = (
        frames.first().map_or(0.0, |f| f.t),
        frames.last().map_or(1.0, |f| f.t),
    );
    let others: Vec<(f64, f64)> = frames
        .iter()
        .flat_map(|f| f.kinks.iter().map(move |k| (f.t, k.1 / sigma)))
        .collect();
    let kink = Chart {
        title: format!("kink position ({}): {}", file.name, track.fate),
        x_label: "t (s)".into(),
        y_label: "kink x (σ)".into(),
        series: vec![
            Series::xy("every kink line", others, PALETTE[5], Mark::Dots),
            Series::xy(
                "the seeded kink",
                track.points.iter().map(|p| (p.0, p.1 / sigma)),
                PALETTE[0],
                Mark::Line,
            ),
        ],
        guides: vec![(0.0, "left wall".into()), (lx / sigma, "right wall".into())],
        log: false,
    };
    let phase = Chart {
        title: format!("Δφ(t): {}", scene.drive.dphi.to_program_string()),
        x_label: "t (s)".into(),
        y_label: "Δφ (rad)".into(),
        series: vec![Series::xy(
            "",
            (0..=400).map(|i| {
                let t = t0 + (t1 - t0) * f64::from(i) / 400.0;
                (t, dphi(t))
            }),
            PALETTE[1],
            Mark::Line,
        )],
        guides: Vec::new(),
        log: false,
    };
    panels(&out.join("kink_trace.png"), &[kink, phase], (1400, 500))?;
    println!(
        "{}: kink followed over {} strobes ({}), {} strobes with another kink; wrote analysis/kink_trace.csv and kink_trace.png",
        dir.display(),
        track.points.len(),
        track.fate,
        track.extra_kink_frames
    );
    Ok(())
}
