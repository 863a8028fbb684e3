//! The strobe's phase and parity from a sync recording (docs/calibration.md, "Strobe"): the
//! recording and the trigger times read, the drive's Δφ(t) undone (from the `kinkseg drive`
//! sidecar), and [`crate::analysis::lab_calibration::sync`] asked where the exposures fall.

use std::f64::consts::TAU;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use kinkseg_sim::drive::DphiProgram;

use super::checks::{SyncPlan, Triggers};
use crate::analysis::lab_calibration::sync::{self, Times};
use crate::io::sync_recording;

/// The drive sidecar's keys that `calibrate` uses (`<stem>.toml` beside a `kinkseg drive` file).
#[derive(Debug, Clone)]
pub struct Sidecar {
    /// The file.
    pub path: PathBuf,
    /// f (Hz).
    pub frequency_hz: f64,
    /// The Δφ program string.
    pub dphi: String,
    /// Instants of the Δφ events, as marked on the sync channel (s, drive time).
    pub events_s: Vec<f64>,
    /// Length of the drive file (s).
    pub duration_s: f64,
    /// Whole 2T periods of a loop (0: not a loop).
    pub loop_periods: u64,
}

/// Reads a drive sidecar, refusing a file that is not one.
pub fn read_sidecar(path: &Path) -> anyhow::Result<Sidecar> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let t: toml::Table = toml::from_str(&text)
        .with_context(|| format!("--drive-sidecar {}: not TOML", path.display()))?;
    if !t.contains_key("kinkseg_version") || !t.contains_key("dphi") {
        bail!(
            "--drive-sidecar {}: not the sidecar of a `kinkseg drive` file (no kinkseg_version, dphi)",
            path.display()
        );
    }
    let num = |k: &str| -> anyhow::Result<f64> {
        t.get(k)
            .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
            .filter(|v| v.is_finite())
            .with_context(|| format!("--drive-sidecar {}: `{k}` is not a number", path.display()))
    };
    let events_s = t
        .get("events_s")
        .and_then(|v| v.as_array())
        .map(|a| {
            a.iter()
                .filter_map(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
                .collect()
        })
        .unwrap_or_default();
    Ok(Sidecar {
        path: path.to_path_buf(),
        frequency_hz: num("frequency_hz")?,
        dphi: t
            .get("dphi")
            .and_then(|v| v.as_str())
            .unwrap_or("const:0")
            .to_string(),
        events_s,
        duration_s: num("duration_s")?,
        loop_periods: num("loop_periods").unwrap_or(0.0) as u64,
    })
}

/// The strobe measured, with its provenance.
#[derive(Debug, Clone)]
pub struct Found {
    /// Phase of the fundamental at exposure (rad).
    pub phase_rad: f64,
    /// Which period of the f/2 cycle.
    pub parity: u8,
    /// Provenance of the phase.
    pub why_phase: String,
    /// Provenance of the parity.
    pub why_parity: String,
    /// f estimated from the sync square wave (Hz), when Δφ is constant.
    pub sync_frequency_hz: Option<f64>,
    /// Median time between triggers (s).
    pub trigger_interval_s: Option<f64>,
    /// Triggers found.
    pub triggers: usize,
    /// Things to say.
    pub warnings: Vec<String>,
}

