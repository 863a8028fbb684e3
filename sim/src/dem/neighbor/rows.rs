//! The rows of one neighbour build. Half lists (the default scheme) enumerate each pair of
//! adjacent cells once (13 forward neighbours and the cell itself) and each large grain's
//! block once, test each candidate pair once, and sort the pairs into rows; full lists
//! (the `gather` scheme) collect each grain's row from the 27 cells around it. Both give
//! every pair closer than a_i + a_j + skin, each row sorted by j; a pair's distance is always
//! computed from its row's grain (d = x_row − x_j), so the entries and their shifts are the
//! same whichever way they were found.

use rayon::prelude::*;

use super::grid::{Grid, LargeNear, Search, for_each_in_block, packed, reach_of};
use crate::dem::state::Particles;

/// Row `i` of a full list (every j ≠ i) from the cells around it.
pub(super) fn collect_row(
    p: &Particles,
    (g, search, near): (&Grid, &Search, &LargeNear),
    ly: f64,
    skin: f64,
    i: usize,
    row: &mut Vec<(u32, i8)>,
) {
    let at_i = packed(p, i);
    // One branch a candidate, taken by the few listed (the self test and the distance test
    // combined without short-circuit).
    let mut consider = |j: usize, at: &[f64; 4]| {
        let (near, s) = pair_test(&at_i, at, (ly, skin));
        if near & (j != i) {
            row.push((j as u32, s));
        }
    };
    // The small grains in the cells within reach: one cell each way for a small grain, more
    // for a large one (its cut with a small grain is a_i + a_small + skin).
    let c = g.cell_of(&p.pos[i]);
    let small = p.radius[i] <= search.small_radius;
    for_each_in_block(g, c, reach_of(p, (g, search), skin, i), &mut consider);
    // The large grains: those whose block holds a small grain; every one for a large grain.
    let large = if small {
        near.of_grain(i)
    } else {
        &search.large
    };
    for &j in large {
        consider(j as usize, &packed(p, j as usize));
    }
}

/// One listed pair of a half list: its row's grain, the other grain (j > row) and the shift.
pub(super) type Pair = (u32, u32, i8);

/// Cells per parallel task of the half list's enumeration (fixed: the pairs come in the same
/// order for any thread count; their rows are sorted anyway).
const CELLS: usize = 256;

/// Large grains per parallel task.
const LARGE: usize = 8;

/// The 13 forward neighbours (dx, dy, dz) of a cell: those after (0, 0, 0) in (z, y, x)
/// order, so that each pair of adjacent cells is visited once (ny ≥ 3: ±1 in y are distinct
/// cells of the period).
const FORWARD: [(isize, isize, isize); 13] = [
    (1, 0, 0),
    (-1, 1, 0),
    (0, 1, 0),
    (1, 1, 0),
    (-1, -1, 1),
    (0, -1, 1),
    (1, -1, 1),
    (-1, 0, 1),
    (0, 0, 1),
    (1, 0, 1),
    (-1, 1, 1),
    (0, 1, 1),
    (1, 1, 1),
];

/// Whether grains a and b (packed position and radius) are closer than a_a + a_b + skin, and
/// the periodic shift of their nearest image, both seen from a (d = x_a − x_b). Both y lie in
/// [0, Ly), so |dy| < Ly; at |dy| = Ly/2 exactly the choice may differ from round(dy/Ly), but
/// such a pair is never listed (Ly > 3 cuts). Compares and selects, no division or libm round.
#[inline(always)]
fn pair_test(pa: &[f64; 4], pb: &[f64; 4], (ly, skin): (f64, f64)) -> (bool, i8) {
    let dx = pa[0] - pb[0];
    let dy0 = pa[1] - pb[1];
    let dz = pa[2] - pb[2];
    let s: f64 = if dy0 > 0.5 * ly {
        1.0
    } else if dy0 < -0.5 * ly {
        -1.0
    } else {
        0.0
    };
    let dy = dy0 - s * ly;
    let cut = pa[3] + pb[3] + skin;
    (dx * dx + dy * dy + dz * dz < cut * cut, s as i8)
}

