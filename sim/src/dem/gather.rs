//! Stage "gather+walls+kick+drift" of the half-list scheme (docs/physics.md): each grain takes its
//! own row's pair sums (from [`super::forces::pair_pass_half`]), adds its partner shares in
//! entry order, its wall and plate contacts and gravity, and closes the step with the half
//! kick v += (dt/2) F/m, ω += (dt/2) T/I. Reduced units.
//!
//! Why the next step's kick and drift happen here too: the gather reads no other grain, and
//! after it nothing in the step reads this grain's old position any more, so the next step's
//! opening half kick, drift and packed [`Body`] can be written while the grain is in cache.
//! The separate kick+drift stage streamed every grain's 300-odd bytes once more per step: it
//! was 19–22 % of the step on `bench-layer` and `paper-fig2`. [`super::World`] keeps the
//! [`Particles`](super::Particles) at the step (x_n, v_n, F_n) and the packed bodies one drift
//! ahead; the same expressions as [`super::integrate::kick_drift`], so the same bits.

use nalgebra::Vector3;
use rayon::prelude::*;

use super::forces::{ForceEnv, MaxOverlap, PartnerSlots, max_overlap, near_wall, unsplit, walls};
use super::integrate::{CHUNK, NonFiniteAt, advance, first_of, name_non_finite};
use super::neighbor::{ContactHistory, Moved, NeighborList};
use super::state::Body;
use super::walls::GrainKin;

/// Per-grain outputs of [`gather_half`].
pub struct HalfOut<'a> {
    /// Forces (mg): in, the row sums; out, the forces.
    pub force: &'a mut [Vector3<f64>],
    /// Torques (mgσ): in, the row sums of n × F_t; out, the torques.
    pub torque: &'a mut [Vector3<f64>],
    /// Wall histories [plate, left, right].
    pub walls: &'a mut [[ContactHistory; 3]],
    /// Which wall histories are live: bit w for wall w.
    pub wall_active: &'a mut [u8],
    /// Positions (σ): written from the bodies when closing.
    pub pos: &'a mut [Vector3<f64>],
    /// Velocities (√(gσ)): the full-step velocities, written when closing.
    pub vel: &'a mut [Vector3<f64>],
    /// Angular velocities (1/τ): likewise.
    pub omega: &'a mut [Vector3<f64>],
    /// In, this step's packed kinematics; out (when closing), the next step's.
    pub bodies: &'a mut [Body],
    /// How the evaluation ends.
    pub closing: Closing<'a>,
}

/// How a half-list evaluation ends.
#[derive(Debug, Clone, Copy)]
pub enum Closing<'a> {
    /// Forces only (a world's first evaluation: the velocities are exact already).
    Forces,
    /// The closing half kick, then the next step's half kick and drift with time step `dt`;
    /// displacements measured from `pos_at_build` (∞ without one entry per grain).
    KickDrift {
        /// Time step (τ).
        dt: f64,
        /// Positions at the last neighbour build (σ).
        pos_at_build: &'a [Vector3<f64>],
        /// Write the step's state (x, v, ω, F, T) into the grains' arrays. Inside a stretch of
        /// steps nothing reads them (the next step starts from the bodies), so only a
        /// stretch's last step does: that saves 120 written bytes per grain and step, a fifth
        /// of this stage's memory traffic.
        copies: bool,
    },
}

/// What [`gather_half`] found: the largest wall overlap, the first non-finite value, and how
/// far the next positions are from the last build's.
pub type GatherFound = (MaxOverlap, Option<NonFiniteAt>, Moved);

/// Stage "gather+walls+kick+drift": see the module doc. `species` per grain; `list` for the
/// transposed index. The sums' order is fixed by the list, so any thread count gives the
/// same bits.
pub fn gather_half(
    species: &[u16],
    list: &NeighborList,
    env: &ForceEnv,
    partner: &PartnerSlots,
    out: HalfOut,
) -> GatherFound {
    let t_start = &list.t_start;
    let closing = out.closing;
    let n = out.bodies.len();
    let have_build = match closing {
        Closing::KickDrift { pos_at_build, .. } => pos_at_build.len() == n,
        Closing::Forces => false,
    };
    let found = out
        .force
        .par_chunks_mut(CHUNK)
        .zip(out.torque.par_chunks_mut(CHUNK))
        .zip(out.walls.par_chunks_mut(CHUNK))
        .zip(out.wall_active.par_chunks_mut(CHUNK))
        .zip(out.pos.par_chunks_mut(CHUNK))
        .zip(out.vel.par_chunks_mut(CHUNK))
        .zip(out.omega.par_chunks_mut(CHUNK))
        .zip(out.bodies.par_chunks_mut(CHUNK))
        .enumerate()
        .with_min_len(unsplit())
        .map(|(c, (((((((f, tq), wh), wa), x), v), w), bs))| {
            let base = c * CHUNK;
            gather_chunk(
                base,
                (&species[base..], &t_start[base..]),
                (env, partner, closing, have_build),
                GatherChunk {
                    f,
                    tq,
                    wh,
                    wa,
                    x,
                    v,
                    w,
                    bs,
                },
            )
        })
        .reduce(
            || (MaxOverlap::default(), None, Moved::NONE),
            |a, b| (max_overlap(a.0, b.0), first_of(a.1, b.1), a.2.merge(b.2)),
        );
    if have_build {
        found
    } else {
        (found.0, found.1, Moved::UNKNOWN)
    }
}

