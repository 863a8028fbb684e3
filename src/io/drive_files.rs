//! The drive-file writers: WAV (sound cards, DAQ players), CSV (every vendor's point-list
//! import, pandas), Keysight/Agilent 33500 `.arb` (arbitrary waveform generators), and the
//! `<stem>.toml` sidecar that says what a file holds (docs/file-formats.md). Each writes atomically.

use std::f64::consts::PI;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use kinkseg_sim::drive::PlateDrive;
use serde::Serialize;

use crate::io::atomic::write_atomic;

/// The drive sampled at `rate_hz`: times (s), z and its fundamental part (m),
/// v (m/s), a (m/s²), Δφ (rad) and the subharmonic's phase θ (rad).
#[derive(Debug, Clone, Default)]
pub struct Samples {
    /// Sample rate (Hz).
    pub rate_hz: f64,
    /// Sample instants n / rate (s).
    pub t_s: Vec<f64>,
    /// Plate height z (m), exactly [`PlateDrive::z`].
    pub z_m: Vec<f64>,
    /// Fundamental part A sin(2πft) of z (m); the subharmonic part is z − this.
    pub z_fund_m: Vec<f64>,
    /// Plate velocity (m/s).
    pub v_m_s: Vec<f64>,
    /// Plate acceleration (m/s²).
    pub a_m_s2: Vec<f64>,
    /// Δφ(t) (rad).
    pub dphi_rad: Vec<f64>,
    /// The subharmonic's phase θ = πft + Δφ (rad).
    pub theta_rad: Vec<f64>,
}

