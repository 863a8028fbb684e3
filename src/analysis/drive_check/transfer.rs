//! The recording held against the drive that was played: where in the recording the file
//! started, the shaker's transfer at f and f/2 (gain, and the phase of the f/2 term against
//! half the fundamental's, the only phase that moves Δφ), the requested against the delivered
//! Δφ(t), and the pre-compensation that undoes the transfer.
//!
//! **Alignment.** The file's time t′ = t − τ (τ the recording's time at the file's start; for a
//! loop, t′ is taken modulo the loop). τ maximises |Σ_k exp 2i(ψ_k − Δφ(t′_k))| over the live
//! windows with a measured ψ, the doubled angle because ψ is defined modulo π
//! ([`super`]); a grid of a quarter hop with Δφ at the windows' centres, then a tenth of that
//! over a window's length about the best, with Δφ averaged over each window as the fit
//! averages it. A live stretch's first and last window and a half are left out (a shaker
//! rings up from rest). For a modulated Δφ, τ includes the shaker's group delay at f/2: the
//! delivered modulation is the played one that much later. A constant program fixes no τ: it is then taken from the signal's onset (or 0 for a loop) and said so.
//!
//! **Transfer.** Gains are the delivered lines over the played ones (the file's A and rA, in
//! the recording's unit after calibration). The phase δ = θ_sub − θ_fund/2 of the shaker's
//! transfer θ is arg Σ exp 2i(ψ − Δφ) / 2, in (−π/2, π/2]: modulo π, as Δφ is.
//!
//! **Correction.** Played with A/G_f, r·G_f/G_sub and Δφ − δ, the plate receives A, r, Δφ.

use std::f64::consts::PI;

use serde::Serialize;

use super::{DriveCheck, MAX_PSI_ERR_RAD, median, wrap};

/// The drive that was played, as its sidecar describes it.
pub struct Played<'a> {
    /// The fundamental's amplitude in the file, in the recording's displacement unit (m, or
    /// the signal's unit).
    pub fundamental: f64,
    /// The subharmonic's amplitude in the file, same unit.
    pub sub: f64,
    /// The file's Δφ(t′) (rad), t′ the file's time (s).
    pub dphi: &'a dyn Fn(f64) -> f64,
    /// The file's length (s).
    pub duration_s: f64,
    /// Whether the file is a seamless loop (played over and over).
    pub looped: bool,
    /// The program's events (file time, s): a step's start, a sine's periods, a table's knots.
    pub events_s: &'a [f64],
}

/// Where the file started in the recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Alignment {
    /// τ: the recording's time of the file's start (s).
    pub offset_s: f64,
    /// How τ was found: `"program"` (the Δφ program's shape), `"onset"` (a constant program:
    /// the signal's onset) or `"loop"` (a constant program played as a loop: τ = 0, any τ fits).
    pub by: String,
    /// |mean exp 2i(ψ − Δφ)| at τ: 1 for a perfect match.
    pub coherence: f64,
}

/// The shaker's transfer at f and f/2.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Transfer {
    /// Delivered / played fundamental.
    pub gain_f: f64,
    /// Delivered / played subharmonic.
    pub gain_sub: f64,
    /// δ = θ_sub − θ_fund/2 (rad, (−π/2, π/2]): the delivered Δφ is the played Δφ + δ.
    pub phase_rad: f64,
    /// δ's standard error from the windows' scatter (rad).
    pub phase_err_rad: f64,
}

/// What `kinkseg drive --transfer` applies to a request to undo a [`Transfer`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Correction {
    /// Multiply A by this (1/G_f).
    pub amplitude_factor: f64,
    /// Multiply r by this (G_f/G_sub).
    pub sub_ratio_factor: f64,
    /// Add this to Δφ (−δ, rad).
    pub phase_offset_rad: f64,
}

impl Transfer {
    /// The pre-compensation that undoes this transfer.
    pub fn correction(&self) -> Correction {
        Correction {
            amplitude_factor: 1.0 / self.gain_f,
            sub_ratio_factor: self.gain_f / self.gain_sub,
            phase_offset_rad: -self.phase_rad,
        }
    }
}

