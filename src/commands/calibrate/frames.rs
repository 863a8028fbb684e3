//! What `calibrate` reads from the frames: their size, count and bits, the scale (two points,
//! two walls given or found) and the frame interval (flags, or a `.cine`'s time stamps).

use anyhow::{Context, bail};
use kinkseg_tracking::frame::FrameSelection;
use kinkseg_tracking::frame_cine::CineInfo;
use kinkseg_tracking::frame_input::{FrameReader, InputKind, InputOptions};

use super::checks::{Interval, Plan, Scale};
use crate::analysis::lab_calibration::{scale_from_points, scale_from_walls, timing, walls};
use crate::io::trackdir::MAX_M_PER_PX;

/// The frames' size and what their container says.
#[derive(Debug, Clone)]
pub struct FramesInfo {
    /// Width (px).
    pub width: usize,
    /// Height (px).
    pub height: usize,
    /// Number of frames (not known for a video before it is read through).
    pub frames: Option<usize>,
    /// Container bits (8 or 16).
    pub bits: u32,
    /// The reader's one-line description.
    pub description: String,
    /// The `.cine` header, for a `.cine`.
    pub cine: Option<CineInfo>,
    /// What kind of input.
    pub kind: InputKind,
}

/// How many frames the wall finder averages (evenly spaced through the input).
pub const WALL_FRAMES: usize = 16;

fn open(input: &str, selection: FrameSelection) -> anyhow::Result<FrameReader> {
    let options = InputOptions {
        selection,
        ..InputOptions::default()
    };
    FrameReader::open(input, &options).with_context(|| format!("reading the frames {input}"))
}

/// Opens the frames and reads the first.
pub fn info(input: &str) -> anyhow::Result<FramesInfo> {
    let mut reader = open(input, FrameSelection::default())?;
    let first = reader
        .next_batch(1)
        .into_iter()
        .next()
        .with_context(|| format!("{input}: no frames"))?;
    let f = first
        .result
        .with_context(|| format!("reading frame 0 of {input}"))?;
    let cine = reader.cine_info().cloned();
    let bits = match &cine {
        Some(c) => u32::from(c.bit_count),
        None if f.max_value <= 255.0 => 8,
        None => 16,
    };
    Ok(FramesInfo {
        width: f.width,
        height: f.height,
        frames: reader.total(),
        bits,
        description: reader.describe(),
        cine,
        kind: reader.kind(),
    })
}

/// The column-mean brightness averaged over up to [`WALL_FRAMES`] frames, and how many.
fn profile(input: &str, info: &FramesInfo) -> anyhow::Result<(Vec<f64>, usize)> {
    let step = info.frames.map_or(1, |n| n.div_ceil(WALL_FRAMES).max(1));
    let end = info.frames.is_none().then_some(WALL_FRAMES);
    let mut reader = open(
        input,
        FrameSelection {
            start: 0,
            end,
            step,
        },
    )?;
    let mut sum = vec![0.0; info.width];
    let mut used = 0usize;
    while used < WALL_FRAMES {
        let batch = reader.next_batch(WALL_FRAMES);
        if batch.is_empty() {
            break;
        }
        for fr in batch {
            let f = fr
                .result
                .with_context(|| format!("reading frame {} of {input}", fr.number))?;
            for (s, v) in sum.iter_mut().zip(walls::column_means(&f.pixels, f.width)) {
                *s += v;
            }
            used += 1;
        }
    }
    sum.iter_mut().for_each(|s| *s /= used.max(1) as f64);
    Ok((sum, used))
}

/// The scale and where it came from.
#[derive(Debug, Clone)]
pub struct ScaleFound {
    /// Metres per pixel.
    pub m_per_px: f64,
    /// Its provenance.
    pub why: String,
    /// x0 (m) when the walls give it (the left wall is x = 0), with its provenance.
    pub x0_m: Option<(f64, String)>,
}

fn inside(v: f64, size: usize) -> bool {
    (-0.5..=size as f64 - 0.5).contains(&v)
}

