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

use anyhow::{Context, anyhow, bail};
use clap::{Args, Parser};
use kinkseg_sim::scene::SceneFile;
use plotters::prelude::*;

use crate::atomic::write_atomic;
use crate::plot::{register_font, save_rgb_png};
use crate::xyplot::{Chart, Mark, PALETTE, Series, panels};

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

/// The kinks of one strobe: frame, time (s), and (id, mean x in m) of each kink line.
#[derive(Debug, Clone, PartialEq)]
pub struct KinkFrame {
    /// Strobe frame number.
    pub frame: u64,
    /// Time (s).
    pub t: f64,
    /// (id, mean x (m)) of each kink.
    pub kinks: Vec<(u32, f64)>,
}

/// Reads `SIMDIR/kinks.csv` (`frame, t_s, kink, y_m, x_m`) into one [`KinkFrame`] per strobe
/// that saw a kink.
pub fn read_kink_frames(dir: &Path) -> anyhow::Result<Vec<KinkFrame>> {
    let path = dir.join("kinks.csv");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("{}: no kinks.csv", dir.display()))?;
    let mut out: Vec<KinkFrame> = Vec::new();
    let mut sums: Vec<Vec<(u32, f64, usize)>> = Vec::new();
    for (ln, line) in text.lines().enumerate().skip(1) {
        let v: Vec<f64> = line.split(',').filter_map(|s| s.parse().ok()).collect();
        if v.len() != 5 {
            bail!(
                "{} line {}: expected frame,t_s,kink,y_m,x_m",
                path.display(),
                ln + 1
            );
        }
        let (frame, id) = (v[0] as u64, v[2] as u32);
        if out.last().is_none_or(|f| f.frame != frame) {
            out.push(KinkFrame {
                frame,
                t: v[1],
                kinks: Vec::new(),
            });
            sums.push(Vec::new());
        }
        let s = sums.last_mut().expect("pushed above");
        match s.iter_mut().find(|k| k.0 == id) {
            Some(k) => {
                k.1 += v[4];
                k.2 += 1;
            }
            None => s.push((id, v[4], 1)),
        }
    }
    for (f, s) in out.iter_mut().zip(sums) {
        f.kinks = s.into_iter().map(|(id, x, n)| (id, x / n as f64)).collect();
    }
    Ok(out)
}

/// The seeded kink followed through a run.
#[derive(Debug, Clone, PartialEq)]
pub struct KinkTrack {
    /// (t s, x m) of the followed kink, every strobe it was seen in.
    pub points: Vec<(f64, f64)>,
    /// Strobes that saw more than one kink.
    pub extra_kink_frames: usize,
    /// What became of it: "stayed" or "reached the left/right wall at t = … s", and how many
    /// strobes in between saw no kink.
    pub fate: String,
}

/// Follows the kink seen at the first strobe nearest `x_seed` (m) by its id (or, where that id
/// is gone, the kink nearest its last position), until it comes within `margin` of a wall.
pub fn follow_seeded(frames: &[KinkFrame], x_seed: f64, lx: f64, margin: f64) -> KinkTrack {
    let extra_kink_frames = frames.iter().filter(|f| f.kinks.len() > 1).count();
    let Some(first) = frames.first() else {
        return KinkTrack {
            points: Vec::new(),
            extra_kink_frames,
            fate: "no kink seen".into(),
        };
    };
    let mut id = first
        .kinks
        .iter()
        .min_by(|a, b| (a.1 - x_seed).abs().total_cmp(&(b.1 - x_seed).abs()))
        .map(|k| k.0);
    let mut points = Vec::new();
    let mut fate = "stayed".to_string();
    let mut last_frame = first.frame;
    let mut lost = 0;
    for f in frames {
        // By id; when the detector gave the line a new id (a jump of more than its 8 σ between
        // windows, as in the first windows after seeding), the kink nearest the last position.
        let last_x = points.last().map_or(x_seed, |p: &(f64, f64)| p.1);
        let Some(&(k, x)) = f.kinks.iter().find(|k| Some(k.0) == id).or_else(|| {
            f.kinks
                .iter()
                .min_by(|a, b| (a.1 - last_x).abs().total_cmp(&(b.1 - last_x).abs()))
        }) else {
            continue;
        };
        id = Some(k);
        lost += f.frame.saturating_sub(last_frame + 1);
        last_frame = f.frame;
        points.push((f.t, x));
        if x < margin || x > lx - margin {
            let side = if x < margin { "left" } else { "right" };
            fate = format!("reached the {side} wall at t = {:.3} s", f.t);
            break;
        }
    }
    if lost > 0 {
        fate = format!("{fate}; unseen in {lost} strobes");
    }
    KinkTrack {
        points,
        extra_kink_frames,
        fate,
    }
}