/// One window, requested against delivered.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DphiRow {
    /// Recording time of the window's centre (s).
    pub t_s: f64,
    /// The file's time there (s).
    pub t_file_s: f64,
    /// The file's Δφ, averaged over the window as the fit averages it (rad).
    pub played_rad: f64,
    /// The delivered Δφ (rad), on the branch nearest to played + δ.
    pub delivered_rad: f64,
    /// delivered − played − δ, wrapped (rad).
    pub error_rad: f64,
    /// Within a window's length of an event, or of the start or end of a file played once (the
    /// fit mixes both sides there, and a shaker rings up from rest).
    pub near_event: bool,
}

/// The recording against the played drive.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Where the file started.
    pub alignment: Alignment,
    /// The shaker's transfer (`phase_rad` NaN without a measured Δφ).
    pub transfer: Transfer,
    /// Every live window inside the file: played against delivered Δφ.
    pub rows: Vec<DphiRow>,
    /// RMS of `error_rad` over the rows away from events (rad).
    pub tracking_rms_rad: f64,
    /// Largest |error_rad| away from events (rad).
    pub tracking_max_rad: f64,
}

/// Why the comparison cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CompareError {
    /// The played amplitudes are not positive.
    #[error(
        "the played file's fundamental {fundamental} and subharmonic {sub} (r·A) must both be > 0: a drive with r = 0 has no f/2 term to measure a transfer at"
    )]
    BadPlayed {
        /// Played fundamental.
        fundamental: f64,
        /// Played subharmonic.
        sub: f64,
    },
    /// Nothing live overlaps the file.
    #[error(
        "no window of the recording with the drive on falls inside the played file ({duration_s} s) at any start offset"
    )]
    NoOverlap {
        /// The file's length (s).
        duration_s: f64,
    },
}

/// Sub-samples of Δφ per window when averaging the played program over a window.
const SUB: usize = 16;

fn file_time(t: f64, tau: f64, p: &Played) -> Option<f64> {
    let tf = t - tau;
    if p.looped {
        Some(tf.rem_euclid(p.duration_s))
    } else if (0.0..=p.duration_s).contains(&tf) {
        Some(tf)
    } else {
        None
    }
}

/// The played Δφ averaged over a window centred at file time `tf` as the fit sees it: the arg
/// of the mean of exp iΔφ.
fn window_mean(p: &Played, tf: f64, window_s: f64) -> f64 {
    let (mut c, mut s) = (0.0, 0.0);
    for k in 0..SUB {
        let t = tf + window_s * ((k as f64 + 0.5) / SUB as f64 - 0.5);
        let t = if p.looped {
            t.rem_euclid(p.duration_s)
        } else {
            t.clamp(0.0, p.duration_s)
        };
        let (sn, cs) = (p.dphi)(t).sin_cos();
        c += cs;
        s += sn;
    }
    s.atan2(c)
}

/// Σ exp 2i(ψ − Δφ(t′)) and the count at offset τ, with Δφ taken at the window's centre
/// (`window_s` = 0) or averaged over the window as the fit averages it.
fn score(usable: &[(f64, f64)], tau: f64, p: &Played, window_s: f64) -> (f64, f64, usize) {
    let (mut c, mut s, mut n) = (0.0, 0.0, 0);
    for &(t, psi) in usable {
        if let Some(tf) = file_time(t, tau, p) {
            let played = if window_s > 0.0 {
                window_mean(p, tf, window_s)
            } else {
                (p.dphi)(tf)
            };
            let (sn, cs) = (2.0 * (psi - played)).sin_cos();
            c += cs;
            s += sn;
            n += 1;
        }
    }
    (c, s, n)
}

/// Whether Δφ is constant over the file (within 1 µrad).
fn constant_program(p: &Played) -> bool {
    let first = (p.dphi)(0.0);
    (0..=400).all(|k| ((p.dphi)(p.duration_s * k as f64 / 400.0) - first).abs() < 1e-6)
}

