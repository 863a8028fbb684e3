//! A track folder (from `kinkseg track`): `tracks.csv` and `kinks.csv` in pixels and frames,
//! read into trajectories and kink lines in SI by the calibration that `camera.toml` (copied
//! beside them by the tracker) and `track.toml` give, each value overridable by a flag.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};

use crate::analysis::calibration::Calibration;
use crate::analysis::trapping::{KinkLines, Track};
use crate::io::columns::read_columns;

/// Calibration values given on the command line (SI), each over camera.toml's.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CalibrationFlags {
    /// Metres per pixel.
    pub m_per_px: Option<f64>,
    /// Time between frames (s).
    pub frame_interval_s: Option<f64>,
    /// Drive frequency f (Hz).
    pub drive_freq_hz: Option<f64>,
    /// Layer depth (m).
    pub layer_depth_m: Option<f64>,
    /// Large-grain diameter (m).
    pub large_diameter_m: Option<f64>,
    /// Kink length (m).
    pub kink_length_m: Option<f64>,
}

/// The calibration of a track folder: pixels to metres, and the recording's [`Calibration`].
#[derive(Debug, Clone, PartialEq)]
pub struct PixelCalibration {
    /// Metres per pixel.
    pub m_per_px: f64,
    /// Position of pixel (0, 0)'s centre (m).
    pub origin_m: [f64; 2],
    /// The rest.
    pub recording: Calibration,
}

/// The largest pixel (m) a camera of a granular layer may have: at 1 cm a pixel, a 1 mm grain
/// is a tenth of a pixel.
pub const MAX_M_PER_PX: f64 = 0.01;

fn num(t: &toml::Table, k: &str) -> Option<f64> {
    t.get(k)
        .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
}

/// Reads `dir/camera.toml` (if any) and applies the flags over it; names every missing value
/// in one message. The frame height (for the kink length) falls back to `track.toml`'s
/// `height_px`, which the tracker always writes.
pub fn calibration(
    dir: &Path,
    flags: &CalibrationFlags,
    tracks_size_px: f64,
) -> anyhow::Result<PixelCalibration> {
    let read = |name: &str| -> anyhow::Result<toml::Table> {
        let path = dir.join(name);
        match std::fs::read_to_string(&path) {
            Ok(text) => toml::from_str(&text).with_context(|| format!("{}", path.display())),
            Err(_) => Ok(toml::Table::new()),
        }
    };
    let cam = read("camera.toml")?;
    let track = read("track.toml")?;
    let mut missing: Vec<String> = Vec::new();
    let cam_path = dir.join("camera.toml");
    for (key, v) in &cam {
        let flag = key == "tiles_y" && v.is_bool();
        if num(&cam, key).is_none() && !(flag || v.is_str() || v.is_array() || v.is_table()) {
            bail!("{}: `{key}` = {v}: not a number", cam_path.display());
        }
    }
    let mut pick = |flag: Option<f64>, key: &str, name: &str| -> anyhow::Result<f64> {
        let from = if flag.is_some() {
            format!("--{name}")
        } else {
            format!("{}: `{key}`", cam_path.display())
        };
        if flag.is_none()
            && let Some(v) = cam.get(key).filter(|_| num(&cam, key).is_none())
        {
            bail!("{from} = {v}: must be a number");
        }
        match flag.or_else(|| num(&cam, key)) {
            Some(v) if v.is_finite() && v > 0.0 => Ok(v),
            Some(v) => bail!("{from} = {v}: must be a finite number > 0 (or give --{name})"),
            None => {
                missing.push(format!("`{key}` (--{name})"));
                Ok(f64::NAN)
            }
        }
    };
    let m_per_px = pick(flags.m_per_px, "m_per_px", "m-per-px")?;
    if m_per_px > MAX_M_PER_PX {
        bail!(
            "{} m_per_px = {m_per_px:e} m: over {MAX_M_PER_PX} m a pixel, a millimetre grain is under a tenth of a pixel and cannot be tracked; is the value in µm or mm instead of m?",
            if flags.m_per_px.is_some() {
                "--m-per-px:".to_string()
            } else {
                format!("{}:", cam_path.display())
            }
        );
    }
    let frame_interval_s = pick(
        flags.frame_interval_s,
        "frame_interval_s",
        "frame-interval-s",
    )?;
    let drive_frequency_hz = pick(flags.drive_freq_hz, "drive_frequency_hz", "drive-freq-hz")?;
    let layer_depth_m = pick(flags.layer_depth_m, "layer_depth_m", "layer-depth-m")?;
    let height_px = num(&cam, "height_px").or_else(|| num(&track, "height_px"));
    if flags.kink_length_m.is_none() && height_px.is_none() {
        missing.push("`height_px` for the kink length (--kink-length-m)".into());
    }
    let large_given = flags
        .large_diameter_m
        .or_else(|| num(&cam, "large_diameter_m").filter(|v| *v > 0.0));
    if large_given.is_none() && !(tracks_size_px.is_finite() && tracks_size_px > 0.0) {
        missing.push("`large_diameter_m` (--large-diameter-m)".into());
    }
    if !missing.is_empty() {
        let s = if missing.len() == 1 { "" } else { "s" };
        bail!(
            "{}: the calibration lacks {} value{s}: {} (no camera.toml here, or it lacks the key{s}): give the flag{s}",
            dir.display(),
            missing.len(),
            missing.join(", "),
        );
    }
    let origin_m = cam
        .get("origin_m")
        .and_then(|v| v.as_array())
        .map(|a| {
            let f = |i: usize| a.get(i).and_then(|v| v.as_float()).unwrap_or(0.0);
            [f(0), f(1)]
        })
        .unwrap_or([0.0, 0.0]);
    // The large diameter: the flag, camera.toml, or twice the tracker's mean size (its radius
    // of gyration is about a disk radius / √2: a rough estimate, said so).
    let large_diameter_m = match large_given {
        Some(v) => v,
        None => {
            let d = 2.0 * std::f64::consts::SQRT_2 * tracks_size_px * m_per_px;
            eprintln!(
                "analyze: no large_diameter_m in camera.toml: using 2√2 × the mean feature size = {d:.3e} m (give --large-diameter-m)"
            );
            d
        }
    };
    let kink_length_m = match (flags.kink_length_m, height_px) {
        (Some(l), _) => l,
        (None, Some(h)) => h * m_per_px,
        (None, None) => unreachable!("named as missing above"),
    };
    Ok(PixelCalibration {
        m_per_px,
        origin_m,
        recording: Calibration {
            frame_interval_s,
            drive_frequency_hz,
            layer_depth_m,
            large_diameter_m,
            kink_length_m,
            periodic_y: cam
                .get("source")
                .and_then(|v| v.as_str())
                .is_some_and(|s| s.starts_with("dem:")),
        },
    })
}

