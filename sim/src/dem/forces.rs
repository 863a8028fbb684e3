//! Force evaluation: the per-species-pair coefficient table, the pair interaction kernel, and
//! the two deterministic parallel schemes (DESIGN §5.2). Reduced units.
//!
//! - [`ForceScheme::HalfList`]: each pair once (half list). Pass 1, parallel over rows, writes
//!   each entry's force and n × F_t into its own slot; pass 2, parallel over grains, sums a
//!   grain's own row then its transposed entries, in entry order. No atomics, no per-thread
//!   buffers: the sums' order is fixed by the list, not by the threads.
//! - [`ForceScheme::Gather`]: each pair twice (full list), each grain summing its row. The two
//!   evaluations of a pair are exact mirror images in IEEE arithmetic (every step of the kernel
//!   is antisymmetric under i ↔ j), so Newton's third law holds bitwise.
//!
//! Both are bit-identical for any thread count. Chosen by measurement: on `bench-layer`
//! (3,200 grains, 1 thread, best of 3, `cargo bench -p kinkseg-sim --bench dem_layer --
//! bench-layer 0.1 1 half,gather`, 2-core Xeon shared with other builds, load ≈ 5) the half
//! list ran 10.8 M particle-steps/s and the gather 9.0 M: [`ForceScheme::HalfList`] is the
//! default. (Cell colouring would also compute each pair once, but needs grains sorted by
//! cell and slabs written from two threads' ranges; not built.)

use nalgebra::Vector3;
use rayon::prelude::*;

use super::contact::tangential_force;
use super::contact::{Material, NormalArgs, PairCoeffs, TangentialArgs, normal_force};
use super::integrate::NonFiniteAt;
use super::neighbor::{ContactHistory, ListKind, NeighborList};
use super::state::{Particles, Species};
use super::walls::{GrainKin, WallsNow, plane_contact, planes};

/// How pair forces are summed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ForceScheme {
    /// Half list, per-entry slots, fixed-order gather.
    HalfList,
    /// Full list, each pair computed twice.
    Gather,
}

impl ForceScheme {
    /// The list kind the scheme needs.
    pub fn list_kind(self) -> ListKind {
        match self {
            ForceScheme::HalfList => ListKind::Half,
            ForceScheme::Gather => ListKind::Full,
        }
    }
}

/// Coefficients for every species pair and every species against the walls.
#[derive(Debug, Clone, PartialEq)]
pub struct CoeffTable {
    /// Number of species.
    pub n_species: usize,
    /// Pair coefficients, index s_i · n_species + s_j (symmetric).
    pub pair: Vec<PairCoeffs>,
    /// Species-wall coefficients (m_eff = m_i), index s.
    pub wall: Vec<PairCoeffs>,
    /// The smallest t_c in the table (τ).
    pub min_t_c: f64,
}

impl CoeffTable {
    /// One material for every pair and for the walls: e and t_c then come out the same for
    /// every contact (the paper's choice), because m_eff enters k_n.
    pub fn uniform(species: &[Species], material: &Material) -> Self {
        let n = species.len();
        let mut pair = Vec::with_capacity(n * n);
        for a in species {
            for b in species {
                let m_eff = a.mass() * b.mass() / (a.mass() + b.mass());
                pair.push(PairCoeffs::new(material, m_eff));
            }
        }
        let wall = species
            .iter()
            .map(|s| PairCoeffs::new(material, s.mass()))
            .collect();
        Self {
            n_species: n,
            pair,
            wall,
            min_t_c: material.t_c,
        }
    }

    /// Gives the pair (a, b) its own material (both orders).
    pub fn set_pair(&mut self, species: &[Species], a: usize, b: usize, material: &Material) {
        let (ma, mb) = (species[a].mass(), species[b].mass());
        let c = PairCoeffs::new(material, ma * mb / (ma + mb));
        self.pair[a * self.n_species + b] = c;
        self.pair[b * self.n_species + a] = c;
        self.min_t_c = self.min_t_c.min(material.t_c);
    }

