//! `kinkseg drive-check RECORDING`: what the shaker did. A recording of the plate (an
//! accelerometer or a displacement probe through a DAQ or a sound card, or the played signal
//! itself) read into SI ([`crate::io::recording`]), checked by
//! [`kinkseg_analysis::drive_check`], and, given the sidecar of the file that was played
//! (`--played FILE.toml`), held against it: the shaker's transfer at f and f/2, the requested
//! against the delivered Δφ(t), and the correction that `kinkseg drive --transfer` applies.
//!
//! Writes `drive-check.json` (every number), `windows.csv` (one row a window), `dphi.csv`
//! (played against delivered, with `--played`) and `dphi.png` into `--out`.

use std::f64::consts::PI;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use kinkseg_analysis::drive_check::transfer::{self, Comparison, Correction, Played};
use kinkseg_analysis::drive_check::{
    CheckParams, DriveCheck, Quantity, Recording, STANDARD_GRAVITY, check,
};
use kinkseg_sim::drive::DphiProgram;
use serde::{Deserialize, Serialize};

use crate::io::atomic::write_atomic;
use crate::io::outdir::{Existing, OutputDir};
use crate::io::recording::{Channel, read_csv, read_wav};

/// Arguments of `kinkseg drive-check` (SI units).
#[derive(Debug, Clone, Args)]
pub struct DriveCheckArgs {
    /// The recording: a WAV (any PCM width or float) or a CSV (a `t_s` column and a value
    /// column, or --rate).
    pub recording: PathBuf,
    /// Drive frequency f (Hz); default: the played file's (--played).
    #[arg(long, value_name = "HZ")]
    pub freq: Option<f64>,
    /// What the recording measures (default: from the --sensitivity unit, else acceleration).
    #[arg(long, value_enum)]
    pub quantity: Option<QuantityArg>,
    /// The sensor's sensitivity with its unit: `100mV/g`, `10.2mV/(m/s2)` (accelerometer),
    /// `2V/mm`, `50mV/um` (displacement probe).
    #[arg(long, value_name = "VALUE/UNIT")]
    pub sensitivity: Option<String>,
    /// Volts at the recorder's digital full scale (a WAV holds fractions of full scale).
    #[arg(long, value_name = "V")]
    pub full_scale_v: Option<f64>,
    /// A calibration file (TOML: `sensitivity`, `full_scale_v`, `quantity`, `channel`); flags
    /// given beside it take precedence.
    #[arg(long, value_name = "FILE.toml")]
    pub calibration: Option<PathBuf>,
    /// WAV channel (1-based; default 1).
    #[arg(long)]
    pub channel: Option<usize>,
    /// CSV value column (default: the only one besides `t_s`).
    #[arg(long)]
    pub column: Option<String>,
    /// A WAV channel that recorded the played signal beside the plate (1-based): gives the
    /// shaker's own phases at f and at f/2.
    #[arg(long, value_name = "N")]
    pub reference_channel: Option<usize>,
    /// The CSV column that recorded the played signal beside the plate.
    #[arg(long, value_name = "NAME")]
    pub reference_column: Option<String>,
    /// Sample rate of a CSV without a `t_s` column (Hz).
    #[arg(long, value_name = "HZ")]
    pub rate: Option<f64>,
    /// The sidecar `<stem>.toml` of the drive file that was played: gives the transfer and the
    /// requested against the delivered Δφ(t).
    #[arg(long, value_name = "FILE.toml")]
    pub played: Option<PathBuf>,
    /// Analysis window in periods of 2T (the Δφ(t) time resolution against its noise).
    #[arg(long, default_value_t = 4)]
    pub window_periods: usize,
    /// Hop between windows in periods of 2T.
    #[arg(long, default_value_t = 1)]
    pub hop_periods: usize,
    /// Check a recording with clipped samples anyway (its lines are then distorted).
    #[arg(long)]
    pub allow_clipped: bool,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace an earlier drive-check's output in --out.
    #[arg(long)]
    pub force: bool,
}

/// `--quantity`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum QuantityArg {
    /// The plate's acceleration (an accelerometer).
    Acceleration,
    /// The plate's displacement (a displacement probe, a laser vibrometer's displacement).
    Displacement,
    /// The played signal itself (the amplifier's input or monitor, or the drive file).
    Signal,
}

