//! The cell grid of one neighbour build: the small grains binned in cells of side
//! 2 · a_small + skin, each with a packed copy of its position and radius in cell order; how a
//! build searches (a few large grains apart, [`Search`]); blocks of cells around a grain; and
//! for each small grain the large grains whose block holds it ([`LargeNear`]). Reduced units.

use nalgebra::Vector3;

use crate::dem::state::Particles;

/// The cell grid of one build.
pub(super) struct Grid {
    pub(super) lo: [f64; 3],
    pub(super) inv: [f64; 3],
    pub(super) n: [usize; 3],
    pub(super) start: Vec<u32>,
    pub(super) items: Vec<u32>,
    /// Each item's position and radius, in the items' (cell) order: the candidate tests read
    /// these in sequence instead of gathering them from the grain arrays, whose order (the
    /// deposit's) is spread over the box after some periods.
    pub(super) item_at: Vec<[f64; 4]>,
}

impl Grid {
    pub(super) fn cell_of(&self, x: &Vector3<f64>) -> [usize; 3] {
        let mut c = [0usize; 3];
        for k in 0..3 {
            // A cast truncates towards zero and takes a negative or NaN value to 0: for every
            // f64 the same cell as floor, then max(0), without a libm call per grain.
            c[k] = (((x[k] - self.lo[k]) * self.inv[k]) as usize).min(self.n[k] - 1);
        }
        c
    }
    pub(super) fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.n[1] + c[1]) * self.n[0] + c[0]
    }
}

/// Grain `i`'s position and radius, packed as the candidate tests read them.
#[inline]
pub(super) fn packed(p: &Particles, i: usize) -> [f64; 4] {
    let (x, a) = (p.pos[i], p.radius[i]);
    [x.x, x.y, x.z, a]
}

pub(super) fn build_grid(p: &Particles, ly: f64, cell: f64, large: &[u32]) -> Grid {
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
        item_at: Vec::new(),
    };
    // Only the small grains are binned; the large ones are searched for apart.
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
    g.item_at = g.items.iter().map(|&i| packed(p, i as usize)).collect();
    g
}

/// How a rebuild searches: grains up to `small_radius` are binned in cells of side
/// 2 · small_radius + skin and found through the 27 cells around a grain; the `large` ones
/// (radius above 1.5 × the smallest, when there are few) are tested against each other by brute
/// force, and a large grain's small neighbours are found through a wider block of cells. Sizing the cells by the largest
/// grain instead put ~18 small grains in each cell of the demo (3 σ tracers among 2,400 small
/// grains): 480 candidates per grain per rebuild, and the rebuild was the demo's largest stage.
pub(super) struct Search {
    pub(super) small_radius: f64,
    pub(super) large: Vec<u32>,
}

impl Search {
    pub(super) fn of(p: &Particles) -> Self {
        let a_min = p.radius.iter().fold(f64::INFINITY, |m, &r| m.min(r));
        let large: Vec<u32> = (0..p.len() as u32)
            .filter(|&i| p.radius[i as usize] > 1.5 * a_min)
            .collect();
        // Many large grains: their blocks and brute force would cost more than big cells.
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

/// The cells' y index of a block `ry` cells either side of row `cy` (the period wrapped; a
/// block as wide as the grid covers every row once).
pub(super) fn block_rows(g: &Grid, cy: usize, ry: usize) -> impl Iterator<Item = usize> {
    let ny = g.n[1];
    let (all_y, ny_span) = if 2 * ry + 1 >= ny {
        (true, ny)
    } else {
        (false, 2 * ry + 1)
    };
    (0..ny_span).map(move |k| if all_y { k } else { (cy + ny - ry + k) % ny })
}

/// Calls `f` with every binned (small) grain in the block of cells within `reach` cells of
/// cell `c` (per axis; clamped in x and z, wrapped in y).
pub(super) fn for_each_in_block(
    g: &Grid,
    c: [usize; 3],
    reach: [usize; 3],
    mut f: impl FnMut(usize, &[f64; 4]),
) {
    let range = |k: usize| {
        (
            c[k].saturating_sub(reach[k]),
            (c[k] + reach[k]).min(g.n[k] - 1),
        )
    };
    let (x0, x1) = range(0);
    let (z0, z1) = range(2);
    for cz in z0..=z1 {
        for cy in block_rows(g, c[1], reach[1]) {
            let base = g.index([x0, cy, cz]);
            let (lo, hi) = (g.start[base] as usize, g.start[base + x1 - x0 + 1] as usize);
            for (&j, at) in g.items[lo..hi].iter().zip(&g.item_at[lo..hi]) {
                f(j as usize, at);
            }
        }
    }
}

/// The block reach (cells per axis) of grain `i`: one cell for a small grain, enough for a
/// large one's cut with a small grain (a_i + a_small + skin).
pub(super) fn reach_of(
    p: &Particles,
    (g, search): (&Grid, &Search),
    skin: f64,
    i: usize,
) -> [usize; 3] {
    if p.radius[i] <= search.small_radius {
        return [1; 3];
    }
    let reach_len = p.radius[i] + search.small_radius + skin;
    std::array::from_fn(|k| ((reach_len * g.inv[k]).ceil() as usize).max(1))
}

/// For each small grain, the large grains whose block of cells holds it (CSR over the grains:
/// `start`, `large`): every large grain within a_i + a_j + skin of it is among them (the same
/// blocks the large grains' own rows search), so a small grain's row tests those instead of
/// every large grain. Brute force over 36 large grains doubled the candidates of the
/// paper's trapping box.
pub(super) struct LargeNear {
    start: Vec<u32>,
    large: Vec<u32>,
}

impl LargeNear {
    pub(super) fn of(p: &Particles, (g, search): (&Grid, &Search), skin: f64) -> Self {
        let mut start = vec![0u32; p.len() + 1];
        if search.large.is_empty() {
            return Self {
                start,
                large: Vec::new(),
            };
        }
        let blocks: Vec<([usize; 3], [usize; 3])> = search
            .large
            .iter()
            .map(|&l| {
                let l = l as usize;
                (g.cell_of(&p.pos[l]), reach_of(p, (g, search), skin, l))
            })
            .collect();
        for &(c, r) in &blocks {
            for_each_in_block(g, c, r, |j, _| start[j + 1] += 1);
        }
        for k in 0..p.len() {
            start[k + 1] += start[k];
        }
        let mut fill = start.clone();
        let mut large = vec![0u32; start[p.len()] as usize];
        for (&l, &(c, r)) in search.large.iter().zip(&blocks) {
            for_each_in_block(g, c, r, |j, _| {
                large[fill[j] as usize] = l;
                fill[j] += 1;
            });
        }
        Self { start, large }
    }

    pub(super) fn of_grain(&self, i: usize) -> &[u32] {
        &self.large[self.start[i] as usize..self.start[i + 1] as usize]
    }
}
