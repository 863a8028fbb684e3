//! The strobe's phase and parity from a recording of the drive's sync channel and the camera's
//! trigger (or exposure) pulses, in the sync recording's time base (s, rad).
//!
//! `kinkseg drive --sync` writes a square wave at f/2 that is high while sin θ ≥ 0, θ(t) =
//! πft + Δφ(t) the subharmonic's phase: a rising edge is θ ≡ 0 (mod 2π), a falling edge θ ≡ π;
//! each Δφ event adds a marker pulse to full scale (above the square's high level). Here:
//!
//! 1. [`levels`]: the two levels of a two-level signal (any gain or offset: volts from a DAQ,
//!    or units of full scale from a sound card);
//! 2. [`read_sync`]: the square wave's edges (hysteresis about the middle, each edge timed by
//!    linear interpolation between the two samples that straddle the middle; samples above the
//!    marker level are masked and their start times kept as markers), checked to be a square
//!    wave (nearly every sample at one of the two levels, high about half the time), and θ
//!    unwrapped along the edges (each edge adds π; a gap of n half periods, a masked edge,
//!    adds nπ);
//! 3. [`SyncWave::theta_at`]: θ at any instant between two edges, by linear interpolation;
//! 4. [`pulses`]: the trigger instants of a pulse channel (its rising or falling edges);
//! 5. [`strobe`]: from ψ_k = θ(t_k) − Δφ(t_k) = πf t_k (mod 2π) at each exposure k, the phase of
//!    the fundamental 2πf t = 2ψ (mod 2π) and the parity ⌊ψ/π⌋: which of the two periods T of
//!    the f/2 cycle the exposures fall in (0: f t ∈ [2m, 2m+1)), refused when the exposures are
//!    not locked to the drive or fall in both periods.
//!
//! With Δφ = 0 the sync wave is the drive's own f/2 clock (θ = πft) and ψ = θ. With Δφ ≠ 0 the
//! square wave follows the subharmonic, shifted by Δφ/(πf) against the fundamental; the caller
//! subtracts Δφ(t) (known from the drive's program) so that phase and parity are those of the
//! fundamental's own periods counted from the drive's t = 0, as the DEM and the renderer
//! count them.

use std::f64::consts::{PI, TAU};

/// When the samples were taken.
#[derive(Debug, Clone, Copy)]
pub enum Times<'a> {
    /// Sample n at `start_s + n / rate_hz` (a WAV file).
    Uniform {
        /// Samples per second (Hz).
        rate_hz: f64,
        /// Time of sample 0 (s).
        start_s: f64,
    },
    /// Each sample's time (s), increasing (a CSV's `t_s` column).
    Listed(&'a [f64]),
}

impl Times<'_> {
    /// Time of sample `n` (s).
    pub fn at(&self, n: usize) -> f64 {
        match self {
            Times::Uniform { rate_hz, start_s } => start_s + n as f64 / rate_hz,
            Times::Listed(t) => t[n],
        }
    }
}

/// The low and high level of a two-level signal (its units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Levels {
    /// Low level.
    pub low: f64,
    /// High level.
    pub high: f64,
}

impl Levels {
    /// high − low.
    pub fn amplitude(&self) -> f64 {
        self.high - self.low
    }
}

