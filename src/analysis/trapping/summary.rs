//! A trapping analysis' `analysis.json`, typed ([`TrappingSummary`]).

use serde::{Deserialize, Serialize};

use super::{ApproachBin, MsdPoint, State, Trapping, TrappingParams};
use crate::Estimate;
use crate::stats::median;

/// Grains by their state in their last frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FinalStates {
    /// Approaching.
    pub approaching: usize,
    /// Diffusing.
    pub diffusing: usize,
    /// Leaked.
    pub leaked: usize,
    /// Trapped.
    pub trapped: usize,
}

/// A trapping analysis' `analysis.json`, typed: every headline number of a [`Trapping`] with
/// its parameters (SI; `*_depths_per_2t` in layer depths per 2T). NaN is written as `null` and
/// read back as NaN; a missing key is an error. The fields are in alphabetical order, the file's key order (as
/// written when the summary was a `json!` map); a test keeps it so.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrappingSummary {
    /// Approach profile.
    pub approach_profile: Vec<ApproachBin>,
    /// Standard error of the approach speed (m/s).
    #[serde(deserialize_with = "crate::nan::de")]
    pub approach_speed_err_m_s: f64,
    /// Mean radial speed of the approaching points (m/s).
    #[serde(deserialize_with = "crate::nan::de")]
    pub approach_speed_m_s: f64,
    /// Diffusion coefficient's standard error (m²/s).
    #[serde(deserialize_with = "crate::nan::de")]
    pub diffusion_err_m2_s: f64,
    /// Diffusion coefficient of far grains (m²/s).
    #[serde(deserialize_with = "crate::nan::de")]
    pub diffusion_m2_s: f64,
    /// Grains by final state.
    pub final_states: FinalStates,
    /// Time between frames (s).
    pub frame_interval_s: f64,
    /// Frames.
    pub frames: usize,
    /// Grains (trajectories).
    pub grains: usize,
    /// Kink length (m).
    pub kink_length_m: f64,
    /// Largest |kink speed| (m/s).
    #[serde(deserialize_with = "crate::nan::de")]
    pub kink_speed_max_m_s: f64,
    /// Mean kink x in its last frame (m).
    #[serde(deserialize_with = "crate::nan::de")]
    pub kink_x_end_m: f64,
    /// Mean kink x in its first frame (m).
    #[serde(deserialize_with = "crate::nan::de")]
    pub kink_x_start_m: f64,
    /// Large-grain diameter (m).
    pub large_diameter_m: f64,
    /// Layer depth (m).
    pub layer_depth_m: f64,
    /// Leak events.
    pub leak_events: usize,
    /// Kink speed at leak-out, layer depths per 2T ([`Trapping::leak_kink_speed`]).
    #[serde(deserialize_with = "crate::nan::de")]
    pub leak_kink_speed_depths_per_2t: f64,
    /// Standard error of the kink speed at leak-out, layer depths per 2T.
    #[serde(deserialize_with = "crate::nan::de")]
    pub leak_kink_speed_err_depths_per_2t: f64,
    /// Standard error of the kink speed at leak-out (m/s).
    #[serde(deserialize_with = "crate::nan::de")]
    pub leak_kink_speed_err_m_s: f64,
    /// Kink speed at leak-out (m/s).
    #[serde(deserialize_with = "crate::nan::de")]
    pub leak_kink_speed_m_s: f64,
    /// Largest |kink speed| while a grain stayed trapped, layer depths per 2T.
    #[serde(deserialize_with = "crate::nan::de")]
    pub max_held_kink_speed_depths_per_2t: f64,
    /// Largest |kink speed| while a grain stayed trapped (m/s).
    #[serde(deserialize_with = "crate::nan::de")]
    pub max_held_kink_speed_m_s: f64,
    /// Monolayer bound over the zone per unit kink length (1/m).
    #[serde(deserialize_with = "crate::nan::de")]
    pub monolayer_bound_per_m: f64,
    /// MSD of the diffusing stretches.
    pub msd: Vec<MsdPoint>,
    /// Drive period (s).
    pub period_s: f64,
    /// The rules, in one line.
    pub rules: String,
    /// Mean segregation index S(t) over the last fifth of the frames with a kink line
    /// ([`super::kinetics`]).
    #[serde(default = "crate::nan::missing", deserialize_with = "crate::nan::de")]
    pub segregation_index_end: f64,
    /// Segregation index in the first frame with a kink line.
    #[serde(default = "crate::nan::missing", deserialize_with = "crate::nan::de")]
    pub segregation_index_start: f64,
    /// Where the tracks came from.
    pub source: String,
    /// Median time from a grain's first point to its trapping, in periods T.
    #[serde(deserialize_with = "crate::nan::de")]
    pub time_to_trap_median_periods: f64,
    /// The same in seconds.
    #[serde(deserialize_with = "crate::nan::de")]
    pub time_to_trap_median_s: f64,
    /// Trap distance (m).
    pub trap_distance_m: f64,
    /// Trapped count in the last frame.
    pub trapped_at_end: usize,
    /// Trapped count in the first frame with a kink.
    pub trapped_at_start: usize,
    /// Trapped per length over the bound.
    #[serde(deserialize_with = "crate::nan::de")]
    pub trapped_fraction_of_bound: f64,
    /// Standard error of the trapped count per unit kink length (1/m).
    #[serde(deserialize_with = "crate::nan::de")]
    pub trapped_per_length_err_per_m: f64,
    /// Trapped grains per unit kink length (1/m), last fifth of the frames.
    #[serde(deserialize_with = "crate::nan::de")]
    pub trapped_per_length_per_m: f64,
    /// Standard error of [`Self::trapped_slope_end_per_s`] (1/s).
    #[serde(default = "crate::nan::missing", deserialize_with = "crate::nan::de")]
    pub trapped_slope_end_err_per_s: f64,
    /// Slope of the trapped count over the last fifth of the frames (grains/s): saturated
    /// when within two standard errors of zero.
    #[serde(default = "crate::nan::missing", deserialize_with = "crate::nan::de")]
    pub trapped_slope_end_per_s: f64,
    /// The units.
    pub units: String,
    /// Standard error of the zone width (m).
    #[serde(deserialize_with = "crate::nan::de")]
    pub zone_width_err_m: f64,
    /// Zone width (m): grains start moving towards the kink within half of it.
    #[serde(deserialize_with = "crate::nan::de")]
    pub zone_width_m: f64,
}