impl Samples {
    /// Samples `drive` at n / `rate_hz` for n in 0..`count` (in parallel; each sample is a pure
    /// function of n, so the result does not depend on the thread count).
    pub fn take(drive: &PlateDrive, rate_hz: f64, count: usize) -> Self {
        use rayon::prelude::*;
        let rows: Vec<[f64; 7]> = (0..count)
            .into_par_iter()
            .map(|n| {
                let t = n as f64 / rate_hz;
                let theta = drive.sub_phase(t).phi;
                let fund = drive.amplitude_m * (drive.omega() * t).sin();
                [
                    t,
                    drive.z(t),
                    fund,
                    drive.v(t),
                    drive.a(t),
                    drive.dphi.phi(t),
                    theta,
                ]
            })
            .collect();
        let col = |k: usize| rows.iter().map(|r| r[k]).collect::<Vec<f64>>();
        Self {
            rate_hz,
            t_s: col(0),
            z_m: col(1),
            z_fund_m: col(2),
            v_m_s: col(3),
            a_m_s2: col(4),
            dphi_rad: col(5),
            theta_rad: col(6),
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// z (m) of sample `n`.
    pub fn z(&self, n: usize) -> f64 {
        self.z_m[n]
    }

    /// Largest |z| over the samples (m).
    pub fn peak_z(&self) -> f64 {
        (0..self.len()).map(|n| self.z(n).abs()).fold(0.0, f64::max)
    }
}

/// How z (m) becomes a signal in units of full scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scaling {
    /// Peak |z| at 0.9 of full scale.
    Peak,
    /// Volts: the fundamental at `volts_per_m`, the subharmonic at `volts_per_m_sub` (a shaker
    /// answers differently at f and f/2), and `full_scale_v` volts at full scale.
    Volts {
        /// Volts per metre of the fundamental (V/m).
        volts_per_m: f64,
        /// Volts per metre of the subharmonic (V/m).
        volts_per_m_sub: f64,
        /// Volts at digital full scale (V).
        full_scale_v: f64,
    },
}

/// The fraction of full scale that the peak |z| takes under [`Scaling::Peak`].
pub const PEAK_FRACTION: f64 = 0.9;

/// The signal of channel 1 in units of full scale (−1…1), refusing clipping.
pub fn signal(samples: &Samples, scaling: Scaling) -> anyhow::Result<Vec<f64>> {
    let out: Vec<f64> = match scaling {
        Scaling::Peak => {
            let peak = samples.peak_z();
            if peak == 0.0 {
                bail!(
                    "the wave is zero at all {} sample(s) (from t = 0): nothing to put at full scale; give a longer --duration, a Δφ with z ≠ 0 there, or a fixed scale (--volts-per-m with --full-scale-v)",
                    samples.len()
                );
            }
            (0..samples.len())
                .map(|n| PEAK_FRACTION * samples.z(n) / peak)
                .collect()
        }
        Scaling::Volts {
            volts_per_m,
            volts_per_m_sub,
            full_scale_v,
        } => (0..samples.len())
            .map(|n| {
                (volts_per_m * samples.z_fund_m[n]
                    + volts_per_m_sub * (samples.z_m[n] - samples.z_fund_m[n]))
                    / full_scale_v
            })
            .collect(),
    };
    if let Some((n, s)) = out.iter().enumerate().find(|(_, s)| !s.is_finite()) {
        bail!(
            "the wave is not a number at sample {n} (t = {} s): {s} of full scale (z = {} m); the drive's numbers are out of range (check --freq and the strength)",
            samples.t_s[n],
            samples.z_m[n]
        );
    }
    if let Some((n, s)) = out.iter().enumerate().find(|(_, s)| s.abs() > 1.0) {
        bail!(
            "the signal clips: sample {n} (t = {} s) is {:.4} of full scale (allowed −1…1); lower --volts-per-m or raise --full-scale-v",
            samples.t_s[n],
            s
        );
    }
    Ok(out)
}

/// Level of the sync square wave (fraction of full scale); markers go to full scale.
pub const SYNC_LEVEL: f64 = 0.5;
/// Duration of a marker pulse on the sync channel (s); at least one sample.
pub const MARKER_S: f64 = 1e-3;

/// The sync channel: ±[`SYNC_LEVEL`] by the sign of sin θ (a square wave at f/2 whose rising edge
/// is the subharmonic's phase 0), and full scale for [`MARKER_S`] from each Δφ event.
pub fn sync_channel(samples: &Samples, events_s: &[f64]) -> Vec<f64> {
    let mut out: Vec<f64> = samples
        .theta_rad
        .iter()
        .map(|th| {
            if th.sin() >= 0.0 {
                SYNC_LEVEL
            } else {
                -SYNC_LEVEL
            }
        })
        .collect();
    let width = ((MARKER_S * samples.rate_hz).round() as usize).max(1);
    for &t in events_s {
        let start = (t * samples.rate_hz).ceil() as usize;
        for s in out.iter_mut().skip(start).take(width) {
            *s = 1.0;
        }
    }
    out
}

/// Sample format of a WAV file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum WavFormat {
    /// 32-bit IEEE float.
    Float32,
    /// 16-bit integer PCM.
    Pcm16,
    /// 24-bit integer PCM.
    Pcm24,
}

impl WavFormat {
    /// Bits per sample.
    pub fn bits(self) -> u16 {
        match self {
            Self::Float32 => 32,
            Self::Pcm16 => 16,
            Self::Pcm24 => 24,
        }
    }
}