/// The law v(Δφ) = v₀ + a sin Δφ + b cos Δφ = v₀ + v₁ sin(Δφ − φ₀) by weighted least squares
/// (weights 1/err²): (v₀, v₁, φ₀, their standard errors (v₀, v₁, φ₀), χ²/dof).
pub fn fit_sine_law(rows: &[(f64, f64, f64)]) -> Option<[f64; 7]> {
    if rows.len() < 4 {
        return None;
    }
    // Normal equations of the 3-parameter linear model.
    let mut m = [[0.0f64; 3]; 3];
    let mut r = [0.0f64; 3];
    for &(phi, v, e) in rows {
        let w = 1.0 / (e * e).max(1e-300);
        let g = [1.0, phi.sin(), phi.cos()];
        for i in 0..3 {
            r[i] += w * g[i] * v;
            for j in 0..3 {
                m[i][j] += w * g[i] * g[j];
            }
        }
    }
    let inv = invert3(m)?;
    let p: Vec<f64> = (0..3)
        .map(|i| (0..3).map(|j| inv[i][j] * r[j]).sum())
        .collect();
    let chi2: f64 = rows
        .iter()
        .map(|&(phi, v, e)| ((v - p[0] - p[1] * phi.sin() - p[2] * phi.cos()) / e).powi(2))
        .sum();
    let dof = (rows.len() - 3) as f64;
    let scale = (chi2 / dof).max(1.0);
    let (a, b) = (p[1], p[2]);
    let v1 = a.hypot(b);
    // sin(Δφ − φ₀) = sin Δφ cos φ₀ − cos Δφ sin φ₀: a = v₁ cos φ₀, b = −v₁ sin φ₀.
    let phi0 = (-b).atan2(a).rem_euclid(std::f64::consts::TAU);
    let (caa, cbb, cab) = (inv[1][1] * scale, inv[2][2] * scale, inv[1][2] * scale);
    let v1_err = ((a * a * caa + b * b * cbb + 2.0 * a * b * cab) / (v1 * v1).max(1e-300)).sqrt();
    let phi0_err =
        ((b * b * caa + a * a * cbb - 2.0 * a * b * cab) / (v1 * v1).powi(2).max(1e-300)).sqrt();
    Some([
        p[0],
        v1,
        phi0,
        (inv[0][0] * scale).sqrt(),
        v1_err,
        phi0_err,
        chi2 / dof.max(1.0),
    ])
}