/// A sample within this fraction of the amplitude of a level is at that level.
pub const LEVEL_BAND: f64 = 0.15;
/// A square wave has at least this fraction of its samples at its two levels (a sine 40 %).
pub const MIN_SQUARE_FRACTION: f64 = 0.8;
/// The sync square wave is high for a fraction of the time within this distance of one half.
pub const DUTY_TOLERANCE: f64 = 0.15;
/// Samples above high + this fraction of the amplitude are marker pulses (the markers of
/// `kinkseg drive` are at high + 0.5 amplitude).
pub const MARKER_ABOVE: f64 = 0.25;
/// The hysteresis of the edge detector, ± this fraction of the amplitude about the middle.
pub const HYSTERESIS: f64 = 0.2;
/// θ is interpolated across at most this many half periods between two timed edges (a
/// masked edge makes two); a longer gap is a drop-out of the sync.
pub const MAX_GAP_HALF_PERIODS: f64 = 3.0;
/// Largest circular spread of the exposures' fundamental phases (rad, about 20°).
pub const MAX_SPREAD_RAD: f64 = 0.35;
/// Triggers in the other period of the f/2 cycle than the rest are tolerated up to this
/// fraction (glitches); more is refused.
pub const MAX_MINORITY: f64 = 0.02;

/// One edge of a two-level signal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edge {
    /// When it crossed the middle (s).
    pub t_s: f64,
    /// Low to high.
    pub rising: bool,
}

/// The f/2 sync square wave of a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct SyncWave {
    /// Its two levels.
    pub levels: Levels,
    /// The timed edges (those next to a marker are left out).
    pub edges: Vec<Edge>,
    /// θ at each edge (rad), unwrapped: 0 or π at the first, then + nπ per n half periods.
    pub theta_rad: Vec<f64>,
    /// Start times of the marker pulses (s).
    pub markers_s: Vec<f64>,
    /// The median time between consecutive edges (s): T = 1/f while Δφ is constant.
    pub half_period_s: f64,
    /// Fraction of the time high.
    pub high_fraction: f64,
    /// Fraction of the (non-marker) samples at one of the two levels.
    pub square_fraction: f64,
    /// Edges next to a marker, left out.
    pub masked_edges: usize,
}

/// What is wrong with a sync recording or a set of triggers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SyncError {
    /// Too few samples.
    #[error("{count} sample(s): too short to hold a square wave")]
    TooShort {
        /// How many.
        count: usize,
    },
    /// A NaN or infinite sample.
    #[error("sample {index} is not finite")]
    NotFinite {
        /// Which.
        index: usize,
    },
    /// The signal is constant.
    #[error("the signal is flat (every sample {value}): no square wave, no pulses")]
    Flat {
        /// The value.
        value: f64,
    },
    /// Not a square wave.
    #[error(
        "not a square wave: only {:.0} % of the samples lie at its two levels ({low:.4} and {high:.4}), a square wave has over {:.0} % (a sine has about 40 %); is this the sync channel?",
        fraction * 100.0, MIN_SQUARE_FRACTION * 100.0
    )]
    NotSquare {
        /// Fraction at the levels.
        fraction: f64,
        /// Low level.
        low: f64,
        /// High level.
        high: f64,
    },
    /// High for far more or less than half the time.
    #[error(
        "a two-level signal high for {:.1} % of the time: the f/2 sync square wave is high half the time (a pulse train: the trigger channel?)",
        high_fraction * 100.0
    )]
    Duty {
        /// Fraction of the time high.
        high_fraction: f64,
    },
    /// Too few edges to time anything.
    #[error(
        "{count} timed edge(s) of the square wave: at least 3 are needed (the recording is shorter than one f/2 cycle)"
    )]
    TooFewEdges {
        /// How many.
        count: usize,
    },
    /// An instant outside the timed edges.
    #[error(
        "t = {t_s} s lies outside the part of the sync recording with a square wave ({first_s} … {last_s} s)"
    )]
    Outside {
        /// The instant (s).
        t_s: f64,
        /// First edge (s).
        first_s: f64,
        /// Last edge (s).
        last_s: f64,
    },
    /// An instant in a drop-out of the square wave.
    #[error(
        "t = {t_s} s lies in a gap of the sync square wave: no edge from {from_s} s to {to_s} s ({half_periods:.0} half periods)"
    )]
    Gap {
        /// The instant (s).
        t_s: f64,
        /// Edge before (s).
        from_s: f64,
        /// Edge after (s).
        to_s: f64,
        /// Half periods between them.
        half_periods: f64,
    },
    /// No pulses on a trigger channel.
    #[error("no trigger pulses: {reason}")]
    NoPulses {
        /// Why.
        reason: String,
    },
    /// No triggers at all.
    #[error("no trigger times to place on the sync wave")]
    NoTriggers,
    /// The exposures are not locked to the drive.
    #[error(
        "the {count} exposures are not locked to the drive: their phases of the fundamental spread by {:.0}° (circular standard deviation; at most {:.0}°): is the camera triggered from the drive's sync?",
        spread_rad.to_degrees(), MAX_SPREAD_RAD.to_degrees()
    )]
    NotLocked {
        /// Exposures.
        count: usize,
        /// Circular spread (rad).
        spread_rad: f64,
    },
    /// The exposures fall in both periods of the f/2 cycle.
    #[error(
        "the exposures fall in both periods of the f/2 cycle: {period0} in period 0 and {period1} in period 1 (the first change at exposure {first_change}, t = {t_s} s); camera.toml's strobe_parity describes frames that all catch the same period: is the frame interval an odd number of periods T?"
    )]
    MixedParity {
        /// Exposures in period 0.
        period0: usize,
        /// Exposures in period 1.
        period1: usize,
        /// Index of the first exposure in the minority.
        first_change: usize,
        /// Its time (s).
        t_s: f64,
    },
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The largest number of samples the level estimate looks at (a stride over longer signals).
const LEVEL_SAMPLES: usize = 1 << 21;

