//! Recordings for `kinkseg drive-check`: one channel of a WAV (any PCM width or float, through
//! [`super::sync_recording`], the one WAV reader) or one column of a CSV, as samples in the recorder's unit (fractions of full scale
//! for a WAV, the column's numbers for a CSV) with the sample rate and the count of clipped
//! samples (runs of at least two samples at the format's full scale).

use std::path::Path;

use anyhow::{Context, bail};

/// One channel of a recording.
#[derive(Debug, Clone)]
pub struct Channel {
    /// Samples: fractions of full scale (WAV) or the column's numbers (CSV).
    pub values: Vec<f64>,
    /// Sample rate (Hz).
    pub rate_hz: f64,
    /// Samples in runs of ≥ 2 at full scale (WAV only; 0 for a CSV).
    pub clipped: usize,
    /// Channels in the file (WAV) or value columns (CSV).
    pub channels: usize,
    /// What was read, in words (`WAV, 2 channels, pcm 24-bit, channel 1`).
    pub description: String,
}

/// Reads `channel` (1-based) of a WAV file, through the project's one WAV reader
/// ([`super::sync_recording`]: PCM 8–32 bit, float 32/64, plain or WAVE_FORMAT_EXTENSIBLE).
pub fn read_wav(path: &Path, channel: usize) -> anyhow::Result<Channel> {
    let r = super::sync_recording::read(path, &[&channel.to_string()])
        .with_context(|| format!("--channel {channel}"))?;
    let rate_hz = r.rate_hz.context("a WAV has a rate")?;
    let values: Vec<f64> = r.channels[0].iter().map(|&v| f64::from(v)).collect();
    Ok(Channel {
        clipped: clipped_runs(&values, 1.0),
        rate_hz,
        channels: r.file_channels,
        description: format!("{}, channel {channel}", r.description),
        values,
    })
}

/// Samples in runs of at least two consecutive samples at |x| ≥ full scale (less one part in
/// 10⁴ for the rounding of a 16-bit code).
pub fn clipped_runs(v: &[f64], full: f64) -> usize {
    let at = |x: f64| x.abs() >= full * (1.0 - 1e-4);
    let mut count = 0;
    let mut k = 0;
    while k < v.len() {
        if at(v[k]) {
            let a = k;
            while k < v.len() && at(v[k]) {
                k += 1;
            }
            if k - a >= 2 {
                count += k - a;
            }
        } else {
            k += 1;
        }
    }
    count
}

/// Reads a CSV (through [`super::columns`]): column `column` (a header name; default the only
/// column besides `t_s`), the rate from a `t_s` column (uniform to 1 %) or from `rate_hz`.
pub fn read_csv(
    path: &Path,
    column: Option<&str>,
    rate_hz: Option<f64>,
) -> anyhow::Result<Channel> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    let header: Vec<&str> = text
        .lines()
        .next()
        .unwrap_or("")
        .split(',')
        .map(str::trim)
        .collect();
    let has_time = header.contains(&"t_s");
    let values: Vec<&str> = header.iter().copied().filter(|h| *h != "t_s").collect();
    let col = match column {
        Some(c) if header.contains(&c) => c,
        Some(c) => bail!(
            "{}: no column `{c}`; the header has {}",
            path.display(),
            header.join(", ")
        ),
        None if values.len() == 1 => values[0],
        None => bail!(
            "{}: {} value columns ({}): name one with --column",
            path.display(),
            values.len(),
            values.join(", ")
        ),
    };
    let names: Vec<&str> = if has_time {
        vec![col, "t_s"]
    } else {
        vec![col]
    };
    let mut cols = super::columns::read_columns(path, &names)?;
    let v = cols.remove(0);
    let rate = match (rate_hz, has_time) {
        (Some(r), _) => r,
        (None, true) => {
            let t = &cols[0];
            if t.len() < 3 {
                bail!(
                    "{}: {} rows: too few to take a rate from t_s",
                    path.display(),
                    t.len()
                );
            }
            let mean = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
            let (lo, hi) = t
                .windows(2)
                .map(|w| w[1] - w[0])
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(x), b.max(x))
                });
            if mean.is_nan() || mean <= 0.0 || lo < 0.99 * mean || hi > 1.01 * mean {
                bail!(
                    "{}: the t_s column is not uniformly sampled (steps from {lo:e} to {hi:e} s about a mean of {mean:e} s): resample it, or give --rate",
                    path.display()
                );
            }
            1.0 / mean
        }
        (None, false) => bail!(
            "{}: no t_s column: give the sample rate with --rate",
            path.display()
        ),
    };
    Ok(Channel {
        values: v,
        rate_hz: rate,
        clipped: 0,
        channels: values.len(),
        description: format!("CSV, column `{col}`"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_counts_runs_not_single_peaks() {
        assert_eq!(
            clipped_runs(&[0.5, 1.0, 0.2, -1.0, -1.0, -1.0, 0.0], 1.0),
            3
        );
        assert_eq!(clipped_runs(&[0.99, 1.0, 0.3], 1.0), 0);
    }
}
