//! `camera.toml`: what a render (or a lab's camera) records about its frames besides the
//! pixels: the frame interval, the drive, the strobe, the layer and the grains (SI;
//! docs/file-formats.md). The tracker copies it beside its tracks, and `analyze TRACKDIR`
//! calibrates by it ([`crate::io::trackdir`]). `kinkseg render` and `kinkseg calibrate` write it
//! through [`CameraToml`], so the keys are one list; `calibrate` adds a `[provenance]` table
//! (one line per value: where it came from) that marks the file as its own ([`owner`]).

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

/// What camera.toml records besides the camera itself.
#[derive(Debug, Clone)]
pub struct CameraMeta {
    /// Time between frames (s).
    pub frame_interval_s: f64,
    /// Drive frequency f (Hz).
    pub drive_frequency_hz: f64,
    /// Phase of the fundamental at exposure (rad).
    pub strobe_phase_rad: f64,
    /// Which period of the f/2 cycle (0/1).
    pub strobe_parity: u8,
    /// Layer depth (m).
    pub layer_depth_m: f64,
    /// Where the frames came from.
    pub source: String,
    /// σ (m).
    pub sigma_m: f64,
    /// Large-grain diameter (m).
    pub large_diameter_m: f64,
    /// The frames are one period of a box periodic in y, drawn with its periodic images.
    pub tiles_y: bool,
}

/// `camera.toml` as written (docs/file-formats.md, in this order); a key that is `None` is
/// left out (a lab that does not know the layer depth yet gives it to `analyze` as a flag).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct CameraToml {
    /// Metres per pixel.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub m_per_px: Option<f64>,
    /// [x0, y0] (m): the point imaged at the centre of pixel (0, 0).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub origin_m: Option<[f64; 2]>,
    /// Time between frames (s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frame_interval_s: Option<f64>,
    /// Drive frequency f (Hz).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub drive_frequency_hz: Option<f64>,
    /// Phase of the fundamental 2πft at exposure (rad).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub strobe_phase_rad: Option<f64>,
    /// Which period of the f/2 cycle the exposures catch (0/1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub strobe_parity: Option<u8>,
    /// Layer depth (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub layer_depth_m: Option<f64>,
    /// `dem:SIMDIR`, `kinematic:SCENE` or `lab:FRAMES`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// Frame width (px).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub width_px: Option<usize>,
    /// Frame height (px).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub height_px: Option<usize>,
    /// Number of frames.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frames: Option<usize>,
    /// Small-grain diameter σ (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_m: Option<f64>,
    /// Large-grain diameter (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub large_diameter_m: Option<f64>,
    /// Bits per pixel of the frames' container (8 or 16).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bits: Option<u32>,
    /// `true`: the frames are one period of a box periodic in y drawn with its periodic images
    /// (a grain across the top edge shows at the bottom too), so they tile in y and `track`
    /// locates them wrapped; written by `render SIMDIR` since 2026-12-24.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tiles_y: Option<bool>,
    /// Where each value came from (`kinkseg calibrate`): key → a sentence, plus
    /// `written_by`, `kinkseg_version`, `created`, `command`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub provenance: Option<BTreeMap<String, String>>,
}

/// `[provenance] written_by` of a camera.toml that `kinkseg calibrate` wrote.
pub const CALIBRATE_MARK: &str = "kinkseg calibrate";

/// Who wrote a camera.toml.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Owner {
    /// No file there.
    Absent,
    /// An earlier `kinkseg calibrate` (its `[provenance]` says so).
    Calibrate,
    /// Someone else: why it is not calibrate's (for the refusal).
    Other(String),
}

/// Who wrote the camera.toml at `path`: `calibrate` marks its own in `[provenance]`; a file
/// listed in its folder's kinkseg manifest belongs to the command named there (a render's
/// ground truth); anything else is the user's.
pub fn owner(path: &Path) -> Owner {
    let Ok(meta) = std::fs::symlink_metadata(path) else {
        return Owner::Absent;
    };
    if !meta.is_file() {
        return Owner::Other("it is not a plain file".into());
    }
    let table: Option<toml::Table> = std::fs::read_to_string(path)
        .ok()
        .and_then(|t| toml::from_str(&t).ok());
    let mark = table
        .as_ref()
        .and_then(|t| t.get("provenance"))
        .and_then(|p| p.get("written_by"))
        .and_then(|w| w.as_str());
    if mark == Some(CALIBRATE_MARK) {
        return Owner::Calibrate;
    }
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    if let Ok(Some(m)) = crate::io::outdir::Manifest::read(dir)
        && m.files.contains(&name)
    {
        return Owner::Other(format!(
            "it was written by `kinkseg {}` (listed in {})",
            m.command,
            dir.join(crate::io::outdir::MANIFEST).display()
        ));
    }
    match table {
        None => Owner::Other("it is not a TOML file kinkseg wrote".into()),
        Some(t) => match t.get("source").and_then(|s| s.as_str()) {
            Some(s) if s.starts_with("dem:") || s.starts_with("kinematic:") => {
                Owner::Other(format!("it describes a render (source = \"{s}\")"))
            }
            _ => Owner::Other(format!(
                "it has no [provenance] written_by = \"{CALIBRATE_MARK}\": written by hand or by another tool"
            )),
        },
    }
}
