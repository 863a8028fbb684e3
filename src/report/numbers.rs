//! Numbers as a reader wants them in a report: a value with its error to the error's two
//! significant figures, in e-notation where fixed decimals would print `0.0000` (a diffusion
//! coefficient of 10⁻⁷ m²/s) or a long string of digits, and a dash, never `NaN`, for a value
//! that was not measured.

/// `v ± e` to the error's two significant figures (`3.96 ± 0.57`, `(4.40 ± 0.31)e-7`); `v` to
/// three significant figures when `e` is missing or zero; "—" when `v` is not finite.
pub fn with_err(v: f64, e: f64) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    if !(e.is_finite() && e > 0.0) {
        return format!("{} (no error)", sig3(v));
    }
    // The decimal place of the error's second significant figure.
    let place = e.log10().floor() as i32 - 1;
    let big = v.abs().max(e);
    if (1e-3..1e5).contains(&big) {
        let d = (-place).max(0) as usize;
        format!("{v:.d$} ± {e:.d$}")
    } else {
        let p = big.log10().floor() as i32;
        let s = 10f64.powi(p);
        let d = (p - place).max(0) as usize;
        format!("({:.d$} ± {:.d$})e{p}", v / s, e / s)
    }
}

/// `v` to three significant figures, in e-notation outside [10⁻³, 10⁵); "—" when not finite.
pub fn sig3(v: f64) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let p = v.abs().log10().floor() as i32;
    if (-3..5).contains(&p) {
        let d = (2 - p).max(0) as usize;
        format!("{v:.d$}")
    } else {
        format!("{v:.2e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_keep_their_significant_figures_and_never_print_nan_or_zero() {
        assert_eq!(with_err(3.96, 0.57), "3.96 ± 0.57");
        assert_eq!(with_err(3.6412, 1.4803), "3.6 ± 1.5");
        assert_eq!(with_err(18.7, 1.2), "18.7 ± 1.2");
        assert_eq!(with_err(1234.0, 56.0), "1234 ± 56");
        // The demo's diffusion coefficient: fixed decimals gave 0.0000 ± 0.0000.
        assert_eq!(with_err(4.40e-7, 3.1e-8), "(4.40 ± 0.31)e-7");
        assert_eq!(with_err(f64::NAN, 0.1), "—");
        assert_eq!(with_err(2.5, f64::NAN), "2.50 (no error)");
        assert_eq!(sig3(4.4e-7), "4.40e-7");
        assert_eq!(sig3(0.0848), "0.0848");
        assert_eq!(sig3(f64::INFINITY), "—");
        for (v, e) in [(1e-9, 1e-10), (0.5, 0.05), (7e6, 2e5), (-0.25, 0.13)] {
            let s = with_err(v, e);
            assert!(!s.contains("NaN") && !s.contains("0.0000 ± 0.0000"), "{s}");
        }
    }
}
