//! The frame interval from per-frame time stamps (s), as a high-speed camera records them (a
//! Phantom `.cine`'s tagged block 1002): the median of the differences, the jitter about it,
//! and the frames dropped (a difference of about a whole number n ≥ 2 of intervals: n − 1
//! frames missing). The analysis numbers frames 0, 1, 2, … and takes them one interval apart,
//! so a dropped frame shifts every later time: the caller reports them.

/// A difference within this fraction of a whole number of intervals counts as that number.
pub const WHOLE_TOLERANCE: f64 = 0.25;

/// The frame interval and how regular the frames are.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameTiming {
    /// The median of the time stamps' differences (s).
    pub interval_s: f64,
    /// Differences (frames − 1).
    pub differences: usize,
    /// RMS deviation of the single-interval differences from the interval (s).
    pub jitter_rms_s: f64,
    /// Largest such deviation (s).
    pub jitter_max_s: f64,
    /// Frames missing: Σ (n − 1) over the differences of about n ≥ 2 intervals.
    pub dropped: usize,
    /// Frame number after the first gap (the frame that follows it), if any.
    pub first_gap_after: Option<usize>,
    /// Differences that are no whole number of intervals (neither 1 nor a gap).
    pub irregular: usize,
}

/// Why the time stamps give no interval.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TimingError {
    /// Fewer than two stamps.
    #[error("{count} time stamp(s): at least two are needed for an interval")]
    TooFew {
        /// How many.
        count: usize,
    },
    /// A stamp that is not after the one before it (or not finite).
    #[error(
        "the time stamps do not increase: frame {frame} is stamped {t_s} s, {dt_s} s after frame {prev}"
    )]
    NotIncreasing {
        /// The frame.
        frame: usize,
        /// Its stamp (s).
        t_s: f64,
        /// Its difference to the frame before (s).
        dt_s: f64,
        /// The frame before.
        prev: usize,
    },
}

/// The interval, jitter and dropped frames of time stamps `t_s` (s, one per frame, in order).
pub fn from_timestamps(t_s: &[f64]) -> Result<FrameTiming, TimingError> {
    if t_s.len() < 2 {
        return Err(TimingError::TooFew { count: t_s.len() });
    }
    let d: Vec<f64> = t_s.windows(2).map(|w| w[1] - w[0]).collect();
    if let Some(i) = d.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(TimingError::NotIncreasing {
            frame: i + 1,
            t_s: t_s[i + 1],
            dt_s: d[i],
            prev: i,
        });
    }
    let mut sorted = d.clone();
    sorted.sort_by(f64::total_cmp);
    let interval_s = sorted[sorted.len() / 2];
    let (mut dropped, mut irregular, mut first_gap_after) = (0, 0, None);
    let (mut ss, mut count, mut max) = (0.0, 0usize, 0.0f64);
    for (i, &v) in d.iter().enumerate() {
        let r = v / interval_s;
        let n = r.round();
        if (r - n).abs() > WHOLE_TOLERANCE || n < 1.0 {
            irregular += 1;
        } else if n == 1.0 {
            ss += (v - interval_s).powi(2);
            count += 1;
            max = max.max((v - interval_s).abs());
        } else {
            dropped += n as usize - 1;
            first_gap_after.get_or_insert(i + 1);
        }
    }
    Ok(FrameTiming {
        interval_s,
        differences: d.len(),
        jitter_rms_s: (ss / count.max(1) as f64).sqrt(),
        jitter_max_s: max,
        dropped,
        first_gap_after,
        irregular,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dropped_frame_is_counted_and_leaves_the_interval() {
        let dt = 1.0 / 46.0;
        // frames 0..=9, with the one between 4 and 5 missing, a 1 µs jitter on two frames, and
        // an absolute time base of seconds since 1970 as a .cine has.
        let t0 = 1.7e9;
        let mut t: Vec<f64> = (0..11).filter(|&k| k != 5).map(|k| k as f64 * dt).collect();
        t[2] += 1e-6;
        t[7] -= 1e-6;
        let t: Vec<f64> = t.iter().map(|v| t0 + v).collect();
        let ft = from_timestamps(&t).unwrap();
        assert!((ft.interval_s - dt).abs() < 2e-6, "{ft:?}");
        assert_eq!(ft.dropped, 1);
        assert_eq!(ft.first_gap_after, Some(5));
        assert_eq!(ft.irregular, 0);
        assert_eq!(ft.differences, 9);
        assert!(ft.jitter_max_s > 0.5e-6 && ft.jitter_max_s < 3e-6, "{ft:?}");
    }

    #[test]
    fn regular_stamps_and_refusals() {
        let t: Vec<f64> = (0..5).map(|k| 0.01 * k as f64).collect();
        let ft = from_timestamps(&t).unwrap();
        assert!((ft.interval_s - 0.01).abs() < 1e-15);
        assert_eq!((ft.dropped, ft.irregular, ft.first_gap_after), (0, 0, None));
        assert!(ft.jitter_max_s < 1e-15);
        // a difference of 1.5 intervals is neither one nor a gap
        let ft = from_timestamps(&[0.0, 1.0, 2.0, 3.5, 4.5]).unwrap();
        assert_eq!(ft.irregular, 1);
        assert_eq!(
            from_timestamps(&[1.0]),
            Err(TimingError::TooFew { count: 1 })
        );
        let e = from_timestamps(&[0.0, 1.0, 1.0, 2.0]).unwrap_err();
        assert!(
            matches!(
                e,
                TimingError::NotIncreasing {
                    frame: 2,
                    prev: 1,
                    ..
                }
            ),
            "{e}"
        );
    }
}