/// The rules in [`TrappingSummary::rules`].
pub const RULES: &str = "kinkseg_analysis::trapping module docs: trapped |d| <= trap distance, leaked beyond 2x once trapped; zone edge = outer edge of the contiguous |d| bins (width = trap distance) whose mean d|d|/dt < -2 SE, over each grain's points before it is first trapped; MSD of diffusing stretches fitted by 4Dt + c; leak-out kink speed = mean +- SE of |kink speed| at the leak events";

impl TrappingSummary {
    /// The summary of `r`, analysed with `p`, from `source` (a description of the input).
    pub fn new(source: &str, r: &Trapping, p: &TrappingParams) -> Self {
        let per_2t = 2.0 * p.period_s / p.layer_depth_m; // m/s → layer depths per 2T
        let leak = r.leak_kink_speed();
        let times: Vec<f64> = r.grains.iter().filter_map(|g| g.time_to_trap_s).collect();
        let kx: Vec<f64> = r
            .per_frame
            .iter()
            .map(|f| f.kink_x_m)
            .filter(|v| v.is_finite())
            .collect();
        let opt = |o: Option<Estimate>| o.unwrap_or(Estimate::NAN);
        let (zone, approach, diffusion) = (
            opt(r.zone_width_m),
            opt(r.approach_speed_m_s),
            opt(r.diffusion_m2_s),
        );
        let bound = r.monolayer_bound_per_m.unwrap_or(f64::NAN);
        let count = |s: State| {
            r.grains
                .iter()
                .filter(|g| g.state.last() == Some(&s))
                .count()
        };
        let time_to_trap = median(&times);
        let seg = super::kinetics::segregation(r, p);
        // The last fifth of the frames with a kink line (a kink swept into a wall has none).
        let finite: Vec<f64> = seg
            .index
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .collect();
        let (slope, slope_err) = super::kinetics::trapped_slope_end(r);
        Self {
            approach_profile: r.approach_profile.clone(),
            approach_speed_err_m_s: approach.err,
            approach_speed_m_s: approach.value,
            diffusion_err_m2_s: diffusion.err,
            diffusion_m2_s: diffusion.value,
            final_states: FinalStates {
                approaching: count(State::Approaching),
                diffusing: count(State::Diffusing),
                leaked: count(State::Leaked),
                trapped: count(State::Trapped),
            },
            frame_interval_s: p.frame_interval_s,
            frames: r.per_frame.len(),
            grains: r.grains.len(),
            kink_length_m: p.kink_length_m,
            kink_speed_max_m_s: r
                .per_frame
                .iter()
                .map(|f| f.kink_speed_m_s.abs())
                .filter(|v| v.is_finite())
                .fold(f64::NAN, f64::max),
            kink_x_end_m: kx.last().copied().unwrap_or(f64::NAN),
            kink_x_start_m: kx.first().copied().unwrap_or(f64::NAN),
            large_diameter_m: p.large_diameter_m,
            layer_depth_m: p.layer_depth_m,
            leak_events: r.leak_kink_speeds_m_s.len(),
            leak_kink_speed_depths_per_2t: leak.value * per_2t,
            leak_kink_speed_err_depths_per_2t: leak.err * per_2t,
            leak_kink_speed_err_m_s: leak.err,
            leak_kink_speed_m_s: leak.value,
            max_held_kink_speed_depths_per_2t: r.max_held_kink_speed_m_s * per_2t,
            max_held_kink_speed_m_s: r.max_held_kink_speed_m_s,
            monolayer_bound_per_m: bound,
            msd: r.msd.clone(),
            period_s: p.period_s,
            rules: RULES.into(),
            segregation_index_end: super::kinetics::mean_finite(
                &finite[finite.len() - finite.len().div_ceil(5)..],
            ),
            segregation_index_start: seg
                .index
                .iter()
                .copied()
                .find(|v| v.is_finite())
                .unwrap_or(f64::NAN),
            source: source.into(),
            time_to_trap_median_periods: time_to_trap / p.period_s,
            time_to_trap_median_s: time_to_trap,
            trap_distance_m: p.trap_distance_m,
            trapped_at_end: r.per_frame.last().map_or(0, |f| f.trapped),
            trapped_at_start: r
                .per_frame
                .iter()
                .find(|f| f.kink_x_m.is_finite())
                .map_or(0, |f| f.trapped),
            trapped_fraction_of_bound: r.trapped_per_length_per_m.value / bound,
            trapped_per_length_err_per_m: r.trapped_per_length_per_m.err,
            trapped_per_length_per_m: r.trapped_per_length_per_m.value,
            trapped_slope_end_err_per_s: slope_err,
            trapped_slope_end_per_s: slope,
            units: "SI: m, s; speeds m/s; *_depths_per_2t in layer depths per 2T".into(),
            zone_width_err_m: zone.err,
            zone_width_m: zone.value,
        }
    }

