//! What the shaker did, read from a recording of the plate: an accelerometer, a displacement
//! probe, or the amplifier's monitor (the played signal). The delivered a_max (Γ), subharmonic
//! ratio r and Δφ(t), the harmonic distortion, and, given the drive that was played
//! ([`transfer`]), the shaker's transfer at f and f/2 and the pre-compensation that makes the
//! delivered drive the requested one.
//!
//! **Method.** Sliding windows of a whole number of 2T periods (T = 1/f), each fitted by least
//! squares with an offset and lines at f/2, f, 3f/2, 2f and 3f ([`lines`]), on the recording's
//! own time axis so that every window's phases share one origin. The drive frequency is then
//! measured from the slope of the fundamental's phase across windows (a generator's and a
//! recorder's clocks differ by tens of ppm, which moves the fundamental's phase by radians over a
//! minute) and the windows are fitted again at the measured f.
//!
//! **Conventions.** A line is x = amplitude·sin(2πνt + phase). Amplitudes and phases are
//! reported for the plate's *displacement*: an acceleration line becomes a displacement line of
//! amplitude a/ω² and phase + π (a = −ω²z); a `Signal` (the played waveform itself, which is z
//! scaled to volts) is taken as it is. The delivered Δφ is ψ = φ_sub − φ_fund/2, the invariant of
//! a shift of the time origin (docs/drive.md, "Which phase is physical"). It is defined **modulo
//! π** by the plate's motion alone: the drive with Δφ + π is the drive with Δφ shifted by one
//! period T. Within a recording, ψ is followed continuously (the fundamental's phase unwrapped
//! window to window), so a step of π shows; the branch of the whole record is 0 or π, chosen
//! against the requested program when one is given ([`transfer`]).
//!
//! In acceleration the subharmonic's line is r/4 of the fundamental's ((πf)² against (2πf)²):
//! r = 0.01 is a 0.25 % line, so the noise that a window's fit leaves sets the Δφ resolution
//! ([`Window::psi_err_rad`], the least-squares phase error s·√(2/N)/amplitude for white noise of
//! RMS s over N samples).

pub mod lines;
pub mod transfer;

#[cfg(test)]
mod tests;

use std::f64::consts::PI;

use lines::{Line, fit_window};
use serde::Serialize;

/// Standard gravity (m/s²), the `g` of Γ.
pub const STANDARD_GRAVITY: f64 = 9.806_65;

/// What the recording measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Quantity {
    /// The plate's acceleration (m/s²).
    Acceleration,
    /// The plate's displacement (m).
    Displacement,
    /// The played signal (the drive file's own units, or volts): a waveform proportional to
    /// the requested displacement, so its f and f/2 lines are taken as displacement lines.
    Signal,
}

/// A recording: one channel, uniformly sampled, in the quantity's unit.
#[derive(Debug, Clone, Copy)]
pub struct Recording<'a> {
    /// Sample rate (Hz).
    pub rate_hz: f64,
    /// The samples (m/s², m, or the signal's unit).
    pub values: &'a [f64],
    /// What they measure.
    pub quantity: Quantity,
}

/// The analysis settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckParams {
    /// The nominal drive frequency f (Hz).
    pub frequency_hz: f64,
    /// Window length in 2T periods: the Δφ(t) resolution in time against its noise.
    pub window_periods: usize,
    /// Hop between windows in 2T periods.
    pub hop_periods: usize,
}

impl CheckParams {
    /// The defaults: 4 periods of 2T a window (8T: 0.13 s at 60 Hz), one 2T a hop.
    pub fn new(frequency_hz: f64) -> Self {
        Self {
            frequency_hz,
            window_periods: 4,
            hop_periods: 1,
        }
    }
}

/// The lines' order in a window's fit: f/2, f, 3f/2, 2f, 3f (multiples of f/2).
const LINE_MULTIPLES: [f64; 5] = [1.0, 2.0, 3.0, 4.0, 6.0];

