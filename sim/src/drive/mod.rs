//! The plate waveform, as pure functions of time (SI: s → m, m/s, m/s²).
//!
//! z(t) = A sin(2πft) + r·A sin(θ(t)), θ(t) = πft + Δφ(t)   (the paper, docs/physics.md, "The paper's setups")
//!
//! v and a are exact, including the dΔφ/dt and d²Δφ/dt² terms:
//! v = 2πfA cos(2πft) + rA (πf + Δφ') cos θ,
//! a = −(2πf)²A sin(2πft) + rA [Δφ'' cos θ − (πf + Δφ')² sin θ].
//!
//! The plate of the simulation and the shaker of the lab obey this one function: `kinkseg drive`
//! samples it into files, the DEM moves its plate with it (after [`crate`]'s unit conversion).

mod program;
mod sampling;

use std::f64::consts::PI;
use std::path::PathBuf;

pub use program::{DphiProgram, PhaseState, parse_phase, read_table};
pub use sampling::{LoopLength, loop_length};

/// Standard gravity (m/s²), the `g` of every `a_max_g`.
pub const STANDARD_GRAVITY: f64 = 9.806_65;

/// The default ratio r of the subharmonic's amplitude to the fundamental's (the paper's 0.01).
pub const DEFAULT_SUB_RATIO: f64 = 0.01;

/// Past this Γ = a_max/g a drive is unusual ([`PlateDrive::unusual`]).
pub const UNUSUAL_GAMMA: f64 = 20.0;

/// Past this amplitude A (m) a drive is unusual: a shaker's stroke is millimetres.
pub const UNUSUAL_AMPLITUDE_M: f64 = 0.01;

/// Past this r the subharmonic is no longer a perturbation.
pub const UNUSUAL_SUB_RATIO: f64 = 0.5;

/// A number for a message: plain between 10⁻³ and 10⁶, in e-notation outside, 4 significant
/// digits.
fn short(v: f64) -> String {
    if v != 0.0 && !(1e-3..1e6).contains(&v.abs()) {
        format!("{v:.3e}")
    } else {
        format!("{}", (v * 1e4).round() / 1e4)
    }
}

/// Errors of the drive: each names the offending value and what is allowed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum DriveError {
    /// The drive frequency is not a positive finite number.
    #[error("drive frequency f = {0} Hz: must be a finite number > 0")]
    BadFrequency(f64),
    /// Not exactly one of amplitude, a_max, V_max was given.
    #[error(
        "give exactly one of the amplitude A (m), a_max (g or m/s²) or V_max (m/s); got {given}"
    )]
    AmplitudeChoice {
        /// What was given, in words.
        given: String,
    },
    /// The chosen amplitude measure is not a positive finite number.
    #[error("{name} = {value}: must be a finite number > 0")]
    BadAmplitude {
        /// Which measure.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The strength given is finite, but the amplitude it makes at this frequency is not (or is 0).
    #[error(
        "{name} = {value} at f = {frequency_hz:e} Hz gives A = {amplitude_m:e} m and a_max = {a_max_m_s2:e} m/s²: both must be finite numbers > 0"
    )]
    DerivedAmplitude {
        /// Which measure was given.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The frequency.
        frequency_hz: f64,
        /// The amplitude it gives.
        amplitude_m: f64,
        /// The peak acceleration it gives.
        a_max_m_s2: f64,
    },
    /// The subharmonic ratio r is negative or not finite.
    #[error("sub_ratio r = {0}: must be a finite number ≥ 0")]
    BadSubRatio(f64),
    /// A Δφ program string does not parse.
    #[error("Δφ program `{program}`: {reason}")]
    BadProgram {
        /// The program as given.
        program: String,
        /// What is wrong and what is allowed.
        reason: String,
    },
    /// A Δφ table file is missing or malformed.
    #[error("Δφ table {}{}: {reason}", path.display(), if *line > 0 { format!(", line {line}") } else { String::new() })]
    Table {
        /// The file.
        path: PathBuf,
        /// 1-based line (0: the whole file).
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A program has no jump that `--continuous-step` could move.
    #[error(
        "--continuous-step needs a step program with a jump (step:T0,TO with RAMP 0); `{0}` has none"
    )]
    NoJumpToPlace(String),
    /// No loop length fits the sample rate and the periods.
    #[error("cannot loop: {0}")]
    Incommensurate(String),
}