    /// The zone width (m).
    pub fn zone_width(&self) -> Estimate {
        Estimate {
            value: self.zone_width_m,
            err: self.zone_width_err_m,
        }
    }

    /// Trapped grains per unit kink length (1/m).
    pub fn trapped_per_length(&self) -> Estimate {
        Estimate {
            value: self.trapped_per_length_per_m,
            err: self.trapped_per_length_err_per_m,
        }
    }

    /// The approach speed (m/s).
    pub fn approach_speed(&self) -> Estimate {
        Estimate {
            value: self.approach_speed_m_s,
            err: self.approach_speed_err_m_s,
        }
    }

    /// The kink speed at leak-out, layer depths per 2T.
    pub fn leak_kink_speed_depths_per_2t(&self) -> Estimate {
        Estimate {
            value: self.leak_kink_speed_depths_per_2t,
            err: self.leak_kink_speed_err_depths_per_2t,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trapping::GrainHistory;

    /// The fields stay in alphabetical order, so the file's keys keep theirs: written as a
    /// struct and as a JSON map (whose keys serde_json sorts), the texts are the same.
    #[test]
    fn fields_are_in_alphabetical_order() {
        let r = Trapping {
            grains: vec![GrainHistory {
                id: 0,
                t_s: vec![0.0],
                x_m: vec![0.0],
                y_m: vec![0.0],
                distance_m: vec![0.0],
                radial_speed_m_s: vec![f64::NAN],
                state: vec![State::Trapped],
                time_to_trap_s: None,
            }],
            zone_width_m: None,
            approach_profile: vec![ApproachBin {
                distance_m: 1.0,
                err_m_s: 0.1,
                points: 3,
                radial_speed_m_s: -1.0,
            }],
            approach_speed_m_s: None,
            per_frame: Vec::new(),
            trapped_per_length_per_m: Estimate::NAN,
            monolayer_bound_per_m: None,
            diffusion_m2_s: None,
            msd: vec![MsdPoint {
                lag_s: 1.0,
                msd_m2: 1.0,
                pairs: 5,
            }],
            leak_kink_speeds_m_s: Vec::new(),
            max_held_kink_speed_m_s: 0.0,
        };
        let p = TrappingParams {
            frame_interval_s: 0.01,
            period_s: 0.01,
            layer_depth_m: 1e-3,
            large_diameter_m: 5e-4,
            trap_distance_m: 1e-3,
            half_window: 2,
            period_y_m: None,
            kink_length_m: 1e-2,
            field_x_m: None,
        };
        let s = TrappingSummary::new("t", &r, &p);
        let as_struct = serde_json::to_string(&s).unwrap();
        let as_map = serde_json::to_string(&serde_json::to_value(&s).unwrap()).unwrap();
        assert_eq!(as_struct, as_map);
    }
}