    /// Gives species `s`'s wall contacts their own material.
    pub fn set_wall(&mut self, species: &[Species], s: usize, material: &Material) {
        self.wall[s] = PairCoeffs::new(material, species[s].mass());
        self.min_t_c = self.min_t_c.min(material.t_c);
    }

    #[inline]
    fn get(&self, a: u16, b: u16) -> &PairCoeffs {
        &self.pair[a as usize * self.n_species + b as usize]
    }
}

/// What the force evaluation reads besides the particles.
#[derive(Debug, Clone, Copy)]
pub struct ForceEnv<'a> {
    /// Coefficients.
    pub coeffs: &'a CoeffTable,
    /// Period in y (σ).
    pub ly: f64,
    /// Time step (τ), for the tangential springs.
    pub dt: f64,
    /// Gravity (g; 1 normally, 0 for free collisions), along −z.
    pub gravity: f64,
    /// Where the walls are now.
    pub walls: WallsNow,
}

/// The result of a pair: force on i (mg), n × F_t (mg), overlap (σ).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PairForce {
    /// Force on grain i (the row's grain); −force on j.
    pub force: Vector3<f64>,
    /// n × F_t; torque on i is −a_i n × F_t, on j −a_j n × F_t.
    pub n_cross_ft: Vector3<f64>,
}

/// The largest overlap seen in one evaluation (σ) and who had it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MaxOverlap {
    /// Overlap (σ).
    pub overlap: f64,
    /// Grain i.
    pub i: usize,
    /// The other grain, or `None` for a wall.
    pub j: Option<usize>,
}

fn max_overlap(a: MaxOverlap, b: MaxOverlap) -> MaxOverlap {
    // Ties go to the smaller index: order-independent, so thread-count independent.
    if b.overlap > a.overlap || (b.overlap == a.overlap && (b.i, b.j) < (a.i, a.j)) {
        b
    } else {
        a
    }
}

/// The interaction of grains i and j (entry with image `shift`): updates the history and
/// returns the force, or `None` (history cleared) when they do not touch.
#[inline(always)]
pub fn pair_interaction(
    p: &Particles,
    (i, j, shift): (usize, usize, i8),
    env: &ForceEnv,
    hist: &mut ContactHistory,
) -> Option<(PairForce, f64)> {
    let mut d = p.pos[i] - p.pos[j];
    d.y -= shift as f64 * env.ly;
    let (ai, aj) = (p.radius[i], p.radius[j]);
    let sum = ai + aj;
    let r2 = d.norm_squared();
    if r2 >= sum * sum {
        if hist.active {
            *hist = ContactHistory::default();
        }
        return None;
    }
    let c = env.coeffs.get(p.species[i], p.species[j]);
    let r = r2.sqrt();
    let n = d * (1.0 / r);
    let overlap = sum - r;
    // v_half moves the tangential spring; v_pred (at the force time) drives the dashpots.
    let v_rel = p.vel[i] - p.vel[j];
    let v_rel_f = p.vel_pred[i] - p.vel_pred[j];
    let v_n = v_rel_f.dot(&n);
    if !hist.active {
        hist.active = true;
        hist.gamma_n = c.gamma_n_at_impact((-v_n).max(0.0));
        hist.xi = Vector3::zeros();
    }
    let fn_mag = normal_force(&NormalArgs {
        overlap,
        v_n,
        k_n: c.k_n,
        m_eff: c.m_eff,
        gamma_n: hist.gamma_n,
    });
    let v_c = v_rel - (p.omega[i] * ai + p.omega[j] * aj).cross(&n);
    let v_t = v_c - n * v_c.dot(&n);
    let v_cf = v_rel_f - (p.omega_pred[i] * ai + p.omega_pred[j] * aj).cross(&n);
    let (f_t, xi) = tangential_force(&TangentialArgs {
        xi: hist.xi,
        n,
        v_t,
        v_t_dash: v_cf - n * v_cf.dot(&n),
        dt: env.dt,
        k_t: c.k_t,
        damping: c.m_eff * c.gamma_t_ratio * hist.gamma_n,
        cap: c.mu * fn_mag.max(0.0),
    });
    hist.xi = xi;
    Some((
        PairForce {
            force: n * fn_mag + f_t,
            n_cross_ft: n.cross(&f_t),
        },
        overlap,
    ))
}

