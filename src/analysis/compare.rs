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
//! One rule per quantity ([`Rules`]): every row but one is computed by the same code on both
//! sides, and its verdict is the comparison's. The row that holds the measured grain-approach
//! zone against the simulated |u|² width (or a sweep's fitted width at the measured V_max) is
//! the paper's own comparison of two different rules: it gets a verdict only through the ratio
//! R of the two rules measured on the simulation side (the simulation's grain-approach zone
//! over its |u|² width), the measured zone held against R × the |u|² width with R's error
//! propagated (R and W taken as independent); without a ratio it says so (*two rules*). On a
//! single simulation R × W is the simulation's own grain-approach zone, so the two-rule row's
//! verdict is the same-rule row's with a larger (conservatively propagated) error: the
//! same-rule row is the test, the two-rule row shows R.
//!
//! Verdict ([`Quantity::verdict`]): *agrees* when |measured − simulated| ≤ 2·√(σ_m² + σ_s²),
//! *differs* otherwise, *not available* when either side lacks the value (the row says why:
//! [`Quantity::missing`]), *no uncertainty* when either lacks its error, *two rules* for a
//! two-rule row without a ratio.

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
    /// Two different rules and no ratio between them: no verdict.
    #[serde(rename = "two rules")]
    TwoRules,
}

impl Verdict {
    /// As written in compare.json and the report.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Agrees => "agrees",
            Verdict::Differs => "differs",
            Verdict::NotAvailable => "not available",
            Verdict::NoUncertainty => "no uncertainty",
            Verdict::TwoRules => "two rules",
        }
    }
}

/// How the two sides of a quantity are measured (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rules {
    /// The same code on both sides.
    Same,
    /// Two different rules; `ratio` is R = (the simulation's value by the measured side's
    /// rule) / (its value by the simulated side's rule), NaN when not measured.
    Two {
        /// R ± its error.
        ratio: Estimate,
    },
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
    /// Same rule on both sides, or two.
    pub rules: Rules,
    /// Why a value is missing and what would give it (empty when both are there).
    pub missing: String,
}

impl Quantity {
    fn new(name: &str, unit: &str, measured: Estimate, simulated: Estimate, from: &str) -> Self {
        Self {
            name: name.into(),
            unit: unit.into(),
            measured,
            simulated,
            simulated_from: from.into(),
            rules: Rules::Same,
            missing: String::new(),
        }
    }

    /// The same quantity with the reasons for a missing value on each side (each used only
    /// when that side's value is missing).
    fn why(mut self, measured: &str, simulated: &str) -> Self {
        let mut r = Vec::new();
        if !self.measured.value.is_finite() {
            r.push(format!("measured: {measured}"));
        }
        if !self.simulated.value.is_finite() {
            r.push(format!("simulated: {simulated}"));
        }
        self.missing = r.join("; ");
        self
    }

    /// What the measured value is held against: the simulated value, or for two rules R × it
    /// with R's error propagated, err² = (R σ_s)² + (s σ_R)² (NaN without R).
    pub fn expected(&self) -> Estimate {
        expected(self.rules, self.simulated)
    }