/// Δφ at each trigger (rad) and the words for the provenance.
fn dphi_at(
    sidecar: Option<(&Sidecar, &DphiProgram)>,
    plan: &SyncPlan,
    markers_s: &[f64],
    t: &[f64],
) -> anyhow::Result<(Vec<f64>, String)> {
    let Some((s, program)) = sidecar else {
        return Ok((
            vec![0.0; t.len()],
            "Δφ taken as 0 (no --drive-sidecar): right for a drive with Δφ = 0; with Δφ ≠ 0 give the drive's sidecar".into(),
        ));
    };
    if let DphiProgram::Const { phi_rad } = *program {
        return Ok((
            vec![phi_rad; t.len()],
            format!(
                "Δφ = {phi_rad} rad undone (`{}` from {})",
                s.dphi,
                s.path.display()
            ),
        ));
    }
    // Δφ varies: place the drive's t = 0 in the recording, by the flag or the markers.
    let start = match plan.drive_start_s {
        Some(t0) => t0,
        None => {
            let (Some(&m0), Some(&e0)) = (markers_s.first(), s.events_s.first()) else {
                bail!(
                    "--drive-sidecar {}: Δφ varies (`{}`), and the sync recording has no marker pulse to place the drive's t = 0 in it: give --drive-start-s S (when the drive file started, in the recording's time)",
                    s.path.display(),
                    s.dphi
                );
            };
            let t0 = m0 - e0;
            let n = s.events_s.len();
            for (k, &m) in markers_s.iter().enumerate() {
                let expect = if s.loop_periods > 0 {
                    t0 + s.events_s[k % n] + (k / n) as f64 * s.duration_s
                } else if k < n {
                    t0 + s.events_s[k]
                } else {
                    bail!(
                        "--sync {}: {} marker pulses, the drive file has {n} Δφ event(s): the recording does not match {}; give --drive-start-s S",
                        plan.path.display(),
                        markers_s.len(),
                        s.path.display()
                    );
                };
                if (m - expect).abs() > 2e-3 {
                    bail!(
                        "--sync {}: marker {k} at {m} s, where the drive's events (from the first marker at {m0} s) put it at {expect} s: the recording may have started after the drive's first Δφ event; give --drive-start-s S",
                        plan.path.display()
                    );
                }
            }
            t0
        }
    };
    let wrap = |x: f64| {
        if s.loop_periods > 0 {
            x.rem_euclid(s.duration_s)
        } else {
            x
        }
    };
    Ok((
        t.iter().map(|&tk| program.phi(wrap(tk - start))).collect(),
        format!(
            "Δφ(t) = `{}` from {} undone, its t = 0 at {start} s of the recording ({})",
            s.dphi,
            s.path.display(),
            if plan.drive_start_s.is_some() {
                "--drive-start-s"
            } else {
                "from the first marker pulse"
            }
        ),
    ))
}

