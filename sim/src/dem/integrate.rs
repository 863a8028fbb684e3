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

/// Grains per parallel task (fixed, so the work split never depends on the thread count;
/// these loops are per grain anyway).
pub const CHUNK: usize = 256;

/// Stage "kick + drift": v += (dt/2) F/m, ω += (dt/2) T/I, x += dt v; and the predicted
/// v_pred = v + (dt/2) F/m, ω_pred likewise, for the dashpots. Returns the two largest squared
/// displacements from `pos_at_build` (the neighbour list's criterion), or ∞ if it has no
/// entry per grain.
pub fn kick_drift(p: &mut Particles, dt: f64, pos_at_build: &[Vector3<f64>]) -> (f64, f64) {
    let h = 0.5 * dt;
    let n = p.len();
    let (inv_m, inv_i) = (&p.inv_mass, &p.inv_inertia);
    let (force, torque) = (&p.force, &p.torque);
    let have_build = pos_at_build.len() == n;
    let top = p
        .pos
        .par_chunks_mut(CHUNK)
        .zip(p.vel.par_chunks_mut(CHUNK))
        .zip(p.omega.par_chunks_mut(CHUNK))
        .zip(p.vel_pred.par_chunks_mut(CHUNK))
        .zip(p.omega_pred.par_chunks_mut(CHUNK))
        .enumerate()
        .map(|(c, ((((x, v), w), vp), wp))| {
            let base = c * CHUNK;
            let (mut d1, mut d2) = (0.0f64, 0.0f64);
            for k in 0..x.len() {
                let i = base + k;
                let dv = force[i] * (h * inv_m[i]);
                let dw = torque[i] * (h * inv_i[i]);
                v[k] += dv;
                w[k] += dw;
                x[k] += v[k] * dt;
                vp[k] = v[k] + dv;
                wp[k] = w[k] + dw;
                if have_build {
                    let d = (x[k] - pos_at_build[i]).norm_squared();
                    if d > d1 {
                        d2 = d1;
                        d1 = d;
                    } else if d > d2 {
                        d2 = d;
                    }
                }
            }
            (d1, d2)
        })
        .reduce(|| (0.0, 0.0), top_two);
    if have_build {
        top
    } else {
        (f64::INFINITY, f64::INFINITY)
    }
}

/// Merges two (largest, second largest) pairs; order-independent, so deterministic.
pub fn top_two(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    let mut v = [a.0, a.1, b.0, b.1];
    v.sort_by(|x, y| y.total_cmp(x));
    (v[0], v[1])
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

/// The first non-finite field of one grain, if any: one sum (NaN and ±∞ propagate through
/// it), and only then a look at each field.
#[inline]
pub fn check_finite(i: usize, fields: [(&'static str, &Vector3<f64>); 5]) -> Option<NonFiniteAt> {
    let all: f64 = fields.iter().map(|(_, v)| v.sum()).sum();
    if all.is_finite() {
        return None;
    }
    fields.iter().find_map(|(field, x)| {
        first_bad(x).map(|value| NonFiniteAt {
            particle: i,
            field,
            value,
        })
    })
}

/// The lowest-index of two findings (deterministic).
pub fn first_of(a: Option<NonFiniteAt>, b: Option<NonFiniteAt>) -> Option<NonFiniteAt> {
    match (a, b) {
        (Some(x), Some(y)) => Some(if y.particle < x.particle { y } else { x }),
        (x, None) => x,
        (None, y) => y,
    }
}

/// Stage "kick": v += (dt/2) F/m, ω += (dt/2) T/I; returns the first grain with a non-finite
/// position, velocity, angular velocity, force or torque. (The half-list scheme does this
/// inside its gather stage instead.)
pub fn kick(p: &mut Particles, dt: f64) -> Option<NonFiniteAt> {
    let h = 0.5 * dt;
    let (inv_m, inv_i) = (&p.inv_mass, &p.inv_inertia);
    let (force, torque, pos) = (&p.force, &p.torque, &p.pos);
    p.vel
        .par_chunks_mut(CHUNK)
        .zip(p.omega.par_chunks_mut(CHUNK))
        .enumerate()
        .map(|(c, (v, w))| {
            let mut bad = None;
            for k in 0..v.len() {
                let i = c * CHUNK + k;
                v[k] += force[i] * (h * inv_m[i]);
                w[k] += torque[i] * (h * inv_i[i]);
                if bad.is_none() {
                    bad = check_finite(
                        i,
                        [
                            ("position", &pos[i]),
                            ("velocity", &v[k]),
                            ("angular velocity", &w[k]),
                            ("force", &force[i]),
                            ("torque", &torque[i]),
                        ],
                    );
                }
            }
            bad
        })
        .reduce(|| None, first_of)
}