/// How the drive's strength is given: exactly one of these (with f).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Strength {
    /// Displacement amplitude A (m).
    AmplitudeM(f64),
    /// Peak acceleration a_max = A(2πf)² in units of g.
    AMaxG(f64),
    /// Peak acceleration a_max (m/s²).
    AMaxMS2(f64),
    /// Peak velocity V_max = 2πAf (m/s).
    VMaxMS(f64),
}

impl Strength {
    /// Picks the single strength given among optional CLI/scene values.
    pub fn choose(
        amplitude_m: Option<f64>,
        a_max_g: Option<f64>,
        a_max_m_s2: Option<f64>,
        v_max_m_s: Option<f64>,
    ) -> Result<Self, DriveError> {
        let given: Vec<(&str, Strength)> = [
            amplitude_m.map(|v| ("A", Self::AmplitudeM(v))),
            a_max_g.map(|v| ("a_max (g)", Self::AMaxG(v))),
            a_max_m_s2.map(|v| ("a_max (m/s²)", Self::AMaxMS2(v))),
            v_max_m_s.map(|v| ("V_max", Self::VMaxMS(v))),
        ]
        .into_iter()
        .flatten()
        .collect();
        match given.as_slice() {
            [(_, s)] => Ok(*s),
            [] => Err(DriveError::AmplitudeChoice {
                given: "none".into(),
            }),
            many => Err(DriveError::AmplitudeChoice {
                given: many
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(" and "),
            }),
        }
    }

    /// The displacement amplitude A (m) at drive frequency `frequency_hz`.
    pub fn amplitude_m(self, frequency_hz: f64) -> Result<f64, DriveError> {
        let w = 2.0 * PI * frequency_hz;
        let (name, value, a) = match self {
            Self::AmplitudeM(a) => ("amplitude A (m)", a, a),
            Self::AMaxG(g) => ("a_max (g)", g, g * STANDARD_GRAVITY / (w * w)),
            Self::AMaxMS2(acc) => ("a_max (m/s²)", acc, acc / (w * w)),
            Self::VMaxMS(v) => ("V_max (m/s)", v, v / w),
        };
        if !(value.is_finite() && value > 0.0) {
            return Err(DriveError::BadAmplitude { name, value });
        }
        let a_max_m_s2 = a * w * w;
        if !(a.is_finite() && a > 0.0 && a_max_m_s2.is_finite() && a_max_m_s2 > 0.0) {
            return Err(DriveError::DerivedAmplitude {
                name,
                value,
                frequency_hz,
                amplitude_m: a,
                a_max_m_s2,
            });
        }
        Ok(a)
    }
}

/// A plate drive: f, A, r and the Δφ(t) program. Evaluate with [`PlateDrive::z`],
/// [`PlateDrive::v`], [`PlateDrive::a`] (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct PlateDrive {
    /// Fundamental frequency f (Hz).
    pub frequency_hz: f64,
    /// Displacement amplitude A of the fundamental (m).
    pub amplitude_m: f64,
    /// Ratio r of the subharmonic's amplitude to A (dimensionless, paper: 0.01).
    pub sub_ratio: f64,
    /// The subharmonic's phase program Δφ(t).
    pub dphi: DphiProgram,
    /// A constant added to the subharmonic's phase (rad): the pre-compensation of a shaker's
    /// phase lag (`kinkseg drive --transfer`); 0 otherwise.
    pub sub_phase_offset_rad: f64,
}