/// Writes channels (in units of full scale) to a WAV file at an integer rate, atomically.
///
/// A canonical RIFF header (format tag 1 for PCM, 3 with a `fact` chunk for float, no
/// WAVE_FORMAT_EXTENSIBLE) so that sox, Python's `wave` (PCM), scipy and every player read it
/// without warnings.
pub fn write_wav(
    path: &Path,
    rate_hz: u32,
    format: WavFormat,
    channels: &[Vec<f64>],
) -> anyhow::Result<()> {
    let n_ch = channels.len() as u16;
    let frames = channels[0].len() as u32;
    let bytes_per_sample = u32::from(format.bits() / 8);
    let data_len = frames * u32::from(n_ch) * bytes_per_sample;
    let float = format == WavFormat::Float32;
    let fmt_len: u32 = if float { 18 } else { 16 };
    let fact_len: u32 = if float { 12 } else { 0 };
    let riff_len = 4 + (8 + fmt_len) + fact_len + (8 + data_len) + (data_len & 1);
    write_atomic(path, |w| {
        w.write_all(b"RIFF")?;
        w.write_all(&riff_len.to_le_bytes())?;
        w.write_all(b"WAVEfmt ")?;
        w.write_all(&fmt_len.to_le_bytes())?;
        w.write_all(&(if float { 3u16 } else { 1u16 }).to_le_bytes())?;
        w.write_all(&n_ch.to_le_bytes())?;
        w.write_all(&rate_hz.to_le_bytes())?;
        w.write_all(&(rate_hz * u32::from(n_ch) * bytes_per_sample).to_le_bytes())?;
        w.write_all(&((u32::from(n_ch) * bytes_per_sample) as u16).to_le_bytes())?;
        w.write_all(&format.bits().to_le_bytes())?;
        if float {
            w.write_all(&0u16.to_le_bytes())?; // cbSize
            w.write_all(b"fact")?;
            w.write_all(&4u32.to_le_bytes())?;
            w.write_all(&frames.to_le_bytes())?;
        }
        w.write_all(b"data")?;
        w.write_all(&data_len.to_le_bytes())?;
        for n in 0..frames as usize {
            for ch in channels {
                let s = ch[n];
                match format {
                    WavFormat::Float32 => w.write_all(&(s as f32).to_le_bytes())?,
                    WavFormat::Pcm16 => {
                        w.write_all(&((s * f64::from(i16::MAX)).round() as i16).to_le_bytes())?
                    }
                    WavFormat::Pcm24 => {
                        let v = (s * 8_388_607.0).round() as i32;
                        w.write_all(&v.to_le_bytes()[..3])?
                    }
                }
            }
        }
        if data_len & 1 == 1 {
            w.write_all(&[0])?;
        }
        Ok(())
    })
}

/// Writes `t_s,z_m,v_m_s,a_m_s2,dphi_rad` (shortest round-trip decimal of each f64).
pub fn write_csv(path: &Path, samples: &Samples) -> anyhow::Result<()> {
    write_atomic(path, |w| {
        writeln!(w, "t_s,z_m,v_m_s,a_m_s2,dphi_rad")?;
        for n in 0..samples.len() {
            writeln!(
                w,
                "{},{},{},{},{}",
                samples.t_s[n],
                samples.z(n),
                samples.v_m_s[n],
                samples.a_m_s2[n],
                samples.dphi_rad[n]
            )?;
        }
        Ok(())
    })
}

/// Largest magnitude of a `short` data point of a 33500 `.arb` file.
pub const ARB_FULL_SCALE: f64 = 32767.0;

/// Writes the Keysight/Agilent 33500 `.arb` text format: `Data Type:"short"` points in
/// −32767…32767 between `Low Level` and `High Level` volts (±1 V when no volts were given:
/// then set the amplitude at the generator).
pub fn write_arb(
    path: &Path,
    rate_hz: f64,
    signal: &[f64],
    full_scale_v: Option<f64>,
) -> anyhow::Result<()> {
    let level = full_scale_v.unwrap_or(1.0);
    write_atomic(path, |w| {
        writeln!(w, "File Format:1.10")?;
        writeln!(w, "Channel Count:1")?;
        writeln!(w, "Sample Rate:{rate_hz:.6}")?;
        writeln!(w, "High Level:{level:.6}")?;
        writeln!(w, "Low Level:{:.6}", -level)?;
        writeln!(w, "Marker Point:{}", (signal.len() / 2).max(1))?;
        writeln!(w, "Data Type:\"short\"")?;
        writeln!(w, "Filter:\"OFF\"")?;
        writeln!(w, "Data Points:{}", signal.len())?;
        writeln!(w, "Data:")?;
        for s in signal {
            writeln!(w, "{}", (s * ARB_FULL_SCALE).round() as i32)?;
        }
        Ok(())
    })
}

