//! How trapping proceeds in time, from a [`Trapping`]: each grain's time to trap against its
//! starting distance, whether the trapped count saturates, and a segregation index over x and
//! time (the paper: grains within the zone are carried to the kink, at most a monolayer of them
//! is held; issue 23 §1).
//!
//! - **Time to trap against starting distance**: a grain's starting distance is |d| at its first
//!   point with a kink line; its time to trap is [`super::GrainHistory::time_to_trap_s`] (None:
//!   not trapped by the last frame, or trapped from its first point).
//! - **Saturation**: the least-squares slope of the trapped count over the last fifth of the
//!   frames, with its standard error; the count saturates when the slope is within two standard
//!   errors of zero. Beside it, the monolayer bound as a count (bound per length × kink length).
//! - **Segregation index** S(t) = (N_in / N) / (2w / L): the fraction of grains with a kink line
//!   whose |d| ≤ w (the trap distance) over the fraction of an x range of length L that lies
//!   within w of the kink. S = 1 for grains spread evenly over the range; S = L / 2w with every
//!   grain at the kink. L is the box (a simulation) or the field of view, else the grains'
//!   own extent, given in [`super::TrappingParams::field_x_m`].
//! - **Space–time map**: grains per x bin (one trap distance wide) per frame, the picture behind
//!   S(t).

use super::{State, Trapping, TrappingParams};
use crate::stats::fit_line;

/// One grain's trapping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrapTime {
    /// Grain id.
    pub id: u64,
    /// |d| at its first point with a kink line (m).
    pub start_distance_m: f64,
    /// Time from that point to its first trapped point (s), if any.
    pub time_to_trap_s: Option<f64>,
    /// Its state in its last frame.
    pub final_state: State,
}

/// Each grain's [`TrapTime`], in the analysis' grain order.
pub fn trap_times(r: &Trapping) -> Vec<TrapTime> {
    r.grains
        .iter()
        .filter(|g| !g.t_s.is_empty())
        .map(|g| TrapTime {
            id: g.id,
            start_distance_m: g
                .distance_m
                .iter()
                .find(|d| d.is_finite())
                .map_or(f64::NAN, |d| d.abs()),
            time_to_trap_s: g.time_to_trap_s,
            final_state: *g.state.last().expect("non-empty"),
        })
        .collect()
}

/// The trapped count's slope over the last fifth of the frames (1/s) and its standard error;
/// NaN with fewer than 3 frames there.
pub fn trapped_slope_end(r: &Trapping) -> (f64, f64) {
    let n = r.per_frame.len();
    let tail = &r.per_frame[n - n / 5..];
    let (t, c): (Vec<f64>, Vec<f64>) = tail.iter().map(|f| (f.t_s, f.trapped as f64)).unzip();
    match fit_line(&t, &c, None) {
        Some(l) if t.len() >= 3 => (l.slope, l.slope_err),
        _ => (f64::NAN, f64::NAN),
    }
}

/// The x range the segregation index is taken over (m): the params' field, else the grains'
/// own extent.
pub fn x_range(r: &Trapping, p: &TrappingParams) -> (f64, f64) {
    p.field_x_m.unwrap_or_else(|| {
        let xs = r.grains.iter().flat_map(|g| g.x_m.iter().copied());
        let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
        (lo, hi)
    })
}

/// The segregation picture: per frame the index, and per frame and x bin the grain count.
#[derive(Debug, Clone, PartialEq)]
pub struct Segregation {
    /// The x range (m).
    pub x_range_m: (f64, f64),
    /// Bin width (m): the trap distance.
    pub bin_m: f64,
    /// Per frame: S(t) (NaN without grains or kink).
    pub index: Vec<f64>,
    /// Per frame, grains per x bin.
    pub map: Vec<Vec<u32>>,
}

