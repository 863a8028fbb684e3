//! The trapping-zone rule on a profile I(ξ): the far field over the quiet window, the widths at
//! 5, 10 and 20 % of (peak − far field) with interpolated ends, the contrast and whether a point
//! is resolved; and the old grain-energy rule, kept for comparison (module docs of
//! [`super`]).

/// The fractions of (peak − far field) above the far field at which the zone's width is
/// reported; [`RULE_FRACTION`] is the rule's, the other two show its sensitivity.
pub const THRESHOLDS: [f64; 3] = [0.05, 0.10, 0.20];

/// The threshold of the zone rule: 10 % of (peak − far field) above the far field.
pub const RULE_FRACTION: f64 = 0.10;

/// The far field is measured at least this far from each wall (in σ): the wall rolls of
/// `paper-fig2` reach 9–12 σ in from each wall.
pub const QUIET_WALL_SIGMA: f64 = 12.0;

/// A point is resolved when its contrast is at least this ...
pub const MIN_CONTRAST: f64 = 5.0;

/// ... and its kink drifted at most this many zone widths over the run.
pub const MAX_DRIFT_ZONES: f64 = 0.25;

/// A zone found on a profile I(ξ) by [`zone_width`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Zone {
    /// Width at the rule's threshold, [`RULE_FRACTION`] (m).
    pub width_m: f64,
    /// Widths at each of [`THRESHOLDS`] (m).
    pub widths_m: [f64; 3],
    /// The far field F: the mean of I over the quiet window (0 where the box has none).
    pub far_field: f64,
    /// The standard deviation of I over the quiet window's bins (NaN with fewer than 2).
    pub far_sd: f64,
    /// Bins in the quiet window.
    pub far_bins: usize,
    /// Peak P of I near the kink.
    pub peak: f64,
}

impl Zone {
    /// The rule's threshold: F + 10 % of (P − F).
    pub fn threshold(&self) -> f64 {
        self.far_field + RULE_FRACTION * (self.peak - self.far_field)
    }

    /// Contrast (P − F) / sd(far-field bins): how far the peak stands above the far field's
    /// bin-to-bin noise (NaN without a quiet window of two bins or more).
    pub fn contrast(&self) -> f64 {
        (self.peak - self.far_field) / self.far_sd
    }
}

/// Whether bin centre `c` (m) lies in the quiet far-field window of a box `lx` long with the
/// kink at `xk`: farther than Lx/4 from the kink and at least [`QUIET_WALL_SIGMA`] σ from each
/// wall.
pub fn in_quiet_window(c: f64, lx: f64, xk: f64, sigma: f64) -> bool {
    let wall = QUIET_WALL_SIGMA * sigma;
    (c - xk).abs() > lx / 4.0 && c >= wall && c <= lx - wall
}

/// The zone of the profile `prof` on bins of `dx` around the kink at `xk` (module docs): the
/// far field F over [`in_quiet_window`] (0 where the box has no such bin), the peak P within
/// Lx/8 of the kink, and for each fraction f of [`THRESHOLDS`] the width of the contiguous
/// run of bins around the peak where I > F + f (P − F), its two ends placed by linear
/// interpolation between the bins on either side of the crossing. None when no bin near the
/// kink rises above F.
pub fn zone_width(prof: &[f64], dx: f64, xk: f64, sigma: f64) -> Option<Zone> {
    let n = prof.len();
    if n == 0 {
        return None;
    }
    let lx = n as f64 * dx;
    let centre = |i: usize| (i as f64 + 0.5) * dx;
    let far: Vec<f64> = (0..n)
        .filter(|&i| in_quiet_window(centre(i), lx, xk, sigma))
        .map(|i| prof[i])
        .collect();
    let far_field = if far.is_empty() {
        0.0
    } else {
        far.iter().sum::<f64>() / far.len() as f64
    };
    let far_sd = if far.len() > 1 {
        (far.iter().map(|v| (v - far_field).powi(2)).sum::<f64>() / (far.len() - 1) as f64).sqrt()
    } else {
        f64::NAN
    };
    let ik = ((xk / dx).max(0.0) as usize).min(n - 1);
    let reach = (lx / 8.0 / dx) as usize;
    let (lo_i, hi_i) = (ik.saturating_sub(reach), (ik + reach).min(n - 1));
    let ip = (lo_i..=hi_i).max_by(|&a, &b| prof[a].total_cmp(&prof[b]))?;
    let peak = prof[ip];
    if peak.is_nan() || peak <= far_field {
        return None;
    }
    let width_at = |f: f64| {
        let thr = far_field + f * (peak - far_field);
        let (mut a, mut b) = (ip, ip);
        while a > 0 && prof[a - 1] > thr {
            a -= 1;
        }
        while b + 1 < n && prof[b + 1] > thr {
            b += 1;
        }
        // Where I crosses thr between bin k (below) and bin k ± 1 (above): a fraction
        // (thr − I_k) / (I_{k±1} − I_k) of a bin from k's centre.
        let left = if a == 0 {
            0.0
        } else {
            centre(a - 1) + dx * (thr - prof[a - 1]) / (prof[a] - prof[a - 1])
        };
        let right = if b + 1 == n {
            lx
        } else {
            centre(b + 1) - dx * (thr - prof[b + 1]) / (prof[b] - prof[b + 1])
        };
        right - left
    };
    let widths_m = THRESHOLDS.map(width_at);
    Some(Zone {
        width_m: width_at(RULE_FRACTION),
        widths_m,
        far_field,
        far_sd,
        far_bins: far.len(),
        peak,
    })
}