/// Holds the check against the played drive.
pub fn compare(check: &DriveCheck, p: &Played) -> Result<Comparison, CompareError> {
    if !(p.fundamental.is_finite() && p.fundamental > 0.0 && p.sub.is_finite() && p.sub > 0.0) {
        return Err(CompareError::BadPlayed {
            fundamental: p.fundamental,
            sub: p.sub,
        });
    }
    let measured = check.no_sub_line.is_none();
    // A live stretch's first and last window and a half are left out of the alignment: a
    // shaker rings up from rest and down at the end (a smooth program's broad peak would
    // follow their stray phases by tens of ms).
    let mut bounds = std::collections::BTreeMap::<usize, (f64, f64)>::new();
    for w in check.windows.iter().filter(|w| w.live) {
        let b = bounds.entry(w.segment).or_insert((w.t_s, w.t_s));
        b.0 = b.0.min(w.t_s);
        b.1 = b.1.max(w.t_s);
    }
    let settled = |w: &super::Window| {
        let (a, b) = bounds[&w.segment];
        w.t_s >= a + 1.5 * check.window_s && w.t_s <= b - 1.5 * check.window_s
    };
    let usable: Vec<(f64, f64)> = check
        .windows
        .iter()
        .filter(|w| w.live && w.psi_err_rad <= MAX_PSI_ERR_RAD && settled(w))
        .map(|w| (w.t_s, w.psi_rad))
        .collect();
    let live: Vec<f64> = check
        .windows
        .iter()
        .filter(|w| w.live)
        .map(|w| w.t_s)
        .collect();
    let first_live = live.first().copied().unwrap_or(0.0);
    let onset = (first_live - 0.5 * check.window_s).max(0.0);
    let alignment = if !measured || constant_program(p) {
        let (offset_s, by) = if p.looped {
            (0.0, "loop")
        } else {
            (onset, "onset")
        };
        let (c, s, n) = score(&usable, offset_s, p, check.window_s);
        Alignment {
            offset_s,
            by: by.into(),
            coherence: if n > 0 {
                c.hypot(s) / n as f64
            } else {
                f64::NAN
            },
        }
    } else {
        // The sum, not the mean: an offset that leaves live windows outside the file scores
        // fewer terms (a mean would reward leaving out the start-up transient).
        let (lo, hi) = if p.looped {
            (0.0, p.duration_s)
        } else {
            (
                -p.duration_s + check.window_s,
                check.duration_s - check.window_s,
            )
        };
        let mut best = (f64::NEG_INFINITY, onset, 0usize);
        let search = |lo: f64, hi: f64, step: f64, window_s: f64, best: &mut (f64, f64, usize)| {
            let n = ((hi - lo) / step).ceil().max(0.0) as usize;
            for k in 0..=n {
                let tau = lo + k as f64 * step;
                let (c, s, cnt) = score(&usable, tau, p, window_s);
                if cnt > 0 && c.hypot(s) > best.0 {
                    *best = (c.hypot(s), tau, cnt);
                }
            }
        };
        let step = 0.25 * check.hop_s;
        search(lo, hi, step, 0.0, &mut best);
        if !best.0.is_finite() {
            return Err(CompareError::NoOverlap {
                duration_s: p.duration_s,
            });
        }
        // The window-centre Δφ makes a plateau a window wide about a step (each window that
        // holds the step is half wrong either way); the window-averaged Δφ has a sharp peak.
        let centre = best.1;
        best.0 = f64::NEG_INFINITY;
        search(
            centre - check.window_s,
            centre + check.window_s,
            0.1 * step,
            check.window_s,
            &mut best,
        );
        Alignment {
            offset_s: best.1,
            by: "program".into(),
            coherence: best.0 / best.2.max(1) as f64,
        }
    };
    let tau = alignment.offset_s;
    // Played Δφ per window, averaged as the fit averages it.
    let mut rows_src = Vec::new();
    for w in check.windows.iter().filter(|w| w.live) {
        if let Some(tf) = file_time(w.t_s, tau, p) {
            // The file's start and end are events too (a shaker rings up from rest).
            let edge = !p.looped && (tf < check.window_s || tf > p.duration_s - check.window_s);
            let near_event = edge
                || p.events_s.iter().any(|&e| {
                    let d = if p.looped {
                        let d = (tf - e).rem_euclid(p.duration_s);
                        d.min(p.duration_s - d)
                    } else {
                        (tf - e).abs()
                    };
                    d < check.window_s
                });
            rows_src.push((w, tf, window_mean(p, tf, check.window_s), near_event));
        }
    }
    let gain_f = median(rows_src.iter().map(|(w, ..)| w.fundamental.amplitude)) / p.fundamental;
    let gain_sub = median(rows_src.iter().map(|(w, ..)| w.sub.amplitude)) / p.sub;
    // δ from the windows away from events.
    let (mut c, mut s, mut n) = (0.0, 0.0, 0usize);
    for (w, _, played, near) in &rows_src {
        if !near && w.psi_err_rad <= MAX_PSI_ERR_RAD {
            let (sn, cs) = (2.0 * (w.psi_rad - played)).sin_cos();
            c += cs;
            s += sn;
            n += 1;
        }
    }
    let delta = if measured && n > 0 {
        half_angle(s.atan2(c))
    } else {
        f64::NAN
    };
    // The branch (0 or π) of each live stretch, nearest to played + δ.
    let mut branch = std::collections::BTreeMap::<usize, (f64, f64)>::new();
    for (w, _, played, near) in &rows_src {
        if !near && w.psi_err_rad <= MAX_PSI_ERR_RAD && delta.is_finite() {
            let (sn, cs) = (w.psi_rad - played - delta).sin_cos();
            let e = branch.entry(w.segment).or_insert((0.0, 0.0));
            e.0 += cs;
            e.1 += sn;
        }
    }
    let mut rows = Vec::with_capacity(rows_src.len());
    let mut errs = Vec::new();
    for (w, tf, played, near) in &rows_src {
        let b = match branch.get(&w.segment) {
            Some(&(c, _)) if c < 0.0 => PI,
            _ => 0.0,
        };
        let (delivered, error) = if delta.is_finite() && w.psi_err_rad <= MAX_PSI_ERR_RAD {
            let e = wrap(w.psi_rad + b - played - delta);
            (played + delta + e, e)
        } else {
            (f64::NAN, f64::NAN)
        };
        if !near && error.is_finite() {
            errs.push(error);
        }
        rows.push(DphiRow {
            t_s: w.t_s,
            t_file_s: *tf,
            played_rad: *played,
            delivered_rad: delivered,
            error_rad: error,
            near_event: *near,
        });
    }
    let phase_err = if errs.len() > 1 {
        let m = errs.iter().sum::<f64>() / errs.len() as f64;
        (errs.iter().map(|e| (e - m).powi(2)).sum::<f64>() / (errs.len() - 1) as f64).sqrt()
            / (errs.len() as f64).sqrt()
    } else {
        f64::NAN
    };
    let rms = if errs.is_empty() {
        f64::NAN
    } else {
        (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt()
    };
    Ok(Comparison {
        alignment,
        transfer: Transfer {
            gain_f,
            gain_sub,
            phase_rad: delta,
            phase_err_rad: phase_err,
        },
        rows,
        tracking_rms_rad: rms,
        tracking_max_rad: errs.iter().fold(f64::NAN, |m, e| m.max(e.abs())),
    })
}

/// Half of an angle in (−π, π], in (−π/2, π/2].
fn half_angle(a: f64) -> f64 {
    0.5 * wrap(a)
}

/// The delivered Δφ against a target program (the request before a correction): each row's
/// delivered − target, modulo π into (−π/2, π/2] (the branch of a corrected drive is its
/// correction's), and the RMS and largest of those away from events.
pub fn against_target(cmp: &Comparison, target: &dyn Fn(f64) -> f64) -> (Vec<f64>, f64, f64) {
    let errs: Vec<f64> = cmp
        .rows
        .iter()
        .map(|r| half_angle(2.0 * (r.delivered_rad - target(r.t_file_s))))
        .collect();
    let away: Vec<f64> = cmp
        .rows
        .iter()
        .zip(&errs)
        .filter(|(r, e)| !r.near_event && e.is_finite())
        .map(|(_, e)| *e)
        .collect();
    let rms = if away.is_empty() {
        f64::NAN
    } else {
        (away.iter().map(|e| e * e).sum::<f64>() / away.len() as f64).sqrt()
    };
    let max = away.iter().fold(f64::NAN, |m, e| m.max(e.abs()));
    (errs, rms, max)
}
