//! Δφ(t) programs: the phase of the subharmonic term of the plate drive, as pure functions of
//! time (s → rad), with exact first and second derivatives.
//!
//! One grammar serves the CLI (`kinkseg drive --dphi`) and the `dphi` key of a scene, so the lab
//! shaker and the simulated plate obey one program (docs/drive.md):
//!
//! | program | Δφ(t) |
//! |---|---|
//! | `const:PHI` | PHI |
//! | `step:T0,TO[,RAMP[,FROM]]` | FROM (default 0) until T0, then TO, reached over RAMP s along a raised cosine (RAMP = 0: a jump) |
//! | `sine:FMS,FMR[,PHI0]` | PHI0 + FMS/FMR · sin(2π·FMR·t) (the paper's Fig. 1b: FMS = 0.17 Hz, FMR = 0.1 Hz, PHI0 = 0; PHI0 centres the swing, e.g. at the phase where the kink stands still) |
//! | `table:FILE.csv` | piecewise-linear through rows `t_s,dphi_rad` (strictly increasing t), constant outside |
//!
//! Times in s, frequencies in Hz, phases in rad; a phase may carry a `deg` suffix (`120deg`).

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use crate::drive::DriveError;

/// A Δφ(t) program (rad as a function of s). Build it with [`DphiProgram::parse`].
#[derive(Debug, Clone, PartialEq)]
pub enum DphiProgram {
    /// Δφ = `phi_rad` at all times.
    Const {
        /// The constant phase (rad).
        phi_rad: f64,
    },
    /// Δφ = `from_rad` until `t0_s`, then `to_rad`, reached over `ramp_s` along a raised cosine.
    Step {
        /// Start of the step (s).
        t0_s: f64,
        /// Phase after the step (rad).
        to_rad: f64,
        /// Duration of the raised-cosine ramp (s); 0 is a jump.
        ramp_s: f64,
        /// Phase before the step (rad): a held phase, e.g. one where the kink stands still.
        from_rad: f64,
    },
    /// Δφ = `fms_hz` / `fmr_hz` · sin(2π `fmr_hz` t): the subharmonic's frequency swings by
    /// ±`fms_hz` about f/2 at the rate `fmr_hz`.
    Sine {
        /// Frequency-modulation swing (Hz).
        fms_hz: f64,
        /// Modulation rate (Hz).
        fmr_hz: f64,
        /// The phase the swing is centred on (rad; 0 in the paper's Fig. 1b).
        center_rad: f64,
    },
    /// Piecewise-linear Δφ through `(t_s, dphi_rad)` knots; constant before the first and after
    /// the last.
    Table {
        /// The file the knots came from (kept so that the program string round-trips).
        path: PathBuf,
        /// Knot times (s), strictly increasing.
        t_s: Vec<f64>,
        /// Knot phases (rad).
        dphi_rad: Vec<f64>,
    },
}

/// Δφ and its first two time derivatives at one instant (rad, rad/s, rad/s²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseState {
    /// Δφ (rad).
    pub phi: f64,
    /// dΔφ/dt (rad/s).
    pub rate: f64,
    /// d²Δφ/dt² (rad/s²).
    pub accel: f64,
}

/// Parses a phase in rad, or in degrees with a `deg` suffix (`2.0944`, `120deg`).
pub fn parse_phase(text: &str) -> Result<f64, String> {
    let text = text.trim();
    let (number, scale) = match text.strip_suffix("deg") {
        Some(n) => (n.trim(), PI / 180.0),
        None => (text.strip_suffix("rad").unwrap_or(text).trim(), 1.0),
    };
    let value: f64 = number.parse().map_err(|_| {
        format!("`{text}` is not a phase (a number in rad, or with a `deg` suffix)")
    })?;
    if !value.is_finite() {
        return Err(format!("phase `{text}` is not finite"));
    }
    Ok(value * scale)
}

fn parse_number(text: &str, what: &str) -> Result<f64, String> {
    let v: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("{what} `{}` is not a number", text.trim()))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{what} `{}` is not finite", text.trim()))
    }
}

