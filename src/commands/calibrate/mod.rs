//! `kinkseg calibrate`: writes a lab's `camera.toml` (docs/file-formats.md) beside its frames
//! from what a lab has: the scale from two marked points or the container's walls, the frame
//! interval from a `.cine`'s time stamps or a given rate, the strobe's phase and parity from a
//! recording of the drive's sync channel with the camera's triggers, and the drive, layer and
//! grains as given. Every value says where it came from in a `[provenance]` table, which also
//! marks the file as calibrate's own: a camera.toml it did not write is never replaced, one it
//! wrote only with `--force` (docs/calibration.md).
//!
//! Stages: [`checks::plan`] (every argument, nothing read or written) → who owns the output →
//! [`frames`] (size, scale, interval) → the drive (f, the sidecar) → [`strobe`] → write
//! atomically (or print with `--dry-run`).

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use anyhow::bail;
use clap::{Args, ValueEnum};

use crate::io::atomic::write_atomic;
use crate::io::camera::{CALIBRATE_MARK, CameraToml, Owner, owner};

pub mod checks;
pub mod frames;
pub mod strobe;

/// Which edge of a trigger pulse is the exposure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TriggerEdge {
    /// Low to high (an active-high trigger or exposure output).
    Rising,
    /// High to low (active low).
    Falling,
}

/// Arguments of `kinkseg calibrate` (SI units; pixels with the origin at the centre of pixel
/// (0, 0)).
#[derive(Debug, Clone, Args)]
#[command(allow_negative_numbers = true)]
pub struct CalibrateArgs {
    /// The frames, as `kinkseg track` reads them: a folder of PNG/TIFF files, a glob, a
    /// multi-page TIFF, a .cine, a video.
    pub frames: String,
    /// Where to write: a camera.toml file, or a folder to write camera.toml in (default:
    /// beside the frames, where `kinkseg track` looks for it).
    #[arg(long, value_name = "PATH")]
    pub out: Option<std::path::PathBuf>,
    /// Replace a camera.toml that an earlier `kinkseg calibrate` wrote (one it did not write
    /// is never replaced).
    #[arg(long)]
    pub force: bool,
    /// Print the camera.toml instead of writing it.
    #[arg(long)]
    pub dry_run: bool,
    /// The scale, measured elsewhere (m per px).
    #[arg(long, value_name = "M")]
    pub m_per_px: Option<f64>,
    /// Two marked points (px), with --distance-m.
    #[arg(long, value_name = "X1,Y1,X2,Y2", allow_hyphen_values = true)]
    pub points: Option<String>,
    /// The distance between the two --points (m).
    #[arg(long, value_name = "M")]
    pub distance_m: Option<f64>,
    /// The columns of the container's two walls' inner faces (px; a wall on the boundary
    /// between columns 9 and 10 is at 9.5), with --inner-width-m.
    #[arg(long, value_name = "L,R", allow_hyphen_values = true)]
    pub wall_columns: Option<String>,
    /// Find the two walls in the frames (the column-mean brightness's strongest steps), with
    /// --inner-width-m.
    #[arg(long)]
    pub find_walls: bool,
    /// The container's inner width between the two walls (m).
    #[arg(long, value_name = "M")]
    pub inner_width_m: Option<f64>,
    /// [x0, y0] (m): the point imaged at the centre of pixel (0, 0) (default: x0 from the left
    /// wall, which is x = 0, when the walls set the scale; else 0).
    #[arg(long, value_name = "X0,Y0", allow_hyphen_values = true)]
    pub origin_m: Option<String>,
    /// The camera's frame rate (Hz) (default: a .cine's time stamps).
    #[arg(long, value_name = "HZ")]
    pub frame_rate: Option<f64>,
    /// The time between frames (s) (default: a .cine's time stamps).
    #[arg(long, value_name = "S")]
    pub frame_interval_s: Option<f64>,
    /// The drive frequency f (Hz) (default: the drive sidecar's, or the sync square wave's).
    #[arg(long, value_name = "HZ")]
    pub freq: Option<f64>,
    /// The `<stem>.toml` that `kinkseg drive` wrote beside the drive file: f, and the Δφ(t)
    /// program that the sync square wave follows.
    #[arg(long, value_name = "FILE.toml")]
    pub drive_sidecar: Option<std::path::PathBuf>,
    /// A recording of the drive's sync channel with the camera's trigger or exposure pulses
    /// (WAV, or CSV with t_s and one column per channel).
    #[arg(long, value_name = "REC.wav|REC.csv")]
    pub sync: Option<std::path::PathBuf>,
    /// The sync recording's channel with the f/2 square wave (a number from 1, or a CSV column
    /// name; default 1).
    #[arg(long, value_name = "N")]
    pub sync_channel: Option<String>,
    /// The sync recording's channel with the trigger pulses (default 2).
    #[arg(long, value_name = "M")]
    pub trigger_channel: Option<String>,
    /// A CSV of trigger times (column t_s, s, in the sync recording's time base) instead of a
    /// trigger channel.
    #[arg(long, value_name = "FILE.csv")]
    pub trigger_log: Option<std::path::PathBuf>,
    /// Which edge of a trigger pulse is the exposure (default rising).
    #[arg(long, value_enum)]
    pub trigger_edge: Option<TriggerEdge>,
    /// When the drive file started, in the sync recording's time (s), for a Δφ that varies
    /// (default: from the first marker pulse).
    #[arg(long, value_name = "S")]
    pub drive_start_s: Option<f64>,
    /// The strobe's phase of the fundamental at exposure, in degrees (instead of --sync).
    #[arg(long, value_name = "DEG")]
    pub strobe_phase_deg: Option<f64>,
    /// The same in rad.
    #[arg(long, value_name = "RAD")]
    pub strobe_phase_rad: Option<f64>,
    /// Which of the two periods of the f/2 cycle the exposures catch, 0 or 1 (instead of
    /// --sync).
    #[arg(long, value_name = "0|1")]
    pub strobe_parity: Option<u8>,
    /// The layer depth (m).
    #[arg(long, value_name = "M")]
    pub layer_depth_m: Option<f64>,
    /// The small-grain diameter σ (m).
    #[arg(long, value_name = "M")]
    pub sigma_m: Option<f64>,
    /// The large-grain diameter (m).
    #[arg(long, value_name = "M")]
    pub large_diameter_m: Option<f64>,
}

