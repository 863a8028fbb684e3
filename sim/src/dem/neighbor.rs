//! Neighbour search: a cell list, periodic in y, giving a Verlet list (CSR, rows sorted by j)
//! of all pairs closer than a_i + a_j + skin, rebuilt when grains have moved far enough, with
//! every contact's history carried across the rebuild. Reduced units (σ).
//!
//! Never missing a contact: a pair that touches now was, at the last build, at most
//! |Δx_i − Δx_j| farther apart than now (Δx = displacement since the build). Horizontally
//! that is at most the sum of the two largest horizontal displacements, vertically at most the
//! range of the vertical ones; the list is rebuilt as soon as the two together (in quadrature)
//! pass the skin ([`Moved`]), so every touching pair is in the list ([`needs_rebuild`]; tested
//! against brute force). The vertical range is what lets a flying layer keep its list: the
//! whole layer moves up and down alike (flight, the plate's push), its grains' displacements
//! pass half the skin within a few hundred steps while their range stays small (`bench-layer`:
//! 133 → 53 rebuilds a cycle; `paper-fig2`: 49 → 18 in 0.2 cycles). The price: grains moving
//! independently with Gaussian displacements are bounded a quarter higher than by the two
//! largest 3-D displacements (1.17–1.33×, 20 draws of 3,200; uniform in a cube 1.02–1.07×);
//! tracking those as well, to take the smaller bound, cost 7 % of the step on `bench-layer`
//! (while the layer flies, nearly every grain passes the second largest).
//!
//! Determinism: rows are built in parallel in fixed blocks and concatenated in block order;
//! each row is sorted by j; the transposed index is filled in entry order. Nothing depends on
//! the thread count.

use nalgebra::Vector3;
use rayon::prelude::*;

use super::state::Particles;

/// The history of one contact (or of one listed pair not touching yet). Whether it is active
/// (touched at the last force evaluation) is kept beside it, one byte per entry
/// ([`NeighborList::active`]): the force loops read that byte for every listed pair and touch
/// these 32 bytes only for pairs in contact.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactHistory {
    /// The tangential spring's extension ξ (σ), seen from the row's grain.
    pub xi: Vector3<f64>,
    /// γ_n (1/τ), fixed at first touch.
    pub gamma_n: f64,
}

/// Half (j > i) or full (j ≠ i) list.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ListKind {
    /// Each pair once, in the row of its smaller index.
    Half,
    /// Each pair twice, once in each grain's row.
    Full,
}

/// The Verlet list in CSR form, with the contacts' histories and (half lists) the transposed
/// index: for grain j, the entries (i, j) with i < j.
#[derive(Debug, Clone)]
pub struct NeighborList {
    /// Half or full.
    pub kind: ListKind,
    /// Skin (σ).
    pub skin: f64,
    /// Row offsets, one more than grains.
    pub start: Vec<u32>,
    /// The other grain of each entry.
    pub j: Vec<u32>,
    /// The row's grain of each entry (so that the pair stage runs over entries, not rows).
    pub row: Vec<u32>,
    /// Periodic image of each entry: dy = y_i − y_j − shift·Ly.
    pub shift: Vec<i8>,
    /// History of each entry.
    pub contacts: Vec<ContactHistory>,
    /// Whether each entry touched at the last force evaluation (its history is live).
    pub active: Vec<bool>,
    /// Transposed index offsets (half lists; empty for full).
    pub t_start: Vec<u32>,
    /// Each entry's place in the transposed order (half lists): entry e = (i, j) is the
    /// `t_pos[e] − t_start[j]`-th of grain j's entries as the `j`, counted in entry order.
    pub t_pos: Vec<u32>,
    /// Positions at the last build (σ).
    pub pos_at_build: Vec<Vector3<f64>>,
    /// How many builds so far.
    pub builds: u64,
}

/// Rows built per parallel task.
const BLOCK: usize = 256;

impl NeighborList {
    /// Fills [`NeighborList::row`] from the row offsets (derived data: a checkpoint restores
    /// the offsets and calls this).
    pub fn index_rows(&mut self) {
        self.row.clear();
        self.row.reserve(self.j.len());
        for (i, w) in self.start.windows(2).enumerate() {
            self.row
                .extend(std::iter::repeat_n(i as u32, (w[1] - w[0]) as usize));
        }
    }

