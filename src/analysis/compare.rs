//! Measured against simulated, one rule per quantity and one verdict rule.
//!
//! - **Zone width**: measured from where tracked grains start moving towards the kink
//!   ([`crate::trapping`]); simulated from the |u|² profile of the simulation ([`crate::flow`],
//!   the paper's Fig. 4 definition), or from a sweep's fit of width against V_max at the
//!   measured V_max ([`ZoneFit`]); and, for a simulation, also by the measured rule applied to
//!   the simulation's own large grains (so that the two definitions can be told apart from the
//!   two systems).
//! - **Trapped grains per unit kink length** (last fifth of the run).
//! - **Approach speed** towards the kink (mean d|d|/dt inside the zone).
//! - **Kink speed at leak-out** (layer depths per 2T; the paper: about 2): the summaries' own
//!   value ([`crate::trapping::Trapping::leak_kink_speed`]), so the report shows one number.
//!
//! Verdict ([`Quantity::verdict`]): *agrees* when |measured − simulated| ≤ 2·√(σ_m² + σ_s²),
//! *differs* otherwise, *not available* when either side lacks the value, *no uncertainty*
//! when either lacks its error.

use serde::{Deserialize, Serialize};

use crate::Estimate;
use crate::flow::FlowSummary;
use crate::trapping::TrappingSummary;

/// The verdict rule, in one line.
pub const RULE: &str = "agrees when |m - s| <= 2 sqrt(sm^2 + ss^2)";

/// The verdict on one quantity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Verdict {
    /// Within two combined standard errors.
    #[serde(rename = "agrees")]
    Agrees,
    /// Beyond them.
    #[serde(rename = "differs")]
    Differs,
    /// A side lacks the value.
    #[serde(rename = "not available")]
    NotAvailable,
    /// A side lacks the uncertainty.
    #[serde(rename = "no uncertainty")]
    NoUncertainty,
}

impl Verdict {
    /// As written in compare.json and the report.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Agrees => "agrees",
            Verdict::Differs => "differs",
            Verdict::NotAvailable => "not available",
            Verdict::NoUncertainty => "no uncertainty",
        }
    }
}

/// One compared quantity: value ± uncertainty on each side, in `unit`.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantity {
    /// What it is.
    pub name: String,
    /// Its unit.
    pub unit: String,
    /// Measured value and uncertainty (NaN: not available).
    pub measured: Estimate,
    /// Simulated value and uncertainty.
    pub simulated: Estimate,
    /// Where the simulated value comes from.
    pub simulated_from: String,
}

impl Quantity {
    fn new(name: &str, unit: &str, measured: Estimate, simulated: Estimate, from: &str) -> Self {
        Self {
            name: name.into(),
            unit: unit.into(),
            measured,
            simulated,
            simulated_from: from.into(),
        }
    }

    /// The verdict by the module's rule.
    pub fn verdict(&self) -> Verdict {
        let (m, s) = (self.measured, self.simulated);
        if !(m.value.is_finite() && s.value.is_finite()) {
            return Verdict::NotAvailable;
        }
        if !(m.err.is_finite() && s.err.is_finite()) {
            return Verdict::NoUncertainty;
        }
        if (m.value - s.value).abs() <= 2.0 * (m.err * m.err + s.err * s.err).sqrt() {
            Verdict::Agrees
        } else {
            Verdict::Differs
        }
    }
}

/// A sweep's fit of zone width against V_max (`fit.json` of `kinkseg sweep gather`): the keys
/// the comparison reads.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ZoneFit {
    /// Slope (s).
    #[serde(deserialize_with = "crate::nan::de")]
    pub slope_s: f64,
    /// Its standard error (s).
    #[serde(deserialize_with = "crate::nan::de")]
    pub slope_err_s: f64,
    /// Intercept (m).
    #[serde(deserialize_with = "crate::nan::de")]
    pub intercept_m: f64,
    /// Its standard error (m).
    #[serde(deserialize_with = "crate::nan::de")]
    pub intercept_err_m: f64,
    /// Covariance of slope and intercept (m s).
    #[serde(deserialize_with = "crate::nan::de")]
    pub cov_slope_intercept_m_s: f64,
    /// χ² per degree of freedom (the errors are scaled by it when it exceeds 1).
    #[serde(deserialize_with = "crate::nan::de")]
    pub chi2_per_dof: f64,
}

impl ZoneFit {
    /// The fitted width (m) at `v_max` (m/s), its error propagated with the covariance.
    pub fn at(&self, v_max: f64) -> Estimate {
        let scale = self.chi2_per_dof.max(1.0);
        let cov = if self.cov_slope_intercept_m_s.is_finite() {
            self.cov_slope_intercept_m_s
        } else {
            0.0
        };
        let (sa, sb) = (self.slope_err_s, self.intercept_err_m);
        let var = (v_max * v_max * sa * sa + sb * sb + 2.0 * v_max * cov)
            * if scale.is_finite() { scale } else { 1.0 };
        Estimate {
            value: self.slope_s * v_max + self.intercept_m,
            err: var.max(0.0).sqrt(),
        }
    }
}

