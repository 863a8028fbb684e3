//! `kinkseg analyze DIR`: a simulation folder ([`sim`]: flow, |u|² profile, zone width, rolls,
//! and the large grains' trapping) or a track folder ([`track`]: trapping of the large grains
//! by the kink). The science is [`crate::analysis`]'s; these read, call and write.

pub mod avalanche;
pub mod sim;
pub mod track;

use std::path::{Path, PathBuf};

use anyhow::bail;
use clap::Args;

use crate::io::trackdir::CalibrationFlags;

/// Arguments of `kinkseg analyze`: a simulation folder or a track folder.
#[derive(Debug, Clone, Args)]
pub struct AnalyzeArgs {
    /// A simulation folder (from `kinkseg simulate`: rolls, |u|² profile, zone width) or a
    /// track folder (from `kinkseg track`: trapping of the large grains by the kink).
    pub dir: PathBuf,
    /// SIMDIR: skip this many strobes at the start (transient after the kink is formed).
    #[arg(long, default_value_t = 0)]
    pub skip: usize,
    /// SIMDIR: measure the flow (u field, |u|² zone, kink drift) only on strobe pairs that end
    /// by this time, s: a held kink before a Δφ program moves it (the trapping of the large
    /// grains still reads the whole run).
    #[arg(long, value_name = "SECONDS")]
    pub flow_until: Option<f64>,
    /// TRACKDIR: metres per pixel (default: camera.toml's m_per_px).
    #[arg(long)]
    pub m_per_px: Option<f64>,
    /// TRACKDIR: time between frames, s (default: camera.toml's).
    #[arg(long)]
    pub frame_interval_s: Option<f64>,
    /// TRACKDIR: drive frequency f, Hz (default: camera.toml's).
    #[arg(long)]
    pub drive_freq_hz: Option<f64>,
    /// TRACKDIR: layer depth, m (default: camera.toml's), for kink speeds per 2T.
    #[arg(long)]
    pub layer_depth_m: Option<f64>,
    /// TRACKDIR: large-grain diameter, m (default: camera.toml's).
    #[arg(long)]
    pub large_diameter_m: Option<f64>,
    /// TRACKDIR: a grain is trapped within this distance of the kink, m (default: two large
    /// diameters, `trapping::DEFAULT_TRAP_DIAMETERS`).
    #[arg(long)]
    pub trap_distance_m: Option<f64>,
    /// TRACKDIR: kink length, m (default: the frame height from camera.toml).
    #[arg(long)]
    pub kink_length_m: Option<f64>,
    /// TRACKDIR: kink lines from this CSV (`frame, kink, y, x` px, e.g. a render's
    /// truth_kinks.csv or hand-marked lines) instead of the tracker's kinks.csv.
    #[arg(long, value_name = "CSV")]
    pub kinks: Option<PathBuf>,
}

impl AnalyzeArgs {
    /// `kinkseg analyze DIR --skip SKIP` with every calibration flag left out (a simulation
    /// folder, or a track folder that carries its camera.toml), for callers inside kinkseg.
    pub fn for_dir(dir: &Path, skip: usize) -> Self {
        Self {
            dir: dir.to_path_buf(),
            skip,
            flow_until: None,
            m_per_px: None,
            frame_interval_s: None,
            drive_freq_hz: None,
            layer_depth_m: None,
            large_diameter_m: None,
            trap_distance_m: None,
            kink_length_m: None,
            kinks: None,
        }
    }

    /// The calibration flags.
    pub fn flags(&self) -> CalibrationFlags {
        CalibrationFlags {
            m_per_px: self.m_per_px,
            frame_interval_s: self.frame_interval_s,
            drive_freq_hz: self.drive_freq_hz,
            layer_depth_m: self.layer_depth_m,
            large_diameter_m: self.large_diameter_m,
            kink_length_m: self.kink_length_m,
        }
    }
}

/// Runs `kinkseg analyze DIR`: a track folder (tracks.csv) or a simulation folder.
pub fn run(args: &AnalyzeArgs) -> anyhow::Result<()> {
    let dir = &args.dir;
    if let Some(u) = args.flow_until
        && !(u.is_finite() && u > 0.0)
    {
        bail!("--flow-until {u}: allowed: a time in s > 0 (the end of the flow's window)");
    }
    if dir.join("tracks.csv").exists() {
        if args.flow_until.is_some() {
            bail!(
                "--flow-until is for a simulation folder; {} is a track folder",
                dir.display()
            );
        }
        return track::run(args);
    }
    if !dir.join("scene.toml").exists() {
        bail!(
            "{}: neither a track folder (tracks.csv from `kinkseg track`) nor a simulation folder (scene.toml from `kinkseg simulate`)",
            dir.display()
        );
    }
    sim::run(dir, args.skip, args.flow_until)
}
