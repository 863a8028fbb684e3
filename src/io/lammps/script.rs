//! The pieces of a deck's input script that its stages share: the Δφ(t) program and the plate's
//! z(t) as LAMMPS variables, the contact coefficients, the walls per species.

use std::fmt::Write as _;

use kinkseg_sim::drive::DphiProgram;
use kinkseg_sim::scene::Scene;

use super::coeffs::{Granular, table};

/// Knots of a `table:` Δφ program written into one LAMMPS variable (longer tables are split
/// into several, summed).
const KNOTS_PER_VARIABLE: usize = 16;

/// Knots of a `table:` Δφ program a deck takes at most.
pub const MAX_TABLE_KNOTS: usize = 512;

/// Why a scene cannot be written as a deck.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum DeckError {
    /// A Δφ table longer than a deck takes.
    #[error(
        "the scene's Δφ program `{program}` has {knots} knots; a deck writes at most {MAX_TABLE_KNOTS} as LAMMPS variables: resample the table"
    )]
    TableTooLong {
        /// The program string.
        program: String,
        /// Its knots.
        knots: usize,
    },
}

/// Δφ(t) as LAMMPS equal-style variables of `v_t` (τ); the last line defines `dphi`.
pub fn dphi_variables(scene: &Scene) -> Result<String, DeckError> {
    let tau = scene.scales.tau_s();
    let mut out = String::new();
    match &scene.drive.dphi {
        DphiProgram::Const { phi_rad } => {
            let _ = writeln!(out, "variable        dphi equal {phi_rad:e}");
        }
        DphiProgram::Step {
            t0_s,
            to_rad,
            ramp_s,
            from_rad,
        } => {
            let (t0, ramp, jump) = (t0_s / tau, ramp_s / tau, to_rad - from_rad);
            if *ramp_s == 0.0 {
                let _ = writeln!(
                    out,
                    "variable        dphi equal {from_rad:e}+{jump:e}*(v_t>={t0:e})"
                );
            } else {
                let _ = writeln!(
                    out,
                    "variable        dphi equal {from_rad:e}+{jump:e}*((v_t>={t1:e})+(v_t>={t0:e})*(v_t<{t1:e})*0.5*(1-cos({pi:e}*(v_t-{t0:e})/{ramp:e})))",
                    t1 = t0 + ramp,
                    pi = std::f64::consts::PI
                );
            }
        }
        DphiProgram::Sine {
            fms_hz,
            fmr_hz,
            center_rad,
        } => {
            let _ = writeln!(
                out,
                "variable        dphi equal {center_rad:e}+{:e}*sin({:e}*v_t)",
                fms_hz / fmr_hz,
                std::f64::consts::TAU * fmr_hz * tau
            );
        }
        DphiProgram::Table { t_s, dphi_rad, .. } => {
            if t_s.len() > MAX_TABLE_KNOTS {
                return Err(DeckError::TableTooLong {
                    program: scene.drive.dphi.to_program_string(),
                    knots: t_s.len(),
                });
            }
            // Δφ = φ_0 + Σ slope_i · clamp(t − t_i, 0, t_{i+1} − t_i): φ_0 before the first
            // knot, the last φ after the last, linear between (kinkseg's table rule).
            let mut parts = Vec::new();
            let segments: Vec<usize> = (0..t_s.len().saturating_sub(1)).collect();
            for (k, chunk) in segments.chunks(KNOTS_PER_VARIABLE).enumerate() {
                let terms: Vec<String> = chunk
                    .iter()
                    .map(|&i| {
                        let (a, b) = (t_s[i] / tau, t_s[i + 1] / tau);
                        let slope = (dphi_rad[i + 1] - dphi_rad[i]) / (b - a);
                        // clamp(t − a, 0, b − a) by LAMMPS's logical operators (its min and
                        // max are reductions over computes, not of two numbers).
                        format!(
                            "{slope:e}*((v_t-{a:e})*(v_t>={a:e})*(v_t<{b:e})+{:e}*(v_t>={b:e}))",
                            b - a
                        )
                    })
                    .collect();
                let _ = writeln!(out, "variable        dphi_{k} equal {}", terms.join("+"));
                parts.push(format!("v_dphi_{k}"));
            }
            parts.insert(0, format!("{:e}", dphi_rad[0]));
            let _ = writeln!(out, "variable        dphi equal {}", parts.join("+"));
        }
    }
    Ok(out)
}

/// The plate: a plane region moved by the variable `zp` (defined before a run uses it).
pub const PLATE_REGION: &str =
    "region          plate plane 0 0 0 0 0 1 side in move NULL NULL v_zp units box\n";

/// The production contact law and drive from kinkseg time `t_origin` (τ) at step 0: pair
/// coefficients, the step, and the variables `t`, `dphi`, `zp`.
pub fn physics(scene: &Scene, dt: f64, t_origin: f64) -> Result<String, DeckError> {
    let sc = &scene.scales;
    let d = &scene.drive;
    let (pairs, _) = table(scene);
    let mut s = pair_coeffs(&pairs);
    let _ = write!(
        s,
        "timestep        {dt:e}\n\
         # The drive (docs/drive.md): t is kinkseg's time (τ).\n\
         variable        t equal {t_origin:e}+step*dt\n"
    );
    s.push_str(&dphi_variables(scene)?);
    let _ = writeln!(
        s,
        "variable        zp equal {amp:e}*(sin({omega:e}*v_t)+{r:e}*sin({pi_f:e}*v_t+v_dphi+{off:e}))",
        amp = sc.length_to_red(d.amplitude_m),
        omega = d.omega() * sc.tau_s(),
        pi_f = std::f64::consts::PI * d.frequency_hz * sc.tau_s(),
        r = d.sub_ratio,
        off = d.sub_phase_offset_rad
    );
    Ok(s)
}

/// `pair_coeff` lines of every species pair.
pub fn pair_coeffs(pairs: &[(usize, usize, Granular)]) -> String {
    let mut s = String::new();
    for (a, b, g) in pairs {
        let _ = writeln!(s, "pair_coeff      {} {} {}", a + 1, b + 1, g.words());
    }
    s
}

/// The sidewalls and the plate, one fix each per species (its own k_n), named with `prefix`.
pub fn walls_text(walls: &[Granular], lx: f64, prefix: &str) -> String {
    let mut s = String::new();
    for (k, w) in walls.iter().enumerate() {
        let t = k + 1;
        let _ = write!(
            s,
            "group           species_{t} type {t}\n\
             fix             {prefix}sidewalls_{t} species_{t} wall/gran granular {w} xplane 0.0 {lx:e}\n\
             fix             {prefix}plate_{t} species_{t} wall/gran/region granular {w} region plate\n",
            w = w.words()
        );
    }
    s
}

/// max(a, b) as a LAMMPS formula (its `max()` is a reduction over a compute's vector).
pub fn max2(a: &str, b: &str) -> String {
    format!("(({a})*(({a})>=({b}))+({b})*(({b})>({a})))")
}
