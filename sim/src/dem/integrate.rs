//! Velocity Verlet for translation and rotation (LAMMPS `nve/sphere`): half kick, drift, new
//! forces, half kick. Reduced units. Every grain is independent, so any thread count gives the
//! same bits.
//!
//! Decision: the dashpots see the velocity predicted to the force time, v_pred = v_half +
//! (dt/2) F_old/m, not the half-step velocity v_half that LAMMPS uses; the springs' history
//! still advances with v_half (the midpoint). The error of e is then O(dt²) instead of O(dt):
//! measured at dt = t_c/50, e = 0.1 comes out 0.0959 with v_half (4 % low) and within 1.5 % with
//! v_pred; e = 0.7 gives LAMMPS's 0.7076 with v_half (`kinkseg validate` shows ours).

use nalgebra::Vector3;
use rayon::prelude::*;

use super::state::Particles;

/// Stage "kick + drift": v += (dt/2) F/m, ω += (dt/2) T/I, x += dt v; and the predicted
/// v_pred = v + (dt/2) F/m, ω_pred likewise, for the dashpots.
pub fn kick_drift(p: &mut Particles, dt: f64) {
    let h = 0.5 * dt;
    let (inv_m, inv_i) = (&p.inv_mass, &p.inv_inertia);
    let (force, torque) = (&p.force, &p.torque);
    p.pos
        .par_iter_mut()
        .zip(p.vel.par_iter_mut())
        .zip(p.omega.par_iter_mut())
        .zip(p.vel_pred.par_iter_mut())
        .zip(p.omega_pred.par_iter_mut())
        .enumerate()
        .with_min_len(512)
        .for_each(|(i, ((((x, v), w), vp), wp))| {
            let dv = force[i] * (h * inv_m[i]);
            let dw = torque[i] * (h * inv_i[i]);
            *v += dv;
            *w += dw;
            *x += *v * dt;
            *vp = *v + dv;
            *wp = *w + dw;
        });
}

/// A non-finite value found by [`kick`]: the first grain (lowest index) and the field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NonFiniteAt {
    /// Grain index.
    pub particle: usize,
    /// Which field.
    pub field: &'static str,
    /// The offending value (one component).
    pub value: f64,
}

fn first_bad(v: &Vector3<f64>) -> Option<f64> {
    v.iter().copied().find(|c| !c.is_finite())
}

/// Stage "kick": v += (dt/2) F/m, ω += (dt/2) T/I; returns the first grain with a non-finite
/// position, velocity, angular velocity, force or torque.
pub fn kick(p: &mut Particles, dt: f64) -> Option<NonFiniteAt> {
    let h = 0.5 * dt;
    let (inv_m, inv_i) = (&p.inv_mass, &p.inv_inertia);
    let (force, torque, pos) = (&p.force, &p.torque, &p.pos);
    p.vel
        .par_iter_mut()
        .zip(p.omega.par_iter_mut())
        .enumerate()
        .with_min_len(512)
        .filter_map(|(i, (v, w))| {
            *v += force[i] * (h * inv_m[i]);
            *w += torque[i] * (h * inv_i[i]);
            // One sum per grain: NaN and ±∞ propagate through it; only then look closer.
            let all = pos[i].sum() + v.sum() + w.sum() + force[i].sum() + torque[i].sum();
            if all.is_finite() {
                return None;
            }
            let checks: [(&'static str, &Vector3<f64>); 5] = [
                ("position", &pos[i]),
                ("velocity", v),
                ("angular velocity", w),
                ("force", &force[i]),
                ("torque", &torque[i]),
            ];
            checks.iter().find_map(|(field, x)| {
                first_bad(x).map(|value| NonFiniteAt {
                    particle: i,
                    field,
                    value,
                })
            })
        })
        .min_by_key(|b| b.particle)
}
