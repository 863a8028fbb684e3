//! `kinkseg calibrate`'s arguments checked before anything is read or written, into a
//! [`Plan`]: every refusal names the flag, the value and what is allowed.

use std::path::{Path, PathBuf};

use anyhow::bail;

use super::{CalibrateArgs, TriggerEdge};
use crate::io::trackdir::MAX_M_PER_PX;

/// Longest length a flag in metres may give: past a metre, the value is in mm or µm.
pub const MAX_LENGTH_M: f64 = 1.0;

/// The sync recording's channel with the f/2 square wave when `--sync-channel` is not given.
pub const DEFAULT_SYNC_CHANNEL: &str = "1";
/// Its channel with the trigger pulses when neither `--trigger-channel` nor `--trigger-log` is.
pub const DEFAULT_TRIGGER_CHANNEL: &str = "2";

/// How the scale is set.
#[derive(Debug, Clone, PartialEq)]
pub enum Scale {
    /// `--m-per-px`.
    Given(f64),
    /// `--points X1,Y1,X2,Y2 --distance-m D`.
    Points {
        /// X1, Y1, X2, Y2 (px).
        xy: [f64; 4],
        /// D (m).
        distance_m: f64,
    },
    /// `--wall-columns L,R --inner-width-m W`.
    Walls {
        /// L (px).
        left_px: f64,
        /// R (px).
        right_px: f64,
        /// W (m).
        width_m: f64,
    },
    /// `--find-walls --inner-width-m W`.
    FindWalls {
        /// W (m).
        width_m: f64,
    },
}

/// How the frame interval is set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Interval {
    /// `--frame-rate HZ`.
    Rate(f64),
    /// `--frame-interval-s S`.
    Seconds(f64),
    /// From the frames (a .cine's time stamps or header).
    FromFrames,
}

/// Where the exposures' instants come from.
#[derive(Debug, Clone, PartialEq)]
pub enum Triggers {
    /// A channel of the sync recording (a number, or a CSV column name).
    Channel(String),
    /// A CSV of trigger times (`t_s`) in the sync recording's time base.
    Log(PathBuf),
}

/// A sync recording to read the strobe from.
#[derive(Debug, Clone, PartialEq)]
pub struct SyncPlan {
    /// The recording.
    pub path: PathBuf,
    /// Its sync channel.
    pub sync_channel: String,
    /// The exposures.
    pub triggers: Triggers,
    /// Trigger on rising edges (else falling).
    pub rising: bool,
    /// The drive file's t = 0 in the recording's time base (s), when given.
    pub drive_start_s: Option<f64>,
}

/// How the strobe is set.
#[derive(Debug, Clone, PartialEq)]
pub enum Strobe {
    /// Not at all: the keys are left out.
    None,
    /// Given: phase (rad, in [0, 2π), with the flag's words) and/or parity.
    Given {
        /// Phase and how it was given.
        phase: Option<(f64, String)>,
        /// Parity.
        parity: Option<u8>,
    },
    /// From a sync recording.
    Sync(SyncPlan),
}

/// Everything `calibrate` will do, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The scale.
    pub scale: Scale,
    /// `--origin-m`.
    pub origin_m: Option<[f64; 2]>,
    /// The frame interval.
    pub interval: Interval,
    /// `--freq`.
    pub freq_hz: Option<f64>,
    /// `--drive-sidecar`.
    pub sidecar: Option<PathBuf>,
    /// The strobe.
    pub strobe: Strobe,
    /// `--layer-depth-m`.
    pub layer_depth_m: Option<f64>,
    /// `--sigma-m`.
    pub sigma_m: Option<f64>,
    /// `--large-diameter-m`.
    pub large_diameter_m: Option<f64>,
    /// The camera.toml to write.
    pub out: PathBuf,
}