impl QuantityArg {
    fn quantity(self) -> Quantity {
        match self {
            Self::Acceleration => Quantity::Acceleration,
            Self::Displacement => Quantity::Displacement,
            Self::Signal => Quantity::Signal,
        }
    }
}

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
        other => bail!(
            "--sensitivity {text}: per `{other}` is not an allowed unit (g, m/s2, m, mm, um)"
        ),
    };
    Ok(Sensitivity {
        volts_per_unit: value * v / per_si,
        quantity,
    })
}

/// A calibration file.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct CalibrationFile {
    sensitivity: Option<String>,
    full_scale_v: Option<f64>,
    quantity: Option<QuantityArg>,
    channel: Option<usize>,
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
#[derive(Debug, Serialize)]
struct Report<'a> {
    kinkseg_version: &'static str,
    recording: String,
    read: String,
    quantity: Quantity,
    calibration: CalibrationOut,
    clipped_samples: usize,
    check: CheckOut<'a>,
    /// θ_f and θ_sub against a reference channel of the played signal.
    phases: Option<kinkseg_analysis::drive_check::AbsolutePhases>,
    played: Option<PlayedOut>,
    notes: Vec<String>,
}

#[derive(Debug, Serialize)]
struct CalibrationOut {
    /// V per SI unit (NaN for a signal).
    volts_per_unit: f64,
    /// The unit: `V/(m/s2)`, `V/m`, or `full scale` for a signal.
    unit: String,
    full_scale_v: f64,
    from: String,
}

#[derive(Debug, Serialize)]
struct CheckOut<'a> {
    frequency_hz_nominal: f64,
    frequency_hz: f64,
    frequency_offset_ppm: f64,
    duration_s: f64,
    rate_hz: f64,
    window_s: f64,
    hop_s: f64,
    windows: usize,
    live_windows: usize,
    amplitude: f64,
    amplitude_unit: &'static str,
    a_max_m_s2: f64,
    gamma: f64,
    sub_ratio: f64,
    sub_ratio_recorded: f64,
    sub_ratio_recorded_note: &'static str,
    peak_abs: f64,
    offset: f64,
    distortion: &'a kinkseg_analysis::drive_check::Distortion,
    psi_noise_rad: f64,
    no_sub_line: &'a Option<String>,
    dphi_modulo: &'static str,
}

#[derive(Debug, Clone, Serialize)]
struct PlayedOut {
    sidecar: String,
    dphi: String,
    sub_phase_offset_rad: f64,
    amplitude_m: f64,
    sub_ratio: f64,
    alignment: transfer::Alignment,
    transfer: transfer::Transfer,
    delivered_sub_ratio_over_played: f64,
    tracking_rms_rad: f64,
    tracking_max_rad: f64,
    correction: Correction,
    target: Option<TargetOut>,
}

#[derive(Debug, Clone, Serialize)]
struct TargetOut {
    amplitude_m: f64,
    sub_ratio: f64,
    dphi: String,
    delivered_amplitude_over_target: f64,
    delivered_sub_ratio_over_target: f64,
    dphi_rms_rad: f64,
    dphi_max_rad: f64,
}

/// What the command resolved before reading the samples.
struct Setup {
    wav: bool,
    channel: usize,
    quantity: QuantityArg,
    sensitivity: Option<Sensitivity>,
    full_scale_v: Option<f64>,
    from: String,
    played: Option<(PathBuf, PlayedSidecar, DphiProgram)>,
    freq: f64,
}

