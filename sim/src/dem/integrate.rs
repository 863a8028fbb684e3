//! Velocity Verlet for translation and rotation (LAMMPS `nve/sphere`): half kick, drift, new
//! forces, half kick. Reduced units. Every grain is independent, so any thread count gives the
//! same bits.
//!
//! Decision: the dashpots see the velocity predicted to the force time, v_pred = v_half +
//! (dt/2) F_old/m, not the half-step velocity v_half that LAMMPS uses; the springs' history
//! still advances with v_half (the midpoint). The error of e is then O(dt²) instead of O(dt):
//! measured at dt = t_c/50, e = 0.1 comes out 0.0959 with v_half (4 % low) and within 1.5 % with
//! v_pred; e = 0.7 gives LAMMPS's 0.7076 with v_half (`kinkseg validate` shows ours).
//! v_pred is not part of the state: the kick+drift stage writes it, with the positions and
//! velocities, into the packed [`Body`] array that the force kernels read.

use nalgebra::Vector3;
use rayon::prelude::*;

use super::neighbor::Moved;
use super::state::{Body, Particles, SpeciesTable};

/// Grains per parallel task (fixed, so the work split never depends on the thread count;
/// these loops are per grain anyway). Small, because on the 2-core test machine a rayon worker
/// often wakes tens of µs after the region starts: with 512-grain chunks `bench-layer`'s 3,200
/// grains made 7 tasks and the gather gained only 1.2× from the second thread; with 128, ~1.5×.
pub const CHUNK: usize = 128;

/// The packed kinematics of every grain with v_pred = v, ω_pred = ω (a world's first force
/// evaluation, where the velocities are exact).
pub fn bodies_at_rest(p: &Particles, table: &SpeciesTable, bodies: &mut Vec<Body>) {
    bodies.clear();
    bodies.extend((0..p.len()).map(|i| Body {
        pos: p.pos[i],
        radius: table.radius[p.species[i] as usize],
        vel: p.vel[i],
        vel_pred: p.vel[i],
        omega: p.omega[i],
        omega_pred: p.omega[i],
    }));
}

/// One grain's half kick and drift from its state at a step, (x, v, ω) with (F, T): v' = v +
/// (dt/2) F/m, ω' = ω + (dt/2) T/I, x' = x + dt v', and the packed [`Body`] at x' with
/// v_pred = v' + (dt/2) F/m (ω_pred likewise). `h_inv` = ((dt/2)/m, (dt/2)/I). The one
/// expression behind both [`kick_drift`] and the gather's look-ahead, so both give the same bits.
#[inline(always)]
pub fn advance(
    (x, v, w): (&Vector3<f64>, &Vector3<f64>, &Vector3<f64>),
    (f, t): (&Vector3<f64>, &Vector3<f64>),
    (h_inv_m, h_inv_i): (f64, f64),
    dt: f64,
    radius: f64,
) -> Body {
    let dv = f * h_inv_m;
    let dw = t * h_inv_i;
    let vk = v + dv;
    let wk = w + dw;
    Body {
        pos: x + vk * dt,
        radius,
        vel: vk,
        vel_pred: vk + dv,
        omega: wk,
        omega_pred: wk + dw,
    }
}