impl PlateDrive {
    /// Builds a drive, checking f, the strength and r.
    pub fn new(
        frequency_hz: f64,
        strength: Strength,
        sub_ratio: f64,
        dphi: DphiProgram,
    ) -> Result<Self, DriveError> {
        if !(frequency_hz.is_finite() && frequency_hz > 0.0) {
            return Err(DriveError::BadFrequency(frequency_hz));
        }
        if !(sub_ratio.is_finite() && sub_ratio >= 0.0) {
            return Err(DriveError::BadSubRatio(sub_ratio));
        }
        let amplitude_m = strength.amplitude_m(frequency_hz)?;
        Ok(Self {
            frequency_hz,
            amplitude_m,
            sub_ratio,
            dphi,
            sub_phase_offset_rad: 0.0,
        })
    }

    /// Angular frequency of the fundamental, ω = 2πf (rad/s).
    pub fn omega(&self) -> f64 {
        2.0 * PI * self.frequency_hz
    }

    /// Peak acceleration of the fundamental, a_max = Aω² (m/s²).
    pub fn a_max_m_s2(&self) -> f64 {
        self.amplitude_m * self.omega().powi(2)
    }

    /// Dimensionless acceleration Γ = a_max / g.
    pub fn gamma(&self) -> f64 {
        self.a_max_m_s2() / STANDARD_GRAVITY
    }

    /// Peak velocity of the fundamental, V_max = Aω (m/s).
    pub fn v_max_m_s(&self) -> f64 {
        self.amplitude_m * self.omega()
    }

    /// Peak plate speed of the fundamental and the subharmonic together at a held Δφ,
    /// A(ω + rπf) (m/s): an upper bound on the plate's speed when Δφ is held.
    pub fn peak_speed_m_s(&self) -> f64 {
        self.amplitude_m * (self.omega() + self.sub_ratio * PI * self.frequency_hz)
    }

    /// What is unusual about this drive, not impossible: each line names the value, the range
    /// and why. Callers refuse a drive with any unless the user passes their override flag.
    pub fn unusual(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.gamma() > UNUSUAL_GAMMA {
            out.push(format!(
                "a_max = {} g is over {UNUSUAL_GAMMA} g: vibrated-layer experiments run at Γ ≲ 10 (the paper's kinks at 4.5–5.5 g), and past 20 g a grain thrown at V_max flies 2V_max/g = Γ/π ≈ {} periods; check the unit (g, not m/s²)",
                short(self.gamma()),
                short(self.gamma() / PI)
            ));
        }
        if self.amplitude_m > UNUSUAL_AMPLITUDE_M {
            out.push(format!(
                "A = {} m is over {UNUSUAL_AMPLITUDE_M} m: a shaker's stroke is millimetres (the paper's A is about 0.15 mm); check the unit (m, not mm)",
                short(self.amplitude_m)
            ));
        }
        if self.sub_ratio > UNUSUAL_SUB_RATIO {
            out.push(format!(
                "sub_ratio r = {} is over {UNUSUAL_SUB_RATIO}: the subharmonic steers the kink as a small perturbation of the fundamental (the paper's r = 0.01); at r > 0.5 it changes a_max by over r/4 = {} %",
                short(self.sub_ratio),
                short(25.0 * self.sub_ratio)
            ));
        }
        out
    }

    /// The period of the combined wave, 2T = 2/f (s).
    pub fn double_period_s(&self) -> f64 {
        2.0 / self.frequency_hz
    }

    /// The subharmonic's phase θ(t) = πft + Δφ(t) (+ the offset) and its derivatives (rad,
    /// rad/s, rad/s²).
    pub fn sub_phase(&self, t_s: f64) -> PhaseState {
        let s = self.dphi.state(t_s);
        PhaseState {
            phi: PI * self.frequency_hz * t_s + s.phi + self.sub_phase_offset_rad,
            rate: PI * self.frequency_hz + s.rate,
            accel: s.accel,
        }
    }