    /// An empty list that [`rebuild`] fills.
    pub fn new(kind: ListKind, skin: f64) -> Self {
        Self {
            kind,
            skin,
            start: vec![0],
            j: Vec::new(),
            row: Vec::new(),
            shift: Vec::new(),
            contacts: Vec::new(),
            active: Vec::new(),
            t_start: Vec::new(),
            t_pos: Vec::new(),
            pos_at_build: Vec::new(),
            builds: 0,
        }
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.j.len()
    }

    /// True with no entry.
    pub fn is_empty(&self) -> bool {
        self.j.is_empty()
    }

    /// Bytes held (capacities).
    pub fn heap_bytes(&self) -> usize {
        self.start.capacity() * 4
            + self.j.capacity() * 4
            + self.row.capacity() * 4
            + self.shift.capacity()
            + self.contacts.capacity() * std::mem::size_of::<ContactHistory>()
            + self.active.capacity()
            + self.t_start.capacity() * 4
            + self.t_pos.capacity() * 4
            + self.pos_at_build.capacity() * 24
    }
}

/// How far the grains moved since the last neighbour build, as the criterion needs it: the two
/// largest squared horizontal displacements, and the range of the vertical ones (its top and
/// its bottom negated, so that both grow by `max`). A NaN never enters (its comparisons are
/// false; the finite guard stops such a run). Merging is order-independent, so any thread
/// count gives the same decision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moved {
    /// (largest, second largest) Δx² + Δy² (σ²).
    pub top_xy: (f64, f64),
    /// max Δz (σ).
    pub z_hi: f64,
    /// max −Δz (σ).
    pub neg_z_lo: f64,
}

impl Moved {
    /// No grain seen yet.
    pub const NONE: Moved = Moved {
        top_xy: (0.0, 0.0),
        z_hi: f64::NEG_INFINITY,
        neg_z_lo: f64::NEG_INFINITY,
    };

    /// Unknown displacements (no build to measure from): calls for a rebuild.
    pub const UNKNOWN: Moved = Moved {
        top_xy: (f64::INFINITY, f64::INFINITY),
        z_hi: f64::INFINITY,
        neg_z_lo: f64::INFINITY,
    };

    /// Takes in one grain's displacement `d` (σ). The range grows by compare-and-select (one
    /// `maxsd` each), not `f64::max`, whose NaN handling costs more instructions.
    #[inline(always)]
    pub fn push(&mut self, d: &Vector3<f64>) {
        super::integrate::push_top_two(&mut self.top_xy, d.x * d.x + d.y * d.y);
        self.z_hi = if d.z > self.z_hi { d.z } else { self.z_hi };
        self.neg_z_lo = if -d.z > self.neg_z_lo {
            -d.z
        } else {
            self.neg_z_lo
        };
    }

    /// Both grain sets' displacements.
    pub fn merge(self, o: Moved) -> Moved {
        let big = |a: f64, b: f64| if b > a { b } else { a };
        Moved {
            top_xy: super::integrate::top_two(self.top_xy, o.top_xy),
            z_hi: big(self.z_hi, o.z_hi),
            neg_z_lo: big(self.neg_z_lo, o.neg_z_lo),
        }
    }

    /// An upper bound (σ) on how much closer any two grains came since the build:
    /// |Δx_i − Δx_j|² ≤ (|Δxy_i| + |Δxy_j|)² + (Δz range)². 0 with fewer than two grains seen.
    pub fn pair_bound(&self) -> f64 {
        let h = self.top_xy.0.sqrt() + self.top_xy.1.sqrt();
        let z = (self.z_hi + self.neg_z_lo).max(0.0);
        (h * h + z * z).sqrt()
    }
}

impl Default for Moved {
    /// [`Moved::NONE`].
    fn default() -> Self {
        Moved::NONE
    }
}