/// The old rule (before 2026-12-24), kept for comparison ([`super::FlowField::grain_energy_profile`]):
/// the bins around the peak where the grains' own energy profile exceeds its median far
/// from the kink (farther than Lx/4, 5 σ from the walls) + 10 % of (peak − median), counted in
/// whole bins. NaN when it finds no zone.
pub fn grain_energy_width(prof: &[f64], dx: f64, xk: f64, sigma: f64) -> f64 {
    let n = prof.len();
    let lx = n as f64 * dx;
    let centre = |i: usize| (i as f64 + 0.5) * dx;
    let mut far: Vec<f64> = (0..n)
        .filter(|&i| {
            (centre(i) - xk).abs() > lx / 4.0
                && centre(i) > 5.0 * sigma
                && centre(i) < lx - 5.0 * sigma
        })
        .map(|i| prof[i])
        .collect();
    if far.is_empty() {
        return f64::NAN;
    }
    far.sort_by(f64::total_cmp);
    let base = far[far.len() / 2];
    let ik = ((xk / dx).max(0.0) as usize).min(n - 1);
    let lo_i = ik.saturating_sub((lx / 8.0 / dx) as usize);
    let hi_i = (ik + (lx / 8.0 / dx) as usize).min(n - 1);
    let Some(ip) = (lo_i..=hi_i).max_by(|&a, &b| prof[a].total_cmp(&prof[b])) else {
        return f64::NAN;
    };
    if prof[ip] <= base {
        return f64::NAN;
    }
    let thr = base + 0.1 * (prof[ip] - base);
    let (mut a, mut b) = (ip, ip);
    while a > 0 && prof[a - 1] > thr {
        a -= 1;
    }
    while b + 1 < n && prof[b + 1] > thr {
        b += 1;
    }
    (b - a + 1) as f64 * dx
}

/// Whether a point's zone is resolved ([`MIN_CONTRAST`], [`MAX_DRIFT_ZONES`], a quiet window),
/// and if not, why: the reasons joined by "; " (empty when resolved).
pub fn resolution(zone: &Zone, drift_m: f64) -> (bool, String) {
    let mut why = Vec::new();
    if zone.far_bins < 2 {
        why.push(format!(
            "no quiet far field: fewer than 2 bins lie farther than Lx/4 from the kink and {QUIET_WALL_SIGMA} σ from the walls (a longer box gives one)"
        ));
    } else if zone.contrast().is_nan() || zone.contrast() < MIN_CONTRAST {
        why.push(format!(
            "contrast {:.2} < {MIN_CONTRAST} (peak − far field over the far field's bin-to-bin sd)",
            zone.contrast()
        ));
    }
    let drift = drift_m.abs() / zone.width_m;
    if drift_m.is_nan() {
        why.push(
            "the kink was not seen both early and late in the run: its drift is unknown".into(),
        );
    } else if drift.is_nan() || drift > MAX_DRIFT_ZONES {
        why.push(format!(
            "the kink drifted {drift:.2} zone widths (> {MAX_DRIFT_ZONES}) over the run"
        ));
    }
    (why.is_empty(), why.join("; "))
}

/// The zone rule in one line, as written into the summary.
pub const ZONE_RULE: &str = "I(xi) = sum over h of phi |mean u|^2 dh, the mean field u averaged over y and time (before squaring) in kink-centred xi = x - x_kink(t) + mean x_kink and height h above the local layer bottom, phi the packing fraction; zone where I > F + 10 % of (peak - F), ends interpolated; F = mean of I over bins farther than Lx/4 from the kink and 12 sigma from the walls (0 where there are none); error = std of 4 time blocks / 2; resolved when contrast (peak - F)/sd(far bins) >= 5 and kink drift <= 1/4 zone";