/// The `<stem>.toml` beside each drive file (docs/file-formats.md keys first, then the details of the file).
#[derive(Debug, Clone, Serialize)]
pub struct Sidecar {
    /// Displacement amplitude A of the fundamental (m).
    pub amplitude_m: f64,
    /// Drive frequency f (Hz).
    pub frequency_hz: f64,
    /// a_max / g.
    pub a_max_g: f64,
    /// V_max (m/s).
    pub v_max_m_s: f64,
    /// Subharmonic ratio r.
    pub sub_ratio: f64,
    /// The Δφ program string (rad), after any `--continuous-step` move.
    pub dphi: String,
    /// Sample rate (Hz).
    pub sample_rate_hz: f64,
    /// Number of samples.
    pub samples: u64,
    /// Duration (s) = samples / rate.
    pub duration_s: f64,
    /// Whole 2T periods in the file if it is a seamless loop, else 0.
    pub loop_periods: u64,
    /// The file this describes (its name).
    pub file: String,
    /// `wav`, `csv` or `arb`.
    pub format: String,
    /// `float32`, `pcm16`, `pcm24`, `short` (arb) or `text` (csv).
    pub sample_format: String,
    /// `peak` (|z| peak at 0.9 of full scale) or `volts`.
    pub scaling: String,
    /// Volts per metre of the fundamental (V/m), when scaling is `volts`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub volts_per_m: Option<f64>,
    /// Volts per metre of the subharmonic (V/m), when scaling is `volts`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub volts_per_m_sub: Option<f64>,
    /// Volts at full scale (V), when scaling is `volts`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub full_scale_v: Option<f64>,
    /// Metres of z per unit of full scale in channel 1 (m) under `peak` scaling.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub m_per_full_scale: Option<f64>,
    /// Whether channel 2 holds the f/2 sync square wave with event markers.
    pub sync_channel: bool,
    /// Instants of the Δφ events (s), as marked on the sync channel.
    pub events_s: Vec<f64>,
    /// Where `--continuous-step` took the jump from (s), when it moved one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step_requested_at_s: Option<f64>,
    /// kinkseg's version.
    pub kinkseg_version: String,
    /// The `--plot` PNG written with this file, when it lies beside it (its file name), so
    /// that a rerun with --force may replace it.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub plot: Option<String>,
    /// A constant added to the subharmonic's phase (rad): the correction's −δ, with
    /// `--transfer`.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub sub_phase_offset_rad: Option<f64>,
    /// The correction this file was written with (`--transfer`): what it undoes and the
    /// request before it.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub transfer: Option<SidecarTransfer>,
}

/// The `[transfer]` table of a sidecar written with `kinkseg drive --transfer`.
#[derive(Debug, Clone, Serialize, serde::Deserialize, PartialEq)]
pub struct SidecarTransfer {
    /// The drive-check.json it came from.
    pub file: String,
    /// The shaker's gain at f that the file undoes.
    pub gain_f: f64,
    /// The shaker's gain at f/2.
    pub gain_sub: f64,
    /// The shaker's δ = θ_sub − θ_fund/2 (rad).
    pub phase_rad: f64,
    /// The plate's requested A (m), before the correction.
    pub target_amplitude_m: f64,
    /// The requested r, before the correction.
    pub target_sub_ratio: f64,
    /// The requested Δφ program, before the correction.
    pub target_dphi: String,
}

/// The sidecar's path: `<stem>.toml` beside `out`.
pub fn sidecar_path(out: &Path) -> PathBuf {
    out.with_extension("toml")
}

/// Writes the sidecar atomically.
pub fn write_sidecar(path: &Path, sidecar: &Sidecar) -> anyhow::Result<()> {
    let text = toml::to_string(sidecar).context("serialising the sidecar")?;
    write_atomic(path, |w| Ok(w.write_all(text.as_bytes())?))
}

/// The subharmonic's phase θ (rad) reduced to [0, 2π), for reports.
pub fn wrap_phase(theta: f64) -> f64 {
    theta.rem_euclid(2.0 * PI)
}
