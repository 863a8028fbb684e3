//! Force evaluation: the per-species-pair coefficient table, the pair interaction kernel, and
//! the two deterministic parallel schemes (docs/physics.md). Reduced units.
//!
//! - [`ForceScheme::HalfList`]: each pair once (half list). Pass 1, parallel over fixed row
//!   blocks, sums each grain's own row into its force and torque Vecs and writes each entry's
//!   share for its partner j (force and n × F_t) into [`PartnerSlots`], laid out in transposed
//!   order; pass 2, parallel over grains, adds a grain's partner shares (one contiguous run, in
//!   entry order), walls and gravity, and kicks it. No atomic read-modify-write, no per-thread
//!   buffers: each sum's order is fixed by the list, not by the threads.
//! - [`ForceScheme::Gather`]: each pair twice (full list), each grain summing its row. The two
//!   evaluations of a pair are exact mirror images in IEEE arithmetic (every step of the kernel
//!   is antisymmetric under i ↔ j), so Newton's third law holds bitwise.
//!
//! Both are bit-identical for any thread count. The kernels read each grain's packed
//! [`Body`] (two cache lines) and one byte of live flag per listed pair; the 32-byte history
//! and the partner share are touched only for pairs in contact (a pair that stops touching
//! zeroes its share once). Chosen by measurement: the half list ran 10.8 M particle-steps/s and
//! the gather 9.0 M on `bench-layer` (1 thread, `cargo bench -p kinkseg-sim --bench dem_layer
//! -- bench-layer 0.1 1 half,gather`, before the packed layout): [`ForceScheme::HalfList`] is
//! the default. (Cell colouring would also compute each pair once, but needs grains sorted by
//! cell; not built: the packings number grains layer by layer, row by row, which keeps
//! neighbours close in memory.)

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use nalgebra::Vector3;
use rayon::prelude::*;
use wide::f64x2;

use super::contact::{ContactForce, ContactGeometry, Material, PairCoeffs, contact_force};
use super::neighbor::{ContactHistory, ListKind, NeighborList};
use super::state::{Body, Particles, Species, SpeciesTable};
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
    /// Radius, mass and inverses per species.
    pub table: &'a SpeciesTable,
}

/// Each half-list entry's share for its partner grain j, laid out in the transposed order
/// ([`NeighborList::t_pos`]) so that grain j reads its shares as one contiguous run. The pair
/// stage writes them from the row blocks' tasks, each entry by exactly one task, through
/// relaxed atomic stores (plain moves on x86; safe Rust for disjoint scattered writes); the
/// gather stage reads them after the pair stage has joined. Invariant: an entry not touching
/// holds zero, so the gather sums every share without looking at flags (`reset` at each
/// rebuild, and a pair that stops touching writes its zero).
/// Beside the shares, one flag per grain: some share of its was written this evaluation (set
/// by the pair stage, read and cleared by the gather), so that a grain with no pair in contact
/// (most grains while the layer flies) skips its run of zeros.
#[derive(Debug, Default)]
pub struct PartnerSlots {
    /// Six f64 bit patterns per entry: force on i (j gets −force), then n × F_t.
    bits: Vec<AtomicU64>,
    /// Per grain: a share was written since the last gather.
    any: Vec<AtomicBool>,
}

impl Clone for PartnerSlots {
    fn clone(&self) -> Self {
        Self {
            bits: self
                .bits
                .iter()
                .map(|b| AtomicU64::new(b.load(Ordering::Relaxed)))
                .collect(),
            any: self
                .any
                .iter()
                .map(|b| AtomicBool::new(b.load(Ordering::Relaxed)))
                .collect(),
        }
    }
}

impl PartnerSlots {
    /// Zero shares for `entries` entries and no flag for `grains` grains.
    pub fn reset(&mut self, entries: usize, grains: usize) {
        self.bits.clear();
        self.bits.resize_with(6 * entries, || AtomicU64::new(0));
        self.any.clear();
        self.any.resize_with(grains, || AtomicBool::new(false));
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.bits.len() / 6
    }

    /// True with no entry.
    pub fn is_empty(&self) -> bool {
        self.bits.is_empty()
    }