/// Stage "pair forces" of the half-list scheme: every entry's [`PairForce`] into `slots`, and
/// each grain's own-row sum (in entry order) into `rows`.
pub fn pair_pass_half(
    p: &Particles,
    list: &mut NeighborList,
    env: &ForceEnv,
    (slots, rows): (&mut Vec<PairForce>, &mut Vec<PairForce>),
) -> MaxOverlap {
    slots.resize(list.len(), PairForce::default());
    rows.resize(p.len(), PairForce::default());
    let n = p.len();
    const ROWS: usize = 128;
    // Split entries into fixed row blocks (independent of the thread count).
    let mut tasks = Vec::with_capacity(n.div_ceil(ROWS));
    let (mut hist_rest, mut slot_rest) = (&mut list.contacts[..], &mut slots[..]);
    let mut row_chunks = rows.chunks_mut(ROWS);
    let mut row0 = 0;
    while row0 < n {
        let row1 = (row0 + ROWS).min(n);
        let len = (list.start[row1] - list.start[row0]) as usize;
        let (h, hr) = std::mem::take(&mut hist_rest).split_at_mut(len);
        let (s, sr) = std::mem::take(&mut slot_rest).split_at_mut(len);
        hist_rest = hr;
        slot_rest = sr;
        tasks.push((
            row0,
            row1,
            h,
            s,
            row_chunks.next().expect("one chunk per block"),
        ));
        row0 = row1;
    }
    let (start, js, shift) = (&list.start, &list.j, &list.shift);
    tasks
        .into_par_iter()
        .map(|(r0, r1, h, s, rs)| {
            let base = start[r0] as usize;
            let mut m = MaxOverlap::default();
            for i in r0..r1 {
                let mut sum = PairForce::default();
                for e in start[i] as usize..start[i + 1] as usize {
                    let k = e - base;
                    let j = js[e] as usize;
                    s[k] = match pair_interaction(p, (i, j, shift[e]), env, &mut h[k]) {
                        Some((f, ov)) => {
                            m = max_overlap(
                                m,
                                MaxOverlap {
                                    overlap: ov,
                                    i,
                                    j: Some(j),
                                },
                            );
                            sum.force += f.force;
                            sum.n_cross_ft += f.n_cross_ft;
                            f
                        }
                        None => PairForce::default(),
                    };
                }
                rs[i - r0] = sum;
            }
            m
        })
        .reduce(MaxOverlap::default, max_overlap)
}

/// Per-grain mutable outputs of the gather stage.
pub struct GrainOut<'a> {
    /// Forces (mg).
    pub force: &'a mut [Vector3<f64>],
    /// Torques (mgσ).
    pub torque: &'a mut [Vector3<f64>],
    /// Wall histories [plate, left, right].
    pub walls: &'a mut [[ContactHistory; 3]],
}

/// Grains per parallel task in the per-grain stages.
const GRAINS: usize = 256;

/// Per-grain outputs of the half-list gather, with the closing half kick fused in (the gather
/// reads no other grain's velocity, so each grain can be kicked as soon as its force is known).
pub struct HalfOut<'a> {
    /// Forces (mg).
    pub force: &'a mut [Vector3<f64>],
    /// Torques (mgσ).
    pub torque: &'a mut [Vector3<f64>],
    /// Wall histories [plate, left, right].
    pub walls: &'a mut [[ContactHistory; 3]],
    /// Velocities (√(gσ)), kicked in place.
    pub vel: &'a mut [Vector3<f64>],
    /// Angular velocities (1/τ), kicked in place.
    pub omega: &'a mut [Vector3<f64>],
    /// dt/2 for the closing half kick, or `None` (the world's first evaluation).
    pub half_dt: Option<f64>,
}