fn setup(a: &DriveCheckArgs) -> anyhow::Result<Setup> {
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
            let text =
                std::fs::read_to_string(p).with_context(|| format!("{}: cannot read", p.display()))?;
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
            bail!("--quantity signal takes no --sensitivity: the played signal is read in its own units")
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
        (None, None) => bail!("give the drive frequency with --freq (or the played file's sidecar with --played)"),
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
fn read_played(p: &Path) -> anyhow::Result<(PathBuf, PlayedSidecar, DphiProgram)> {
    let text = std::fs::read_to_string(p).with_context(|| format!("--played {}: cannot read", p.display()))?;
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
fn played_amplitudes(s: &PlayedSidecar, q: QuantityArg, column: Option<&str>, wav: bool) -> anyhow::Result<(f64, f64)> {
    let (a, sub) = (s.amplitude_m, s.amplitude_m * s.sub_ratio);
    Ok(match q {
        QuantityArg::Acceleration | QuantityArg::Displacement => (a, sub),
        QuantityArg::Signal if !wav && column == Some("z_m") => (a, sub),
        QuantityArg::Signal => match (s.scaling.as_str(), wav) {
            ("peak", true) => {
                let m = s.m_per_full_scale.context("the sidecar has no m_per_full_scale")?;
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

/// Runs `kinkseg drive-check`.
pub fn run(a: &DriveCheckArgs) -> anyhow::Result<()> {
    let s = setup(a)?;
    crate::io::outdir::refuse_input_inside(&a.recording, &a.out)?;
    let ch: Channel = if s.wav {
        read_wav(&a.recording, s.channel)?
    } else {
        read_csv(&a.recording, a.column.as_deref(), a.rate)?
    };
    if ch.clipped > 0 && !a.allow_clipped {
        bail!(
            "{}: {} samples are clipped (runs at full scale): the lines are distorted; lower the recorder's gain and record again, or give --allow-clipped",
            a.recording.display(),
            ch.clipped
        );
    }
    // To SI.
    let (values, unit, vpu, fsv): (Vec<f64>, &str, f64, f64) = match (s.quantity, s.sensitivity) {
        (QuantityArg::Signal, _) => (ch.values.clone(), "signal", f64::NAN, f64::NAN),
        (q, Some(sens)) => {
            let fs = if s.wav { s.full_scale_v.unwrap_or(f64::NAN) } else { 1.0 };
            let k = fs / sens.volts_per_unit;
            (
                ch.values.iter().map(|v| v * k).collect(),
                if q == QuantityArg::Acceleration { "V/(m/s2)" } else { "V/m" },
                sens.volts_per_unit,
                fs,
            )
        }
        (_, None) => unreachable!("setup requires a sensitivity"),
    };
    let rec = Recording {
        rate_hz: ch.rate_hz,
        values: &values,
        quantity: s.quantity.quantity(),
    };
    let params = CheckParams {
        frequency_hz: s.freq,
        window_periods: a.window_periods,
        hop_periods: a.hop_periods,
    };
    let c = check(&rec, &params).with_context(|| format!("{}", a.recording.display()))?;
    let phases = match (&a.reference_channel, &a.reference_column) {
        (None, None) => None,
        (rc, rcol) => {
            let r = match rc {
                Some(n) => read_wav(&a.recording, *n)?,
                None => read_csv(&a.recording, rcol.as_deref(), a.rate)?,
            };
            let rrec = Recording {
                rate_hz: r.rate_hz,
                values: &r.values,
                quantity: Quantity::Signal,
            };
            let rc = kinkseg_analysis::drive_check::check_at(&rrec, &params, c.frequency_hz)
                .with_context(|| format!("{}: the reference", a.recording.display()))?;
            Some(kinkseg_analysis::drive_check::absolute_phases(&c, &rc))
        }
    };
    let mut notes = Vec::new();
    if ch.clipped > 0 {
        notes.push(format!("{} samples clipped (--allow-clipped)", ch.clipped));
    }
    let played = match &s.played {
        Some((path, side, program)) => {
            let (fund, sub) = played_amplitudes(side, s.quantity, a.column.as_deref(), s.wav)?;
            let off = side.sub_phase_offset_rad.unwrap_or(0.0);
            let dphi = |t: f64| program.phi(t) + off;
            let p = Played {
                fundamental: fund,
                sub,
                dphi: &dphi,
                duration_s: side.duration_s,
                looped: side.loop_periods > 0,
                events_s: &side.events_s,
            };
            let cmp = transfer::compare(&c, &p)?;
            if cmp.alignment.by == "onset" {
                notes.push("a constant Δφ fixes no start offset: the file's start is taken at the signal's onset".into());
            }
            let target = match &side.transfer {
                Some(t) => {
                    let tp = DphiProgram::parse(&t.target_dphi, path.parent().filter(|d| !d.as_os_str().is_empty()))?;
                    let (_, rms, max) = transfer::against_target(&cmp, &|tf| tp.phi(tf));
                    Some(TargetOut {
                        amplitude_m: t.target_amplitude_m,
                        sub_ratio: t.target_sub_ratio,
                        dphi: t.target_dphi.clone(),
                        delivered_amplitude_over_target: c.amplitude
                            / (t.target_amplitude_m * fund / side.amplitude_m),
                        delivered_sub_ratio_over_target: c.sub_ratio / t.target_sub_ratio,
                        dphi_rms_rad: rms,
                        dphi_max_rad: max,
                    })
                }
                None => None,
            };
            Some((
                PlayedOut {
                    sidecar: path.display().to_string(),
                    dphi: side.dphi.clone(),
                    sub_phase_offset_rad: off,
                    amplitude_m: side.amplitude_m,
                    sub_ratio: side.sub_ratio,
                    alignment: cmp.alignment.clone(),
                    transfer: cmp.transfer,
                    delivered_sub_ratio_over_played: cmp.transfer.gain_sub / cmp.transfer.gain_f,
                    tracking_rms_rad: cmp.tracking_rms_rad,
                    tracking_max_rad: cmp.tracking_max_rad,
                    correction: cmp.transfer.correction(),
                    target,
                },
                cmp,
                program.clone(),
                off,
            ))
        }
        None => None,
    };
    let mut od = OutputDir::claim(&a.out, "drive-check", Existing::RefuseUnlessForced, a.force)?;
    let report = Report {
        kinkseg_version: env!("CARGO_PKG_VERSION"),
        recording: a.recording.display().to_string(),
        read: ch.description.clone(),
        quantity: c.quantity,
        calibration: CalibrationOut {
            volts_per_unit: vpu,
            unit: if unit == "signal" { "full scale".into() } else { unit.into() },
            full_scale_v: fsv,
            from: s.from.clone(),
        },
        clipped_samples: ch.clipped,
        check: check_out(&c),
        phases,
        played: played.as_ref().map(|p| p.0.clone()),
        notes: notes.clone(),
    };
    let json = serde_json::to_string_pretty(&report).context("serialising drive-check.json")?;
    let path = od.file("drive-check.json")?;
    write_atomic(&path, |w| Ok(w.write_all(json.as_bytes())?))?;
    write_windows(&od.file("windows.csv")?, &c)?;
    if let Some((_, cmp, _, _)) = &played {
        write_dphi(&od.file("dphi.csv")?, cmp)?;
    }
    let png = od.file("dphi.png")?;
    crate::report::drive_check::plot(&png, &c, played.as_ref().map(|p| &p.1))?;
    print_summary(a, &c, phases.as_ref(), played.as_ref().map(|p| &p.0), &notes);
    Ok(())
}

fn check_out(c: &DriveCheck) -> CheckOut<'_> {
    CheckOut {
        frequency_hz_nominal: c.frequency_hz_nominal,
        frequency_hz: c.frequency_hz,
        frequency_offset_ppm: c.frequency_offset_ppm,
        duration_s: c.duration_s,
        rate_hz: c.rate_hz,
        window_s: c.window_s,
        hop_s: c.hop_s,
        windows: c.windows.len(),
        live_windows: c.live_windows,
        amplitude: c.amplitude,
        amplitude_unit: match c.quantity {
            Quantity::Signal => "signal",
            _ => "m",
        },
        a_max_m_s2: c.a_max_m_s2,
        gamma: c.gamma,
        sub_ratio: c.sub_ratio,
        sub_ratio_recorded: c.sub_ratio_recorded,
        sub_ratio_recorded_note: "in acceleration the f/2 line is r/4 of the f line: (πf)² against (2πf)²",
        peak_abs: c.peak_abs,
        offset: c.offset,
        distortion: &c.distortion,
        psi_noise_rad: c.psi_noise_rad,
        no_sub_line: &c.no_sub_line,
        dphi_modulo: "Δφ is defined modulo π by the plate's motion alone (Δφ + π is the same drive one period T later); within a recording it is followed continuously",
    }
}

fn csv_num(v: f64) -> String {
    if v.is_finite() { format!("{v}") } else { String::new() }
}

fn write_windows(path: &Path, c: &DriveCheck) -> anyhow::Result<()> {
    write_atomic(path, |w| {
        writeln!(
            w,
            "t_s,live,fundamental_amplitude,fundamental_phase_rad,sub_amplitude,sub_phase_rad,sub_ratio,psi_rad,psi_err_rad,h2,h3,h3_2,residual_rms"
        )?;
        for x in &c.windows {
            writeln!(
                w,
                "{},{},{},{},{},{},{},{},{},{},{},{},{}",
                x.t_s,
                u8::from(x.live),
                csv_num(x.fundamental.amplitude),
                csv_num(x.fundamental.phase_rad),
                csv_num(x.sub.amplitude),
                csv_num(x.sub.phase_rad),
                csv_num(x.sub.amplitude / x.fundamental.amplitude),
                csv_num(x.psi_rad),
                csv_num(x.psi_err_rad),
                csv_num(x.harmonics[0]),
                csv_num(x.harmonics[1]),
                csv_num(x.harmonics[2]),
                csv_num(x.residual_rms)
            )?;
        }
        Ok(())
    })
}

fn write_dphi(path: &Path, cmp: &Comparison) -> anyhow::Result<()> {
    write_atomic(path, |w| {
        writeln!(w, "t_s,t_file_s,played_rad,delivered_rad,error_rad,near_event")?;
        for r in &cmp.rows {
            writeln!(
                w,
                "{},{},{},{},{},{}",
                r.t_s,
                r.t_file_s,
                csv_num(r.played_rad),
                csv_num(r.delivered_rad),
                csv_num(r.error_rad),
                u8::from(r.near_event)
            )?;
        }
        Ok(())
    })
}

fn deg(r: f64) -> f64 {
    r * 180.0 / PI
}

fn print_summary(
    a: &DriveCheckArgs,
    c: &DriveCheck,
    phases: Option<&kinkseg_analysis::drive_check::AbsolutePhases>,
    p: Option<&PlayedOut>,
    notes: &[String],
) {
    println!("drive-check {}", a.recording.display());
    println!(
        "  f = {:.5} Hz ({:+.1} ppm from {} Hz), {:.2} s, {} of {} windows live ({:.3} s a window)",
        c.frequency_hz,
        c.frequency_offset_ppm,
        c.frequency_hz_nominal,
        c.duration_s,
        c.live_windows,
        c.windows.len(),
        c.window_s
    );
    if c.quantity == Quantity::Signal {
        println!("  fundamental {:.4e} (signal units), r = {:.5}", c.amplitude, c.sub_ratio);
    } else {
        println!(
            "  Γ = {:.4} (a_max {:.4} m/s², A = {:.4e} m), r = {:.5} (the f/2 line is {:.3e} of the f line in {:?}), offset {:.3e}",
            c.gamma,
            c.a_max_m_s2,
            c.amplitude,
            c.sub_ratio,
            c.sub_ratio_recorded,
            c.quantity,
            c.offset
        );
    }
    println!(
        "  distortion: 2f {:.2e}, 3f {:.2e}, 3f/2 {:.2e}, THD {:.2e}; Δφ noise {:.3} rad a window",
        c.distortion.h2, c.distortion.h3, c.distortion.h3_2, c.distortion.thd, c.psi_noise_rad
    );
    if let Some(why) = &c.no_sub_line {
        println!("  {why}");
    }
    if let Some(ph) = phases {
        println!(
            "  against the reference: θ_f = {:.4} ± {:.4} rad, θ_sub = {:.4} ± {:.4} rad (the plate's displacement against the played signal, {} windows)",
            ph.phase_f_rad, ph.phase_f_err_rad, ph.phase_sub_rad, ph.phase_sub_err_rad, ph.windows
        );
    }

    if let Some(p) = p {
        println!(
            "  played {} (Δφ {}): starts at {:.4} s of the recording (by {}, coherence {:.3})",
            p.sidecar, p.dphi, p.alignment.offset_s, p.alignment.by, p.alignment.coherence
        );
        println!(
            "  transfer: gain {:.4} at f, {:.4} at f/2, Δφ shifted by δ = {:.4} ± {:.4} rad ({:.2}°, modulo 180°); Δφ tracking RMS {:.4} rad away from events",
            p.transfer.gain_f,
            p.transfer.gain_sub,
            p.transfer.phase_rad,
            p.transfer.phase_err_rad,
            deg(p.transfer.phase_rad),
            p.tracking_rms_rad
        );
        println!(
            "  correction (kinkseg drive --transfer {}): A × {:.4}, r × {:.4}, Δφ {:+.4} rad",
            a.out.join("drive-check.json").display(),
            p.correction.amplitude_factor,
            p.correction.sub_ratio_factor,
            p.correction.phase_offset_rad
        );
        if let Some(t) = &p.target {
            println!(
                "  against the request before correction: A × {:.4}, r × {:.4}, Δφ RMS {:.4} rad (max {:.4}) away from events",
                t.delivered_amplitude_over_target,
                t.delivered_sub_ratio_over_target,
                t.dphi_rms_rad,
                t.dphi_max_rad
            );
        }
    }
    for n in notes {
        println!("  note: {n}");
    }
    println!("  wrote {}", a.out.display());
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