/// The two levels: from the extremes, twice the medians of the samples either side of the
/// middle (markers and rare glitches move a median little).
pub fn levels(samples: &[f32]) -> Result<Levels, SyncError> {
    if samples.len() < 4 {
        return Err(SyncError::TooShort {
            count: samples.len(),
        });
    }
    if let Some(index) = samples.iter().position(|v| !v.is_finite()) {
        return Err(SyncError::NotFinite { index });
    }
    let stride = samples.len().div_ceil(LEVEL_SAMPLES).max(1);
    let v: Vec<f64> = samples
        .iter()
        .step_by(stride)
        .map(|&s| f64::from(s))
        .collect();
    let (mut lo, mut hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if hi <= lo {
        return Err(SyncError::Flat { value: lo });
    }
    for _ in 0..2 {
        let mid = 0.5 * (lo + hi);
        let mut below: Vec<f64> = v.iter().copied().filter(|&x| x < mid).collect();
        let mut above: Vec<f64> = v.iter().copied().filter(|&x| x >= mid).collect();
        if below.is_empty() || above.is_empty() {
            break;
        }
        lo = median(&mut below);
        hi = median(&mut above);
    }
    if hi <= lo {
        return Err(SyncError::Flat { value: lo });
    }
    Ok(Levels { low: lo, high: hi })
}

/// The edges of a two-level signal (module docs, step 2), with samples above `marker_above`
/// masked.
struct Crossings {
    edges: Vec<Edge>,
    markers_s: Vec<f64>,
    masked_edges: usize,
    high: usize,
    known: usize,
    at_levels: usize,
    unmasked: usize,
}

fn crossings(samples: &[f32], times: &Times, lv: Levels, marker_above: Option<f64>) -> Crossings {
    let amp = lv.amplitude();
    let mid = 0.5 * (lv.low + lv.high);
    let (up, down) = (mid + HYSTERESIS * amp, mid - HYSTERESIS * amp);
    let band = LEVEL_BAND * amp;
    let mut c = Crossings {
        edges: Vec::new(),
        markers_s: Vec::new(),
        masked_edges: 0,
        high: 0,
        known: 0,
        at_levels: 0,
        unmasked: 0,
    };
    let mut state: Option<bool> = None;
    let (mut last_below, mut last_above): (Option<usize>, Option<usize>) = (None, None);
    let mut last_masked: Option<usize> = None;
    let mut in_marker = false;
    for (n, &s) in samples.iter().enumerate() {
        let s = f64::from(s);
        if marker_above.is_some_and(|m| s > m) {
            if !in_marker {
                c.markers_s.push(times.at(n));
            }
            in_marker = true;
            last_masked = Some(n);
            continue;
        }
        in_marker = false;
        c.unmasked += 1;
        if (s - lv.low).abs() <= band || (s - lv.high).abs() <= band {
            c.at_levels += 1;
        }
        if s < mid {
            last_below = Some(n);
        } else {
            last_above = Some(n);
        }
        let new = if s >= up {
            Some(true)
        } else if s <= down {
            Some(false)
        } else {
            None
        };
        if let (Some(old), Some(now)) = (state, new)
            && old != now
        {
            let a = if now { last_below } else { last_above };
            match a {
                Some(a) if last_masked.is_none_or(|m| m < a) && a < n => {
                    let (sa, sb) = (f64::from(samples[a]), f64::from(samples[a + 1]));
                    let (ta, tb) = (times.at(a), times.at(a + 1));
                    let f = if sb != sa {
                        (mid - sa) / (sb - sa)
                    } else {
                        0.5
                    };
                    c.edges.push(Edge {
                        t_s: ta + f.clamp(0.0, 1.0) * (tb - ta),
                        rising: now,
                    });
                }
                _ => c.masked_edges += 1,
            }
        }
        if new.is_some() {
            state = new;
        }
        if let Some(st) = state {
            c.known += 1;
            if st {
                c.high += 1;
            }
        }
    }
    c
}

/// Reads the f/2 sync square wave of a channel (module docs, step 2).
pub fn read_sync(samples: &[f32], times: &Times) -> Result<SyncWave, SyncError> {
    let lv = levels(samples)?;
    let marker = lv.high + MARKER_ABOVE * lv.amplitude();
    let c = crossings(samples, times, lv, Some(marker));
    let square_fraction = c.at_levels as f64 / c.unmasked.max(1) as f64;
    if square_fraction < MIN_SQUARE_FRACTION {
        return Err(SyncError::NotSquare {
            fraction: square_fraction,
            low: lv.low,
            high: lv.high,
        });
    }
    if c.edges.len() < 3 {
        return Err(SyncError::TooFewEdges {
            count: c.edges.len(),
        });
    }
    let high_fraction = c.high as f64 / c.known.max(1) as f64;
    if (high_fraction - 0.5).abs() > DUTY_TOLERANCE {
        return Err(SyncError::Duty { high_fraction });
    }
    let mut gaps: Vec<f64> = c.edges.windows(2).map(|w| w[1].t_s - w[0].t_s).collect();
    let half = median(&mut gaps);
    let mut theta = Vec::with_capacity(c.edges.len());
    theta.push(if c.edges[0].rising { 0.0 } else { PI });
    for w in c.edges.windows(2) {
        let r = (w[1].t_s - w[0].t_s) / half;
        let mut n = r.round().max(1.0);
        let odd = w[1].rising != w[0].rising;
        if (n % 2.0 == 1.0) != odd {
            n = if r > n { n + 1.0 } else { n - 1.0 };
            if n < 1.0 {
                n = 2.0;
            }
        }
        let last = *theta.last().expect("one pushed");
        theta.push(last + n * PI);
    }
    Ok(SyncWave {
        levels: lv,
        edges: c.edges,
        theta_rad: theta,
        markers_s: c.markers_s,
        half_period_s: half,
        high_fraction,
        square_fraction,
        masked_edges: c.masked_edges,
    })
}

impl SyncWave {
    /// θ (rad, unwrapped as [`SyncWave::theta_rad`]) at `t_s`, interpolated between the edges
    /// either side.
    pub fn theta_at(&self, t_s: f64) -> Result<f64, SyncError> {
        let (first, last) = (self.edges[0].t_s, self.edges[self.edges.len() - 1].t_s);
        if !(t_s >= first && t_s <= last) {
            return Err(SyncError::Outside {
                t_s,
                first_s: first,
                last_s: last,
            });
        }
        let j = self.edges.partition_point(|e| e.t_s <= t_s).max(1) - 1;
        if j + 1 >= self.edges.len() {
            return Ok(self.theta_rad[j]);
        }
        let (ta, tb) = (self.edges[j].t_s, self.edges[j + 1].t_s);
        let (qa, qb) = (self.theta_rad[j], self.theta_rad[j + 1]);
        let half_periods = (qb - qa) / PI;
        if half_periods > MAX_GAP_HALF_PERIODS {
            return Err(SyncError::Gap {
                t_s,
                from_s: ta,
                to_s: tb,
                half_periods,
            });
        }
        Ok(qa + (t_s - ta) / (tb - ta) * (qb - qa))
    }

    /// f/2 from a least-squares line through (t, θ) of the edges (Hz): the drive's f/2 while
    /// Δφ is constant.
    pub fn sub_frequency_hz(&self) -> f64 {
        let n = self.edges.len() as f64;
        let mt = self.edges.iter().map(|e| e.t_s).sum::<f64>() / n;
        let mq = self.theta_rad.iter().sum::<f64>() / n;
        let (mut sxy, mut sxx) = (0.0, 0.0);
        for (e, q) in self.edges.iter().zip(&self.theta_rad) {
            sxy += (e.t_s - mt) * (q - mq);
            sxx += (e.t_s - mt).powi(2);
        }
        sxy / sxx / TAU
    }
}

/// The pulses of a trigger channel.
#[derive(Debug, Clone, PartialEq)]
pub struct Pulses {
    /// The trigger instants: the chosen edges (s).
    pub times_s: Vec<f64>,
    /// The median time from a trigger edge to the next opposite edge (s): the pulse width.
    pub width_s: Option<f64>,
    /// The channel's levels.
    pub levels: Levels,
}

/// The trigger instants of a pulse channel: its rising edges (`rising`) or its falling ones.
pub fn pulses(samples: &[f32], times: &Times, rising: bool) -> Result<Pulses, SyncError> {
    let lv = match levels(samples) {
        Ok(l) => l,
        Err(SyncError::Flat { value }) => {
            return Err(SyncError::NoPulses {
                reason: format!("the channel is flat (every sample {value})"),
            });
        }
        Err(e) => return Err(e),
    };
    // The noise about the levels: two levels closer than 10 noise widths are no pulses.
    let mid = 0.5 * (lv.low + lv.high);
    let stride = samples.len().div_ceil(LEVEL_SAMPLES).max(1);
    let mut dev: Vec<f64> = samples
        .iter()
        .step_by(stride)
        .map(|&s| {
            let s = f64::from(s);
            if s < mid { s - lv.low } else { s - lv.high }.abs()
        })
        .collect();
    let noise = 1.4826 * median(&mut dev);
    if lv.amplitude() < 10.0 * noise {
        return Err(SyncError::NoPulses {
            reason: format!(
                "the channel's two levels ({:.4}, {:.4}) are within 10 noise widths ({noise:.4}) of each other",
                lv.low, lv.high
            ),
        });
    }
    let c = crossings(samples, times, lv, None);
    let times_s: Vec<f64> = c
        .edges
        .iter()
        .filter(|e| e.rising == rising)
        .map(|e| e.t_s)
        .collect();
    if times_s.is_empty() {
        return Err(SyncError::NoPulses {
            reason: format!(
                "no {} edge on the channel",
                if rising { "rising" } else { "falling" }
            ),
        });
    }
    let mut widths: Vec<f64> = c
        .edges
        .windows(2)
        .filter(|w| w[0].rising == rising && w[1].rising != rising)
        .map(|w| w[1].t_s - w[0].t_s)
        .collect();
    let width_s = (!widths.is_empty()).then(|| median(&mut widths));
    Ok(Pulses {
        times_s,
        width_s,
        levels: lv,
    })
}

/// The strobe: the phase and parity of the exposures.
#[derive(Debug, Clone, PartialEq)]
pub struct Strobe {
    /// Phase of the fundamental 2πft at exposure, in [0, 2π) (rad).
    pub phase_rad: f64,
    /// 0: the exposures fall in f t ∈ [2m, 2m+1) (the first period of the f/2 cycle), 1: in
    /// the second.
    pub parity: u8,
    /// The mean f/2 phase ψ = πft (mod 2π) of the exposures (rad).
    pub psi_rad: f64,
    /// Circular standard deviation of the exposures' fundamental phases (rad).
    pub spread_rad: f64,
    /// Exposures used.
    pub count: usize,
    /// Exposures in the other period, left out (at most [`MAX_MINORITY`] of them).
    pub minority: usize,
    /// Distance of ψ from the nearest boundary between the two periods, 0 or π (rad): when
    /// small against the spread, the parity is a near thing.
    pub margin_rad: f64,
}

/// Circular mean (rad, in [0, 2π)) and resultant length of angles.
fn circular(angles: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut c, mut s, mut n) = (0.0, 0.0, 0usize);
    for a in angles {
        c += a.cos();
        s += a.sin();
        n += 1;
    }
    let n = n.max(1) as f64;
    (s.atan2(c).rem_euclid(TAU), (c * c + s * s).sqrt() / n)
}