/// Lists the pair (a, b) if closer than a_a + a_b + skin, seen from the smaller index's grain
/// (the row's, as [`collect_row`] sees it).
#[inline(always)]
fn test_pair(
    (a, pa): (u32, &[f64; 4]),
    (b, pb): (u32, &[f64; 4]),
    ly_skin: (f64, f64),
    out: &mut Vec<Pair>,
) {
    let (r, k, pr, pk) = if a < b {
        (a, b, pa, pb)
    } else {
        (b, a, pb, pa)
    };
    let (near, s) = pair_test(pr, pk, ly_skin);
    if near {
        out.push((r, k, s));
    }
}

/// The small–small pairs of the cells `cells`: each grain with the later grains of its own
/// cell and with every grain of the 13 forward cells.
fn cell_pairs(g: &Grid, cells: std::ops::Range<usize>, ly_skin: (f64, f64), out: &mut Vec<Pair>) {
    let [nx, ny, nz] = g.n;
    for c in cells {
        let (lo, hi) = (g.start[c] as usize, g.start[c + 1] as usize);
        if lo == hi {
            continue;
        }
        let (cx, cy, cz) = (c % nx, c / nx % ny, c / (nx * ny));
        for s in lo..hi {
            for t in s + 1..hi {
                test_pair(
                    (g.items[s], &g.item_at[s]),
                    (g.items[t], &g.item_at[t]),
                    ly_skin,
                    out,
                );
            }
        }
        for &(dx, dy, dz) in &FORWARD {
            let (x2, z2) = (cx as isize + dx, cz as isize + dz);
            if x2 < 0 || x2 >= nx as isize || z2 >= nz as isize {
                continue;
            }
            let y2 = (cy as isize + ny as isize + dy) as usize % ny;
            let c2 = g.index([x2 as usize, y2, z2 as usize]);
            let (lo2, hi2) = (g.start[c2] as usize, g.start[c2 + 1] as usize);
            for s in lo..hi {
                let a = (g.items[s], &g.item_at[s]);
                for t in lo2..hi2 {
                    test_pair(a, (g.items[t], &g.item_at[t]), ly_skin, out);
                }
            }
        }
    }
}

/// The pairs of the large grains `large`: with the small grains in each one's block, and with
/// the large grains of higher index.
fn large_pairs(
    p: &Particles,
    (g, search): (&Grid, &Search),
    large: &[u32],
    (ly, skin): (f64, f64),
    out: &mut Vec<Pair>,
) {
    for &l in large {
        let at = packed(p, l as usize);
        let li = l as usize;
        let reach = reach_of(p, (g, search), skin, li);
        for_each_in_block(g, g.cell_of(&p.pos[li]), reach, |k, kat| {
            test_pair((l, &at), (k as u32, kat), (ly, skin), out);
        });
        for &m in search.large.iter().filter(|&&m| m > l) {
            test_pair((l, &at), (m, &packed(p, m as usize)), (ly, skin), out);
        }
    }
}

/// Every pair of a half list, in fixed chunks (cells, then large grains), each pair once.
pub(super) fn half_pairs(
    p: &Particles,
    (g, search): (&Grid, &Search),
    ly: f64,
    skin: f64,
) -> Vec<Vec<Pair>> {
    let ncell = g.n[0] * g.n[1] * g.n[2];
    let mut chunks: Vec<Vec<Pair>> = (0..ncell.div_ceil(CELLS))
        .into_par_iter()
        .map(|b| {
            let mut out = Vec::new();
            cell_pairs(
                g,
                b * CELLS..((b + 1) * CELLS).min(ncell),
                (ly, skin),
                &mut out,
            );
            out
        })
        .collect();
    chunks.par_extend(search.large.par_chunks(LARGE).map(|ls| {
        let mut out = Vec::new();
        large_pairs(p, (g, search), ls, (ly, skin), &mut out);
        out
    }));
    chunks
}