/// Where the measured zone width is compared.
const ZONE: &str = "trapping zone width";

/// The measured trapping against a sweep's fit at the measured `v_max` (m/s).
pub fn against_sweep(
    measured: &TrappingSummary,
    fit: &ZoneFit,
    v_max: f64,
    sweep: &str,
) -> Vec<Quantity> {
    vec![Quantity::new(
        ZONE,
        "mm",
        measured.zone_width().scaled(1e3),
        fit.at(v_max).scaled(1e3),
        &format!("sweep fit at V_max = {v_max:.4} m/s ({sweep})"),
    )]
}

/// The measured trapping against a simulation: its flow's zone width, and its own large
/// grains' trapping by the same rule as the measured side.
pub fn against_simulation(
    measured: &TrappingSummary,
    flow: &FlowSummary,
    simulated: &TrappingSummary,
) -> Vec<Quantity> {
    let same = "the simulation's own large grains, same rule";
    let (m, s) = (measured, simulated);
    vec![
        Quantity::new(
            ZONE,
            "mm",
            m.zone_width().scaled(1e3),
            flow.zone_width().scaled(1e3),
            "|u|² profile of the simulation (analyze SIMDIR)",
        ),
        Quantity::new(
            "trapping zone width (grain-approach rule)",
            "mm",
            m.zone_width().scaled(1e3),
            s.zone_width().scaled(1e3),
            same,
        ),
        Quantity::new(
            "trapped grains per unit kink length",
            "1/mm",
            m.trapped_per_length().scaled(1e-3),
            s.trapped_per_length().scaled(1e-3),
            same,
        ),
        Quantity::new(
            "approach speed towards the kink",
            "mm/s",
            m.approach_speed().scaled(1e3),
            s.approach_speed().scaled(1e3),
            same,
        ),
        Quantity::new(
            "kink speed at leak-out",
            "layer depths / 2T",
            m.leak_kink_speed_depths_per_2t(),
            s.leak_kink_speed_depths_per_2t(),
            same,
        ),
    ]
}

/// One row of `compare.json` (fields in the file's key order).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuantityRow {
    /// Measured value.
    #[serde(deserialize_with = "crate::nan::de")]
    pub measured: f64,
    /// Its uncertainty.
    #[serde(deserialize_with = "crate::nan::de")]
    pub measured_err: f64,
    /// What it is.
    pub name: String,
    /// Simulated value.
    #[serde(deserialize_with = "crate::nan::de")]
    pub simulated: f64,
    /// Its uncertainty.
    #[serde(deserialize_with = "crate::nan::de")]
    pub simulated_err: f64,
    /// Where the simulated value comes from.
    pub simulated_from: String,
    /// Its unit.
    pub unit: String,
    /// The verdict.
    pub verdict: Verdict,
}

impl From<&Quantity> for QuantityRow {
    fn from(q: &Quantity) -> Self {
        Self {
            measured: q.measured.value,
            measured_err: q.measured.err,
            name: q.name.clone(),
            simulated: q.simulated.value,
            simulated_err: q.simulated.err,
            simulated_from: q.simulated_from.clone(),
            unit: q.unit.clone(),
            verdict: q.verdict(),
        }
    }
}

/// `compare.json`, typed (fields in the file's key order).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompareSummary {
    /// The measured folder.
    pub measured: String,
    /// The quantities.
    pub quantities: Vec<QuantityRow>,
    /// The verdict rule.
    pub rule: String,
    /// The simulated folder.
    pub simulated: String,
    /// V_max used (m/s).
    #[serde(deserialize_with = "crate::nan::de")]
    pub v_max_m_s: f64,
}