/// True when the grains may have closed in on each other by more than the skin since the last
/// build (or the grain count changed): a touching pair could then be missing from the list.
/// (The world gets the displacements from its kick+drift stage; this is the standalone form.)
pub fn needs_rebuild(list: &NeighborList, p: &Particles) -> bool {
    if list.pos_at_build.len() != p.len() || list.builds == 0 {
        return true;
    }
    let mut moved = Moved::NONE;
    for (x, x0) in p.pos.iter().zip(&list.pos_at_build) {
        moved.push(&(x - x0));
    }
    exceeds_skin(list, &moved)
}

/// The criterion on the displacements since the last build.
pub fn exceeds_skin(list: &NeighborList, moved: &Moved) -> bool {
    skin_exceeded((list.builds, list.skin), moved)
}

/// [`exceeds_skin`] from a list's build count and skin (for callers that hold parts of the
/// list mutably).
pub fn skin_exceeded((builds, skin): (u64, f64), moved: &Moved) -> bool {
    builds == 0 || moved.pair_bound() > skin
}

/// The cell grid of one build.
struct Grid {
    lo: [f64; 3],
    inv: [f64; 3],
    n: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    fn cell_of(&self, x: &Vector3<f64>) -> [usize; 3] {
        let mut c = [0usize; 3];
        for k in 0..3 {
            let f = ((x[k] - self.lo[k]) * self.inv[k]).floor();
            c[k] = (f.max(0.0) as usize).min(self.n[k] - 1);
        }
        c
    }
    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.n[1] + c[1]) * self.n[0] + c[0]
    }
}