/// Reads the sync recording and the triggers and measures the strobe; `freq_hz` the drive's
/// f when known (checked against the square wave while Δφ is constant).
pub fn measure(
    plan: &SyncPlan,
    sidecar: Option<&Sidecar>,
    freq_hz: Option<f64>,
) -> anyhow::Result<Found> {
    let program = sidecar
        .map(|s| {
            let base = s.path.parent().filter(|d| !d.as_os_str().is_empty());
            DphiProgram::parse(&s.dphi, base)
                .with_context(|| format!("--drive-sidecar {}: its dphi", s.path.display()))
        })
        .transpose()?;
    let mut wanted: Vec<&str> = vec![plan.sync_channel.as_str()];
    if let Triggers::Channel(c) = &plan.triggers {
        wanted.push(c.as_str());
    }
    let rec = sync_recording::read(&plan.path, &wanted)
        .with_context(|| format!("--sync {}", plan.path.display()))?;
    let times = match rec.rate_hz {
        Some(r) => Times::Uniform {
            rate_hz: r,
            start_s: 0.0,
        },
        None => Times::Listed(&rec.t_s),
    };
    let wave = sync::read_sync(&rec.channels[0], &times).map_err(|e| {
        // kinkseg drive's own WAV holds z on channel 1 and the sync on channel 2.
        let hint = if rec.rate_hz.is_some() && rec.file_channels > 1 && rec.names[0] == "1" {
            " (kinkseg drive --sync writes the sync square wave on channel 2 of its WAV; give --sync-channel)"
        } else {
            ""
        };
        anyhow::anyhow!(
            "--sync {} channel {}: {e}{hint}",
            plan.path.display(),
            rec.names[0]
        )
    })?;
    let edge = if plan.rising { "rising" } else { "falling" };
    let (t, trigger_words, width_s) = match &plan.triggers {
        Triggers::Channel(_) => {
            let p = sync::pulses(&rec.channels[1], &times, plan.rising).map_err(|e| {
                anyhow::anyhow!(
                    "--sync {} trigger channel {}: {e}",
                    plan.path.display(),
                    rec.names[1]
                )
            })?;
            (
                p.times_s,
                format!(
                    "the {edge} edges of channel {} of {}",
                    rec.names[1],
                    plan.path.display()
                ),
                p.width_s,
            )
        }
        Triggers::Log(path) => {
            let c = crate::io::columns::read_columns(path, &["t_s"])
                .with_context(|| format!("--trigger-log {}", path.display()))?;
            if c[0].is_empty() {
                bail!("--trigger-log {}: no trigger times", path.display());
            }
            (
                c[0].clone(),
                format!("the trigger times of {} (--trigger-log)", path.display()),
                None,
            )
        }
    };
    let (first, last) = (wave.edges[0].t_s, wave.edges[wave.edges.len() - 1].t_s);
    let outside: Vec<usize> = (0..t.len())
        .filter(|&k| !(t[k] >= first && t[k] <= last))
        .collect();
    if let Some(&k) = outside.first() {
        bail!(
            "{} of the {} trigger times lie outside the sync recording's square wave ({first:.6} … {last:.6} s of {}): the first is trigger {k} at {} s; the trigger times must be in the sync recording's time base, within it",
            outside.len(),
            t.len(),
            plan.path.display(),
            t[k]
        );
    }
    let mut theta = Vec::with_capacity(t.len());
    for (k, &tk) in t.iter().enumerate() {
        theta
            .push(wave.theta_at(tk).map_err(|e| {
                anyhow::anyhow!("--sync {}: trigger {k}: {e}", plan.path.display())
            })?);
    }
    let constant = program
        .as_ref()
        .is_none_or(|p| matches!(p, DphiProgram::Const { .. }));
    let sync_f = 2.0 * wave.sub_frequency_hz();
    if let Some(f) = freq_hz.filter(|_| constant) {
        let rel = (sync_f - f).abs() / f;
        if rel > 0.02 {
            bail!(
                "--sync {} channel {}: the square wave runs at {:.4} Hz = f/2 for f = {sync_f:.4} Hz, and the drive's f is {f} Hz ({:.1} % apart): is this the sync of this drive?",
                plan.path.display(),
                rec.names[0],
                sync_f / 2.0,
                rel * 100.0
            );
        }
    }
    let (dphi, dphi_words) = dphi_at(sidecar.zip(program.as_ref()), plan, &wave.markers_s, &t)?;
    let psi: Vec<f64> = theta
        .iter()
        .zip(&dphi)
        .map(|(q, d)| (q - d).rem_euclid(TAU))
        .collect();
    let s = sync::strobe(&psi, &t)
        .map_err(|e| anyhow::anyhow!("--sync {}: {e}", plan.path.display()))?;
    let f_for_width = freq_hz.unwrap_or(sync_f);
    let width_words = width_s.map_or(String::new(), |w| {
        format!(
            "; the pulses are {:.3} ms wide ({:.1}° of the fundamental): the phase is that of their {edge} edges",
            w * 1e3,
            (w * f_for_width * 360.0)
        )
    });
    let mut warnings = Vec::new();
    // spread_rad is of the fundamental's phase 2ψ; the margin is in ψ.
    if s.margin_rad < (1.5 * s.spread_rad).max(2f64.to_radians()) {
        warnings.push(format!(
            "the exposures sit {:.1}° of the f/2 phase from the boundary between the two periods (spread {:.1}°): the parity is a near thing; strobe a little later or earlier",
            s.margin_rad.to_degrees(),
            (s.spread_rad / 2.0).to_degrees()
        ));
    }
    if sidecar.is_none() {
        warnings.push(
            "no --drive-sidecar: Δφ taken as 0 when placing the exposures (right only for a drive with Δφ = 0)".into(),
        );
    }
    let mut gaps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    gaps.sort_by(f64::total_cmp);
    let trigger_interval_s = gaps.get(gaps.len() / 2).copied();
    if let (Some(w), Some(gap)) = (width_s, trigger_interval_s)
        && w > 0.5 * gap
    {
        warnings.push(format!(
            "the trigger pulses are {:.3} ms wide, over half their {:.3} ms spacing: is the output active-{}? then give --trigger-edge {}",
            w * 1e3,
            gap * 1e3,
            if plan.rising { "low" } else { "high" },
            if plan.rising { "falling" } else { "rising" }
        ));
    }
    Ok(Found {
        phase_rad: s.phase_rad,
        parity: s.parity,
        why_phase: format!(
            "{} exposure(s) ({trigger_words}) placed in the f/2 sync square wave of channel {} of {}, {} edges timed: phase = 2ψ with ψ = θ − Δφ = πft; {dphi_words}; spread {:.2}° (circular s.d.){width_words}",
            s.count,
            rec.names[0],
            rec.description,
            wave.edges.len(),
            s.spread_rad.to_degrees()
        ),
        why_parity: format!(
            "period {} of the f/2 cycle: the exposures' πft (mod 2π) = {:.2}°, in [{}) ({:.1}° from the nearer boundary){}",
            s.parity,
            s.psi_rad.to_degrees(),
            if s.parity == 0 {
                "0°, 180°"
            } else {
                "180°, 360°"
            },
            s.margin_rad.to_degrees(),
            if s.minority > 0 {
                format!("; {} exposure(s) in the other period left out", s.minority)
            } else {
                String::new()
            }
        ),
        sync_frequency_hz: constant.then_some(sync_f),
        trigger_interval_s,
        triggers: t.len(),
        warnings,
    })
}