/// A track folder read in SI: its trajectories, kink lines and calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackDir {
    /// One trajectory per particle id, in frame order.
    pub tracks: Vec<Track>,
    /// The kink lines of every frame.
    pub kinks: KinkLines,
    /// Frames (the largest frame number of tracks and kinks + 1).
    pub frames: usize,
    /// The calibration used.
    pub calibration: PixelCalibration,
}

/// Most frames a track folder may span: the kink lines are held per frame (a frame number of
/// 10¹¹ asked for 2.4 TB).
pub const MAX_FRAMES: f64 = 1e8;

/// Frame numbers must be whole, ≥ 0 and below [`MAX_FRAMES`]; with `particle`, each
/// (frame, particle) pair at most once (a grain is in one place per frame).
fn check_frames(path: &Path, frame: &[f64], particle: Option<&[f64]>) -> anyhow::Result<()> {
    for (i, &f) in frame.iter().enumerate() {
        if !(f >= 0.0 && f.fract() == 0.0 && f < MAX_FRAMES) {
            bail!(
                "{} line {}: frame = {f}: frames are whole numbers 0 … {MAX_FRAMES:e}",
                path.display(),
                i + 2
            );
        }
    }
    if let Some(p) = particle {
        for (i, &id) in p.iter().enumerate() {
            if !(id >= 0.0 && id.fract() == 0.0) {
                bail!(
                    "{} line {}: particle = {id}: particle ids are whole numbers ≥ 0",
                    path.display(),
                    i + 2
                );
            }
        }
        let mut seen: Vec<(u64, u64, usize)> = (0..frame.len())
            .map(|i| (frame[i] as u64, p[i] as u64, i))
            .collect();
        seen.sort_unstable();
        if let Some(w) = seen
            .windows(2)
            .find(|w| (w[0].0, w[0].1) == (w[1].0, w[1].1))
        {
            bail!(
                "{} lines {} and {}: particle {} appears twice in frame {}: a grain is in one place per frame",
                path.display(),
                w[0].2 + 2,
                w[1].2 + 2,
                w[0].1,
                w[0].0
            );
        }
    }
    Ok(())
}

/// Reads `dir/tracks.csv` and the kink lines (`kinks`, default `dir/kinks.csv`, `frame, kink,
/// y, x` px), calibrated by [`calibration`].
pub fn read(
    dir: &Path,
    kinks: Option<&Path>,
    flags: &CalibrationFlags,
) -> anyhow::Result<TrackDir> {
    let t = read_columns(
        &dir.join("tracks.csv"),
        &["frame", "particle", "x", "y", "size"],
    )?;
    let kink_file: PathBuf = kinks.map_or_else(|| dir.join("kinks.csv"), Path::to_path_buf);
    let k = read_columns(&kink_file, &["frame", "kink", "y", "x"]).with_context(|| {
        format!(
            "{}: the kink lines are needed (kinkseg track writes kinks.csv; or give --kinks)",
            kink_file.display()
        )
    })?;
    check_frames(&dir.join("tracks.csv"), &t[0], Some(&t[1]))?;
    check_frames(&kink_file, &k[0], None)?;
    let mean_size = t[4].iter().sum::<f64>() / t[4].len().max(1) as f64;
    let cal = calibration(dir, flags, mean_size)?;
    let to_m = |px: f64, axis: usize| cal.origin_m[axis] + px * cal.m_per_px;
    let tracks = Track::group((0..t[0].len()).map(|i| {
        (
            t[1][i] as u64,
            t[0][i] as u64,
            to_m(t[2][i], 0),
            to_m(t[3][i], 1),
        )
    }));
    let frames = t[0].iter().chain(&k[0]).fold(0.0f64, |a, &b| a.max(b)) as usize + 1;
    let rows: Vec<(u64, u32, f64, f64)> = (0..k[0].len())
        .map(|i| {
            (
                k[0][i] as u64,
                k[1][i] as u32,
                to_m(k[2][i], 1),
                to_m(k[3][i], 0),
            )
        })
        .collect();
    Ok(TrackDir {
        tracks,
        kinks: KinkLines::from_rows(&rows, frames),
        frames,
        calibration: cal,
    })
}