/// `n` finite numbers separated by commas.
fn numbers(flag: &str, text: &str, n: usize, what: &str) -> anyhow::Result<Vec<f64>> {
    let v: Vec<Option<f64>> = text
        .split(',')
        .map(|s| s.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect();
    if v.len() != n || v.iter().any(Option::is_none) {
        bail!("{flag} {text}: give {n} finite numbers {what}, separated by commas");
    }
    Ok(v.into_iter().flatten().collect())
}

/// A finite number > 0 (and, for a length, at most [`MAX_LENGTH_M`]).
fn positive(flag: &str, v: Option<f64>, length: bool) -> anyhow::Result<Option<f64>> {
    match v {
        Some(x) if !(x.is_finite() && x > 0.0) => {
            bail!("{flag} {x}: must be a finite number > 0")
        }
        Some(x) if length && x > MAX_LENGTH_M => {
            bail!("{flag} {x}: over {MAX_LENGTH_M} m; lengths are in metres (is it in mm or µm?)")
        }
        _ => Ok(v),
    }
}

fn scale(a: &CalibrateArgs) -> anyhow::Result<Scale> {
    let given: Vec<&str> = [
        (a.m_per_px.is_some(), "--m-per-px"),
        (a.points.is_some(), "--points"),
        (a.wall_columns.is_some(), "--wall-columns"),
        (a.find_walls, "--find-walls"),
    ]
    .into_iter()
    .filter_map(|(g, n)| g.then_some(n))
    .collect();
    match given.as_slice() {
        [] => bail!(
            "no scale: give one of --points X1,Y1,X2,Y2 with --distance-m D (two marked points D metres apart), --wall-columns L,R with --inner-width-m W (the container's walls), --find-walls with --inner-width-m W, or --m-per-px M"
        ),
        [_] => {}
        _ => bail!(
            "{}: give one way to set the scale, not {}",
            given.join(" and "),
            given.len()
        ),
    }
    if a.distance_m.is_some() && a.points.is_none() {
        bail!("--distance-m goes with --points X1,Y1,X2,Y2 (the two points it separates)");
    }
    if a.inner_width_m.is_some() && a.wall_columns.is_none() && !a.find_walls {
        bail!("--inner-width-m goes with --wall-columns L,R or --find-walls");
    }
    let width = || -> anyhow::Result<f64> {
        match positive("--inner-width-m", a.inner_width_m, true)? {
            Some(w) => Ok(w),
            None => bail!(
                "{} needs --inner-width-m W: the container's inner width between the walls (m)",
                if a.find_walls {
                    "--find-walls"
                } else {
                    "--wall-columns"
                }
            ),
        }
    };
    if let Some(m) = a.m_per_px {
        let m = positive("--m-per-px", Some(m), false)?.expect("given");
        if m > MAX_M_PER_PX {
            bail!(
                "--m-per-px {m}: over {MAX_M_PER_PX} m a pixel, a millimetre grain is under a tenth of a pixel; is the value in µm or mm instead of m?"
            );
        }
        return Ok(Scale::Given(m));
    }
    if let Some(p) = &a.points {
        let v = numbers("--points", p, 4, "X1,Y1,X2,Y2 (px)")?;
        let Some(d) = positive("--distance-m", a.distance_m, true)? else {
            bail!("--points needs --distance-m D: the distance between the two points (m)");
        };
        if v[0] == v[2] && v[1] == v[3] {
            bail!(
                "--points {p}: the two points coincide at ({}, {}) px; mark two points a known distance apart",
                v[0],
                v[1]
            );
        }
        return Ok(Scale::Points {
            xy: [v[0], v[1], v[2], v[3]],
            distance_m: d,
        });
    }
    if let Some(w) = &a.wall_columns {
        let v = numbers("--wall-columns", w, 2, "L,R (px)")?;
        if v[1] <= v[0] {
            bail!(
                "--wall-columns {w}: the left wall's column L must be less than the right's R (px)"
            );
        }
        return Ok(Scale::Walls {
            left_px: v[0],
            right_px: v[1],
            width_m: width()?,
        });
    }
    Ok(Scale::FindWalls { width_m: width()? })
}

fn strobe(a: &CalibrateArgs) -> anyhow::Result<Strobe> {
    let direct = a.strobe_phase_deg.is_some() || a.strobe_phase_rad.is_some();
    let Some(path) = &a.sync else {
        for (set, flag) in [
            (a.sync_channel.is_some(), "--sync-channel"),
            (a.trigger_channel.is_some(), "--trigger-channel"),
            (a.trigger_log.is_some(), "--trigger-log"),
            (a.trigger_edge.is_some(), "--trigger-edge"),
            (a.drive_start_s.is_some(), "--drive-start-s"),
        ] {
            if set {
                bail!("{flag} goes with --sync REC.wav|REC.csv (the recording it describes)");
            }
        }
        let phase = match (a.strobe_phase_deg, a.strobe_phase_rad) {
            (Some(_), Some(_)) => {
                bail!("--strobe-phase-deg and --strobe-phase-rad: give the phase once")
            }
            (Some(d), None) if d.is_finite() => Some((
                d.to_radians().rem_euclid(std::f64::consts::TAU),
                format!("--strobe-phase-deg {d}"),
            )),
            (None, Some(r)) if r.is_finite() => Some((
                r.rem_euclid(std::f64::consts::TAU),
                format!("--strobe-phase-rad {r}"),
            )),
            (Some(v), None) => bail!("--strobe-phase-deg {v}: must be a finite number"),
            (None, Some(v)) => bail!("--strobe-phase-rad {v}: must be a finite number"),
            (None, None) => None,
        };
        if let Some(p) = a.strobe_parity
            && p > 1
        {
            bail!(
                "--strobe-parity {p}: allowed 0 or 1 (which of the two periods of the f/2 cycle)"
            );
        }
        return Ok(if phase.is_none() && a.strobe_parity.is_none() {
            Strobe::None
        } else {
            Strobe::Given {
                phase,
                parity: a.strobe_parity,
            }
        });
    };
    if direct || a.strobe_parity.is_some() {
        bail!(
            "--sync and {}: the sync recording measures the strobe; give one or the other",
            if direct {
                "--strobe-phase-deg/--strobe-phase-rad"
            } else {
                "--strobe-parity"
            }
        );
    }
    let sync_channel = a
        .sync_channel
        .clone()
        .unwrap_or_else(|| DEFAULT_SYNC_CHANNEL.into());
    let triggers = match (&a.trigger_channel, &a.trigger_log) {
        (Some(_), Some(_)) => bail!(
            "--trigger-channel and --trigger-log: the exposures come from one of them, not both"
        ),
        (Some(c), None) => Triggers::Channel(c.clone()),
        (None, Some(p)) => Triggers::Log(p.clone()),
        (None, None) => Triggers::Channel(DEFAULT_TRIGGER_CHANNEL.into()),
    };
    if let Triggers::Channel(c) = &triggers
        && c.trim() == sync_channel.trim()
    {
        bail!(
            "--sync-channel {sync_channel} and --trigger-channel {c}: the sync square wave and the trigger pulses are two different channels"
        );
    }
    if let Some(t) = a.drive_start_s {
        if !t.is_finite() {
            bail!("--drive-start-s {t}: must be a finite number (s)");
        }
        if a.drive_sidecar.is_none() {
            bail!(
                "--drive-start-s places the drive's Δφ(t) program: it needs --drive-sidecar FILE.toml"
            );
        }
    }
    Ok(Strobe::Sync(SyncPlan {
        path: path.clone(),
        sync_channel,
        triggers,
        rising: a.trigger_edge.unwrap_or(TriggerEdge::Rising) == TriggerEdge::Rising,
        drive_start_s: a.drive_start_s,
    }))
}

/// Where camera.toml goes: `--out` (a file, or a folder to write camera.toml in) or the
/// frames' folder (where `kinkseg track` looks for it).
fn out_path(a: &CalibrateArgs) -> anyhow::Result<PathBuf> {
    let frames = Path::new(&a.frames);
    let path = match &a.out {
        Some(o) if o.is_dir() => o.join("camera.toml"),
        Some(o) => o.clone(),
        None if frames.is_dir() => frames.join("camera.toml"),
        None => frames
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."))
            .join("camera.toml"),
    };
    if !path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"))
    {
        bail!(
            "--out {}: give a .toml file (camera.toml beside the frames is what kinkseg track reads) or a folder",
            path.display()
        );
    }
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !dir.is_dir() {
        bail!(
            "{}: its folder {} does not exist",
            if a.out.is_some() {
                format!("--out {}", path.display())
            } else {
                path.display().to_string()
            },
            dir.display()
        );
    }
    Ok(path)
}

/// Checks every argument; reads and writes nothing.
pub fn plan(a: &CalibrateArgs) -> anyhow::Result<Plan> {
    let scale = scale(a)?;
    let origin_m = match &a.origin_m {
        Some(t) => {
            let v = numbers("--origin-m", t, 2, "X0,Y0 (m)")?;
            Some([v[0], v[1]])
        }
        None => None,
    };
    let interval = match (a.frame_rate, a.frame_interval_s) {
        (Some(_), Some(_)) => {
            bail!("--frame-rate and --frame-interval-s: give the frame interval once")
        }
        (Some(r), None) => Interval::Rate(positive("--frame-rate", Some(r), false)?.expect("set")),
        (None, Some(s)) => {
            Interval::Seconds(positive("--frame-interval-s", Some(s), false)?.expect("set"))
        }
        (None, None) => Interval::FromFrames,
    };
    let freq_hz = positive("--freq", a.freq, false)?;
    if let Some(s) = &a.drive_sidecar
        && !s.is_file()
    {
        bail!("--drive-sidecar {}: no such file", s.display());
    }
    let strobe = strobe(a)?;
    if let Strobe::Sync(s) = &strobe {
        if !s.path.is_file() {
            bail!("--sync {}: no such file", s.path.display());
        }
        if let Triggers::Log(p) = &s.triggers
            && !p.is_file()
        {
            bail!("--trigger-log {}: no such file", p.display());
        }
    }
    Ok(Plan {
        scale,
        origin_m,
        interval,
        freq_hz,
        sidecar: a.drive_sidecar.clone(),
        strobe,
        layer_depth_m: positive("--layer-depth-m", a.layer_depth_m, true)?,
        sigma_m: positive("--sigma-m", a.sigma_m, true)?,
        large_diameter_m: positive("--large-diameter-m", a.large_diameter_m, true)?,
        out: out_path(a)?,
    })
}