    /// Bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.bits.capacity() * 8 + self.any.capacity()
    }

    /// Writes the share of transposed position `t` (grain j's) and flags grain j.
    #[inline(always)]
    fn store(&self, (t, j): (usize, usize), f: &ContactForce) {
        self.any[j].store(true, Ordering::Relaxed);
        let b = &self.bits[6 * t..6 * t + 6];
        let v = [
            f.force.x,
            f.force.y,
            f.force.z,
            f.n_cross_ft.x,
            f.n_cross_ft.y,
            f.n_cross_ft.z,
        ];
        for (a, x) in b.iter().zip(v) {
            a.store(x.to_bits(), Ordering::Relaxed);
        }
    }

    /// Grain j's shares (transposed positions `t0..t1`) summed in order into (force, n × F_t):
    /// force −= share, n × F_t += share; skipped when none was written (all zero); clears the
    /// flag.
    #[inline(always)]
    pub(crate) fn sum_into(
        &self,
        (j, t0, t1): (usize, usize, usize),
        f: &mut Vector3<f64>,
        nx: &mut Vector3<f64>,
    ) {
        // A load and a store, not a swap: only the gather's task for j touches the flag now.
        if !self.any[j].load(Ordering::Relaxed) {
            return;
        }
        self.any[j].store(false, Ordering::Relaxed);
        for b in self.bits[6 * t0..6 * t1].chunks_exact(6) {
            let g = |k: usize| f64::from_bits(b[k].load(Ordering::Relaxed));
            *f -= Vector3::new(g(0), g(1), g(2));
            *nx += Vector3::new(g(3), g(4), g(5));
        }
    }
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

pub(crate) fn max_overlap(a: MaxOverlap, b: MaxOverlap) -> MaxOverlap {
    // Ties go to the smaller index: order-independent, so thread-count independent.
    if b.overlap > a.overlap || (b.overlap == a.overlap && (b.i, b.j) < (a.i, a.j)) {
        b
    } else {
        a
    }
}

/// The interaction of grains i and j of species (s_i, s_j), j seen through the periodic image
/// `shift` (dy = y_i − y_j − shift·Ly): updates the history and its `active` flag and returns
/// the force, or `None` (flag cleared) when they do not touch.
#[inline(always)]
pub fn pair_interaction(
    (bi, bj): (&Body, &Body),
    (si, sj): (u16, u16),
    shift: i8,
    env: &ForceEnv,
    (hist, active): (&mut ContactHistory, &mut bool),
) -> Option<(ContactForce, f64)> {
    let mut d = bi.pos - bj.pos;
    d.y -= shift as f64 * env.ly;
    let (ai, aj) = (bi.radius, bj.radius);
    let sum = ai + aj;
    let r2 = d.norm_squared();
    if r2 >= sum * sum {
        *active = false;
        return None;
    }
    let r = r2.sqrt();
    let geometry = ContactGeometry {
        n: d * (1.0 / r),
        overlap: sum - r,
        v_rel: bi.vel - bj.vel,
        v_rel_pred: bi.vel_pred - bj.vel_pred,
        spin: bi.omega * ai + bj.omega * aj,
        spin_pred: bi.omega_pred * ai + bj.omega_pred * aj,
    };
    let c = env.coeffs.get(si, sj);
    let f = contact_force(&geometry, c, env.dt, (hist, active));
    Some((f, geometry.overlap))
}

/// Stage "pair forces" of the half-list scheme: each grain's own-row sums (in entry order) of
/// the force and of n × F_t into `rows` (the grains' force and torque Vecs, free to reuse:
/// the last gather has read them), and every entry's share for its partner into `partner`
/// (zero once it stops touching).
pub fn pair_pass_half(
    (bodies, species): (&[Body], &[u16]),
    list: &mut NeighborList,
    env: &ForceEnv,
    (partner, rows): (&PartnerSlots, RowSums),
) -> MaxOverlap {
    let n = bodies.len();
    // Split entries into fixed row blocks (independent of the thread count).
    let mut tasks = Vec::with_capacity(n.div_ceil(ROWS));
    let (view, mut hist_rest, mut act_rest) = ListView::split(list);
    let mut row_chunks = rows.0.chunks_mut(ROWS).zip(rows.1.chunks_mut(ROWS));
    let mut row0 = 0;
    while row0 < n {
        let row1 = (row0 + ROWS).min(n);
        let len = (view.start[row1] - view.start[row0]) as usize;
        let (h, hr) = std::mem::take(&mut hist_rest).split_at_mut(len);
        let (a, ar) = std::mem::take(&mut act_rest).split_at_mut(len);
        (hist_rest, act_rest) = (hr, ar);
        let rs = row_chunks.next().expect("one chunk per block");
        tasks.push((row0, (h, a), rs));
        row0 = row1;
    }
    tasks
        .into_par_iter()
        .with_min_len(unsplit())
        .map(|(r0, h, rs)| pair_rows(r0, h, rs, (bodies, species), &view, env, partner))
        .reduce(MaxOverlap::default, max_overlap)
}