/// The segregation index and the space–time map of `r` (module docs).
pub fn segregation(r: &Trapping, p: &TrappingParams) -> Segregation {
    let frames = r.per_frame.len();
    let (lo, hi) = x_range(r, p);
    let w = p.trap_distance_m;
    let length = (hi - lo).max(w);
    let bins = ((length / w).ceil() as usize).clamp(1, 10_000);
    let mut map = vec![vec![0u32; bins]; frames];
    let (mut inside, mut seen) = (vec![0usize; frames], vec![0usize; frames]);
    for g in &r.grains {
        for i in 0..g.t_s.len() {
            let f = (g.t_s[i] / p.frame_interval_s).round() as usize;
            if f >= frames {
                continue;
            }
            let b = (((g.x_m[i] - lo) / w).floor().max(0.0) as usize).min(bins - 1);
            map[f][b] += 1;
            let d = g.distance_m[i];
            if d.is_finite() {
                seen[f] += 1;
                inside[f] += usize::from(d.abs() <= w);
            }
        }
    }
    let even = (2.0 * w / length).min(1.0);
    let index = (0..frames)
        .map(|f| {
            if seen[f] == 0 {
                f64::NAN
            } else {
                inside[f] as f64 / seen[f] as f64 / even
            }
        })
        .collect();
    Segregation {
        x_range_m: (lo, hi),
        bin_m: w,
        index,
        map,
    }
}

/// Mean of the finite values of `v` (NaN if none).
pub fn mean_finite(v: &[f64]) -> f64 {
    let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if f.is_empty() {
        f64::NAN
    } else {
        f.iter().sum::<f64>() / f.len() as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trapping::{KinkLines, Track, analyse};

    /// Grains start at 2, 4, … mm from a kink at x = 50 mm and move in at 1 mm/s until they
    /// reach it; a kink line in every frame. Times to trap follow the starting distance (a
    /// grain starting within the trap distance has none), the count saturates once all are in,
    /// and the index rises from its start to L/2w with every grain at the kink.
    #[test]
    fn times_follow_distance_and_the_index_reaches_its_bound() {
        let frames = 200;
        let dt = 0.1;
        let mut tracks = Vec::new();
        for k in 0..5u64 {
            let d0 = 2e-3 * (k + 1) as f64;
            let mut t = Track {
                id: k,
                ..Track::default()
            };
            for f in 0..frames {
                let d = (d0 - 1e-3 * f as f64 * dt).max(0.0);
                t.frame.push(f as u64);
                t.x.push(0.05 + d);
                t.y.push(0.001);
            }
            tracks.push(t);
        }
        let rows: Vec<(u64, u32, f64, f64)> = (0..frames as u64)
            .flat_map(|f| [(f, 0, 0.0, 0.05), (f, 0, 0.01, 0.05)])
            .collect();
        let p = TrappingParams {
            frame_interval_s: dt,
            period_s: 0.01,
            layer_depth_m: 1e-3,
            large_diameter_m: 5e-4,
            trap_distance_m: 1e-3,
            half_window: 2,
            period_y_m: None,
            kink_length_m: 1e-2,
            field_x_m: Some((0.0, 0.1)),
        };
        let r = analyse(&tracks, &KinkLines::from_rows(&rows, frames), frames, &p).unwrap();
        let tt = trap_times(&r);
        assert_eq!(tt.len(), 5);
        for (k, g) in tt.iter().enumerate() {
            let d0 = 2e-3 * (k + 1) as f64;
            assert!((g.start_distance_m - d0).abs() < 1e-12);
            // Trapped once d ≤ 1 mm: after (d0 − 1 mm) / (1 mm/s).
            let want = (d0 - 1e-3) / 1e-3;
            let got = g.time_to_trap_s.unwrap();
            assert!(
                (got - want).abs() <= dt + 1e-9,
                "grain {k}: {got} s, want {want}"
            );
            assert_eq!(g.final_state, State::Trapped);
        }
        let (slope, err) = trapped_slope_end(&r);
        assert!(slope.abs() <= 2.0 * err + 1e-12, "{slope} ± {err}");
        let s = segregation(&r, &p);
        let bound = 0.1 / 2e-3;
        assert!(
            (s.index[frames - 1] - bound).abs() < 1e-9,
            "{}",
            s.index[frames - 1]
        );
        assert!(s.index[0] < 0.3 * bound);
        assert_eq!(s.map[0].iter().sum::<u32>(), 5);
    }
}
