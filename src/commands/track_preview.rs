//! `kinkseg track FRAMES --preview DIR`: the automatic parameters and locate on 3 frames spread
//! over the input, drawn, in seconds and without linking, so that a user sees the choice before
//! a long run. Writes into DIR (an output folder of its own, by the rules of `io::outdir`):
//! `preview_frame_N.png` per frame (kept grains circled in green, candidates the mass cut
//! rejected as red crosses, brightness kink lines in magenta), `mass_histogram.png` (the
//! candidate masses of the first frames, pooled as a run pools them, with the cut and the two
//! modes) and `preview.toml` (the parameters a
//! run would use and the minmass evidence). Also the overlay drawing `kinkseg track --overlay`
//! uses. Units: px, input counts.

use std::io::Write;
use std::path::Path;

use anyhow::{Context, bail};
use kinkseg_tracking::locate::estimate::{POOLED_FRAMES, minmass_evidence};
use kinkseg_tracking::preview::{Preview, preview};
use kinkseg_tracking::{FrameReader, FrameSelection, InputOptions};

use crate::io::outdir::{Existing, OutputDir};
use crate::report::xyplot::{Chart, Mark, PALETTE, Series, chart};
use kinkseg_tracking::pipeline::TrackConfig;

/// Frames previewed (the first, the middle and the last of the selection, where it is known).
pub const PREVIEW_FRAMES: usize = 3;

/// The selection narrowed to [`PREVIEW_FRAMES`] frames spread over `total` selected frames.
fn spread(sel: FrameSelection, total: Option<usize>) -> FrameSelection {
    let gap = match total {
        Some(n) if n > PREVIEW_FRAMES => (n - 1) / (PREVIEW_FRAMES - 1),
        _ => 1,
    };
    let step = sel.step.max(1) * gap;
    let end = sel.start + (PREVIEW_FRAMES - 1) * step + 1;
    FrameSelection {
        start: sel.start,
        end: Some(sel.end.map_or(end, |e| e.min(end))),
        step,
    }
}

#[derive(serde::Serialize)]
struct PreviewToml<'a> {
    kinkseg_version: &'static str,
    input: &'a str,
    frames_previewed: Vec<usize>,
    minmass_frames_pooled: Vec<usize>,
    features_per_frame: Vec<usize>,
    rejected_per_frame: Vec<usize>,
    diameter_estimated: bool,
    minmass_auto: bool,
    invert_auto: bool,
    locate: &'a kinkseg_tracking::locate::LocateParams,
    minmass_evidence: Option<&'a kinkseg_tracking::locate::estimate::MinmassEvidence>,
}

/// What the preview needs of `kinkseg track`'s arguments (validated).
pub struct PreviewArgs<'a> {
    /// The input as given.
    pub input: &'a str,
    /// The run's input options.
    pub opts: &'a InputOptions,
    /// The run's configuration.
    pub cfg: TrackConfig,
    /// `--force`.
    pub force: bool,
}

/// Runs the preview into `dir`.
pub fn run(args: &PreviewArgs, dir: &Path) -> anyhow::Result<()> {
    let opts = args.opts;
    let command = "track --preview";
    OutputDir::preflight(dir, command, Existing::RefuseUnlessForced, args.force)?;
    let total = FrameReader::open(args.input, opts)
        .with_context(|| format!("opening {}", args.input))?
        .total();
    let narrowed = InputOptions {
        selection: spread(opts.selection, total),
        ..opts.clone()
    };
    let mut reader = FrameReader::open(args.input, &narrowed)
        .with_context(|| format!("opening {}", args.input))?;
    // The automatic minmass pools the selection's first frames, as a run does.
    let step = opts.selection.step.max(1);
    let head = InputOptions {
        selection: FrameSelection {
            end: Some(
                opts.selection
                    .end
                    .map_or(opts.selection.start + POOLED_FRAMES * step, |e| {
                        e.min(opts.selection.start + POOLED_FRAMES * step)
                    }),
            ),
            ..opts.selection
        },
        ..opts.clone()
    };
    let mut first =
        FrameReader::open(args.input, &head).with_context(|| format!("opening {}", args.input))?;
    let pv = preview(&mut reader, &mut first, &args.cfg)?;
    let mut names: Vec<String> = pv
        .frames
        .iter()
        .map(|f| format!("preview_frame_{}.png", f.frame.number))
        .collect();
    names.extend(["mass_histogram.png".into(), "preview.toml".into()]);
    let mut od = OutputDir::claim(dir, command, Existing::RefuseUnlessForced, args.force)?;
    od.files(&names)?;
    for (f, name) in pv.frames.iter().zip(&names) {
        let mut img = grey(&f.frame);
        let r = 0.5 * pv.params.diameter;
        for (&x, &y) in f.found.x.iter().zip(&f.found.y) {
            circle(&mut img, (x, y), r, image::Rgb([40, 220, 40]));
        }
        for &(x, y, _) in &f.rejected {
            for d in -3i64..=3 {
                dot(
                    &mut img,
                    x + d as f64,
                    y + d as f64,
                    image::Rgb([235, 40, 40]),
                );
                dot(
                    &mut img,
                    x + d as f64,
                    y - d as f64,
                    image::Rgb([235, 40, 40]),
                );
            }
        }
        for k in &f.kinks {
            let pts: Vec<(f64, f64)> = k.x.iter().copied().zip(k.y.iter().copied()).collect();
            for win in pts.windows(2) {
                line(&mut img, win[0], win[1], image::Rgb([230, 40, 230]));
            }
        }
        crate::io::atomic::write_atomic(&dir.join(name), |w| {
            img.write_to(w, image::ImageFormat::Png)?;
            Ok(())
        })?;
    }
    histogram(&pv, &dir.join("mass_histogram.png"))?;
    let doc = PreviewToml {
        kinkseg_version: env!("CARGO_PKG_VERSION"),
        input: args.input,
        frames_previewed: pv.frames.iter().map(|f| f.frame.number).collect(),
        minmass_frames_pooled: pv.pooled_frames.clone(),
        features_per_frame: pv.frames.iter().map(|f| f.found.len()).collect(),
        rejected_per_frame: pv.frames.iter().map(|f| f.rejected.len()).collect(),
        diameter_estimated: pv.automatic.0,
        minmass_auto: pv.automatic.1,
        invert_auto: pv.automatic.2,
        locate: &pv.params,
        minmass_evidence: pv.evidence.as_ref(),
    };
    let text = toml::to_string(&doc)?;
    crate::io::atomic::write_atomic(&dir.join("preview.toml"), |w| {
        Ok(w.write_all(text.as_bytes())?)
    })?;
    let p = &pv.params;
    println!(
        "diameter {:.2} px{}, invert {}{}, minmass {:.1}{}",
        p.diameter,
        if pv.automatic.0 { " (estimated)" } else { "" },
        p.invert,
        if pv.automatic.2 { " (auto)" } else { "" },
        p.minmass,
        if pv.automatic.1 { " (auto)" } else { "" },
    );
    if let Some(ev) = &pv.evidence {
        println!(
            "minmass evidence: {} candidates, {} ({} above the cut)",
            ev.candidates, ev.verdict, ev.above_cut
        );
        if let Some(w) = &ev.warning {
            eprintln!("warning: {w}");
        }
    }
    for f in &pv.frames {
        println!(
            "frame {}: {} grains kept, {} candidates rejected, {} kink line(s)",
            f.frame.number,
            f.found.len(),
            f.rejected.len(),
            f.kinks.len()
        );
    }
    println!(
        "wrote {}/{{{}}} (no linking: run without --preview to track)",
        dir.display(),
        names.join(",")
    );
    Ok(())
}