/// The fewest tasks rayon may hand a thread at once: all of them on one thread (one sequential
/// loop, no splitting and joining of 25-odd tasks per stage and step), else one.
pub(crate) fn unsplit() -> usize {
    if rayon::current_num_threads() == 1 {
        usize::MAX
    } else {
        1
    }
}

/// The read-only part of a half list that the pair and gather stages need.
#[derive(Clone, Copy)]
pub(crate) struct ListView<'a> {
    /// Row offsets.
    pub(crate) start: &'a [u32],
    /// The other grain of each entry.
    pub(crate) j: &'a [u32],
    /// The row's grain of each entry.
    pub(crate) row: &'a [u32],
    /// Periodic image of each entry.
    pub(crate) shift: &'a [i8],
    /// Each entry's place in the transposed order.
    pub(crate) t_pos: &'a [u32],
    /// Each grain's first place in the transposed order.
    pub(crate) t_start: &'a [u32],
    /// Positions at the last build (σ).
    pub(crate) pos_at_build: &'a [Vector3<f64>],
}

impl<'a> ListView<'a> {
    /// `list` split into its read-only part and its histories and live flags (mutable).
    pub(crate) fn split(
        list: &'a mut NeighborList,
    ) -> (Self, &'a mut [ContactHistory], &'a mut [bool]) {
        let view = ListView {
            start: &list.start,
            j: &list.j,
            row: &list.row,
            shift: &list.shift,
            t_pos: &list.t_pos,
            t_start: &list.t_start,
            pos_at_build: &list.pos_at_build,
        };
        (view, &mut list.contacts, &mut list.active)
    }
}

/// The pair stage of the rows `r0..r0 + rf.len()`: `h` and `a` are those rows' histories and
/// live flags; writes the row sums into (`rf`, `rn`) and the partner shares; returns the
/// largest overlap (ties: the first in entry order).
///
/// Over entries, not rows, in two passes per run of [`PRE`] entries: the kernel's distance
/// test on every entry without a branch, keeping the entries that touch or were touching (a
/// compacted index list); then the kernel on those only, in entry order, each summed into its
/// row. Most listed pairs are apart and a row holds 2–4 entries, so the per-row loop set-up
/// and a branch on each test weighed as much as the tests: over entries the stage took 10 %
/// less time on `bench-layer` (1.345 → 1.217 s a cycle, one thread). The test zips the entry
/// arrays instead of indexing them (their bounds checks gone: 1.10 → 1.04 s a cycle).
#[inline]
pub(crate) fn pair_rows(
    r0: usize,
    (h, a): (&mut [ContactHistory], &mut [bool]),
    (rf, rn): (&mut [Vector3<f64>], &mut [Vector3<f64>]),
    (bodies, species): (&[Body], &[u16]),
    list: &ListView,
    env: &ForceEnv,
    partner: &PartnerSlots,
) -> MaxOverlap {
    let r1 = r0 + rf.len();
    let (lo, hi) = (list.start[r0] as usize, list.start[r1] as usize);
    let len = hi - lo;
    let (rows, js) = (&list.row[lo..hi], &list.j[lo..hi]);
    let (shift, t_pos) = (&list.shift[lo..hi], &list.t_pos[lo..hi]);
    let (h, a) = (&mut h[..len], &mut a[..len]);
    rf.fill(Vector3::zeros());
    rn.fill(Vector3::zeros());
    let ly = env.ly;
    // shift·Ly by table, as the y lane of an (x, y) pair (index: the shift's two low bits;
    // −1, 0, 1 ↦ 3, 0, 1; a list holds nothing else, a checkpoint is checked for it): the
    // same values as the kernel's `shift as f64 * ly`, without an int-to-float conversion.
    let image = [
        f64x2::ZERO,
        f64x2::new([0.0, ly]),
        f64x2::ZERO,
        f64x2::new([0.0, -ly]),
    ];
    let mut m = MaxOverlap::default();
    let mut keep = [0u32; PRE];
    let mut e0 = 0;
    while e0 < len {
        let e1 = (e0 + PRE).min(len);
        let mut n = 0;
        let entries = rows[e0..e1]
            .iter()
            .zip(&js[e0..e1])
            .zip(shift[e0..e1].iter().zip(&a[e0..e1]));
        for (e, ((&i, &j), (&s, &was))) in (e0..e1).zip(entries) {
            let near = touching_lanes(
                (&bodies[i as usize], &bodies[j as usize]),
                image[(s as u8 & 3) as usize],
            );
            keep[n & (PRE - 1)] = e as u32;
            n += (was | near) as usize;
        }
        for &e in &keep[..n] {
            let e = e as usize;
            let (i, j) = (rows[e] as usize, js[e] as usize);
            let was = a[e];
            let pair = ((&bodies[i], &bodies[j]), (species[i], species[j]));
            match pair_interaction(pair.0, pair.1, shift[e], env, (&mut h[e], &mut a[e])) {
                Some((f, ov)) => {
                    if ov > m.overlap {
                        m = MaxOverlap {
                            overlap: ov,
                            i,
                            j: Some(j),
                        };
                    }
                    rf[i - r0] += f.force;
                    rn[i - r0] += f.n_cross_ft;
                    partner.store((t_pos[e] as usize, j), &f);
                }
                None if was => partner.store((t_pos[e] as usize, j), &ContactForce::default()),
                None => {}
            }
        }
        e0 = e1;
    }
    m
}