/// Stage "kick + drift": v += (dt/2) F/m, ω += (dt/2) T/I, x += dt v, and each grain's packed
/// [`Body`] with v_pred = v + (dt/2) F/m (ω_pred likewise) for the force kernels. Returns the
/// displacements from `pos_at_build` (the neighbour list's criterion), or
/// [`Moved::UNKNOWN`] if it has no entry per grain.
pub fn kick_drift(
    p: &mut Particles,
    table: &SpeciesTable,
    dt: f64,
    pos_at_build: &[Vector3<f64>],
    bodies: &mut Vec<Body>,
) -> Moved {
    let h = 0.5 * dt;
    let n = p.len();
    bodies.resize(n, Body::default());
    let (force, torque, species) = (&p.force, &p.torque, &p.species);
    let (inv_m, inv_i, radius) = (&table.inv_mass, &table.inv_inertia, &table.radius);
    let have_build = pos_at_build.len() == n;
    let moved = p
        .pos
        .par_chunks_mut(CHUNK)
        .zip(p.vel.par_chunks_mut(CHUNK))
        .zip(p.omega.par_chunks_mut(CHUNK))
        .zip(bodies.par_chunks_mut(CHUNK))
        .enumerate()
        .map(|(c, (((x, v), w), b))| {
            let base = c * CHUNK;
            let len = x.len();
            let (f, t, sp) = (
                &force[base..base + len],
                &torque[base..base + len],
                &species[base..base + len],
            );
            let mut moved = Moved::NONE;
            for k in 0..len {
                let s = sp[k] as usize;
                let hs = (h * inv_m[s], h * inv_i[s]);
                b[k] = advance((&x[k], &v[k], &w[k]), (&f[k], &t[k]), hs, dt, radius[s]);
                let xk = b[k].pos;
                (v[k], w[k], x[k]) = (b[k].vel, b[k].omega, xk);
                if have_build {
                    moved.push(&(xk - pos_at_build[base + k]));
                }
            }
            moved
        })
        .reduce(|| Moved::NONE, Moved::merge);
    if have_build { moved } else { Moved::UNKNOWN }
}

/// Puts `d` into `top` = (largest, second largest). A branch taken only when `d` passes the
/// second largest (rare once a chunk is under way): the branch-free form (d2 = max(d2,
/// min(d, d1)), d1 = max(d1, d)) carried a chain of NaN-aware min/max blends from grain to grain
/// that cost a fifth of the gather stage. NaN never enters (its comparisons are false).
#[inline(always)]
pub fn push_top_two(top: &mut (f64, f64), d: f64) {
    if d > top.1 {
        if d > top.0 {
            *top = (d, top.0);
        } else {
            top.1 = d;
        }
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
pub fn check_finite(i: usize, fields: [(&'static str, Vector3<f64>); 5]) -> Option<NonFiniteAt> {
    let all: f64 = fields.iter().map(|(_, v)| v.sum()).sum();
    if all.is_finite() {
        return None;
    }
    name_non_finite(i, fields)
}

/// The first non-finite field of grain `i` among `fields`. Out of line and by value: a
/// reference to a hot loop's local (the gather's torque) kept that local on the stack for
/// every grain, where a 16-byte reload of two 8-byte stores stalled store forwarding (a
/// fifth of the gather stage).
#[cold]
#[inline(never)]
pub fn name_non_finite(i: usize, fields: [(&'static str, Vector3<f64>); 5]) -> Option<NonFiniteAt> {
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
pub fn kick(p: &mut Particles, table: &SpeciesTable, dt: f64) -> Option<NonFiniteAt> {
    let h = 0.5 * dt;
    let (inv_m, inv_i) = (&table.inv_mass, &table.inv_inertia);
    let (force, torque, pos, species) = (&p.force, &p.torque, &p.pos, &p.species);
    p.vel
        .par_chunks_mut(CHUNK)
        .zip(p.omega.par_chunks_mut(CHUNK))
        .enumerate()
        .map(|(c, (v, w))| {
            let mut bad = None;
            for k in 0..v.len() {
                let i = c * CHUNK + k;
                let s = species[i] as usize;
                v[k] += force[i] * (h * inv_m[s]);
                w[k] += torque[i] * (h * inv_i[s]);
                if bad.is_none() {
                    bad = check_finite(
                        i,
                        [
                            ("position", pos[i]),
                            ("velocity", v[k]),
                            ("angular velocity", w[k]),
                            ("force", force[i]),
                            ("torque", torque[i]),
                        ],
                    );
                }
            }
            bad
        })
        .reduce(|| None, first_of)
}