fn build_grid(p: &Particles, ly: f64, cell: f64, large: &[u32]) -> Grid {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for x in &p.pos {
        for k in [0, 2] {
            lo[k] = lo[k].min(x[k]);
            hi[k] = hi[k].max(x[k]);
        }
    }
    lo[1] = 0.0;
    hi[1] = ly;
    let mut n = [1usize; 3];
    let mut inv = [0.0; 3];
    for k in 0..3 {
        let span = (hi[k] - lo[k]).max(0.0);
        n[k] = ((span / cell).floor() as usize).max(1);
        inv[k] = n[k] as f64 / span.max(f64::MIN_POSITIVE);
    }
    // In y the cells tile the period exactly; at least 3 so that −1, 0, +1 are distinct.
    n[1] = ((ly / cell).floor() as usize).max(3);
    inv[1] = n[1] as f64 / ly;
    let ncell = n[0] * n[1] * n[2];
    let mut g = Grid {
        lo,
        inv,
        n,
        start: vec![0; ncell + 1],
        items: Vec::with_capacity(p.len() - large.len()),
    };
    // Only the small grains are binned; the large ones are searched for by brute force.
    let mut is_large = vec![false; p.len()];
    for &l in large {
        is_large[l as usize] = true;
    }
    let cells: Vec<usize> = p.pos.iter().map(|x| g.index(g.cell_of(x))).collect();
    for (i, &c) in cells.iter().enumerate() {
        if !is_large[i] {
            g.start[c + 1] += 1;
        }
    }
    for c in 0..ncell {
        g.start[c + 1] += g.start[c];
    }
    g.items.resize(g.start[ncell] as usize, 0);
    let mut fill = g.start.clone();
    for (i, &c) in cells.iter().enumerate() {
        if !is_large[i] {
            g.items[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
    }
    g
}

/// How a rebuild searches: grains up to `small_radius` are binned in cells of side
/// 2 · small_radius + skin and found through the 27 cells around a grain; the `large` ones
/// (radius above 1.5 × the smallest, when there are few) are found by brute force, and a large
/// grain's small neighbours through a wider block of cells. Sizing the cells by the largest
/// grain instead put ~18 small grains in each cell of the demo (3 σ tracers among 2,400 small
/// grains): 480 candidates per grain per rebuild, and the rebuild was the demo's largest stage.
struct Search {
    small_radius: f64,
    large: Vec<u32>,
}

impl Search {
    fn of(p: &Particles) -> Self {
        let a_min = p.radius.iter().fold(f64::INFINITY, |m, &r| m.min(r));
        let large: Vec<u32> = (0..p.len() as u32)
            .filter(|&i| p.radius[i as usize] > 1.5 * a_min)
            .collect();
        // Many large grains: brute force would cost more than big cells.
        let few = large.len() <= 256 && large.len() * 8 <= p.len();
        let a_max = p.radius.iter().fold(0.0f64, |m, &r| m.max(r));
        if large.is_empty() || !few {
            return Search {
                small_radius: a_max,
                large: Vec::new(),
            };
        }
        let small_radius = p
            .radius
            .iter()
            .filter(|&&r| r <= 1.5 * a_min)
            .fold(0.0f64, |m, &r| m.max(r));
        Search {
            small_radius,
            large,
        }
    }
}

/// Rebuilds the list: wraps y into [0, Ly), bins the grains into cells (see [`Search`]: a few
/// large grains are searched for apart), lists every pair closer than a_i + a_j + skin, and
/// carries the histories over.
/// Needs Ly > 2 (largest diameter + skin), checked by the world.
pub fn rebuild(list: &mut NeighborList, p: &mut Particles, ly: f64) {
    for i in 0..p.len() {
        let w = (p.pos[i].y / ly).floor();
        if w != 0.0 {
            p.pos[i].y -= w * ly;
            if p.pos[i].y >= ly {
                p.pos[i].y -= ly; // rounding at the edge
            }
            p.image_y[i] += w as i32;
        }
    }
    let search = Search::of(p);
    let grid = build_grid(p, ly, 2.0 * search.small_radius + list.skin, &search.large);
    let skin = list.skin;
    let full = list.kind == ListKind::Full;
    let n = p.len();
    let pp: &Particles = p;
    let old: &NeighborList = list;
    // Rows in fixed blocks, each with its histories carried over from the old list (a merge
    // per row: rows are sorted by j), concatenated in block order.
    let blocks: Vec<Block> = (0..n.div_ceil(BLOCK))
        .into_par_iter()
        .map(|b| {
            let mut out = Block::default();
            let mut row: Vec<(u32, i8)> = Vec::new();
            for i in b * BLOCK..((b + 1) * BLOCK).min(n) {
                row.clear();
                collect_row(pp, (&grid, &search), ly, skin, full, i, &mut row);
                row.sort_unstable_by_key(|e| e.0);
                out.lens.push(row.len() as u32);
                carry_row(old, i, &row, &mut out);
                out.js.extend(row.iter().map(|e| e.0));
                out.shift.extend(row.iter().map(|e| e.1));
            }
            out
        })
        .collect();
    let mut start = Vec::with_capacity(n + 1);
    start.push(0u32);
    let total: usize = blocks.iter().map(|b| b.js.len()).sum();
    let mut cat = Block {
        lens: Vec::new(),
        js: Vec::with_capacity(total),
        shift: Vec::with_capacity(total),
        contacts: Vec::with_capacity(total),
        active: Vec::with_capacity(total),
    };
    for b in blocks {
        for l in b.lens {
            start.push(start.last().unwrap() + l);
        }
        cat.js.extend(b.js);
        cat.shift.extend(b.shift);
        cat.contacts.extend(b.contacts);
        cat.active.extend(b.active);
    }
    list.start = start;
    list.j = cat.js;
    list.shift = cat.shift;
    list.contacts = cat.contacts;
    list.active = cat.active;
    list.index_rows();
    if full {
        list.t_start.clear();
        list.t_pos.clear();
    } else {
        transpose(list, n);
    }
    list.pos_at_build.clone_from(&p.pos);
    list.builds += 1;
}

fn collect_row(
    p: &Particles,
    (g, search): (&Grid, &Search),
    ly: f64,
    skin: f64,
    full: bool,
    i: usize,
    row: &mut Vec<(u32, i8)>,
) {
    let xi = p.pos[i];
    let mut consider = |j: usize| {
        if j == i || (!full && j < i) {
            return;
        }
        let mut d = xi - p.pos[j];
        // The nearest image: both y in [0, Ly), so |dy| < Ly. (At |dy| = Ly/2 exactly the
        // choice may differ from round(dy/Ly), but such a pair is never listed: Ly > 3 cuts.)
        // Compares, not a division and a libm round per candidate.
        let s = if d.y > 0.5 * ly {
            1.0
        } else if d.y < -0.5 * ly {
            -1.0
        } else {
            0.0
        };
        d.y -= s * ly;
        let cut = p.radius[i] + p.radius[j] + skin;
        if d.norm_squared() < cut * cut {
            row.push((j as u32, s as i8));
        }
    };
    // The small grains in the cells within reach: one cell each way for a small grain, more
    // for a large one (its cut with a small grain is a_i + a_small + skin).
    let c = g.cell_of(&xi);
    let reach_len = p.radius[i] + search.small_radius + skin;
    let reach = |k: usize| -> usize {
        if p.radius[i] <= search.small_radius {
            1
        } else {
            ((reach_len * g.inv[k]).ceil() as usize).max(1)
        }
    };
    let range = |k: usize| -> (usize, usize) {
        let r = reach(k);
        (c[k].saturating_sub(r), (c[k] + r).min(g.n[k] - 1))
    };
    let (x0, x1) = range(0);
    let (z0, z1) = range(2);
    let ny = g.n[1];
    let ry = reach(1);
    // Distinct y cells, the period wrapped (a wide block may cover every cell once).
    let (all_y, ny_span) = if 2 * ry + 1 >= ny {
        (true, ny)
    } else {
        (false, 2 * ry + 1)
    };
    for cz in z0..=z1 {
        for k in 0..ny_span {
            let cy = if all_y { k } else { (c[1] + ny - ry + k) % ny };
            for cx in x0..=x1 {
                let ci = g.index([cx, cy, cz]);
                for &j in &g.items[g.start[ci] as usize..g.start[ci + 1] as usize] {
                    consider(j as usize);
                }
            }
        }
    }
    for &j in &search.large {
        consider(j as usize);
    }
}

/// One block of rows of a rebuild.
#[derive(Default)]
struct Block {
    lens: Vec<u32>,
    js: Vec<u32>,
    shift: Vec<i8>,
    contacts: Vec<ContactHistory>,
    active: Vec<bool>,
}

/// Appends row i's histories to `out`: each entry takes its old history if the pair was listed
/// and touching before (rows are sorted by j, so a merge).
fn carry_row(old: &NeighborList, i: usize, row: &[(u32, i8)], out: &mut Block) {
    let (mut k, ke) = if i + 1 < old.start.len() {
        (old.start[i] as usize, old.start[i + 1] as usize)
    } else {
        (0, 0)
    };
    for &(j, _) in row {
        while k < ke && old.j[k] < j {
            k += 1;
        }
        if k < ke && old.j[k] == j && old.active[k] {
            out.contacts.push(old.contacts[k]);
            out.active.push(true);
        } else {
            out.contacts.push(ContactHistory::default());
            out.active.push(false);
        }
    }
}

fn transpose(list: &mut NeighborList, n: usize) {
    let mut t_start = vec![0u32; n + 1];
    for &j in &list.j {
        t_start[j as usize + 1] += 1;
    }
    for k in 0..n {
        t_start[k + 1] += t_start[k];
    }
    let mut fill = t_start.clone();
    let mut t_pos = vec![0u32; list.j.len()];
    for (e, &j) in list.j.iter().enumerate() {
        t_pos[e] = fill[j as usize];
        fill[j as usize] += 1;
    }
    list.t_start = t_start;
    list.t_pos = t_pos;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::state::Species;
    use rand::{RngExt, SeedableRng};

    fn gas(n: usize, lx: f64, ly: f64, lz: f64, seed: u64) -> Particles {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut p = Particles::new();
        let big = Species {
            diameter: 1.6,
            density: 1.0,
        };
        for k in 0..n {
            let s = if k % 5 == 0 { big } else { Species::UNIT };
            let x = Vector3::new(
                rng.random_range(0.0..lx),
                rng.random_range(0.0..ly),
                rng.random_range(0.0..lz),
            );
            let v = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            p.push(&s, (k % 5 == 0) as u16, x, v);
        }
        p
    }

    /// All pairs closer than a_i + a_j + extra, brute force, min image in y.
    fn brute(p: &Particles, ly: f64, extra: f64) -> Vec<(u32, u32)> {
        let mut v = Vec::new();
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                let mut d = p.pos[i] - p.pos[j];
                d.y -= (d.y / ly).round() * ly;
                if d.norm() < p.radius[i] + p.radius[j] + extra {
                    v.push((i as u32, j as u32));
                }
            }
        }
        v
    }

    fn listed(l: &NeighborList) -> Vec<(u32, u32)> {
        let mut v = Vec::new();
        for i in 0..l.start.len() - 1 {
            for e in l.start[i] as usize..l.start[i + 1] as usize {
                let j = l.j[e];
                if l.kind == ListKind::Half || j > i as u32 {
                    v.push((i as u32, j));
                }
            }
        }
        v.sort();
        v
    }

    #[test]
    fn list_equals_brute_force_half_and_full() {
        let ly = 6.0;
        for kind in [ListKind::Half, ListKind::Full] {
            let mut p = gas(400, 12.0, ly, 8.0, 3);
            let mut l = NeighborList::new(kind, 0.2);
            rebuild(&mut l, &mut p, ly);
            assert_eq!(listed(&l), brute(&p, ly, 0.2), "{kind:?}");
        }
    }

    #[test]
    fn list_equals_brute_force_with_a_few_large_grains() {
        // The two-level search: 3 σ tracers (fewer than 1/8 of the grains) found by brute
        // force and through a wide block of small cells, small grains through 27 cells; in a
        // narrow periodic box (Ly = 10 σ: a tracer's block wraps) and a wide one.
        for (ly, n) in [(10.0, 700), (14.0, 900)] {
            for kind in [ListKind::Half, ListKind::Full] {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
                let mut p = Particles::new();
                let big = Species {
                    diameter: 3.0,
                    density: 1.0,
                };
                for k in 0..n {
                    let x = Vector3::new(
                        rng.random_range(0.0..16.0),
                        rng.random_range(0.0..ly),
                        rng.random_range(0.0..7.0),
                    );
                    let (s, idx) = if k % 90 == 4 {
                        (big, 1)
                    } else {
                        (Species::UNIT, 0)
                    };
                    p.push(&s, idx, x, Vector3::zeros());
                }
                assert!(
                    !Search::of(&p).large.is_empty(),
                    "the two-level search runs"
                );
                let mut l = NeighborList::new(kind, 0.15);
                rebuild(&mut l, &mut p, ly);
                assert_eq!(listed(&l), brute(&p, ly, 0.15), "{kind:?}, Ly = {ly}");
            }
        }
    }

    /// Drifts the grains `steps` steps of dt = 0.01 with their velocities (no forces), the
    /// half list (skin 0.15) rebuilt only by the criterion, and asserts after every step that
    /// each touching pair (brute force) is listed. Returns the rebuilds.
    fn drift_checking_every_step(p: &mut Particles, ly: f64, steps: usize) -> usize {
        let mut l = NeighborList::new(ListKind::Half, 0.15);
        let dt = 0.01;
        let mut rebuilds = 0;
        for _ in 0..steps {
            if needs_rebuild(&l, p) {
                rebuild(&mut l, p, ly);
                rebuilds += 1;
            }
            let have = listed(&l);
            for pair in brute(p, ly, 0.0) {
                assert!(have.binary_search(&pair).is_ok(), "missed {pair:?}");
            }
            for i in 0..p.len() {
                let v = p.vel[i];
                p.pos[i] += v * dt;
            }
        }
        rebuilds
    }

    #[test]
    fn displacement_criterion_never_misses_a_touching_pair() {
        // Grains drift with random velocities (no forces); at every step each touching pair
        // (brute force) must be in the list, rebuilt only by the criterion.
        let ly = 5.0;
        let mut p = gas(300, 10.0, ly, 6.0, 11);
        let rebuilds = drift_checking_every_step(&mut p, ly, 300);
        // The criterion did its job with far fewer rebuilds than steps.
        assert!(rebuilds > 3 && rebuilds < 150, "{rebuilds} rebuilds");
    }

    #[test]
    fn a_layer_flying_together_keeps_its_list_and_misses_no_pair() {
        // Every grain moves with the layer (3 √(gσ) up, 0.5 sideways, as in a flight) plus a
        // small random part. The two largest displacements pass the skin every 3 steps; the
        // criterion must see that the grains hardly moved relative to each other, and still
        // never miss a touching pair (brute force at every step).
        let ly = 5.0;
        let mut p = gas(300, 10.0, ly, 6.0, 5);
        for v in p.vel.iter_mut() {
            *v = Vector3::new(0.5, 0.0, 3.0) + *v * 0.05;
        }
        let rebuilds = drift_checking_every_step(&mut p, ly, 300);
        // Relative speeds up to 0.05·√3·2 ≈ 0.17 and the sideways 0.5 (counted twice in the
        // horizontal bound): ~1.2 σ/τ·dt per step against a skin of 0.15 → a rebuild every
        // ~12 steps at most, against every 3 from the displacements alone.
        assert!(rebuilds <= 300 / 8, "{rebuilds} rebuilds");
    }

    #[test]
    fn moved_bounds_every_pairs_relative_displacement() {
        // Random displacements (each component within ±0.1) with a common part: the bound is
        // never below the largest |Δx_i − Δx_j| (brute force), and merging two halves gives
        // the same bound. A common vertical part drops out: the bound stays within
        // √((2·0.1√2)² + 0.2²) = 0.346; a horizontal one does not (the layer flies vertically).
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for common in [
            Vector3::zeros(),
            Vector3::new(0.0, 0.0, 2.0),
            Vector3::new(0.3, -0.2, 2.0),
        ] {
            let d: Vec<Vector3<f64>> = (0..200)
                .map(|_| {
                    common
                        + Vector3::new(
                            rng.random_range(-0.1..0.1),
                            rng.random_range(-0.1..0.1),
                            rng.random_range(-0.1..0.1),
                        )
                })
                .collect();
            let (mut all, mut a, mut b) = (Moved::NONE, Moved::NONE, Moved::NONE);
            for (k, x) in d.iter().enumerate() {
                all.push(x);
                if k < 77 { a.push(x) } else { b.push(x) }
            }
            assert_eq!(a.merge(b), all);
            assert_eq!(b.merge(a), all);
            let worst = d
                .iter()
                .flat_map(|x| d.iter().map(move |y| (x - y).norm()))
                .fold(0.0, f64::max);
            let bound = all.pair_bound();
            assert!(bound >= worst, "bound {bound} < {worst}");
            if common.x == 0.0 && common.y == 0.0 {
                assert!(bound <= 0.346, "bound {bound}");
            }
        }
        assert_eq!(Moved::NONE.pair_bound(), 0.0);
        assert!(Moved::UNKNOWN.pair_bound().is_infinite());
    }

    #[test]
    fn history_survives_rebuild_and_y_wrap() {
        let ly = 5.0;
        let mut p = Particles::new();
        p.push(
            &Species::UNIT,
            0,
            Vector3::new(1.0, 4.8, 1.0),
            Vector3::zeros(),
        );
        p.push(
            &Species::UNIT,
            0,
            Vector3::new(1.0, 0.6, 1.0),
            Vector3::zeros(),
        );
        p.push(
            &Species::UNIT,
            0,
            Vector3::new(3.0, 2.0, 1.0),
            Vector3::zeros(),
        );
        let mut l = NeighborList::new(ListKind::Half, 0.2);
        rebuild(&mut l, &mut p, ly);
        assert_eq!(l.j, vec![1]); // 0–1 across the periodic boundary
        assert_eq!(l.shift, vec![1]);
        l.contacts[0].xi = Vector3::new(1e-3, 0.0, 0.0);
        l.active[0] = true;
        // Grain 0 crosses y = Ly: wrapped to 0.1 with one image count, history kept.
        p.pos[0].y = 5.1;
        rebuild(&mut l, &mut p, ly);
        assert!((p.pos[0].y - 0.1).abs() < 1e-12 && p.image_y[0] == 1);
        assert_eq!(l.j, vec![1]);
        assert_eq!(l.shift, vec![0]);
        assert_eq!(l.contacts[0].xi.x, 1e-3);
        assert!(l.active[0]);
        // Transposed index: grain 1 is the j of entry 0.
        assert_eq!((l.t_start[1], l.t_start[2]), (0, 1));
        assert_eq!(l.t_pos, vec![0]);
    }
}