/// Distance between two angles on the circle (rad, 0 … π).
fn circ_dist(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(TAU);
    d.min(TAU - d)
}

/// The strobe from each exposure's f/2 phase ψ_k = πf t_k (mod 2π, rad) and time (s, for
/// messages) (module docs, step 5).
pub fn strobe(psi_rad: &[f64], t_s: &[f64]) -> Result<Strobe, SyncError> {
    if psi_rad.is_empty() {
        return Err(SyncError::NoTriggers);
    }
    let (phi, r) = circular(psi_rad.iter().map(|p| 2.0 * p));
    let spread = (-2.0 * r.max(1e-300).ln()).max(0.0).sqrt();
    if spread > MAX_SPREAD_RAD {
        return Err(SyncError::NotLocked {
            count: psi_rad.len(),
            spread_rad: spread,
        });
    }
    let c0 = phi / 2.0;
    let in0: Vec<bool> = psi_rad
        .iter()
        .map(|&p| circ_dist(p, c0) <= circ_dist(p, c0 + PI))
        .collect();
    let n0 = in0.iter().filter(|&&b| b).count();
    let n1 = in0.len() - n0;
    let major0 = n0 >= n1;
    let minority = n0.min(n1);
    if minority as f64 > MAX_MINORITY * psi_rad.len() as f64 {
        let first = in0
            .iter()
            .position(|&b| b != major0)
            .expect("a minority exists");
        // c0 = φ/2 lies in [0, π): its cluster is period 0, the other period 1.
        return Err(SyncError::MixedParity {
            period0: n0,
            period1: n1,
            first_change: first,
            t_s: t_s.get(first).copied().unwrap_or(f64::NAN),
        });
    }
    let (psi, _) = circular(
        psi_rad
            .iter()
            .zip(&in0)
            .filter(|(_, b)| **b == major0)
            .map(|(p, _)| *p),
    );
    let m = psi.rem_euclid(PI);
    Ok(Strobe {
        phase_rad: (2.0 * psi).rem_euclid(TAU),
        parity: u8::from(psi >= PI),
        psi_rad: psi,
        spread_rad: spread,
        count: psi_rad.len() - minority,
        minority,
        margin_rad: m.min(PI - m),
    })
}

#[cfg(test)]
mod tests;