impl CompareSummary {
    /// The summary of `quantities` compared between `measured` and `simulated` at `v_max_m_s`.
    pub fn new(measured: &str, simulated: &str, v_max_m_s: f64, quantities: &[Quantity]) -> Self {
        Self {
            measured: measured.into(),
            quantities: quantities.iter().map(QuantityRow::from).collect(),
            rule: RULE.into(),
            simulated: simulated.into(),
            v_max_m_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trapping::{GrainHistory, State, Trapping, TrappingParams, TrappingSummary};

    fn e(value: f64, err: f64) -> Estimate {
        Estimate { value, err }
    }

    #[test]
    fn verdicts_on_constructed_numbers() {
        let q = |m: Estimate, s: Estimate| Quantity::new("q", "mm", m, s, "t").verdict();
        assert_eq!(q(e(1.0, 0.1), e(1.2, 0.1)), Verdict::Agrees); // 0.2 ≤ 2·0.141
        assert_eq!(q(e(1.0, 0.1), e(1.3, 0.1)), Verdict::Differs); // 0.3 > 0.283
        assert_eq!(q(e(f64::NAN, 0.1), e(1.0, 0.1)), Verdict::NotAvailable);
        assert_eq!(q(e(1.0, f64::NAN), e(1.0, 0.1)), Verdict::NoUncertainty);
        assert_eq!(
            serde_json::to_string(&Verdict::NotAvailable).unwrap(),
            "\"not available\""
        );
    }

    #[test]
    fn a_sweep_fit_is_evaluated_with_its_covariance() {
        let fit = ZoneFit {
            slope_s: 0.01,
            slope_err_s: 0.001,
            intercept_m: 1e-3,
            intercept_err_m: 1e-4,
            cov_slope_intercept_m_s: -5e-8,
            chi2_per_dof: 0.5, // below 1: no scaling
        };
        let w = fit.at(0.2);
        assert!((w.value - 3e-3).abs() < 1e-15);
        let var: f64 = 0.04 * 1e-6 + 1e-8 + 2.0 * 0.2 * -5e-8;
        assert!((w.err - var.sqrt()).abs() < 1e-15);
    }

    /// The two-values defect: `analyze` wrote the median leak-out kink speed and `compare`
    /// the mean ± SE. Leak events at 1, 1, 4 m/s (median 1, mean 2): the summary and the
    /// comparison now carry the same mean ± SE, so report.html shows one value.
    #[test]
    fn the_leak_out_speed_is_one_value_in_analysis_and_comparison() {
        let p = TrappingParams {
            frame_interval_s: 0.01,
            period_s: 0.01,
            layer_depth_m: 1e-3,
            large_diameter_m: 5e-4,
            trap_distance_m: 1e-3,
            half_window: 2,
            period_y_m: None,
            kink_length_m: 1e-2,
        };
        let r = Trapping {
            grains: vec![GrainHistory {
                id: 0,
                t_s: vec![0.0],
                x_m: vec![0.0],
                y_m: vec![0.0],
                distance_m: vec![0.0],
                radial_speed_m_s: vec![f64::NAN],
                state: vec![State::Leaked],
                time_to_trap_s: None,
            }],
            zone_width_m: None,
            approach_profile: Vec::new(),
            approach_speed_m_s: None,
            per_frame: Vec::new(),
            trapped_per_length_per_m: e(0.0, 0.0),
            monolayer_bound_per_m: None,
            diffusion_m2_s: None,
            msd: Vec::new(),
            leak_kink_speeds_m_s: vec![1.0, 1.0, 4.0],
            max_held_kink_speed_m_s: 0.0,
        };
        let s = TrappingSummary::new("constructed", &r, &p);
        let per_2t = 2.0 * 0.01 / 1e-3;
        assert_eq!(s.leak_kink_speed_m_s, 2.0); // the mean, not the median 1
        assert!((s.leak_kink_speed_err_m_s - 1.0).abs() < 1e-12); // √(3/3) = 1
        let flow: FlowSummary = serde_json::from_str(FLOW).unwrap();
        let q = against_simulation(&s, &flow, &s);
        let leak = q
            .iter()
            .find(|q| q.name == "kink speed at leak-out")
            .unwrap();
        assert_eq!(leak.measured.value, s.leak_kink_speed_depths_per_2t);
        assert_eq!(leak.measured.value, 2.0 * per_2t);
        assert_eq!(leak.measured.err, s.leak_kink_speed_err_depths_per_2t);
        // And the file round-trips: what compare reads back is what analyze wrote.
        let back: TrappingSummary =
            serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
        assert_eq!(back.leak_kink_speed_m_s, s.leak_kink_speed_m_s);
        assert!(back.zone_width_m.is_nan()); // null → NaN
    }

    /// A missing key is an error that names it, never a NaN.
    #[test]
    fn a_missing_key_is_an_error_naming_it() {
        let text = FLOW.replace("\"zone_width_m\": 0.002,", "");
        let e = serde_json::from_str::<FlowSummary>(&text).unwrap_err();
        assert!(
            e.to_string().contains("missing field `zone_width_m`"),
            "{e}"
        );
    }

    const FLOW: &str = r#"{
  "simdir": "s", "strobes": 10, "pairs_used": 8, "period_s": 0.01,
  "kink_x_start_m": 0.004, "kink_x_end_m": 0.004, "kink_drift_m": 0.0,
  "kink_drift_zone_widths": 0.0,
  "zone_width_m": 0.002, "zone_width_err_m": null, "zone_width_sigma": 6.0,
  "zone_width_5pct_m": 0.0025, "zone_width_20pct_m": 0.0015,
  "zone_width_grain_energy_m": null,
  "zone_threshold_rule": "r", "u2_far_field_m3_s2": 1e-10, "u2_far_field_sd_m3_s2": 1e-11,
  "far_field_bins": 40, "u2_peak_m3_s2": 1e-8, "zone_contrast": 990.0,
  "zone_resolved": true, "zone_unresolved_reason": "", "block_periods": 2.0,
  "v_max_m_s": 0.2, "roll_circulation_time_s": 0.1, "roll_circulation_periods": 10.0,
  "downflow_at_kink_m_s": -0.001, "large_grains": 0,
  "large_mean_distance_start_m": null, "large_mean_distance_end_m": null
}"#;
}