fn invert3(m: [[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    if det.abs() < 1e-300 {
        return None;
    }
    let c = |i: usize, j: usize| {
        let (r0, r1) = ((i + 1) % 3, (i + 2) % 3);
        let (c0, c1) = ((j + 1) % 3, (j + 2) % 3);
        m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0]
    };
    let mut inv = [[0.0; 3]; 3];
    for (i, row) in inv.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = c(j, i) / det;
        }
    }
    Some(inv)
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
    let base = crate::simulate_cmd::load_scene(&args.scene)?;
    // Resumable: an earlier kink-speed output here is kept and reused value by value.
    let mut od = crate::outdir::OutputDir::claim(
        &args.out,
        "kink-speed",
        crate::outdir::Existing::Continue,
        false,
    )?;
    od.files(["kink_speed.csv", "kink_speed_fit.json", "kink_speed.png"])?;
    let mut rows = Vec::new();
    for k in (0..args.values).filter(|k| args.only.is_empty() || args.only.contains(k)) {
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
        let file = od.file(&format!("dphi-{k}.toml"))?;
        let text = scene.to_toml();
        write_atomic(&file, |w| Ok(w.write_all(text.as_bytes())?))?;
        let dir = od.subdir(&format!("dphi-{k}"))?;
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
    write_table(args, &base, &rows)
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
        &read_kink_frames(dir)?,
        x_seed,
        lx,
        args.wall_margin_sigma * sigma,
    );
    let margin = args.wall_margin_sigma * sigma;
    let fit: Vec<(f64, f64)> = track
        .points
        .iter()
        .skip(args.skip)
        .copied()
        .filter(|p| p.1 >= margin && p.1 <= lx - margin)
        .collect();
    let (t, x): (Vec<f64>, Vec<f64>) = fit.into_iter().unzip();
    let (speed, err) = fit_slope(&t, &x).unwrap_or((f64::NAN, f64::NAN));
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
            "v0_m_s": p[0], "v0_err_m_s": p[3],
            "v1_m_s": p[1], "v1_err_m_s": p[4],
            "phi0_rad": p[2], "phi0_err_rad": p[5],
            "v1_depths_per_2t": p[1] / depth_per_2t,
            "chi2_per_dof": p[6],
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
            p[0] * 1e3,
            p[3] * 1e3,
            p[1] * 1e3,
            p[4] * 1e3,
            p[2],
            p[5],
            p[6]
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
    law: Option<[f64; 7]>,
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
                    (x, (p[0] + p[1] * (x - p[2]).sin()) * 1e3)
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
    let text = std::fs::read_to_string(dir.join("scene.toml"))
        .with_context(|| format!("{}: no scene.toml (not a simulation folder)", dir.display()))?;
    let file = SceneFile::from_toml(&text)?;
    let scene = file.resolve()?;
    let (sigma, lx) = (file.layer.sigma_m, file.layer.lx_m);
    let frames = read_kink_frames(dir)?;
    let track = follow_seeded(
        &frames,
        file.kink.x_m.unwrap_or(0.5 * lx),
        lx,
        margin_sigma * sigma,
    );
    let dphi = |t: f64| scene.drive.dphi.state(t).phi;
    let out = dir.join("analysis");
    // Beside an `analyze` output, if there is one: its files are kept, these two added.
    let mut od =
        crate::outdir::OutputDir::claim(&out, "analyze", crate::outdir::Existing::Continue, false)?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_of_a_line_with_noise() {
        let x: Vec<f64> = (0..10).map(f64::from).collect();
        let y: Vec<f64> = x
            .iter()
            .enumerate()
            .map(|(i, v)| 2.0 * v + 1.0 + if i % 2 == 0 { 0.1 } else { -0.1 })
            .collect();
        let (s, e) = fit_slope(&x, &y).unwrap();
        assert!((s - 2.0).abs() < 0.03 && e > 0.0 && e < 0.05, "{s} ± {e}");
        assert!(fit_slope(&x[..2], &y[..2]).is_none());
    }

    /// Six values of 0.3 + 2 sin(Δφ − 1) with ±0.05 noise give back v₀, v₁, φ₀.
    #[test]
    fn sine_law_is_recovered() {
        let rows: Vec<(f64, f64, f64)> = (0..6)
            .map(|k| {
                let phi = std::f64::consts::TAU * f64::from(k) / 6.0;
                let noise = if k % 2 == 0 { 0.05 } else { -0.05 };
                (phi, 0.3 + 2.0 * (phi - 1.0).sin() + noise, 0.05)
            })
            .collect();
        let p = fit_sine_law(&rows).unwrap();
        assert!((p[0] - 0.3).abs() < 0.06, "v0 {}", p[0]);
        assert!((p[1] - 2.0).abs() < 0.08, "v1 {}", p[1]);
        assert!((p[2] - 1.0).abs() < 0.05, "phi0 {}", p[2]);
        assert!(p[3] > 0.0 && p[4] > 0.0 && p[5] > 0.0);
        assert!(fit_sine_law(&rows[..3]).is_none());
    }

    /// The seeded kink is followed by id past a second kink and stops at the wall.
    #[test]
    fn the_seeded_kink_is_followed_to_the_wall() {
        let frames: Vec<KinkFrame> = (0..10)
            .map(|k| KinkFrame {
                frame: k,
                t: k as f64 * 0.01,
                kinks: if k == 3 {
                    vec![(0, 5.0 - k as f64), (1, 8.0)]
                } else {
                    vec![(0, 5.0 - k as f64)]
                },
            })
            .collect();
        let t = follow_seeded(&frames, 5.0, 10.0, 0.5);
        assert_eq!(t.extra_kink_frames, 1);
        assert_eq!(t.points.len(), 6, "{t:?}");
        assert!(t.fate.contains("left wall"), "{}", t.fate);
        // A new id for the same line (a jump between windows) and a strobe with no kink.
        let mut renamed = frames[..4].to_vec();
        renamed[2].kinks = vec![(7, 9.5)];
        renamed[3].frame = 5;
        renamed[3].kinks = vec![(8, 2.1), (7, 9.0)];
        let t = follow_seeded(&renamed, 5.0, 10.0, 0.5);
        assert_eq!(t.points.len(), 4);
        assert_eq!(t.points[3].1, 9.0, "{t:?}");
        assert_eq!(t.fate, "stayed; unseen in 2 strobes");
    }
}