/// One window of the recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Window {
    /// The window's centre on the recording's time axis (s).
    pub t_s: f64,
    /// The fundamental, as a displacement line (m; signal units for a `Signal`).
    pub fundamental: LineOut,
    /// The subharmonic, as a displacement line.
    pub sub: LineOut,
    /// The delivered Δφ, ψ = φ_sub − φ_fund/2 (rad, (−π, π]), with the fundamental's phase
    /// followed from window to window.
    pub psi_rad: f64,
    /// Its least-squares standard error (rad).
    pub psi_err_rad: f64,
    /// 2f, 3f and 3f/2 relative to f, in the recorded quantity.
    pub harmonics: [f64; 3],
    /// RMS of the fit's residual (the recorded quantity's unit).
    pub residual_rms: f64,
    /// Whether the drive is on in this window (its fundamental at least a fifth of the
    /// recording's typical one).
    pub live: bool,
    /// The contiguous stretch of live windows this one belongs to (its ψ branch is that
    /// stretch's); `usize::MAX` when not live.
    pub segment: usize,
}

/// A line in a report: amplitude and phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LineOut {
    /// Amplitude.
    pub amplitude: f64,
    /// Phase (rad).
    pub phase_rad: f64,
}

/// Harmonic distortion of the recording, relative to the fundamental, in the recorded quantity
/// (an accelerometer weighs a harmonic n by n² against a displacement probe).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Distortion {
    /// The 2f line / the f line.
    pub h2: f64,
    /// The 3f line / the f line.
    pub h3: f64,
    /// The 3f/2 line / the f line (the subharmonic's own distortion).
    pub h3_2: f64,
    /// √(h2² + h3²).
    pub thd: f64,
}

/// The whole check of a recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DriveCheck {
    /// The quantity recorded.
    pub quantity: Quantity,
    /// Sample rate (Hz).
    pub rate_hz: f64,
    /// Duration of the recording (s).
    pub duration_s: f64,
    /// The nominal f (Hz).
    pub frequency_hz_nominal: f64,
    /// The measured f (Hz).
    pub frequency_hz: f64,
    /// (measured − nominal)/nominal, in ppm.
    pub frequency_offset_ppm: f64,
    /// Window length (s) and hop (s).
    pub window_s: f64,
    /// Hop between windows (s).
    pub hop_s: f64,
    /// Live windows (the drive on) of all windows.
    pub live_windows: usize,
    /// The fundamental's displacement amplitude A (m; signal units for a `Signal`), the median
    /// over live windows.
    pub amplitude: f64,
    /// The fundamental's peak acceleration A(2πf)² (m/s²); NaN for a `Signal`.
    pub a_max_m_s2: f64,
    /// Γ = a_max/g; NaN for a `Signal`.
    pub gamma: f64,
    /// The delivered subharmonic ratio r in displacement (the median over live windows).
    pub sub_ratio: f64,
    /// The subharmonic's line relative to the fundamental's in the recorded quantity (r/4 in
    /// acceleration).
    pub sub_ratio_recorded: f64,
    /// Peak |x| of the recording (its unit).
    pub peak_abs: f64,
    /// Mean of the recording (its unit): an accelerometer's or a DAQ's offset.
    pub offset: f64,
    /// Harmonic distortion.
    pub distortion: Distortion,
    /// The median of the windows' ψ errors (rad).
    pub psi_noise_rad: f64,
    /// Why Δφ was not measured, when the f/2 line is not above the noise.
    pub no_sub_line: Option<String>,
    /// Every window.
    pub windows: Vec<Window>,
}

