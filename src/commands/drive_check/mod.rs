//! `kinkseg drive-check RECORDING`: what the shaker did. A recording of the plate (an
//! accelerometer or a displacement probe through a DAQ or a sound card, or the played signal
//! itself) read into SI ([`crate::io::recording`]), checked by
//! [`kinkseg_analysis::drive_check`], and, given the sidecar of the file that was played
//! (`--played FILE.toml`), held against it: the shaker's transfer at f and f/2, the requested
//! against the delivered Δφ(t), and the correction that `kinkseg drive --transfer` applies.
//!
//! Writes `drive-check.json` (every number), `windows.csv` (one row a window), `dphi.csv`
//! (played against delivered, with `--played`) and `dphi.png` into `--out`.
//!
//! | module | job |
//! |---|---|
//! | [`input`] | the arguments resolved: sensitivity, calibration file, the played sidecar, `--transfer`'s file |
//! | [`output`] | drive-check.json, the CSVs and the printed summary |

mod input;
mod output;

pub use input::{PlayedSidecar, Sensitivity, TransferFile, parse_sensitivity, read_transfer};
use input::{played_amplitudes, setup};
use output::{
    CalibrationOut, PlayedOut, Report, TargetOut, check_out, print_summary, write_dphi,
    write_windows,
};

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use kinkseg_analysis::drive_check::transfer::{self, Played};
use kinkseg_analysis::drive_check::{CheckParams, Quantity, Recording, check};
use kinkseg_sim::drive::DphiProgram;
use serde::Deserialize;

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
            let fs = if s.wav {
                s.full_scale_v.unwrap_or(f64::NAN)
            } else {
                1.0
            };
            let k = fs / sens.volts_per_unit;
            (
                ch.values.iter().map(|v| v * k).collect(),
                if q == QuantityArg::Acceleration {
                    "V/(m/s2)"
                } else {
                    "V/m"
                },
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
                    let tp = DphiProgram::parse(
                        &t.target_dphi,
                        path.parent().filter(|d| !d.as_os_str().is_empty()),
                    )?;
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
            unit: if unit == "signal" {
                "full scale".into()
            } else {
                unit.into()
            },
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
    print_summary(
        a,
        &c,
        phases.as_ref(),
        played.as_ref().map(|p| &p.0),
        &notes,
    );
    Ok(())
}