impl DphiProgram {
    /// Parses the program grammar of the module docs. `table:` reads its file now, relative to
    /// the current directory (or to `base_dir` when given, as a scene file does).
    pub fn parse(text: &str, base_dir: Option<&Path>) -> Result<Self, DriveError> {
        let bad = |reason: String| DriveError::BadProgram {
            program: text.to_string(),
            reason,
        };
        let (kind, args) = text.split_once(':').ok_or_else(|| {
            bad("expected KIND:ARGS with KIND one of const, step, sine, table".into())
        })?;
        let fields: Vec<&str> = args.split(',').collect();
        match kind.trim() {
            "const" => {
                if fields.len() != 1 {
                    return Err(bad("const takes one phase: const:PHI".into()));
                }
                Ok(Self::Const {
                    phi_rad: parse_phase(fields[0]).map_err(bad)?,
                })
            }
            "step" => {
                if !(2..=4).contains(&fields.len()) {
                    return Err(bad(
                        "step takes step:T0,TO[,RAMP[,FROM]] (s, rad, s, rad)".into()
                    ));
                }
                let t0_s = parse_number(fields[0], "step time T0").map_err(bad)?;
                let to_rad = parse_phase(fields[1]).map_err(bad)?;
                let ramp_s = match fields.get(2) {
                    Some(r) => parse_number(r, "ramp RAMP").map_err(bad)?,
                    None => 0.0,
                };
                if ramp_s < 0.0 {
                    return Err(bad(format!("ramp RAMP = {ramp_s} s is negative")));
                }
                let from_rad = match fields.get(3) {
                    Some(f) => parse_phase(f).map_err(bad)?,
                    None => 0.0,
                };
                Ok(Self::Step {
                    t0_s,
                    to_rad,
                    ramp_s,
                    from_rad,
                })
            }
            "sine" => {
                if !(2..=3).contains(&fields.len()) {
                    return Err(bad("sine takes sine:FMS,FMR[,PHI0] (Hz, Hz, rad)".into()));
                }
                let fms_hz = parse_number(fields[0], "swing FMS").map_err(bad)?;
                let fmr_hz = parse_number(fields[1], "rate FMR").map_err(bad)?;
                if fmr_hz <= 0.0 {
                    return Err(bad(format!("rate FMR = {fmr_hz} Hz must be > 0")));
                }
                let center_rad = match fields.get(2) {
                    Some(c) => parse_phase(c).map_err(bad)?,
                    None => 0.0,
                };
                Ok(Self::Sine {
                    fms_hz,
                    fmr_hz,
                    center_rad,
                })
            }
            "table" => {
                let raw = PathBuf::from(args.trim());
                let path = match base_dir {
                    Some(dir) if raw.is_relative() => dir.join(&raw),
                    _ => raw.clone(),
                };
                let (t_s, dphi_rad) = read_table(&path)?;
                Ok(Self::Table {
                    path: raw,
                    t_s,
                    dphi_rad,
                })
            }
            other => Err(bad(format!(
                "unknown kind `{other}`; allowed: const, step, sine, table"
            ))),
        }
    }

    /// The program as a string of the grammar (phases in rad), as written to `<stem>.toml`.
    pub fn to_program_string(&self) -> String {
        match self {
            Self::Const { phi_rad } => format!("const:{phi_rad}"),
            Self::Step {
                t0_s,
                to_rad,
                ramp_s,
                from_rad,
            } => {
                if *from_rad != 0.0 {
                    format!("step:{t0_s},{to_rad},{ramp_s},{from_rad}")
                } else if *ramp_s > 0.0 {
                    format!("step:{t0_s},{to_rad},{ramp_s}")
                } else {
                    format!("step:{t0_s},{to_rad}")
                }
            }
            Self::Sine {
                fms_hz,
                fmr_hz,
                center_rad,
            } => {
                if *center_rad != 0.0 {
                    format!("sine:{fms_hz},{fmr_hz},{center_rad}")
                } else {
                    format!("sine:{fms_hz},{fmr_hz}")
                }
            }
            Self::Table { path, .. } => format!("table:{}", path.display()),
        }
    }