/// Resolves `plan.scale` on these frames.
pub fn scale(plan: &Plan, input: &str, info: &FramesInfo) -> anyhow::Result<ScaleFound> {
    let (w, h) = (info.width, info.height);
    let walls_scale = |l: f64, r: f64, width_m: f64, how: String| -> anyhow::Result<ScaleFound> {
        let (m, x0) = scale_from_walls(l, r, width_m).expect("L < R and W > 0 checked");
        Ok(ScaleFound {
            m_per_px: m,
            why: format!(
                "{how}: their inner faces {:.2} px apart are the inner width {width_m} m (--inner-width-m)",
                r - l
            ),
            x0_m: Some((
                x0,
                format!(
                    "x0 = −L × m_per_px = {x0:e} m, L = {l:.2} px: the left wall's inner face (x = 0 in the simulation's axes) at column L"
                ),
            )),
        })
    };
    let found = match &plan.scale {
        Scale::Given(m) => ScaleFound {
            m_per_px: *m,
            why: "given (--m-per-px)".into(),
            x0_m: None,
        },
        Scale::Points { xy, distance_m } => {
            for (i, (v, size, axis)) in [
                (xy[0], w, 'X'),
                (xy[1], h, 'Y'),
                (xy[2], w, 'X'),
                (xy[3], h, 'Y'),
            ]
            .into_iter()
            .enumerate()
            {
                if !inside(v, size) {
                    bail!(
                        "--points: {axis}{} = {v} px is outside the {w} × {h} px frames (columns and rows −0.5 … {} px)",
                        i / 2 + 1,
                        size as f64 - 0.5
                    );
                }
            }
            let m = scale_from_points([xy[0], xy[1]], [xy[2], xy[3]], *distance_m)
                .expect("distinct points and D > 0 checked");
            ScaleFound {
                m_per_px: m,
                why: format!(
                    "two points ({}, {})–({}, {}) px, {:.2} px apart, {distance_m} m apart (--points, --distance-m)",
                    xy[0],
                    xy[1],
                    xy[2],
                    xy[3],
                    (xy[2] - xy[0]).hypot(xy[3] - xy[1])
                ),
                x0_m: None,
            }
        }
        Scale::Walls {
            left_px,
            right_px,
            width_m,
        } => {
            for (flag, v) in [("L", left_px), ("R", right_px)] {
                if !inside(*v, w) {
                    bail!(
                        "--wall-columns: {flag} = {v} px is outside the {w}-px-wide frames (columns −0.5 … {} px; a wall on the frame's edge is at −0.5 or {})",
                        w as f64 - 0.5,
                        w as f64 - 0.5
                    );
                }
            }
            walls_scale(
                *left_px,
                *right_px,
                *width_m,
                format!("walls at columns {left_px} and {right_px} (--wall-columns)"),
            )?
        }
        Scale::FindWalls { width_m } => {
            let (p, used) = profile(input, info)?;
            let found = walls::find_walls(&p).map_err(|e| {
                anyhow::anyhow!(
                    "--find-walls: {input}: {e}; give the walls' columns with --wall-columns L,R"
                )
            })?;
            walls_scale(
                found.left.column_px,
                found.right.column_px,
                *width_m,
                format!(
                    "walls found at columns {:.2} and {:.2} in the column-mean brightness of {used} frame(s) (steps into the layer {:+.1} and {:+.1} counts, a wall needed {:.1}; --find-walls)",
                    found.left.column_px,
                    found.right.column_px,
                    found.left.step,
                    found.right.step,
                    found.needed
                ),
            )?
        }
    };
    if found.m_per_px > MAX_M_PER_PX {
        bail!(
            "m_per_px = {:e} m from {}: over {MAX_M_PER_PX} m a pixel, a millimetre grain is under a tenth of a pixel; is a length in mm instead of m?",
            found.m_per_px,
            found.why
        );
    }
    Ok(found)
}

/// The frame interval (s), its provenance, and warnings about the frames' timing.
pub fn interval(
    plan: &Plan,
    input: &str,
    info: &FramesInfo,
) -> anyhow::Result<(f64, String, Vec<String>)> {
    let mut warnings = Vec::new();
    let stamps = info
        .cine
        .as_ref()
        .filter(|c| c.timestamps_s.len() >= 2)
        .map(|c| timing::from_timestamps(&c.timestamps_s))
        .transpose()
        .with_context(|| format!("{input}: the .cine's time stamps"))?;
    let stamp_words = |t: &timing::FrameTiming| {
        format!(
            "the median of the {} differences of the .cine's time stamps (jitter {:.2} µs RMS, {:.2} µs at most; {} frame(s) dropped{})",
            t.differences,
            t.jitter_rms_s * 1e6,
            t.jitter_max_s * 1e6,
            t.dropped,
            if t.irregular > 0 {
                format!(", {} irregular interval(s)", t.irregular)
            } else {
                String::new()
            }
        )
    };
    if let Some(t) = &stamps {
        if t.dropped > 0 {
            warnings.push(format!(
                "{input}: {} frame(s) dropped (the first gap before frame {}): the analysis takes frames one interval apart, so every time after a gap is early; cut the recording at the gap",
                t.dropped,
                t.first_gap_after.unwrap_or(0)
            ));
        }
        if t.irregular > 0 {
            warnings.push(format!(
                "{input}: {} interval(s) of the time stamps are no whole number of {} s",
                t.irregular, t.interval_s
            ));
        }
    }
    let given = match plan.interval {
        Interval::Rate(r) => Some((1.0 / r, format!("1 / --frame-rate {r} Hz"))),
        Interval::Seconds(s) => Some((s, "given (--frame-interval-s)".to_string())),
        Interval::FromFrames => None,
    };
    if let Some((v, mut why)) = given {
        if let Some(t) = &stamps {
            let rel = (v - t.interval_s).abs() / t.interval_s;
            why.push_str(&format!("; the .cine's time stamps say {} s", t.interval_s));
            if rel > 0.005 {
                warnings.push(format!(
                    "the frame interval given, {v} s, differs by {:.1} % from the .cine's time stamps ({} s)",
                    rel * 100.0,
                    t.interval_s
                ));
            }
        }
        return Ok((v, why, warnings));
    }
    if let Some(t) = stamps {
        return Ok((t.interval_s, stamp_words(&t), warnings));
    }
    if let Some(c) = info.cine.as_ref().filter(|c| c.frame_rate_hz > 0) {
        return Ok((
            1.0 / f64::from(c.frame_rate_hz),
            format!(
                "1 / the .cine header's frame rate {} Hz (the file has no time stamps)",
                c.frame_rate_hz
            ),
            warnings,
        ));
    }
    let what = match info.kind {
        InputKind::Cine => "this .cine has neither time stamps nor a frame rate",
        InputKind::Video => "video frames are read without their time stamps",
        _ => "PNG/TIFF frames carry no time stamps",
    };
    bail!("{input}: {what}: give --frame-rate HZ or --frame-interval-s S")
}