/// The kernel's distance test (`!(r² >= (a_i + a_j)²)`, so a NaN goes on to the kernel, as
/// there) in two SSE2 lanes: (x, y) and (z, a) of each body are one 16-byte load each (the
/// body's first 32 bytes), `image` is (0, shift·Ly). The same operations on the same values as
/// [`pair_interaction`]'s scalar test, so the same answer for every input: dx = x_i − x_j − 0,
/// dy = y_i − y_j − shift·Ly, dz = z_i + (−z_j), a_i + a_j, and r² = (dx² + dy²) + dz² in
/// nalgebra's order. Loads were the limit of the scalar test (eight 8-byte loads of the two
/// bodies, against four here).
#[inline(always)]
fn touching_lanes((bi, bj): (&Body, &Body), image: f64x2) -> bool {
    let lanes = |b: &Body| {
        (
            f64x2::new([b.pos.x, b.pos.y]),
            f64x2::new([b.pos.z, b.radius]),
        )
    };
    let ((xy_i, za_i), (xy_j, za_j)) = (lanes(bi), lanes(bj));
    let dxy = (xy_i - xy_j) - image;
    let dza = za_i + za_j * f64x2::new([-1.0, 1.0]);
    let [dx2, dy2] = (dxy * dxy).to_array();
    let [dz2, sum2] = (dza * dza).to_array();
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    let near = !((dx2 + dy2) + dz2 >= sum2);
    near
}

/// Entries per pass of [`pair_rows`] (its compacted index list lives on the stack).
const PRE: usize = 256;

/// Per-grain outputs of [`pair_pass_half`]: the own-row sums of the force and of n × F_t.
pub type RowSums<'a> = (&'a mut [Vector3<f64>], &'a mut [Vector3<f64>]);

/// Rows per parallel task of the pair stage: small, so that a thread late to wake (tens of µs
/// on the 2-core test machine) costs little; see [`super::integrate::CHUNK`].
const ROWS: usize = 128;

/// Per-grain mutable outputs of the gather stage.
pub struct GrainOut<'a> {
    /// Forces (mg).
    pub force: &'a mut [Vector3<f64>],
    /// Torques (mgσ).
    pub torque: &'a mut [Vector3<f64>],
    /// Wall histories [plate, left, right].
    pub walls: &'a mut [[ContactHistory; 3]],
    /// Which wall histories are live: bit w for wall w.
    pub wall_active: &'a mut [u8],
}

/// Grains per parallel task in the per-grain stages.
const GRAINS: usize = 256;