/// Why a recording cannot be checked.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DriveCheckError {
    /// f is not a positive number.
    #[error("drive frequency f = {0} Hz: must be a finite number > 0")]
    BadFrequency(f64),
    /// The sample rate cannot hold the 3f line.
    #[error(
        "sample rate {rate_hz} Hz is too low for f = {frequency_hz} Hz: the check fits lines up to 3f and needs at least 8f = {need_hz} Hz (is the file's rate right?)"
    )]
    RateTooLow {
        /// The rate.
        rate_hz: f64,
        /// f.
        frequency_hz: f64,
        /// 8f.
        need_hz: f64,
    },
    /// The window settings are out of range.
    #[error(
        "window of {window} and hop of {hop} periods of 2T: both must be ≥ 1, the hop at most the window"
    )]
    BadWindow {
        /// Window (2T periods).
        window: usize,
        /// Hop (2T periods).
        hop: usize,
    },
    /// Shorter than one window.
    #[error(
        "the recording is {duration_s:.4} s long, shorter than one analysis window of {window_s:.4} s ({periods} periods of 2T at f = {frequency_hz} Hz): record longer or give a shorter window"
    )]
    TooShort {
        /// Duration (s).
        duration_s: f64,
        /// Window (s).
        window_s: f64,
        /// Window (2T periods).
        periods: usize,
        /// f.
        frequency_hz: f64,
    },
    /// A sample is NaN or infinite.
    #[error("sample {index} is {value}: a recording must be finite numbers")]
    NotFinite {
        /// Its index.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// No line at f.
    #[error(
        "the line at f = {frequency_hz} Hz holds only {percent:.1} % of the recording's variance (a drive recording holds > 50 %): wrong --freq, a wrong sample rate in the file, the wrong channel, or no drive playing"
    )]
    NoFundamental {
        /// f.
        frequency_hz: f64,
        /// The fundamental's share of the variance (%), median over windows.
        percent: f64,
    },
    /// The fundamental's phase drifts as if f were off by more than allowed.
    #[error(
        "the fundamental runs at {measured_hz:.5} Hz, {percent:+.2} % from f = {nominal_hz} Hz (at most ±1 % is a clock difference): wrong --freq, or the file's sample rate is not the rate it was recorded at"
    )]
    FrequencyMismatch {
        /// Nominal f.
        nominal_hz: f64,
        /// Measured.
        measured_hz: f64,
        /// Their difference (%).
        percent: f64,
    },
}

/// ψ error above which the f/2 line counts as absent (rad): 20°.
pub const MAX_PSI_ERR_RAD: f64 = 0.35;

/// The f/2 line under this fraction of the fundamental (in the recorded quantity) is absent:
/// a 24-bit recorder's floor is 6e-8 of full scale.
pub const MIN_SUB_RATIO_RECORDED: f64 = 1e-5;

/// Wraps an angle into (−π, π].
pub fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(2.0 * PI);
    if w > PI { w - 2.0 * PI } else { w }
}

/// Checks a recording of the plate against the nominal f.
pub fn check(rec: &Recording, params: &CheckParams) -> Result<DriveCheck, DriveCheckError> {
    check_inner(rec, params, None)
}

/// Checks a second channel of the same recording (the played signal, as a reference) at the
/// frequency `frequency_hz` measured on the first, so that both have the same windows.
pub fn check_at(
    rec: &Recording,
    params: &CheckParams,
    frequency_hz: f64,
) -> Result<DriveCheck, DriveCheckError> {
    check_inner(rec, params, Some(frequency_hz))
}

/// The shaker's own phases at f and f/2 (displacement against the played signal, rad in
/// (−π, π]), from a reference channel that recorded the played signal beside the plate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AbsolutePhases {
    /// θ_f: the plate's fundamental against the played one.
    pub phase_f_rad: f64,
    /// θ_sub: the plate's subharmonic against the played one.
    pub phase_sub_rad: f64,
    /// Their standard errors from the windows' scatter (rad).
    pub phase_f_err_rad: f64,
    /// θ_sub's.
    pub phase_sub_err_rad: f64,
    /// Windows used (live in both).
    pub windows: usize,
}

