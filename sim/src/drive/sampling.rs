//! Sampling a drive into a seamless loop: a whole number of 2T periods (and of the Δφ
//! modulation period, when there is one) that is also a whole number of samples, so that the
//! sample after the last equals the first (docs/notes.md, "Drive signals: seamless loops").

use crate::drive::{DriveError, PlateDrive};

/// A loop that repeats seamlessly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopLength {
    /// Number of whole 2T periods in the loop.
    pub double_periods: u64,
    /// Number of samples (no duplicated end point).
    pub samples: u64,
    /// Duration (s) = samples / rate.
    pub duration_s: f64,
}

/// The most 2T periods a loop may hold (a loop longer than that is not a loop a bench plays).
pub const MAX_LOOP_PERIODS: u64 = 1_000_000;

/// Whether `x` is a whole number to within the rounding of its computation (x ≤ ~1e9 here, so
/// an absolute 1e-6 is far above f64 rounding and far below a sample).
fn is_whole(x: f64) -> bool {
    (x - x.round()).abs() <= 1e-6 + 1e-13 * x.abs()
}

/// The shortest seamless loop of `drive` at `rate_hz`: k whole 2T periods with k·2/f·rate a whole
/// number of samples and k·2/f a whole number of modulation periods.
pub fn loop_length(drive: &PlateDrive, rate_hz: f64) -> Result<LoopLength, DriveError> {
    let two_t = drive.double_period_s();
    let modulation = drive
        .dphi
        .period_s()
        .map_err(|why| DriveError::Incommensurate(format!("{why}; use a duration instead")))?;
    for k in 1..=MAX_LOOP_PERIODS {
        let length = k as f64 * two_t;
        let samples = length * rate_hz;
        if !is_whole(samples) {
            continue;
        }
        if let Some(p) = modulation
            && !is_whole(length / p)
        {
            continue;
        }
        let samples = samples.round() as u64;
        return Ok(LoopLength {
            double_periods: k,
            samples,
            duration_s: samples as f64 / rate_hz,
        });
    }
    let mut why = format!(
        "no whole number of 2T periods (2T = {two_t} s at f = {} Hz) up to {MAX_LOOP_PERIODS} is a whole number of samples at {rate_hz} Hz",
        drive.frequency_hz
    );
    if let Some(p) = modulation {
        why.push_str(&format!(" and of the modulation period {p} s"));
    }
    why.push_str("; change f, the rate or the modulation rate, or give a duration");
    Err(DriveError::Incommensurate(why))
}