    /// The verdict by the module's rule.
    pub fn verdict(&self) -> Verdict {
        let (m, s) = (self.measured, self.simulated);
        if !(m.value.is_finite() && s.value.is_finite()) {
            return Verdict::NotAvailable;
        }
        if let Rules::Two { ratio } = self.rules
            && !ratio.value.is_finite()
        {
            return Verdict::TwoRules;
        }
        let s = self.expected();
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

/// What a measured value is held against under `rules` ([`Quantity::expected`]).
fn expected(rules: Rules, s: Estimate) -> Estimate {
    match rules {
        Rules::Same => s,
        Rules::Two { ratio } => Estimate {
            value: ratio.value * s.value,
            err: (ratio.value * s.err).hypot(s.value * ratio.err),
        },
    }
}

/// R = a / b with its error, (σ_R/R)² = (σ_a/a)² + (σ_b/b)² (the two taken as independent).
pub fn ratio(a: Estimate, b: Estimate) -> Estimate {
    let value = a.value / b.value;
    Estimate {
        value,
        err: value.abs() * (a.err / a.value).hypot(b.err / b.value),
    }
}

/// Why a tracked or simulated trapping summary lacks each value, from its own counts.
struct Missing<'a>(&'a TrappingSummary);

impl Missing<'_> {
    fn frames(&self) -> Option<String> {
        (self.0.frames < 10).then(|| {
            format!(
                "too few frames ({}; the analysis needs about 10 or more)",
                self.0.frames
            )
        })
    }
    fn zone(&self) -> String {
        self.frames().unwrap_or_else(|| {
            "no grain approached the kink from outside the trap distance: start large grains farther from the kink than the zone (and 15 σ from the walls)".into()
        })
    }
    fn trapped(&self) -> String {
        self.frames().unwrap_or_else(|| {
            if self.0.grains == 0 {
                "no large grain was tracked".into()
            } else {
                "no kink line in the last fifth of the frames".into()
            }
        })
    }
    fn approach(&self) -> String {
        self.frames().unwrap_or_else(|| {
            "no grain moved towards the kink inside the zone (or no zone)".into()
        })
    }
    fn leak(&self) -> String {
        if self.0.leak_events == 0 {
            "no leak event: no trapped grain left the kink; a kink moved faster (a Δφ step) would give one".into()
        } else {
            format!("{} leak event(s) without a kink speed", self.0.leak_events)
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

/// The measured trapping against a sweep's fit at the measured `v_max` (m/s).
pub fn against_sweep(
    measured: &TrappingSummary,
    fit: &ZoneFit,
    v_max: f64,
    sweep: &str,
) -> Vec<Quantity> {
    let mut q = Quantity::new(
        ZONE_TWO_RULES,
        "mm",
        measured.zone_width().scaled(1e3),
        fit.at(v_max).scaled(1e3),
        &format!("|u|² width of the sweep's fit at V_max = {v_max:.4} m/s ({sweep}); two rules, no ratio measured"),
    )
    .why(
        &Missing(measured).zone(),
        "the sweep's fit gives no width (fewer than 2 resolved points?)",
    );
    q.rules = Rules::Two {
        ratio: Estimate::NAN,
    };
    vec![q]
}

/// What would give an unresolved |u|² zone a value (the reasons are `flow::zone::resolution`'s).
const UNRESOLVED_REMEDY: &str = "what would give it: more strobes with the kink held still (the contrast grows with the pairs read), a box long enough for a quiet far field, or `analyze SIMDIR --flow-until` ending before the kink moves";

/// The two-rule zone row's name.
const ZONE_TWO_RULES: &str =
    "trapping zone width: grain approach (measured) vs |u|² (simulated), two rules";

/// The measured trapping against a simulation: its flow's zone width, and its own large
/// grains' trapping by the same rule as the measured side.
pub fn against_simulation(
    measured: &TrappingSummary,
    flow: &FlowSummary,
    simulated: &TrappingSummary,
) -> Vec<Quantity> {
    let same = "the simulation's own large grains, same rule";
    let (m, s) = (measured, simulated);
    let (mw, sw) = (Missing(m), Missing(s));
    // An unresolved |u|² zone (the flow analysis's own rule: contrast, kink drift, quiet far
    // field) is no value, here as in a sweep's fit.
    let flow_w = if flow.zone_resolved {
        flow.zone_width().scaled(1e3)
    } else {
        Estimate::NAN
    };
    let flow_why = if flow.zone_resolved {
        "no |u|² zone in analysis.json (rerun `kinkseg analyze SIMDIR`)".to_string()
    } else {
        format!(
            "the simulation's |u|² zone ({:.3} mm) is unresolved: {}; {UNRESOLVED_REMEDY}",
            flow.zone_width_m * 1e3,
            flow.zone_unresolved_reason
        )
    };
    let r = ratio(s.zone_width().scaled(1e3), flow_w);
    let mut two = Quantity::new(
        ZONE_TWO_RULES,
        "mm",
        m.zone_width().scaled(1e3),
        flow_w,
        &if r.value.is_finite() {
            format!(
                "|u|² profile of the simulation (analyze SIMDIR); ratio R = grain-approach / |u|² on the simulation = {:.3} ± {:.3}: R × |u|² is the same-rule row's simulated value",
                r.value, r.err
            )
        } else {
            "|u|² profile of the simulation (analyze SIMDIR); the ratio R = grain-approach / |u|² on the simulation is not measured (one of the two is missing), so this row gets no verdict".to_string()
        },
    )
    .why(&mw.zone(), &flow_why);
    two.rules = Rules::Two { ratio: r };
    vec![
        two,
        Quantity::new(
            "trapping zone width (grain-approach rule)",
            "mm",
            m.zone_width().scaled(1e3),
            s.zone_width().scaled(1e3),
            same,
        )
        .why(&mw.zone(), &sw.zone()),
        Quantity::new(
            "trapped grains per unit kink length",
            "1/mm",
            m.trapped_per_length().scaled(1e-3),
            s.trapped_per_length().scaled(1e-3),
            same,
        )
        .why(&mw.trapped(), &sw.trapped()),
        Quantity::new(
            "approach speed towards the kink",
            "mm/s",
            m.approach_speed().scaled(1e3),
            s.approach_speed().scaled(1e3),
            same,
        )
        .why(&mw.approach(), &sw.approach()),
        Quantity::new(
            "kink speed at leak-out",
            "layer depths / 2T",
            m.leak_kink_speed_depths_per_2t(),
            s.leak_kink_speed_depths_per_2t(),
            same,
        )
        .why(&mw.leak(), &sw.leak()),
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
    /// `same` (one rule on both sides) or `two rules`.
    pub rules: String,
    /// For two rules: R, the ratio of the two rules on the simulation (NaN: not measured).
    #[serde(deserialize_with = "crate::nan::de")]
    pub ratio: f64,
    /// Its uncertainty.
    #[serde(deserialize_with = "crate::nan::de")]
    pub ratio_err: f64,
    /// Why a value is missing and what would give it (empty when both are there).
    pub missing: String,
}

impl From<&Quantity> for QuantityRow {
    fn from(q: &Quantity) -> Self {
        let (rules, r) = match q.rules {
            Rules::Same => ("same", Estimate::NAN),
            Rules::Two { ratio } => ("two rules", ratio),
        };
        Self {
            measured: q.measured.value,
            measured_err: q.measured.err,
            name: q.name.clone(),
            simulated: q.simulated.value,
            simulated_err: q.simulated.err,
            simulated_from: q.simulated_from.clone(),
            unit: q.unit.clone(),
            verdict: q.verdict(),
            rules: rules.into(),
            ratio: r.value,
            ratio_err: r.err,
            missing: q.missing.clone(),
        }
    }
}

impl QuantityRow {
    /// What the measured value is held against ([`Quantity::expected`]).
    pub fn expected(&self) -> Estimate {
        let s = Estimate {
            value: self.simulated,
            err: self.simulated_err,
        };
        if self.rules == "two rules" {
            let ratio = Estimate {
                value: self.ratio,
                err: self.ratio_err,
            };
            expected(Rules::Two { ratio }, s)
        } else {
            s
        }
    }

    /// How strong the test is: the smallest difference it could detect, 2√(σ_m² + σ_e²),
    /// relative to the value held against (NaN where a value or an error is missing).
    pub fn resolution(&self) -> f64 {
        let e = self.expected();
        2.0 * self.measured_err.hypot(e.err) / e.value.abs()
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

    /// The trapping parameters both constructed-summary tests use.
    fn params() -> TrappingParams {
        TrappingParams {
            frame_interval_s: 0.01,
            period_s: 0.01,
            layer_depth_m: 1e-3,
            large_diameter_m: 5e-4,
            trap_distance_m: 1e-3,
            half_window: 2,
            period_y_m: None,
            kink_length_m: 1e-2,
            field_x_m: None,
        }
    }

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

    /// Two rules: no verdict without a ratio; with R the measured value is held against
    /// R × simulated, err² = (R σ_s)² + (s σ_R)²: 2.0 ± 0.2 against 0.5 × (3.0 ± 0.3) with
    /// R's error 0.05: expected 1.5 ± √(0.15² + 0.15²) = 1.5 ± 0.212, |2.0 − 1.5| = 0.5 ≤
    /// 2 √(0.04 + 0.045) = 0.583: agrees; with σ_m = 0.1 the bound is 0.469: differs.
    #[test]
    fn a_two_rule_row_gets_its_verdict_only_through_the_ratio() {
        let mut q = Quantity::new("zone", "mm", e(2.0, 0.2), e(3.0, 0.3), "t");
        q.rules = Rules::Two {
            ratio: Estimate::NAN,
        };
        assert_eq!(q.verdict(), Verdict::TwoRules);
        assert_eq!(Verdict::TwoRules.as_str(), "two rules");
        q.rules = Rules::Two {
            ratio: e(0.5, 0.05),
        };
        let x = q.expected();
        assert!((x.value - 1.5).abs() < 1e-12 && (x.err - 0.15f64.hypot(0.15)).abs() < 1e-12);
        assert_eq!(q.verdict(), Verdict::Agrees);
        q.measured = e(2.0, 0.1);
        assert_eq!(q.verdict(), Verdict::Differs);
        // Held directly (one rule), 2.0 against 3.0 would differ for either σ_m.
        q.rules = Rules::Same;
        assert_eq!(q.verdict(), Verdict::Differs);
        let r = ratio(e(2.0, 0.2), e(4.0, 0.4));
        assert!((r.value - 0.5).abs() < 1e-12 && (r.err - 0.5 * 0.1f64.hypot(0.1)).abs() < 1e-12);
        // compare.json's row holds the same: R × s, and the test's resolution
        // 2√(0.1² + 0.212²)/1.5 = 0.313.
        q.rules = Rules::Two {
            ratio: e(0.5, 0.05),
        };
        let row = QuantityRow::from(&q);
        assert_eq!(row.expected(), q.expected());
        let want = 2.0 * 0.1f64.hypot(0.15f64.hypot(0.15)) / 1.5;
        assert!(
            (row.resolution() - want).abs() < 1e-12,
            "{}",
            row.resolution()
        );
        q.measured = e(f64::NAN, f64::NAN);
        assert!(QuantityRow::from(&q).resolution().is_nan());
    }

    /// A missing value names its side and the reason from the summary's own counts: a run
    /// with no frames and no leak event says "too few frames" for the zone and "no leak event"
    /// for the leak-out speed, on both sides; a sweep fit's row names the measured side only.
    #[test]
    fn a_missing_value_says_why() {
        let p = params();
        let r = Trapping {
            grains: Vec::new(),
            zone_width_m: None,
            approach_profile: Vec::new(),
            approach_speed_m_s: None,
            per_frame: Vec::new(),
            trapped_per_length_per_m: e(f64::NAN, f64::NAN),
            monolayer_bound_per_m: None,
            diffusion_m2_s: None,
            msd: Vec::new(),
            leak_kink_speeds_m_s: Vec::new(),
            max_held_kink_speed_m_s: 0.0,
        };
        let s = TrappingSummary::new("constructed", &r, &p);
        let flow: FlowSummary = serde_json::from_str(FLOW).unwrap();
        let q = against_simulation(&s, &flow, &s);
        let row = |name: &str| q.iter().find(|q| q.name == name).unwrap();
        let zone = row("trapping zone width (grain-approach rule)");
        assert_eq!(zone.verdict(), Verdict::NotAvailable);
        assert!(
            zone.missing.starts_with("measured: too few frames (0")
                && zone.missing.contains("; simulated: too few frames"),
            "{}",
            zone.missing
        );
        let leak = row("kink speed at leak-out");
        assert!(leak.missing.contains("no leak event"), "{}", leak.missing);
        // The two-rule row: measured side missing, the |u|² side present.
        assert!(q[0].missing.starts_with("measured: ") && !q[0].missing.contains("simulated"));
        // An unresolved |u|² zone is no value: said, with the flow analysis's reason.
        let unresolved: FlowSummary = serde_json::from_str(&FLOW.replace(
            "\"zone_resolved\": true, \"zone_unresolved_reason\": \"\"",
            "\"zone_resolved\": false, \"zone_unresolved_reason\": \"the kink drifted 0.66 zone widths\"",
        ))
        .unwrap();
        let q = against_simulation(&s, &unresolved, &s);
        assert!(q[0].simulated.value.is_nan());
        assert!(
            q[0].missing.contains("simulated: the simulation's |u|² zone (2.000 mm) is unresolved: the kink drifted 0.66 zone widths")
                && q[0].missing.contains("what would give it: more strobes with the kink held still"),
            "{}",
            q[0].missing
        );
        let fit = ZoneFit {
            slope_s: 0.01,
            slope_err_s: 0.001,
            intercept_m: 1e-3,
            intercept_err_m: 1e-4,
            cov_slope_intercept_m_s: 0.0,
            chi2_per_dof: 1.0,
        };
        let sw = against_sweep(&s, &fit, 0.1, "sw");
        assert!(matches!(sw[0].rules, Rules::Two { ratio } if ratio.value.is_nan()));
        let row = QuantityRow::from(&sw[0]);
        assert_eq!(
            (row.rules.as_str(), row.verdict),
            ("two rules", Verdict::NotAvailable)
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
        let p = params();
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
