//! `camera.toml`: what a render (or a lab's camera) records about its frames besides the
//! pixels: the frame interval, the drive, the strobe, the layer and the grains (SI;
//! docs/file-formats.md). The tracker copies it beside its tracks, and `analyze TRACKDIR`
//! calibrates by it ([`crate::io::trackdir`]).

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
}