    /// Δφ, dΔφ/dt and d²Δφ/dt² at `t_s` (s). At a jump (ramp 0) or a table knot the one-sided
    /// value after the instant is returned and the (delta-like) derivative is left out.
    pub fn state(&self, t_s: f64) -> PhaseState {
        match self {
            Self::Const { phi_rad } => PhaseState {
                phi: *phi_rad,
                rate: 0.0,
                accel: 0.0,
            },
            Self::Step {
                t0_s,
                to_rad,
                ramp_s,
                from_rad,
            } => step_state(t_s - t0_s, *from_rad, *to_rad, *ramp_s),
            Self::Sine {
                fms_hz,
                fmr_hz,
                center_rad,
            } => {
                let w = 2.0 * PI * fmr_hz;
                let (s, c) = (w * t_s).sin_cos();
                PhaseState {
                    phi: center_rad + fms_hz / fmr_hz * s,
                    rate: 2.0 * PI * fms_hz * c,
                    accel: -2.0 * PI * fms_hz * w * s,
                }
            }
            Self::Table {
                t_s: ts, dphi_rad, ..
            } => table_state(ts, dphi_rad, t_s),
        }
    }

    /// Δφ at `t_s` (rad).
    pub fn phi(&self, t_s: f64) -> f64 {
        self.state(t_s).phi
    }

    /// Instants (s) of the program's events, in `[0, duration_s)`: the start of a step, each
    /// table knot, each start of a modulation period of a sine. The sync channel marks them.
    pub fn events(&self, duration_s: f64) -> Vec<f64> {
        let inside = |t: &f64| *t >= 0.0 && *t < duration_s;
        match self {
            Self::Const { .. } => Vec::new(),
            Self::Step { t0_s, .. } => [*t0_s].into_iter().filter(inside).collect(),
            Self::Sine { fmr_hz, .. } => {
                let n = (duration_s * fmr_hz).ceil().max(0.0) as usize;
                (0..n).map(|k| k as f64 / fmr_hz).filter(inside).collect()
            }
            Self::Table { t_s, .. } => t_s.iter().copied().filter(inside).collect(),
        }
    }

    /// The period (s) after which the program repeats, `None` for a constant (periodic with any
    /// period). Steps and tables are not periodic: `Err` with the reason.
    pub fn period_s(&self) -> Result<Option<f64>, String> {
        match self {
            Self::Const { .. } => Ok(None),
            Self::Sine { fmr_hz, .. } => Ok(Some(1.0 / fmr_hz)),
            Self::Step { .. } => Err("a step program is not periodic".into()),
            Self::Table { .. } => Err("a table program is not periodic".into()),
        }
    }

    /// The jump of the program, if it has one: (instant in s, phase before, phase after), rad.
    pub fn jump(&self) -> Option<(f64, f64, f64)> {
        match self {
            Self::Step {
                t0_s,
                to_rad,
                ramp_s,
                from_rad,
            } if *ramp_s == 0.0 && *to_rad != *from_rad => Some((*t0_s, *from_rad, *to_rad)),
            _ => None,
        }
    }
}

/// The raised-cosine step from `from` to `to`, `s` s after its start.
fn step_state(s: f64, from: f64, to: f64, ramp: f64) -> PhaseState {
    if s < 0.0 {
        return PhaseState {
            phi: from,
            rate: 0.0,
            accel: 0.0,
        };
    }
    if ramp == 0.0 || s >= ramp {
        return PhaseState {
            phi: to,
            rate: 0.0,
            accel: 0.0,
        };
    }
    let (w, jump) = (PI / ramp, to - from);
    let (sn, cs) = (w * s).sin_cos();
    PhaseState {
        phi: from + jump * 0.5 * (1.0 - cs),
        rate: jump * 0.5 * w * sn,
        accel: jump * 0.5 * w * w * cs,
    }
}