/// θ_f and θ_sub from the plate's check and the reference's (same windows: [`check_at`]).
pub fn absolute_phases(plate: &DriveCheck, reference: &DriveCheck) -> AbsolutePhases {
    let pairs: Vec<(&Window, &Window)> = plate
        .windows
        .iter()
        .zip(&reference.windows)
        .filter(|(p, r)| p.live && r.live)
        .collect();
    let circ = |d: &dyn Fn(&Window, &Window) -> f64| {
        let (mut c, mut s) = (0.0, 0.0);
        let ds: Vec<f64> = pairs.iter().map(|(p, r)| d(p, r)).collect();
        for x in &ds {
            c += x.cos();
            s += x.sin();
        }
        // The median about the circular mean: a few windows across a Δφ step (where the
        // plate's modulation lags the played one by the group delay) do not move it.
        let m0 = s.atan2(c);
        let m = wrap(m0 + median(ds.iter().map(|x| wrap(x - m0))));
        let n = ds.len() as f64;
        let sd = if ds.len() > 1 {
            (ds.iter().map(|x| wrap(x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt() / n.sqrt()
        } else {
            f64::NAN
        };
        (m, sd)
    };
    let (pf, ef) = circ(&|p, r| wrap(p.fundamental.phase_rad - r.fundamental.phase_rad));
    let (ps, es) = circ(&|p, r| wrap(p.sub.phase_rad - r.sub.phase_rad));
    AbsolutePhases {
        phase_f_rad: pf,
        phase_sub_rad: ps,
        phase_f_err_rad: ef,
        phase_sub_err_rad: es,
        windows: pairs.len(),
    }
}

fn check_inner(
    rec: &Recording,
    params: &CheckParams,
    at: Option<f64>,
) -> Result<DriveCheck, DriveCheckError> {
    let f = params.frequency_hz;
    if !(f.is_finite() && f > 0.0) {
        return Err(DriveCheckError::BadFrequency(f));
    }
    if !(rec.rate_hz.is_finite() && rec.rate_hz >= 8.0 * f) {
        return Err(DriveCheckError::RateTooLow {
            rate_hz: rec.rate_hz,
            frequency_hz: f,
            need_hz: 8.0 * f,
        });
    }
    let (wp, hp) = (params.window_periods, params.hop_periods);
    if wp == 0 || hp == 0 || hp > wp {
        return Err(DriveCheckError::BadWindow {
            window: wp,
            hop: hp,
        });
    }
    if let Some((index, &value)) = rec.values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(DriveCheckError::NotFinite { index, value });
    }
    let duration_s = rec.values.len() as f64 / rec.rate_hz;
    let window_s = wp as f64 * 2.0 / f;
    if duration_s < window_s {
        return Err(DriveCheckError::TooShort {
            duration_s,
            window_s,
            periods: wp,
            frequency_hz: f,
        });
    }
    // Pass 1 at the nominal f, pass 2 at the f measured from pass 1's phase slope.
    let first = windows_at(rec, f, params);
    let live = live_mask(&first);
    let share =
        median(
            first.iter().zip(&live).filter(|(_, l)| **l).map(|(w, _)| {
                0.5 * w.lines[1].amplitude.powi(2) / w.variance.max(f64::MIN_POSITIVE)
            }),
        );
    if share.is_nan() || share <= 0.5 {
        return Err(DriveCheckError::NoFundamental {
            frequency_hz: f,
            percent: 100.0 * share.min(1.0),
        });
    }
    let measured = at.unwrap_or_else(|| measured_frequency(&first, &live, f));
    let percent = 100.0 * (measured - f) / f;
    if percent.abs() > 1.0 {
        return Err(DriveCheckError::FrequencyMismatch {
            nominal_hz: f,
            measured_hz: measured,
            percent,
        });
    }
    let fits = windows_at(rec, measured, params);
    let live = live_mask(&fits);
    Ok(assemble(rec, params, measured, &fits, &live, duration_s))
}

/// A window's raw fit and its place.
struct RawWindow {
    t_s: f64,
    lines: [Line; 5],
    residual_rms: f64,
    variance: f64,
    samples: usize,
}

fn windows_at(rec: &Recording, f: f64, params: &CheckParams) -> Vec<RawWindow> {
    let rate = rec.rate_hz;
    let omegas = LINE_MULTIPLES.map(|m| m * PI * f);
    let len = ((params.window_periods as f64 * 2.0 / f) * rate).round() as usize;
    let hop = ((params.hop_periods as f64 * 2.0 / f) * rate)
        .round()
        .max(1.0) as usize;
    let mut out = Vec::new();
    let mut start = 0;
    while start + len <= rec.values.len() {
        let t0 = start as f64 / rate;
        if let Some(fit) = fit_window(&rec.values[start..start + len], t0, 1.0 / rate, &omegas) {
            out.push(RawWindow {
                t_s: t0 + 0.5 * (len - 1) as f64 / rate,
                lines: fit.lines,
                residual_rms: fit.residual_rms,
                variance: fit.variance,
                samples: fit.samples,
            });
        }
        start += hop;
    }
    out
}

/// Live: the fundamental at least a fifth of the 90th percentile of all windows'.
fn live_mask(w: &[RawWindow]) -> Vec<bool> {
    let mut amps: Vec<f64> = w.iter().map(|w| w.lines[1].amplitude).collect();
    amps.sort_by(f64::total_cmp);
    let top = amps
        .get(((amps.len() as f64 * 0.9) as usize).min(amps.len().saturating_sub(1)))
        .copied()
        .unwrap_or(0.0);
    w.iter()
        .map(|w| w.lines[1].amplitude >= 0.2 * top && top > 0.0)
        .collect()
}

/// f from the slope of the fundamental's unwrapped phase over the longest live stretch.
fn measured_frequency(w: &[RawWindow], live: &[bool], f: f64) -> f64 {
    let segs = segments(live);
    let Some(&(a, b)) = segs.iter().max_by_key(|(a, b)| b - a) else {
        return f;
    };
    if b - a < 3 {
        return f;
    }
    let mut prev = w[a].lines[1].phase_rad;
    let mut acc = prev;
    let (mut st, mut sp, mut stt, mut stp) = (0.0, 0.0, 0.0, 0.0);
    let n = (b - a) as f64;
    for win in &w[a..b] {
        let p = win.lines[1].phase_rad;
        acc += wrap(p - prev);
        prev = p;
        st += win.t_s;
        sp += acc;
        stt += win.t_s * win.t_s;
        stp += win.t_s * acc;
    }
    let slope = (n * stp - st * sp) / (n * stt - st * st);
    f + slope / (2.0 * PI)
}

/// The contiguous stretches [a, b) of live windows.
fn segments(live: &[bool]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut k = 0;
    while k < live.len() {
        if live[k] {
            let a = k;
            while k < live.len() && live[k] {
                k += 1;
            }
            out.push((a, k));
        } else {
            k += 1;
        }
    }
    out
}

fn assemble(
    rec: &Recording,
    params: &CheckParams,
    f: f64,
    fits: &[RawWindow],
    live: &[bool],
    duration_s: f64,
) -> DriveCheck {
    let (w_f, w_s) = (2.0 * PI * f, PI * f);
    // A recorded line → a displacement line.
    let to_z = |l: Line, w: f64| match rec.quantity {
        Quantity::Acceleration => LineOut {
            amplitude: l.amplitude / (w * w),
            phase_rad: wrap(l.phase_rad + PI),
        },
        Quantity::Displacement | Quantity::Signal => LineOut {
            amplitude: l.amplitude,
            phase_rad: l.phase_rad,
        },
    };
    let mut seg_of = vec![usize::MAX; fits.len()];
    for (s, &(a, b)) in segments(live).iter().enumerate() {
        seg_of[a..b].fill(s);
    }
    let mut windows = Vec::with_capacity(fits.len());
    let mut fund_acc = 0.0;
    let mut prev: Option<(usize, f64)> = None;
    for (k, raw) in fits.iter().enumerate() {
        let fund = to_z(raw.lines[1], w_f);
        let sub = to_z(raw.lines[0], w_s);
        // The fundamental's phase followed within a live stretch (a new stretch starts its own
        // branch).
        fund_acc = match prev {
            Some((seg, p)) if seg == seg_of[k] && seg != usize::MAX => {
                fund_acc + wrap(fund.phase_rad - p)
            }
            _ => fund.phase_rad,
        };
        prev = Some((seg_of[k], fund.phase_rad));
        let psi = wrap(sub.phase_rad - 0.5 * fund_acc);
        let se = raw.residual_rms * (2.0 / raw.samples as f64).sqrt();
        let rec_f = raw.lines[1].amplitude.max(f64::MIN_POSITIVE);
        let psi_err = ((se / raw.lines[0].amplitude.max(f64::MIN_POSITIVE)).powi(2)
            + 0.25 * (se / rec_f).powi(2))
        .sqrt();
        windows.push(Window {
            t_s: raw.t_s,
            fundamental: fund,
            sub,
            psi_rad: psi,
            psi_err_rad: psi_err,
            harmonics: [
                raw.lines[3].amplitude / rec_f,
                raw.lines[4].amplitude / rec_f,
                raw.lines[2].amplitude / rec_f,
            ],
            residual_rms: raw.residual_rms,
            live: live[k],
            segment: seg_of[k],
        });
    }
    let lw = || windows.iter().filter(|w| w.live);
    let amplitude = median(lw().map(|w| w.fundamental.amplitude));
    let sub_ratio = median(lw().map(|w| w.sub.amplitude / w.fundamental.amplitude));
    let rec_ratio = median(
        fits.iter()
            .zip(live)
            .filter(|(_, l)| **l)
            .map(|(w, _)| w.lines[0].amplitude / w.lines[1].amplitude),
    );
    let (h2, h3, h3_2) = (
        median(lw().map(|w| w.harmonics[0])),
        median(lw().map(|w| w.harmonics[1])),
        median(lw().map(|w| w.harmonics[2])),
    );
    let psi_noise = median(lw().map(|w| w.psi_err_rad));
    let a_max = match rec.quantity {
        Quantity::Signal => f64::NAN,
        _ => amplitude * w_f * w_f,
    };
    let no_sub_line = if rec_ratio.is_nan() || rec_ratio < MIN_SUB_RATIO_RECORDED {
        Some(format!(
            "no f/2 line: it is {rec_ratio:.1e} of the fundamental in the recorded quantity (under {MIN_SUB_RATIO_RECORDED:.0e}, below any recorder's floor); Δφ is not measured. Is the subharmonic on (r > 0)?"
        ))
    } else {
        (psi_noise.is_nan() || psi_noise > MAX_PSI_ERR_RAD).then(|| {
        format!(
            "the f/2 line ({:.3e} of the fundamental in the recorded quantity) is within the noise: its phase error is {:.2} rad a window (at most {MAX_PSI_ERR_RAD} rad); Δφ is not measured. Is the subharmonic on (r > 0)? A longer window (--window-periods) lowers the error as its square root",
            rec_ratio, psi_noise
        )
        })
    };
    let n = rec.values.len() as f64;
    DriveCheck {
        quantity: rec.quantity,
        rate_hz: rec.rate_hz,
        duration_s,
        frequency_hz_nominal: params.frequency_hz,
        frequency_hz: f,
        frequency_offset_ppm: 1e6 * (f - params.frequency_hz) / params.frequency_hz,
        window_s: params.window_periods as f64 * 2.0 / f,
        hop_s: params.hop_periods as f64 * 2.0 / f,
        live_windows: lw().count(),
        amplitude,
        a_max_m_s2: a_max,
        gamma: a_max / STANDARD_GRAVITY,
        sub_ratio,
        sub_ratio_recorded: rec_ratio,
        peak_abs: rec.values.iter().fold(0.0_f64, |m, v| m.max(v.abs())),
        offset: rec.values.iter().sum::<f64>() / n,
        distortion: Distortion {
            h2,
            h3,
            h3_2,
            thd: h2.hypot(h3),
        },
        psi_noise_rad: psi_noise,
        no_sub_line,
        windows,
    }
}

/// The median of finite values; NaN when there are none.
pub fn median(v: impl Iterator<Item = f64>) -> f64 {
    let mut v: Vec<f64> = v.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}
