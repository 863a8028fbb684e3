//! `drive-check`'s arguments resolved before any sample is read: the sensitivity and its unit,
//! the calibration file, the played file's sidecar and program, and the transfer file that
//! `kinkseg drive --transfer` reads back.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use kinkseg_analysis::drive_check::STANDARD_GRAVITY;
use kinkseg_sim::drive::DphiProgram;
use serde::Deserialize;

use super::{DriveCheckArgs, QuantityArg};

/// A sensitivity in volts per SI unit of its quantity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensitivity {
    /// V per m/s² or V per m.
    pub volts_per_unit: f64,
    /// What it measures.
    pub quantity: QuantityArg,
}

/// Parses `100mV/g`, `10.2 mV/(m/s2)`, `2V/mm`, `50mV/um`.
pub fn parse_sensitivity(text: &str) -> anyhow::Result<Sensitivity> {
    let t: String = text.chars().filter(|c| !c.is_whitespace()).collect();
    let split = t
        .find(|c: char| c.is_ascii_alphabetic() || c == 'µ')
        .with_context(|| {
            format!("--sensitivity {text}: no unit; write e.g. 100mV/g, 10.2mV/(m/s2), 2V/mm")
        })?;
    let (num, unit) = t.split_at(split);
    let value: f64 = num
        .parse()
        .ok()
        .filter(|v: &f64| v.is_finite() && *v > 0.0)
        .with_context(|| format!("--sensitivity {text}: `{num}` is not a number > 0"))?;
    let (volts, per) = unit.split_once('/').with_context(|| {
        format!("--sensitivity {text}: the unit `{unit}` is not V/… (e.g. mV/g)")
    })?;
    let v = match volts {
        "V" => 1.0,
        "mV" => 1e-3,
        _ => bail!("--sensitivity {text}: `{volts}` is not V or mV"),
    };
    let (per_si, quantity) = match per.trim_start_matches('(').trim_end_matches(')') {
        "g" => (STANDARD_GRAVITY, QuantityArg::Acceleration),
        "m/s2" | "m/s^2" | "m/s²" | "ms-2" => (1.0, QuantityArg::Acceleration),
        "m" => (1.0, QuantityArg::Displacement),
        "mm" => (1e-3, QuantityArg::Displacement),
        "um" | "µm" | "micron" => (1e-6, QuantityArg::Displacement),
        other => {
            bail!("--sensitivity {text}: per `{other}` is not an allowed unit (g, m/s2, m, mm, um)")
        }
    };
    Ok(Sensitivity {
        volts_per_unit: value * v / per_si,
        quantity,
    })
}

/// A calibration file.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CalibrationFile {
    pub(super) sensitivity: Option<String>,
    pub(super) full_scale_v: Option<f64>,
    pub(super) quantity: Option<QuantityArg>,
    pub(super) channel: Option<usize>,
}

/// The part of a drive sidecar that the check reads.
#[derive(Debug, Clone, Deserialize)]
pub struct PlayedSidecar {
    /// A (m).
    pub amplitude_m: f64,
    /// f (Hz).
    pub frequency_hz: f64,
    /// r.
    pub sub_ratio: f64,
    /// The Δφ program.
    pub dphi: String,
    /// The file's length (s).
    pub duration_s: f64,
    /// Whole 2T periods of a loop (0: played once).
    pub loop_periods: u64,
    /// `peak` or `volts`.
    pub scaling: String,
    /// V/m at f.
    pub volts_per_m: Option<f64>,
    /// V/m at f/2.
    pub volts_per_m_sub: Option<f64>,
    /// V at full scale.
    pub full_scale_v: Option<f64>,
    /// m of z per full scale (peak scaling).
    pub m_per_full_scale: Option<f64>,
    /// The program's events (s).
    #[serde(default)]
    pub events_s: Vec<f64>,
    /// A constant added to the subharmonic's phase (a correction).
    #[serde(default)]
    pub sub_phase_offset_rad: Option<f64>,
    /// kinkseg's version (a sidecar kinkseg wrote has it).
    pub kinkseg_version: String,
    /// The correction this file was written with.
    #[serde(default)]
    pub transfer: Option<crate::io::drive_files::SidecarTransfer>,
}

/// drive-check.json.

pub(super) struct Setup {
    pub(super) wav: bool,
    pub(super) channel: usize,
    pub(super) quantity: QuantityArg,
    pub(super) sensitivity: Option<Sensitivity>,
    pub(super) full_scale_v: Option<f64>,
    pub(super) from: String,
    pub(super) played: Option<(PathBuf, PlayedSidecar, DphiProgram)>,
    pub(super) freq: f64,
}

