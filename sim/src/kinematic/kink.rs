//! Kink programs of the kinematic scenes: the kink line x_k(y, t) (m, s) as a centre x_c(t)
//! plus a fixed waviness along y.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::drive::DphiProgram;
use crate::kinematic::KinematicError;

/// How the kink's centre moves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "program", rename_all = "lowercase", deny_unknown_fields)]
pub enum KinkProgram {
    /// Held at `x0_m`.
    Still {
        /// Position (m).
        x0_m: f64,
    },
    /// From `x0_m` at `speed_m_s`, stopping at `stop_m` when given.
    Sweep {
        /// Start (m).
        x0_m: f64,
        /// Speed (m/s, signed).
        speed_m_s: f64,
        /// Where it stops (m), if anywhere.
        #[serde(default)]
        stop_m: Option<f64>,
    },
    /// x0 + amplitude · sin(2π t / period).
    Sine {
        /// Centre (m).
        x0_m: f64,
        /// Amplitude (m).
        amplitude_m: f64,
        /// Period (s).
        period_s: f64,
    },
    /// Driven by a Δφ(t) program through a kink-speed law v(Δφ) (the law `kinkseg simulate`
    /// measures), piecewise-linear and periodic in 2π.
    Dphi {
        /// Start (m).
        x0_m: f64,
        /// The Δφ(t) program (the drive's grammar).
        dphi: String,
        /// The law: rows [Δφ (rad), speed (m/s)], Δφ increasing within [0, 2π).
        law: Vec<[f64; 2]>,
    },
}

/// A kink line in a box of width `ly_m`: its program and waviness.
#[derive(Debug, Clone)]
pub struct KinkLine {
    program: KinkProgram,
    dphi: Option<DphiProgram>,
    waviness_m: f64,
    ly_m: f64,
    x_limits: [f64; 2],
}

/// Sub-steps per second used to integrate a Δφ-driven kink (s⁻¹).
const DPHI_STEPS_PER_S: f64 = 2000.0;

impl KinkLine {
    /// Checks the program; `x_limits` bounds the centre (the box less a margin).
    pub fn new(
        program: KinkProgram,
        waviness_m: f64,
        ly_m: f64,
        x_limits: [f64; 2],
    ) -> Result<Self, KinematicError> {
        let bad = |field: &str, why: String| {
            Err(KinematicError::Field {
                field: format!("kink.{field}"),
                reason: why,
            })
        };
        let dphi = match &program {
            KinkProgram::Sine { period_s, .. } if !(*period_s > 0.0) => {
                return bad("period_s", format!("{period_s}: must be > 0"));
            }
            KinkProgram::Dphi { dphi, law, .. } => {
                if law.is_empty() || law.windows(2).any(|w| w[1][0] <= w[0][0]) {
                    return bad(
                        "law",
                        "needs rows [dphi_rad, speed_m_s] with increasing dphi".into(),
                    );
                }
                Some(
                    DphiProgram::parse(dphi, None).map_err(|e| KinematicError::Field {
                        field: "kink.dphi".into(),
                        reason: e.to_string(),
                    })?,
                )
            }
            _ => None,
        };
        if !waviness_m.is_finite() || waviness_m < 0.0 {
            return bad("waviness_m", format!("{waviness_m}: must be ≥ 0"));
        }
        Ok(Self {
            program,
            dphi,
            waviness_m,
            ly_m,
            x_limits,
        })
    }

    /// The law's speed at Δφ (m/s), periodic in 2π, linear between rows.
    fn law_speed(law: &[[f64; 2]], phi: f64) -> f64 {
        let p = phi.rem_euclid(2.0 * PI);
        let n = law.len();
        if n == 1 {
            return law[0][1];
        }
        // Wrap around: the segment from the last row to the first + 2π.
        let i = law.partition_point(|r| r[0] <= p);
        let (a, b) = match i {
            0 => ([law[n - 1][0] - 2.0 * PI, law[n - 1][1]], law[0]),
            i if i == n => (law[n - 1], [law[0][0] + 2.0 * PI, law[0][1]]),
            i => (law[i - 1], law[i]),
        };
        a[1] + (b[1] - a[1]) * (p - a[0]) / (b[0] - a[0])
    }

    /// The centre x_c(t) (m), clamped to the limits.
    pub fn centre(&self, t_s: f64) -> f64 {
        let x = match &self.program {
            KinkProgram::Still { x0_m } => *x0_m,
            KinkProgram::Sweep {
                x0_m,
                speed_m_s,
                stop_m,
            } => {
                let x = x0_m + speed_m_s * t_s;
                match stop_m {
                    Some(s) if (speed_m_s > &0.0 && x > *s) || (speed_m_s < &0.0 && x < *s) => *s,
                    _ => x,
                }
            }
            KinkProgram::Sine {
                x0_m,
                amplitude_m,
                period_s,
            } => x0_m + amplitude_m * (2.0 * PI * t_s / period_s).sin(),
            KinkProgram::Dphi { x0_m, law, .. } => {
                let dphi = self.dphi.as_ref().expect("checked in new");
                let n = (t_s * DPHI_STEPS_PER_S).ceil().max(1.0) as usize;
                let h = t_s / n as f64;
                let mut x = *x0_m;
                for k in 0..n {
                    let tm = (k as f64 + 0.5) * h;
                    x = (x + h * Self::law_speed(law, dphi.phi(tm)))
                        .clamp(self.x_limits[0], self.x_limits[1]);
                }
                x
            }
        };
        x.clamp(self.x_limits[0], self.x_limits[1])
    }

    /// The kink line x_k(y, t) (m).
    pub fn x_at(&self, y_m: f64, t_s: f64) -> f64 {
        self.centre(t_s) + self.waviness_m * (2.0 * PI * y_m / self.ly_m).sin()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn programs_move_the_kink_as_written() {
        let lim = [0.0, 1.0];
        let still = KinkLine::new(KinkProgram::Still { x0_m: 0.3 }, 0.0, 0.1, lim).unwrap();
        assert_eq!(still.centre(5.0), 0.3);
        let sweep = KinkLine::new(
            KinkProgram::Sweep {
                x0_m: 0.1,
                speed_m_s: 0.01,
                stop_m: Some(0.15),
            },
            0.0,
            0.1,
            lim,
        )
        .unwrap();
        assert!((sweep.centre(2.0) - 0.12).abs() < 1e-12);
        assert_eq!(sweep.centre(10.0), 0.15);
        let law = vec![[0.0, 0.0], [PI / 2.0, 0.02], [PI, 0.0], [1.5 * PI, -0.02]];
        let d = KinkLine::new(
            KinkProgram::Dphi {
                x0_m: 0.5,
                dphi: "const:1.5707963267948966".into(),
                law,
            },
            0.0,
            0.1,
            lim,
        )
        .unwrap();
        assert!((d.centre(1.0) - 0.52).abs() < 1e-9, "{}", d.centre(1.0));
        let wavy = KinkLine::new(KinkProgram::Still { x0_m: 0.3 }, 0.01, 0.1, lim).unwrap();
        assert!((wavy.x_at(0.025, 0.0) - 0.31).abs() < 1e-12);
        assert!(
            KinkLine::new(
                KinkProgram::Sine {
                    x0_m: 0.3,
                    amplitude_m: 0.1,
                    period_s: 0.0
                },
                0.0,
                0.1,
                lim
            )
            .is_err()
        );
    }
}