/// One chunk's per-grain slices for [`gather_chunk`]: force, torque (in, the row sums), wall
/// histories and live bits, position, velocity, angular velocity, packed bodies.
pub(crate) struct GatherChunk<'a> {
    pub(crate) f: &'a mut [Vector3<f64>],
    pub(crate) tq: &'a mut [Vector3<f64>],
    pub(crate) wh: &'a mut [[ContactHistory; 3]],
    pub(crate) wa: &'a mut [u8],
    pub(crate) x: &'a mut [Vector3<f64>],
    pub(crate) v: &'a mut [Vector3<f64>],
    pub(crate) w: &'a mut [Vector3<f64>],
    pub(crate) bs: &'a mut [Body],
}

/// The gather of the grains `base..base + len` (one chunk): `species` and `t_start` start at
/// grain `base`.
#[inline(always)]
pub(crate) fn gather_chunk(
    base: usize,
    (species, t_start): (&[u16], &[u32]),
    (env, partner, closing, have_build): (&ForceEnv, &PartnerSlots, Closing, bool),
    GatherChunk {
        f,
        tq,
        wh,
        wa,
        x,
        v,
        w,
        bs,
    }: GatherChunk,
) -> GatherFound {
    let t = env.table;
    let mut m = MaxOverlap::default();
    let mut bad = None;
    let mut moved = Moved::NONE;
    let len = f.len();
    let (sp, ts) = (&species[..len], &t_start[..len + 1]);
    for k in 0..len {
        let i = base + k;
        let (b, s) = (&mut bs[k], sp[k] as usize);
        let (mut fi, mut nxft) = (f[k], tq[k]);
        let run = (i, ts[k] as usize, ts[k + 1] as usize);
        partner.sum_into(run, &mut fi, &mut nxft);
        let mut ti = -(nxft * b.radius);
        if wa[k] != 0 || near_wall(env, &b.pos, b.radius) {
            let g = GrainKin::of(b);
            // Through copies, so that fi and ti need no address on the common path (4 % of
            // the step on `bench-layer`; see `name_non_finite` for what an address costs).
            let (mut wf, mut wt) = (fi, ti);
            let o = walls(
                (i, sp[k]),
                env,
                (&mut wh[k], &mut wa[k]),
                &g,
                (&mut wf, &mut wt),
            );
            (fi, ti) = (wf, wt);
            m = max_overlap(m, o);
        }
        fi.z -= env.gravity * t.mass[s];
        let Closing::KickDrift {
            dt,
            pos_at_build,
            copies,
        } = closing
        else {
            (f[k], tq[k]) = (fi, ti);
            continue;
        };
        let h = 0.5 * dt;
        let (h_inv_m, h_inv_i) = (h * t.inv_mass[s], h * t.inv_inertia[s]);
        let vk = b.vel + fi * h_inv_m;
        let wk = b.omega + ti * h_inv_i;
        // Component by component: a whole-vector copy here compiled to a 16-byte load
        // of a value just stored as 8-byte halves (a store-forwarding stall that took a
        // third of this stage's time).
        if copies {
            (f[k], tq[k]) = (fi, ti);
            put(&mut x[k], &b.pos);
            put(&mut v[k], &vk);
            put(&mut w[k], &wk);
        }
        // A non-finite force, torque or position shows in v or ω: check those first,
        // name the field only then.
        if bad.is_none() && !(vk.sum() + wk.sum()).is_finite() {
            bad = name_non_finite(
                i,
                [
                    ("position", b.pos),
                    ("velocity", vk),
                    ("angular velocity", wk),
                    ("force", fi),
                    ("torque", ti),
                ],
            );
        }
        *b = advance(
            (&b.pos, &vk, &wk),
            (&fi, &ti),
            (h_inv_m, h_inv_i),
            dt,
            b.radius,
        );
        if have_build {
            moved.push(&(b.pos - pos_at_build[i]));
        }
    }
    (m, bad, moved)
}

/// `*dst = *src`, written as three scalar stores.
#[inline(always)]
fn put(dst: &mut Vector3<f64>, src: &Vector3<f64>) {
    dst.x = src.x;
    dst.y = src.y;
    dst.z = src.z;
}