/// Stage "gather+walls+kick" of the half-list scheme: each grain sums its own row's slots and
/// then its transposed entries (fixed order), adds walls and gravity, and is kicked. `p`'s
/// force, torque, vel and omega are taken out (they are in `out`). Returns the largest overlap
/// and the first non-finite value.
pub fn gather_half(
    p: &Particles,
    list: &NeighborList,
    env: &ForceEnv,
    (slots, rows): (&[PairForce], &[PairForce]),
    out: HalfOut,
) -> (MaxOverlap, Option<NonFiniteAt>) {
    use super::integrate::{CHUNK, check_finite, first_of};
    let (t_start, t_entry) = (&list.t_start, &list.t_entry);
    let half_dt = out.half_dt;
    out.force
        .par_chunks_mut(CHUNK)
        .zip(out.torque.par_chunks_mut(CHUNK))
        .zip(out.walls.par_chunks_mut(CHUNK))
        .zip(out.vel.par_chunks_mut(CHUNK))
        .zip(out.omega.par_chunks_mut(CHUNK))
        .enumerate()
        .map(|(c, ((((f, t), wh), v), w))| {
            let mut m = MaxOverlap::default();
            let mut bad = None;
            for k in 0..f.len() {
                let i = c * CHUNK + k;
                let (mut fi, mut nxft) = (rows[i].force, rows[i].n_cross_ft);
                for &e in &t_entry[t_start[i] as usize..t_start[i + 1] as usize] {
                    let s = &slots[e as usize];
                    fi -= s.force;
                    nxft += s.n_cross_ft;
                }
                let mut ti = -(nxft * p.radius[i]);
                if near_wall(env, &p.pos[i], p.radius[i]) {
                    let g = GrainKin {
                        pos: p.pos[i],
                        vel: v[k],
                        omega: w[k],
                        vel_pred: p.vel_pred[i],
                        omega_pred: p.omega_pred[i],
                        radius: p.radius[i],
                    };
                    m = max_overlap(m, walls(p, i, env, &mut wh[k], &g, (&mut fi, &mut ti)));
                } else {
                    clear_walls(&mut wh[k]);
                }
                fi.z -= env.gravity * p.mass[i];
                f[k] = fi;
                t[k] = ti;
                if let Some(h) = half_dt {
                    v[k] += fi * (h * p.inv_mass[i]);
                    w[k] += ti * (h * p.inv_inertia[i]);
                    // A non-finite force, torque or position shows in v or ω: check those
                    // first, name the field only then.
                    if bad.is_none() && !(v[k].sum() + w[k].sum()).is_finite() {
                        bad = check_finite(
                            i,
                            [
                                ("position", &p.pos[i]),
                                ("velocity", &v[k]),
                                ("angular velocity", &w[k]),
                                ("force", &fi),
                                ("torque", &ti),
                            ],
                        );
                    }
                }
            }
            (m, bad)
        })
        .reduce(
            || (MaxOverlap::default(), None),
            |a, b| (max_overlap(a.0, b.0), first_of(a.1, b.1)),
        )
}

/// Stage "gather+walls" of the full-list scheme: each grain computes its row's pairs (each
/// pair twice), its walls and gravity. The closing half kick is a separate pass.
pub fn gather_full(
    p: &Particles,
    list: &mut NeighborList,
    env: &ForceEnv,
    out: GrainOut,
) -> MaxOverlap {
    let (start, js, shift) = (&list.start, &list.j, &list.shift);
    // Each grain owns its row of histories.
    let mut rows: Vec<&mut [ContactHistory]> = Vec::with_capacity(p.len());
    let mut rest = &mut list.contacts[..];
    for i in 0..p.len() {
        let len = (start[i + 1] - start[i]) as usize;
        let (h, r) = std::mem::take(&mut rest).split_at_mut(len);
        rows.push(h);
        rest = r;
    }
    out.force
        .par_iter_mut()
        .zip(out.torque.par_iter_mut())
        .zip(out.walls.par_iter_mut())
        .zip(rows.into_par_iter())
        .enumerate()
        .with_min_len(GRAINS)
        .map(|(i, (((f, t), wh), hrow))| {
            let mut m = MaxOverlap::default();
            let (mut fi, mut nxft) = (Vector3::zeros(), Vector3::zeros());
            for (k, e) in (start[i] as usize..start[i + 1] as usize).enumerate() {
                let j = js[e] as usize;
                if let Some((pf, ov)) = pair_interaction(p, (i, j, shift[e]), env, &mut hrow[k]) {
                    fi += pf.force;
                    nxft += pf.n_cross_ft;
                    let (a, b) = (i.min(j), i.max(j));
                    m = max_overlap(
                        m,
                        MaxOverlap {
                            overlap: ov,
                            i: a,
                            j: Some(b),
                        },
                    );
                }
            }
            let mut ti = -(nxft * p.radius[i]);
            if near_wall(env, &p.pos[i], p.radius[i]) {
                let g = GrainKin {
                    pos: p.pos[i],
                    vel: p.vel[i],
                    omega: p.omega[i],
                    vel_pred: p.vel_pred[i],
                    omega_pred: p.omega_pred[i],
                    radius: p.radius[i],
                };
                m = max_overlap(m, walls(p, i, env, wh, &g, (&mut fi, &mut ti)));
            } else {
                clear_walls(wh);
            }
            fi.z -= env.gravity * p.mass[i];
            *f = fi;
            *t = ti;
            m
        })
        .reduce(MaxOverlap::default, max_overlap)
}