pub(super) fn setup(a: &DriveCheckArgs) -> anyhow::Result<Setup> {
    if !a.recording.is_file() {
        bail!("{}: no such file", a.recording.display());
    }
    let ext = a
        .recording
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let wav = match ext.as_deref() {
        Some("wav") => true,
        Some("csv") => false,
        other => bail!(
            "{}: extension {:?}: a recording is a .wav or a .csv",
            a.recording.display(),
            other.unwrap_or("")
        ),
    };
    let cal: CalibrationFile = match &a.calibration {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("{}: cannot read", p.display()))?;
            toml::from_str(&text).with_context(|| {
                format!(
                    "{}: not a calibration file (keys: sensitivity, full_scale_v, quantity, channel)",
                    p.display()
                )
            })?
        }
        None => CalibrationFile::default(),
    };
    let sens_text = a.sensitivity.clone().or(cal.sensitivity.clone());
    let sensitivity = sens_text.as_deref().map(parse_sensitivity).transpose()?;
    let quantity = match (a.quantity.or(cal.quantity), sensitivity) {
        (Some(QuantityArg::Signal), Some(_)) => {
            bail!(
                "--quantity signal takes no --sensitivity: the played signal is read in its own units"
            )
        }
        (Some(q), Some(s)) if q != s.quantity => bail!(
            "--quantity {q:?} but --sensitivity {} is a {:?} sensitivity",
            sens_text.unwrap_or_default(),
            s.quantity
        ),
        (Some(q), _) => q,
        (None, Some(s)) => s.quantity,
        (None, None) => QuantityArg::Acceleration,
    };
    if quantity != QuantityArg::Signal && sensitivity.is_none() {
        bail!(
            "a {} recording needs the sensor's --sensitivity (e.g. 100mV/g for an accelerometer, 2V/mm for a displacement probe) or a --calibration file; for the played signal itself give --quantity signal",
            format!("{quantity:?}").to_lowercase()
        );
    }
    let full_scale_v = a.full_scale_v.or(cal.full_scale_v);
    if let Some(v) = full_scale_v
        && !(v.is_finite() && v > 0.0)
    {
        bail!("--full-scale-v {v}: must be a finite number > 0 (V)");
    }
    if wav && quantity != QuantityArg::Signal && full_scale_v.is_none() {
        bail!(
            "{}: a WAV holds fractions of full scale: give --full-scale-v (the recorder's volts at full scale) or a --calibration file",
            a.recording.display()
        );
    }
    if quantity == QuantityArg::Signal && a.full_scale_v.is_some() {
        bail!("--quantity signal is read in the file's own units: leave out --full-scale-v");
    }
    if !wav && a.channel.is_some() {
        bail!("--channel applies to a WAV; a CSV's column is --column");
    }
    if !wav && a.reference_channel.is_some() {
        bail!("--reference-channel applies to a WAV; a CSV's is --reference-column");
    }
    if wav && a.reference_column.is_some() {
        bail!("--reference-column applies to a CSV; a WAV's is --reference-channel");
    }
    if wav && (a.column.is_some() || a.rate.is_some()) {
        bail!("--column and --rate apply to a CSV; a WAV names its channel (--channel) and rate");
    }
    if let Some(r) = a.rate
        && !(r.is_finite() && r > 0.0)
    {
        bail!("--rate {r}: must be a finite number > 0 (Hz)");
    }
    let played = match &a.played {
        Some(p) => Some(read_played(p)?),
        None => None,
    };
    let freq = match (a.freq, &played) {
        (Some(f), _) => f,
        (None, Some((_, s, _))) => s.frequency_hz,
        (None, None) => bail!(
            "give the drive frequency with --freq (or the played file's sidecar with --played)"
        ),
    };
    if !(freq.is_finite() && freq > 0.0) {
        bail!("--freq {freq}: must be a finite number > 0 (Hz)");
    }
    if let Some((p, s, _)) = &played
        && (s.frequency_hz - freq).abs() > 0.01 * freq
    {
        bail!(
            "--freq {freq} Hz but {} was played at f = {} Hz",
            p.display(),
            s.frequency_hz
        );
    }
    let from = match (&a.sensitivity, &a.calibration) {
        (Some(_), _) => "flags".to_string(),
        (None, Some(p)) => p.display().to_string(),
        (None, None) => "none (the played signal's own units)".to_string(),
    };
    Ok(Setup {
        wav,
        channel: a.channel.or(cal.channel).unwrap_or(1),
        quantity,
        sensitivity,
        full_scale_v,
        from,
        played,
        freq,
    })
}

