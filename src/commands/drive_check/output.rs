//! `drive-check`'s outputs: drive-check.json, windows.csv, dphi.csv and the summary it prints.

use std::f64::consts::PI;
use std::io::Write as _;
use std::path::Path;

use kinkseg_analysis::drive_check::transfer::{self, Comparison, Correction};
use kinkseg_analysis::drive_check::{DriveCheck, Quantity};
use serde::Serialize;

use super::DriveCheckArgs;
use crate::io::atomic::write_atomic;

#[derive(Debug, Serialize)]
pub(super) struct Report<'a> {
    pub(super) kinkseg_version: &'static str,
    pub(super) recording: String,
    pub(super) read: String,
    pub(super) quantity: Quantity,
    pub(super) calibration: CalibrationOut,
    pub(super) clipped_samples: usize,
    pub(super) check: CheckOut<'a>,
    /// θ_f and θ_sub against a reference channel of the played signal.
    pub(super) phases: Option<kinkseg_analysis::drive_check::AbsolutePhases>,
    pub(super) played: Option<PlayedOut>,
    pub(super) notes: Vec<String>,
}

#[derive(Debug, Serialize)]
pub(super) struct CalibrationOut {
    /// V per SI unit (NaN for a signal).
    pub(super) volts_per_unit: f64,
    /// The unit: `V/(m/s2)`, `V/m`, or `full scale` for a signal.
    pub(super) unit: String,
    pub(super) full_scale_v: f64,
    pub(super) from: String,
}

#[derive(Debug, Serialize)]
pub(super) struct CheckOut<'a> {
    pub(super) frequency_hz_nominal: f64,
    pub(super) frequency_hz: f64,
    pub(super) frequency_offset_ppm: f64,
    pub(super) duration_s: f64,
    pub(super) rate_hz: f64,
    pub(super) window_s: f64,
    pub(super) hop_s: f64,
    pub(super) windows: usize,
    pub(super) live_windows: usize,
    pub(super) amplitude: f64,
    pub(super) amplitude_unit: &'static str,
    pub(super) a_max_m_s2: f64,
    pub(super) gamma: f64,
    pub(super) sub_ratio: f64,
    pub(super) sub_ratio_recorded: f64,
    pub(super) sub_ratio_recorded_note: &'static str,
    pub(super) peak_abs: f64,
    pub(super) offset: f64,
    pub(super) distortion: &'a kinkseg_analysis::drive_check::Distortion,
    pub(super) psi_noise_rad: f64,
    pub(super) no_sub_line: &'a Option<String>,
    pub(super) dphi_modulo: &'static str,
}

#[derive(Debug, Clone, Serialize)]
pub(super) struct PlayedOut {
    pub(super) sidecar: String,
    pub(super) dphi: String,
    pub(super) sub_phase_offset_rad: f64,
    pub(super) amplitude_m: f64,
    pub(super) sub_ratio: f64,
    pub(super) alignment: transfer::Alignment,
    pub(super) transfer: transfer::Transfer,
    pub(super) delivered_sub_ratio_over_played: f64,
    pub(super) tracking_rms_rad: f64,
    pub(super) tracking_max_rad: f64,
    pub(super) correction: Correction,
    pub(super) target: Option<TargetOut>,
}

#[derive(Debug, Clone, Serialize)]
pub(super) struct TargetOut {
    pub(super) amplitude_m: f64,
    pub(super) sub_ratio: f64,
    pub(super) dphi: String,
    pub(super) delivered_amplitude_over_target: f64,
    pub(super) delivered_sub_ratio_over_target: f64,
    pub(super) dphi_rms_rad: f64,
    pub(super) dphi_max_rad: f64,
}

/// What the command resolved before reading the samples.

pub(super) fn check_out(c: &DriveCheck) -> CheckOut<'_> {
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

pub(super) fn csv_num(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

pub(super) fn write_windows(path: &Path, c: &DriveCheck) -> anyhow::Result<()> {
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

pub(super) fn write_dphi(path: &Path, cmp: &Comparison) -> anyhow::Result<()> {
    write_atomic(path, |w| {
        writeln!(
            w,
            "t_s,t_file_s,played_rad,delivered_rad,error_rad,near_event"
        )?;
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

pub(super) fn deg(r: f64) -> f64 {
    r * 180.0 / PI
}

pub(super) fn print_summary(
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
        println!(
            "  fundamental {:.4e} (signal units), r = {:.5}",
            c.amplitude, c.sub_ratio
        );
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