/// Whether a grain at `x` with radius `a` may touch a wall or the plate now.
#[inline]
fn near_wall(env: &ForceEnv, x: &Vector3<f64>, a: f64) -> bool {
    env.walls.plate.is_some_and(|(zp, _)| x.z - zp < a)
        || env
            .walls
            .sidewalls
            .is_some_and(|lx| x.x < a || lx - x.x < a)
}

/// Clears the wall histories of a grain that touches no wall.
#[inline]
fn clear_walls(wh: &mut [ContactHistory; 3]) {
    for h in wh.iter_mut() {
        if h.active {
            *h = ContactHistory::default();
        }
    }
}

/// Adds grain i's wall and plate contacts to (force, torque).
fn walls(
    p: &Particles,
    i: usize,
    env: &ForceEnv,
    wh: &mut [ContactHistory; 3],
    g: &GrainKin,
    (fi, ti): (&mut Vector3<f64>, &mut Vector3<f64>),
) -> MaxOverlap {
    let mut m = MaxOverlap::default();
    let c = &env.coeffs.wall[p.species[i] as usize];
    for (w, plane) in planes(&env.walls, &g.pos) {
        let h = &mut wh[w as usize];
        let Some(plane) = plane else { continue };
        if plane.distance >= g.radius {
            if h.active {
                *h = ContactHistory::default();
            }
            continue;
        }
        if let Some(o) = plane_contact(g, &plane, c, env.dt, h) {
            *fi += o.force;
            *ti += o.torque;
            m = max_overlap(
                m,
                MaxOverlap {
                    overlap: o.overlap,
                    i,
                    j: None,
                },
            );
        }
    }
    m
}

/// Elastic energy stored in the listed contacts and wall contacts (mgσ): Σ ½ k_n δ² +
/// ½ k_t |ξ|². For energy checks; not on the hot path.
pub fn elastic_energy(
    p: &Particles,
    list: &NeighborList,
    walls_hist: &[[ContactHistory; 3]],
    env: &ForceEnv,
) -> f64 {
    let mut e = 0.0;
    for (i, wh) in walls_hist.iter().enumerate().take(p.len()) {
        for k in list.start[i] as usize..list.start[i + 1] as usize {
            let j = list.j[k] as usize;
            if list.kind == ListKind::Full && j < i {
                continue;
            }
            let mut d = p.pos[i] - p.pos[j];
            d.y -= list.shift[k] as f64 * env.ly;
            let ov = p.radius[i] + p.radius[j] - d.norm();
            if ov > 0.0 {
                let c = env.coeffs.get(p.species[i], p.species[j]);
                e += 0.5 * c.k_n * ov * ov + 0.5 * c.k_t * list.contacts[k].xi.norm_squared();
            }
        }
        let c = &env.coeffs.wall[p.species[i] as usize];
        for (w, plane) in planes(&env.walls, &p.pos[i]) {
            if let Some(plane) = plane {
                let ov = p.radius[i] - plane.distance;
                if ov > 0.0 {
                    e += 0.5 * c.k_n * ov * ov + 0.5 * c.k_t * wh[w as usize].xi.norm_squared();
                }
            }
        }
    }
    e
}