/// Stage "gather+walls" of the full-list scheme: each grain computes its row's pairs (each
/// pair twice), its walls and gravity, into `out`. The closing half kick is a separate pass.
pub fn gather_full(
    (p, bodies): (&Particles, &[Body]),
    list: &mut NeighborList,
    env: &ForceEnv,
    out: GrainOut,
) -> MaxOverlap {
    let (start, js, shift) = (&list.start, &list.j, &list.shift);
    // Each grain owns its row of histories.
    let mut rows: Vec<(&mut [ContactHistory], &mut [bool])> = Vec::with_capacity(p.len());
    let (mut rest, mut act) = (&mut list.contacts[..], &mut list.active[..]);
    for i in 0..p.len() {
        let len = (start[i + 1] - start[i]) as usize;
        let (h, r) = std::mem::take(&mut rest).split_at_mut(len);
        let (a, ar) = std::mem::take(&mut act).split_at_mut(len);
        rows.push((h, a));
        (rest, act) = (r, ar);
    }
    let t = env.table;
    out.force
        .par_iter_mut()
        .zip(out.torque.par_iter_mut())
        .zip(out.walls.par_iter_mut())
        .zip(out.wall_active.par_iter_mut())
        .zip(rows.into_par_iter())
        .enumerate()
        .with_min_len(GRAINS)
        .map(|(i, ((((f, tq), wh), wa), (hrow, arow)))| {
            let mut m = MaxOverlap::default();
            let (mut fi, mut nxft) = (Vector3::zeros(), Vector3::zeros());
            let (b, si) = (&bodies[i], p.species[i]);
            for (k, e) in (start[i] as usize..start[i + 1] as usize).enumerate() {
                let j = js[e] as usize;
                let hk = (&mut hrow[k], &mut arow[k]);
                let pair = ((b, &bodies[j]), (si, p.species[j]));
                if let Some((pf, ov)) = pair_interaction(pair.0, pair.1, shift[e], env, hk) {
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
            let mut ti = -(nxft * b.radius);
            if *wa != 0 || near_wall(env, &b.pos, b.radius) {
                let g = GrainKin::of(b);
                m = max_overlap(m, walls((i, si), env, (wh, wa), &g, (&mut fi, &mut ti)));
            }
            fi.z -= env.gravity * t.mass[si as usize];
            *f = fi;
            *tq = ti;
            m
        })
        .reduce(MaxOverlap::default, max_overlap)
}

/// Whether a grain at `x` with radius `a` may touch a wall or the plate now.
#[inline]
pub(crate) fn near_wall(env: &ForceEnv, x: &Vector3<f64>, a: f64) -> bool {
    env.walls.plate.is_some_and(|(zp, _)| x.z - zp < a)
        || env
            .walls
            .sidewalls
            .is_some_and(|lx| x.x < a || lx - x.x < a)
}

/// Adds grain i's wall and plate contacts to (force, torque); updates its wall histories and
/// their live bits (bit w for wall w).
#[inline(never)]
pub(crate) fn walls(
    (i, species): (usize, u16),
    env: &ForceEnv,
    (wh, bits): (&mut [ContactHistory; 3], &mut u8),
    g: &GrainKin,
    (fi, ti): (&mut Vector3<f64>, &mut Vector3<f64>),
) -> MaxOverlap {
    let mut m = MaxOverlap::default();
    let c = &env.coeffs.wall[species as usize];
    for (w, plane) in planes(&env.walls, &g.pos) {
        let bit = 1u8 << (w as u8);
        let mut on = *bits & bit != 0;
        let contact = match plane {
            Some(plane) if plane.distance < g.radius => {
                plane_contact(g, &plane, c, env.dt, (&mut wh[w as usize], &mut on))
            }
            _ => {
                on = false;
                None
            }
        };
        *bits = if on { *bits | bit } else { *bits & !bit };
        if let Some(o) = contact {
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
/// ½ k_t |ξ|², the tangential term only where friction can act (μ > 0): with μ = 0 the capped
/// history still moves (ξ = −m_eff γ_t v_t/k_t, the LAMMPS rule at the cap) but never exerts a
/// force, so it stores no energy (counting it showed a grain sliding into a sidewall at
/// e = 0.05 "gaining" 1.8 mgσ in one step). For energy checks; not on the hot path.
pub fn elastic_energy(
    p: &Particles,
    list: &NeighborList,
    (walls_hist, wall_active): (&[[ContactHistory; 3]], &[u8]),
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
                let xi = if list.active[k] && c.mu > 0.0 {
                    list.contacts[k].xi.norm_squared()
                } else {
                    0.0
                };
                e += 0.5 * c.k_n * ov * ov + 0.5 * c.k_t * xi;
            }
        }
        let c = &env.coeffs.wall[p.species[i] as usize];
        for (w, plane) in planes(&env.walls, &p.pos[i]) {
            if let Some(plane) = plane {
                let ov = p.radius[i] - plane.distance;
                if ov > 0.0 {
                    let xi = if wall_active[i] & (1 << w as u8) != 0 && c.mu > 0.0 {
                        wh[w as usize].xi.norm_squared()
                    } else {
                        0.0
                    };
                    e += 0.5 * c.k_n * ov * ov + 0.5 * c.k_t * xi;
                }
            }
        }
    }
    e
}