/// The command line as typed, for the provenance.
fn command_line() -> String {
    std::env::args()
        .enumerate()
        .map(|(i, a)| if i == 0 { "kinkseg".to_string() } else { a })
        .map(|a| {
            if a.is_empty() || a.contains(char::is_whitespace) {
                format!("'{a}'")
            } else {
                a
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Refuses an output that calibrate may not replace.
fn check_owner(out: &Path, force: bool) -> anyhow::Result<()> {
    match owner(out) {
        Owner::Absent => Ok(()),
        Owner::Calibrate if force => Ok(()),
        Owner::Calibrate => bail!(
            "{}: exists (written by an earlier kinkseg calibrate): give --force to replace it",
            out.display()
        ),
        Owner::Other(why) => bail!(
            "{}: exists and was not written by kinkseg calibrate ({why}); refusing to replace it: move it away, or write elsewhere with --out",
            out.display()
        ),
    }
}

/// Runs `kinkseg calibrate`.
pub fn run(args: &CalibrateArgs) -> anyhow::Result<()> {
    let plan = checks::plan(args)?;
    if !args.dry_run {
        check_owner(&plan.out, args.force)?;
    }
    let input = args.frames.as_str();
    let info = frames::info(input)?;
    let mut why: BTreeMap<String, String> = BTreeMap::new();
    let mut warnings: Vec<String> = Vec::new();
    let scale = frames::scale(&plan, input, &info)?;
    why.insert("m_per_px".into(), scale.why.clone());
    let origin = match (plan.origin_m, &scale.x0_m) {
        (Some(o), _) => {
            why.insert("origin_m".into(), "given (--origin-m)".into());
            o
        }
        (None, Some((x0, w))) => {
            why.insert(
                "origin_m".into(),
                format!("{w}; y0 = 0, not measured (give --origin-m X0,Y0)"),
            );
            [*x0, 0.0]
        }
        (None, None) => {
            why.insert(
                "origin_m".into(),
                "not measured: [0, 0], pixel (0, 0)'s centre taken as the origin (give --origin-m X0,Y0)".into(),
            );
            [0.0, 0.0]
        }
    };
    let (interval_s, why_interval, w) = frames::interval(&plan, input, &info)?;
    warnings.extend(w);
    let sidecar = plan
        .sidecar
        .as_deref()
        .map(strobe::read_sidecar)
        .transpose()?;
    let mut freq = match (plan.freq_hz, &sidecar) {
        (Some(f), Some(s)) if (f - s.frequency_hz).abs() > 1e-9 * f => bail!(
            "--freq {f} and --drive-sidecar {} (frequency_hz = {}) disagree: give one",
            s.path.display(),
            s.frequency_hz
        ),
        (Some(f), _) => Some((f, "given (--freq)".to_string())),
        (None, Some(s)) => Some((
            s.frequency_hz,
            format!("the drive sidecar {} (frequency_hz)", s.path.display()),
        )),
        (None, None) => None,
    };
    let (phase, parity) = match &plan.strobe {
        checks::Strobe::None => (None, None),
        checks::Strobe::Given { phase, parity } => {
            if let Some((_, words)) = phase {
                why.insert(
                    "strobe_phase_rad".into(),
                    format!("given ({words}, taken mod 360°)"),
                );
            }
            if parity.is_some() {
                why.insert("strobe_parity".into(), "given (--strobe-parity)".into());
            }
            (phase.as_ref().map(|(p, _)| *p), *parity)
        }
        checks::Strobe::Sync(sp) => {
            let found = strobe::measure(sp, sidecar.as_ref(), freq.as_ref().map(|f| f.0))?;
            warnings.extend(found.warnings.iter().cloned());
            if freq.is_none()
                && let Some(f) = found.sync_frequency_hz
            {
                freq = Some((
                    f,
                    format!(
                        "twice the f/2 of the sync square wave in {} (a line through its edges' phases; Δφ taken as constant)",
                        sp.path.display()
                    ),
                ));
            }
            if let Some(ti) = found.trigger_interval_s {
                let rel = (ti - interval_s).abs() / interval_s;
                if rel > 0.01 {
                    warnings.push(format!(
                        "the triggers come every {ti} s (median), the frames every {interval_s} s: are all triggers frames of this recording?"
                    ));
                }
            }
            if let Some(n) = info.frames.filter(|&n| n != found.triggers) {
                warnings.push(format!(
                    "{} trigger(s) for {n} frame(s): the strobe is measured from the triggers, whichever frames they made",
                    found.triggers
                ));
            }
            why.insert("strobe_phase_rad".into(), found.why_phase.clone());
            why.insert("strobe_parity".into(), found.why_parity.clone());
            (Some(found.phase_rad), Some(found.parity))
        }
    };
    let Some((f, why_f)) = freq else {
        bail!(
            "no drive frequency: give --freq HZ or --drive-sidecar FILE.toml (or a --sync recording, whose square wave runs at f/2)"
        );
    };
    why.insert("drive_frequency_hz".into(), why_f);
    let periods = interval_s * f;
    let mut why_interval = format!("{why_interval}; {periods:.4} drive periods T = 1/f apart");
    if (periods - periods.round()).abs() > 0.02 {
        warnings.push(format!(
            "the frames are {periods:.4} drive periods apart, not a whole number: they are not strobed at one phase of the drive"
        ));
    } else if periods.round() as u64 % 2 == 1 && parity.is_some() {
        why_interval.push_str(" (an odd number: the frames alternate between the two periods of the f/2 cycle; strobe_parity is frame 0's)");
    }
    why.insert("frame_interval_s".into(), why_interval);
    let from_frames = format!("read from the frames ({})", info.description);
    for key in ["width_px", "height_px", "bits"] {
        why.insert(key.into(), from_frames.clone());
    }
    if info.frames.is_some() {
        why.insert("frames".into(), from_frames.clone());
    }
    let source = format!("lab:{input}");
    why.insert("source".into(), "the frames calibrated (lab:FRAMES)".into());
    for (key, v, flag) in [
        ("layer_depth_m", plan.layer_depth_m, "--layer-depth-m"),
        ("sigma_m", plan.sigma_m, "--sigma-m"),
        (
            "large_diameter_m",
            plan.large_diameter_m,
            "--large-diameter-m",
        ),
    ] {
        if v.is_some() {
            why.insert(key.into(), format!("given ({flag})"));
        }
    }
    why.insert("written_by".into(), CALIBRATE_MARK.into());
    why.insert("kinkseg_version".into(), env!("CARGO_PKG_VERSION").into());
    why.insert("created".into(), crate::io::outdir::utc_now());
    why.insert("command".into(), command_line());
    let cam = CameraToml {
        m_per_px: Some(scale.m_per_px),
        origin_m: Some(origin),
        frame_interval_s: Some(interval_s),
        drive_frequency_hz: Some(f),
        strobe_phase_rad: phase,
        strobe_parity: parity,
        layer_depth_m: plan.layer_depth_m,
        source: Some(source),
        width_px: Some(info.width),
        height_px: Some(info.height),
        frames: info.frames,
        sigma_m: plan.sigma_m,
        large_diameter_m: plan.large_diameter_m,
        bits: Some(info.bits),
        tiles_y: None,
        provenance: Some(why),
    };
    let text = format!(
        "# camera.toml written by kinkseg calibrate {} (docs/calibration.md): each value's source is in [provenance].\n{}",
        env!("CARGO_PKG_VERSION"),
        toml::to_string(&cam)?
    );
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    let missing: Vec<&str> = [
        ("strobe_phase_rad", cam.strobe_phase_rad.is_none()),
        ("strobe_parity", cam.strobe_parity.is_none()),
        ("layer_depth_m", cam.layer_depth_m.is_none()),
        ("sigma_m", cam.sigma_m.is_none()),
        ("large_diameter_m", cam.large_diameter_m.is_none()),
    ]
    .into_iter()
    .filter_map(|(k, m)| m.then_some(k))
    .collect();
    if args.dry_run {
        print!("{text}");
        return Ok(());
    }
    write_atomic(&plan.out, |w| Ok(w.write_all(text.as_bytes())?))?;
    println!(
        "calibrate: wrote {}: m_per_px = {:.6e} m, frame_interval_s = {:.6e} s, f = {f} Hz{}",
        plan.out.display(),
        scale.m_per_px,
        interval_s,
        match (phase, parity) {
            (Some(p), Some(q)) => format!(
                ", strobe at {:.2}° of the fundamental in period {q}",
                p.to_degrees()
            ),
            _ => String::new(),
        }
    );
    if !missing.is_empty() {
        println!(
            "not given (left out of camera.toml): {} (analyze needs layer_depth_m: --layer-depth-m; the rest are optional)",
            missing.join(", ")
        );
    }
    let name_ok = plan.out.file_name().is_some_and(|n| n == "camera.toml");
    if !name_ok {
        println!("note: kinkseg track copies only a file named camera.toml beside the frames");
    }
    Ok(())
}