    /// Plate height z(t) (m).
    pub fn z(&self, t_s: f64) -> f64 {
        let th = self.sub_phase(t_s);
        self.amplitude_m * ((self.omega() * t_s).sin() + self.sub_ratio * th.phi.sin())
    }

    /// Plate velocity dz/dt (m/s), exact.
    pub fn v(&self, t_s: f64) -> f64 {
        let th = self.sub_phase(t_s);
        let w = self.omega();
        self.amplitude_m * (w * (w * t_s).cos() + self.sub_ratio * th.rate * th.phi.cos())
    }

    /// Plate acceleration d²z/dt² (m/s²), exact.
    pub fn a(&self, t_s: f64) -> f64 {
        let th = self.sub_phase(t_s);
        let w = self.omega();
        let (s, c) = th.phi.sin_cos();
        self.amplitude_m
            * (-w * w * (w * t_s).sin() + self.sub_ratio * (th.accel * c - th.rate * th.rate * s))
    }

    /// Height, velocity and acceleration at once (m, m/s, m/s²).
    pub fn kinematics(&self, t_s: f64) -> (f64, f64, f64) {
        (self.z(t_s), self.v(t_s), self.a(t_s))
    }

    /// Moves the program's jump (a step with RAMP = 0) to the instant nearest to it where z stays
    /// continuous: the subharmonic's phase θ = π/2 − Δ/2 (mod π) just before the jump of size Δ,
    /// so that sin θ = sin(θ + Δ). Returns the new drive and the instant chosen (s).
    pub fn with_continuous_step(&self) -> Result<(Self, f64), DriveError> {
        let Some((t0, before, after)) = self.dphi.jump() else {
            return Err(DriveError::NoJumpToPlace(self.dphi.to_program_string()));
        };
        let off = self.sub_phase_offset_rad;
        let t_new = continuous_jump_time(self.frequency_hz, t0, before + off, after + off);
        let DphiProgram::Step {
            to_rad,
            ramp_s,
            from_rad,
            ..
        } = self.dphi
        else {
            unreachable!("jump() only answers for steps")
        };
        let mut moved = self.clone();
        moved.dphi = DphiProgram::Step {
            t0_s: t_new,
            to_rad,
            ramp_s,
            from_rad,
        };
        Ok((moved, t_new))
    }

    /// Jumps of the program that move z at once, as (instant s, size of the jump in z in m).
    /// Zero-size jumps (placed where z stays continuous) are left out; the simulation refuses the
    /// rest (docs/drive.md).
    pub fn unplaced_jumps(&self) -> Vec<(f64, f64)> {
        let Some((t0, before, after)) = self.dphi.jump() else {
            return Vec::new();
        };
        let theta = PI * self.frequency_hz * t0 + before + self.sub_phase_offset_rad;
        let dz = self.sub_ratio * self.amplitude_m * ((theta + after - before).sin() - theta.sin());
        // A placed jump leaves at most rounding error: 1e-9 of the largest possible jump.
        if dz.abs() > 1e-9 * self.sub_ratio * self.amplitude_m * 2.0 {
            vec![(t0, dz)]
        } else {
            Vec::new()
        }
    }
}

/// The instant nearest to `t0_s` where the subharmonic phase before a jump from `before` to
/// `after` (rad) is π/2 − Δ/2 (mod π), Δ = after − before, at drive frequency `f_hz`.
pub fn continuous_jump_time(f_hz: f64, t0_s: f64, before: f64, after: f64) -> f64 {
    let delta = after - before;
    let target = PI / 2.0 - delta / 2.0 - before; // πf t must equal this mod π
    let k = ((PI * f_hz * t0_s - target) / PI).round();
    let t = (target + k * PI) / (PI * f_hz);
    if t < 0.0 { t + 1.0 / f_hz } else { t }
}

#[cfg(test)]
mod tests;
