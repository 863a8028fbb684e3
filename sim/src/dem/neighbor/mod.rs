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
//! A build ([`rebuild`]): the grid and its search (`grid.rs`), then the rows (`rows.rs`): a
//! half list tests each pair of adjacent cells once and sorts the pairs into rows, a full list
//! collects each grain's row from the 27 cells around it. In the paper's bidisperse trapping
//! box, where the rebuilds took half the step, the half list's build went from about 950 to
//! 460 ns a grain on one thread, idle (`cargo bench -p kinkseg-sim --bench neighbor`,
//! docs/benchmarks.md), with the same list, so the same bits.
//!
//! Determinism: pairs are found in parallel in fixed chunks of cells, rows are sorted by j and
//! built in fixed blocks, concatenated in block order; the transposed index is filled in entry
//! order. Nothing depends on the thread count.

mod grid;
mod rows;

use nalgebra::Vector3;
use rayon::prelude::*;

use super::state::Particles;
use grid::{LargeNear, Search, build_grid};
use rows::collect_row;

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
    let n = p.len();
    let (start, rows) = if list.kind == ListKind::Full {
        full_rows(list, p, (&grid, &search), ly)
    } else {
        half_rows(list, p, (&grid, &search), ly)
    };
    let total = rows.iter().map(|b| b.js.len()).sum();
    let mut cat = Block {
        lens: Vec::new(),
        js: Vec::with_capacity(total),
        shift: Vec::with_capacity(total),
        contacts: Vec::with_capacity(total),
        active: Vec::with_capacity(total),
    };
    for b in rows {
        cat.js.extend(b.js);
        cat.shift.extend(b.shift);
        cat.contacts.extend(b.contacts);
        cat.active.extend(b.active);
    }
    debug_assert_eq!(start.len(), n + 1);
    list.start = start;
    list.j = cat.js;
    list.shift = cat.shift;
    list.contacts = cat.contacts;
    list.active = cat.active;
    list.index_rows();
    if list.kind == ListKind::Full {
        list.t_start.clear();
        list.t_pos.clear();
    } else {
        transpose(list, n);
    }
    list.pos_at_build.clone_from(&p.pos);
    list.builds += 1;
}

/// The rows of a full list: each grain's row from the 27 cells around it (and the large grains
/// whose block holds it), in fixed blocks of rows, each with its histories carried over.
fn full_rows(
    old: &NeighborList,
    p: &Particles,
    (grid, search): (&grid::Grid, &Search),
    ly: f64,
) -> (Vec<u32>, Vec<Block>) {
    let (skin, n) = (old.skin, p.len());
    let near = LargeNear::of(p, (grid, search), skin);
    let blocks: Vec<Block> = (0..n.div_ceil(BLOCK))
        .into_par_iter()
        .map(|b| {
            let mut out = Block::default();
            let mut row: Vec<(u32, i8)> = Vec::new();
            for i in b * BLOCK..((b + 1) * BLOCK).min(n) {
                row.clear();
                collect_row(p, (grid, search, &near), ly, skin, i, &mut row);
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
    for l in blocks.iter().flat_map(|b| &b.lens) {
        start.push(start.last().unwrap() + l);
    }
    (start, blocks)
}

/// The rows of a half list: every pair found once ([`rows::half_pairs`]), counted and placed
/// into its row (the smaller index), then each row sorted by j and its histories carried
/// over, in fixed blocks of rows. The same entries as a full list's j > i (tested), at half the
/// distance tests.
fn half_rows(
    old: &NeighborList,
    p: &Particles,
    (grid, search): (&grid::Grid, &Search),
    ly: f64,
) -> (Vec<u32>, Vec<Block>) {
    let n = p.len();
    let chunks = rows::half_pairs(p, (grid, search), ly, old.skin);
    let mut start = vec![0u32; n + 1];
    for &(r, _, _) in chunks.iter().flatten() {
        start[r as usize + 1] += 1;
    }
    for k in 0..n {
        start[k + 1] += start[k];
    }
    let mut entries = vec![(0u32, 0i8); start[n] as usize];
    let mut fill = start.clone();
    for &(r, j, s) in chunks.iter().flatten() {
        entries[fill[r as usize] as usize] = (j, s);
        fill[r as usize] += 1;
    }
    drop(chunks);
    // Disjoint slices of whole rows, one per block of rows.
    let mut parts: Vec<(usize, &mut [(u32, i8)])> = Vec::with_capacity(n.div_ceil(BLOCK));
    let mut rest: &mut [(u32, i8)] = &mut entries;
    for b in 0..n.div_ceil(BLOCK) {
        let (r0, r1) = (b * BLOCK, ((b + 1) * BLOCK).min(n));
        let (part, tail) = rest.split_at_mut((start[r1] - start[r0]) as usize);
        parts.push((r0, part));
        rest = tail;
    }
    let start_ref = &start;
    let blocks: Vec<Block> = parts
        .into_par_iter()
        .map(|(r0, part)| {
            let mut out = Block::default();
            let r1 = (r0 + BLOCK).min(n);
            let base = start_ref[r0] as usize;
            for i in r0..r1 {
                let row = &mut part[start_ref[i] as usize - base..start_ref[i + 1] as usize - base];
                row.sort_unstable_by_key(|e| e.0);
                carry_row(old, i, row, &mut out);
                out.js.extend(row.iter().map(|e| e.0));
                out.shift.extend(row.iter().map(|e| e.1));
            }
            out
        })
        .collect();
    (start, blocks)
}

/// One block of rows of a rebuild.
#[derive(Default)]
pub(super) struct Block {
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
mod tests;