/// The pooled frames' candidate masses, log-binned, with the cut and the modes.
fn histogram(pv: &Preview, path: &Path) -> anyhow::Result<()> {
    if pv.masses.is_empty() {
        bail!("no candidate maxima in the pooled frames: nothing to draw a mass histogram of");
    }
    let ev = minmass_evidence(&pv.masses, None);
    let mut bars = Vec::new();
    for (i, &c) in ev.histogram_counts.iter().enumerate() {
        let (a, b) = (
            ev.histogram_edges[i].log10(),
            ev.histogram_edges[i + 1].log10(),
        );
        bars.extend([(a, 0.0), (a, c as f64), (b, c as f64), (b, 0.0)]);
    }
    let top = ev.histogram_counts.iter().copied().max().unwrap_or(1) as f64;
    let vline = |name: &str, m: f64, colour| {
        Series::xy(
            name,
            [(m.log10(), 0.0), (m.log10(), 1.05 * top)],
            colour,
            Mark::Line,
        )
    };
    let mut series = vec![Series::xy("candidates", bars, PALETTE[6], Mark::Line)];
    if pv.params.minmass > 0.0 {
        series.push(vline(
            &format!("minmass {:.0}", pv.params.minmass),
            pv.params.minmass,
            PALETTE[1],
        ));
    }
    let evidence = pv.evidence.as_ref().unwrap_or(&ev);
    for (name, m, c) in [
        ("texture mode", evidence.lower_mode, PALETTE[0]),
        ("grain mode", evidence.upper_mode, PALETTE[2]),
    ] {
        if let Some(m) = m {
            series.push(vline(name, m, c));
        }
    }
    chart(
        path,
        &Chart {
            title: format!(
                "candidate masses, {} ({})",
                match pv.pooled_frames.as_slice() {
                    [one] => format!("frame {one}"),
                    [a, .., b] => format!("frames {a}–{b} pooled"),
                    [] => "no frame".into(),
                },
                if pv.evidence.is_some() {
                    evidence.verdict
                } else {
                    "minmass given"
                }
            ),
            x_label: "log10 mass (input counts)".into(),
            y_label: "candidates".into(),
            series,
            guides: Vec::new(),
            log: false,
        },
    )
}

/// The frame in grey, stretched to its range.
pub fn grey(frame: &kinkseg_tracking::Frame) -> image::RgbImage {
    let w = frame.width;
    let (lo, hi) = frame
        .pixels
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let span = (hi - lo).max(1.0);
    let mut img = image::RgbImage::new(w as u32, frame.height as u32);
    for (i, &v) in frame.pixels.iter().enumerate() {
        let g = (((v - lo) / span) * 200.0 + 20.0) as u8;
        img.put_pixel((i % w) as u32, (i / w) as u32, image::Rgb([g, g, g]));
    }
    img
}

/// A circle of radius `r` px around (x, y).
pub fn circle(img: &mut image::RgbImage, (x, y): (f64, f64), r: f64, c: image::Rgb<u8>) {
    let n = ((2.0 * std::f64::consts::PI * r).ceil() as usize).max(8);
    for s in 0..n {
        let a = 2.0 * std::f64::consts::PI * s as f64 / n as f64;
        dot(img, x + r * a.cos(), y + r * a.sin(), c);
    }
}

/// One pixel, where it is inside the image.
pub fn dot(img: &mut image::RgbImage, x: f64, y: f64, c: image::Rgb<u8>) {
    let (x, y) = (x.round() as i64, y.round() as i64);
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

/// A straight line from a to b.
pub fn line(img: &mut image::RgbImage, a: (f64, f64), b: (f64, f64), c: image::Rgb<u8>) {
    let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
    for s in 0..=n {
        let t = s as f64 / n as f64;
        dot(img, a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1), c);
    }
}