fn table_state(ts: &[f64], phis: &[f64], t: f64) -> PhaseState {
    let flat = |phi| PhaseState {
        phi,
        rate: 0.0,
        accel: 0.0,
    };
    let n = ts.len();
    if t <= ts[0] {
        return flat(phis[0]);
    }
    if t >= ts[n - 1] {
        return flat(phis[n - 1]);
    }
    // First knot strictly after t: the segment is [i-1, i].
    let i = ts.partition_point(|&x| x <= t);
    let slope = (phis[i] - phis[i - 1]) / (ts[i] - ts[i - 1]);
    PhaseState {
        phi: phis[i - 1] + slope * (t - ts[i - 1]),
        rate: slope,
        accel: 0.0,
    }
}

/// Reads a `t_s,dphi_rad` table: an optional header line, then rows of two numbers with t
/// strictly increasing.
pub fn read_table(path: &Path) -> Result<(Vec<f64>, Vec<f64>), DriveError> {
    let text = std::fs::read_to_string(path).map_err(|e| DriveError::Table {
        path: path.to_path_buf(),
        line: 0,
        reason: format!("cannot read it: {e}"),
    })?;
    let mut t_s: Vec<f64> = Vec::new();
    let mut dphi: Vec<f64> = Vec::new();
    for (index, raw) in text.lines().enumerate() {
        let line = index + 1;
        let row = raw.trim();
        if row.is_empty() || row.starts_with('#') {
            continue;
        }
        let err = |reason: String| DriveError::Table {
            path: path.to_path_buf(),
            line,
            reason,
        };
        let cols: Vec<&str> = row.split(',').map(str::trim).collect();
        if cols.len() != 2 {
            return Err(err(format!(
                "expected 2 columns `t_s,dphi_rad`, found {}",
                cols.len()
            )));
        }
        let (t, p) = match (cols[0].parse::<f64>(), cols[1].parse::<f64>()) {
            (Ok(t), Ok(p)) => (t, p),
            _ if t_s.is_empty() && line == 1 => continue, // header
            _ => return Err(err(format!("`{row}` is not two numbers"))),
        };
        if !t.is_finite() || !p.is_finite() {
            return Err(err(format!("non-finite value in `{row}`")));
        }
        if let Some(&last) = t_s.last()
            && t <= last
        {
            return Err(err(format!(
                "t = {t} s does not increase (previous row t = {last} s); times must be strictly increasing"
            )));
        }
        if let (Some(&t0), Some(&p0)) = (t_s.last(), dphi.last())
            && !((p - p0) / (t - t0)).is_finite()
        {
            return Err(err(format!(
                "Δφ goes from {p0} to {p} rad between t = {t0} and {t} s: the rate dΔφ/dt is not a finite number"
            )));
        }
        t_s.push(t);
        dphi.push(p);
    }
    if t_s.is_empty() {
        return Err(DriveError::Table {
            path: path.to_path_buf(),
            line: 0,
            reason: "no data rows".into(),
        });
    }
    Ok((t_s, dphi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn phases_parse_in_rad_and_deg() {
        assert_relative_eq!(
            parse_phase("120deg").unwrap(),
            2.0 * PI / 3.0,
            epsilon = 1e-15
        );
        assert_eq!(parse_phase("1.5").unwrap(), 1.5);
        assert!(parse_phase("abc").is_err());
        assert!(parse_phase("inf").is_err());
    }

    #[test]
    fn grammar_round_trips() {
        for text in [
            "const:0.5",
            "step:2,2.5",
            "step:2,2.5,0.1",
            "step:2,2.5,0,1.79",
            "sine:0.17,0.1",
            "sine:0.17,0.1,4.7",
        ] {
            let p = DphiProgram::parse(text, None).unwrap();
            assert_eq!(p.to_program_string(), text);
        }
        assert!(DphiProgram::parse("ramp:1", None).is_err());
        assert!(DphiProgram::parse("step:1", None).is_err());
        assert!(DphiProgram::parse("sine:0.17,0", None).is_err());
    }

    #[test]
    fn raised_cosine_step_derivatives_match_finite_differences() {
        let p = DphiProgram::parse("step:1,2,0.5", None).unwrap();
        let h = 1e-6;
        for t in [1.05, 1.2, 1.33, 1.49] {
            let s = p.state(t);
            let d1 = (p.phi(t + h) - p.phi(t - h)) / (2.0 * h);
            let d2 = (p.phi(t + h) - 2.0 * p.phi(t) + p.phi(t - h)) / (h * h);
            assert_relative_eq!(s.rate, d1, max_relative = 1e-6);
            assert_relative_eq!(s.accel, d2, max_relative = 1e-3);
        }
        assert_eq!(p.phi(0.99), 0.0);
        assert_eq!(p.phi(1.6), 2.0);
    }

    #[test]
    fn a_step_from_a_held_phase_holds_it_then_ramps_to_the_new_one() {
        let p = DphiProgram::parse("step:1,0.5,0.2,1.5", None).unwrap();
        assert_eq!(p.phi(0.0), 1.5);
        assert_eq!(p.phi(0.99), 1.5);
        assert_relative_eq!(p.phi(1.1), 1.0, epsilon = 1e-12); // half-way down the ramp
        assert_eq!(p.phi(1.3), 0.5);
        let h = 1e-6;
        let d1 = (p.phi(1.05 + h) - p.phi(1.05 - h)) / (2.0 * h);
        assert_relative_eq!(p.state(1.05).rate, d1, max_relative = 1e-6);
        // A jump from the held phase: before and after as given; none when both are equal.
        let j = DphiProgram::parse("step:1,0.5,0,1.5", None).unwrap();
        assert_eq!(j.jump(), Some((1.0, 1.5, 0.5)));
        assert_eq!(
            DphiProgram::parse("step:1,0.5,0,0.5", None).unwrap().jump(),
            None
        );
        assert!(DphiProgram::parse("step:1,0.5,0,x", None).is_err());
    }

    #[test]
    fn a_centred_sine_swings_about_its_centre() {
        let p = DphiProgram::parse("sine:0.17,0.1,4.7", None).unwrap();
        assert_relative_eq!(p.phi(0.0), 4.7, epsilon = 1e-12);
        assert_relative_eq!(p.phi(2.5), 4.7 + 1.7, epsilon = 1e-12);
        assert_relative_eq!(p.phi(7.5), 4.7 - 1.7, epsilon = 1e-12);
        let plain = DphiProgram::parse("sine:0.17,0.1", None).unwrap();
        assert_eq!(p.state(3.3).rate, plain.state(3.3).rate);
        assert_eq!(p.period_s(), Ok(Some(10.0)));
        assert!(DphiProgram::parse("sine:0.17,0.1,4.7,1", None).is_err());
    }

    #[test]
    fn table_interpolates_and_rejects_bad_rows() {
        let dir = std::env::temp_dir().join(format!("kinkseg-table-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = dir.join("good.csv");
        std::fs::write(&good, "t_s,dphi_rad\n0,0\n1,2\n3,0\n").unwrap();
        let p = DphiProgram::parse(&format!("table:{}", good.display()), None).unwrap();
        assert_relative_eq!(p.phi(0.5), 1.0);
        assert_relative_eq!(p.state(2.0).rate, -1.0);
        assert_eq!(p.phi(10.0), 0.0);
        let unsorted = dir.join("unsorted.csv");
        std::fs::write(&unsorted, "0,0\n2,1\n1,2\n").unwrap();
        let e = DphiProgram::parse(&format!("table:{}", unsorted.display()), None).unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
        let nan = dir.join("nan.csv");
        std::fs::write(&nan, "0,0\n1,NaN\n").unwrap();
        assert!(DphiProgram::parse(&format!("table:{}", nan.display()), None).is_err());
        let missing = dir.join("missing.csv");
        assert!(DphiProgram::parse(&format!("table:{}", missing.display()), None).is_err());
        let one = dir.join("one.csv");
        std::fs::write(&one, "0.5,1.25\n").unwrap();
        let p = DphiProgram::parse(&format!("table:{}", one.display()), None).unwrap();
        assert_eq!(p.phi(0.0), 1.25);
        assert_eq!(p.phi(9.0), 1.25);
    }
}