/// Reads a drive sidecar and its program.
pub(super) fn read_played(p: &Path) -> anyhow::Result<(PathBuf, PlayedSidecar, DphiProgram)> {
    let text = std::fs::read_to_string(p)
        .with_context(|| format!("--played {}: cannot read", p.display()))?;
    let s: PlayedSidecar = toml::from_str(&text).with_context(|| {
        format!(
            "--played {}: not a sidecar of kinkseg drive (the <stem>.toml beside the drive file)",
            p.display()
        )
    })?;
    let dir = p.parent().filter(|d| !d.as_os_str().is_empty());
    let program = DphiProgram::parse(&s.dphi, dir)
        .with_context(|| format!("--played {}: its dphi", p.display()))?;
    Ok((p.to_path_buf(), s, program))
}

/// The played amplitudes (fundamental, subharmonic) in the recording's displacement unit.
pub(super) fn played_amplitudes(
    s: &PlayedSidecar,
    q: QuantityArg,
    column: Option<&str>,
    wav: bool,
) -> anyhow::Result<(f64, f64)> {
    let (a, sub) = (s.amplitude_m, s.amplitude_m * s.sub_ratio);
    Ok(match q {
        QuantityArg::Acceleration | QuantityArg::Displacement => (a, sub),
        QuantityArg::Signal if !wav && column == Some("z_m") => (a, sub),
        QuantityArg::Signal => match (s.scaling.as_str(), wav) {
            ("peak", true) => {
                let m = s
                    .m_per_full_scale
                    .context("the sidecar has no m_per_full_scale")?;
                (a / m, sub / m)
            }
            ("volts", _) => {
                let (v, vs) = (
                    s.volts_per_m.context("the sidecar has no volts_per_m")?,
                    s.volts_per_m_sub.or(s.volts_per_m).unwrap_or(f64::NAN),
                );
                let fs = if wav {
                    s.full_scale_v.context("the sidecar has no full_scale_v")?
                } else {
                    1.0
                };
                (a * v / fs, sub * vs / fs)
            }
            (other, _) => bail!(
                "a signal recording of a CSV column other than z_m needs a drive written in volts (--volts-per-m); this one's scaling is `{other}`"
            ),
        },
    })
}

/// The transfer in a drive-check.json, for `kinkseg drive --transfer`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransferFile {
    /// Gain at f.
    pub gain_f: f64,
    /// Gain at f/2.
    pub gain_sub: f64,
    /// δ (rad).
    pub phase_rad: f64,
    /// The f it was measured at (Hz).
    pub frequency_hz: f64,
}

/// Reads the transfer of a drive-check.json; errors name the file and the missing value.
pub fn read_transfer(path: &Path) -> anyhow::Result<TransferFile> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("--transfer {}: cannot read", path.display()))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("--transfer {}: not JSON", path.display()))?;
    let t = v
        .get("played")
        .and_then(|p| p.get("transfer"))
        .with_context(|| {
            format!(
                "--transfer {}: no played.transfer: a drive-check.json of a check run with --played",
                path.display()
            )
        })?;
    let num = |k: &str| -> anyhow::Result<f64> {
        t.get(k)
            .and_then(serde_json::Value::as_f64)
            .filter(|x| x.is_finite())
            .with_context(|| {
                format!(
                    "--transfer {}: played.transfer.{k} is missing or null (was Δφ measured? see check.no_sub_line)",
                    path.display()
                )
            })
    };
    let tf = TransferFile {
        gain_f: num("gain_f")?,
        gain_sub: num("gain_sub")?,
        phase_rad: num("phase_rad")?,
        frequency_hz: v
            .get("check")
            .and_then(|c| c.get("frequency_hz"))
            .and_then(serde_json::Value::as_f64)
            .with_context(|| format!("--transfer {}: no check.frequency_hz", path.display()))?,
    };
    if !(tf.gain_f > 0.0 && tf.gain_sub > 0.0) {
        bail!(
            "--transfer {}: gains {} at f and {} at f/2 must be > 0",
            path.display(),
            tf.gain_f,
            tf.gain_sub
        );
    }
    Ok(tf)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sensitivities_parse_to_volts_per_si_unit() {
        let s = parse_sensitivity("100mV/g").unwrap();
        assert!((s.volts_per_unit - 0.1 / STANDARD_GRAVITY).abs() < 1e-15);
        assert_eq!(s.quantity, QuantityArg::Acceleration);
        let s = parse_sensitivity("10.2 mV/(m/s2)").unwrap();
        assert!((s.volts_per_unit - 0.0102).abs() < 1e-15);
        let s = parse_sensitivity("2V/mm").unwrap();
        assert!((s.volts_per_unit - 2000.0).abs() < 1e-9);
        assert_eq!(s.quantity, QuantityArg::Displacement);
        for bad in ["100", "100mV", "-1V/g", "1kV/g", "1V/furlong"] {
            assert!(parse_sensitivity(bad).is_err(), "{bad}");
        }
    }
}
