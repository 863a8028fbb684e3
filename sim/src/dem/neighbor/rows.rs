//! The rows of one neighbour build. Half lists (the default scheme) enumerate each pair of
//! adjacent cells once (13 forward neighbours and the cell itself) and each large grain's
//! block once, test each candidate pair once, and sort the pairs into rows; full lists
//! (the `gather` scheme) collect each grain's row from the 27 cells around it. Both give
//! every pair closer than a_i + a_j + skin, each row sorted by j; a pair's distance is always
//! computed from its row's grain (d = x_row − x_j), so the entries and their shifts are the
//! same whichever way they were found.

use rayon::prelude::*;

use super::grid::{Grid, LargeNear, Search, for_each_in_block, reach_of};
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
    let xi = p.pos[i];
    let ai = p.radius[i];
    // One branch a candidate, taken by the few listed (the self test and the distance test
    // combined without short-circuit).
    let half_ly = 0.5 * ly;
    let mut consider = |j: usize, at: &[f64; 4]| {
        let dx = xi.x - at[0];
        let dy0 = xi.y - at[1];
        let dz = xi.z - at[2];
        // The nearest image: both y in [0, Ly), so |dy| < Ly. (At |dy| = Ly/2 exactly the
        // choice may differ from round(dy/Ly), but such a pair is never listed: Ly > 3 cuts.)
        let s: f64 = if dy0 > half_ly {
            1.0
        } else if dy0 < -half_ly {
            -1.0
        } else {
            0.0
        };
        let dy = dy0 - s * ly;
        let cut = ai + at[3] + skin;
        let near = dx * dx + dy * dy + dz * dz < cut * cut;
        if near & (j != i) {
            row.push((j as u32, s as i8));
        }
    };
    // The small grains in the cells within reach: one cell each way for a small grain, more
    // for a large one (its cut with a small grain is a_i + a_small + skin).
    let c = g.cell_of(&xi);
    let small = p.radius[i] <= search.small_radius;
    for_each_in_block(g, c, reach_of(p, (g, search), skin, i), &mut consider);
    // The large grains: those whose block holds a small grain; every one for a large grain.
    let large = if small {
        near.of_grain(i)
    } else {
        &search.large
    };
    for &j in large {
        let (x, a) = (p.pos[j as usize], p.radius[j as usize]);
        consider(j as usize, &[x.x, x.y, x.z, a]);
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

/// Lists the pair (a, b) if closer than a_a + a_b + skin, with d taken from the smaller
/// index's grain (the row's, as [`collect_row`] takes it), from their packed position and
/// radius. One branch, taken by the few listed.
#[inline(always)]
fn test_pair(
    (a, pa): (u32, &[f64; 4]),
    (b, pb): (u32, &[f64; 4]),
    (ly, skin): (f64, f64),
    out: &mut Vec<Pair>,
) {
    let (r, k, pr, pk) = if a < b {
        (a, b, pa, pb)
    } else {
        (b, a, pb, pa)
    };
    let dx = pr[0] - pk[0];
    let dy0 = pr[1] - pk[1];
    let dz = pr[2] - pk[2];
    let s: f64 = if dy0 > 0.5 * ly {
        1.0
    } else if dy0 < -0.5 * ly {
        -1.0
    } else {
        0.0
    };
    let dy = dy0 - s * ly;
    let cut = pr[3] + pk[3] + skin;
    if dx * dx + dy * dy + dz * dz < cut * cut {
        out.push((r, k, s as i8));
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
    let packed = |i: u32| {
        let (x, a) = (p.pos[i as usize], p.radius[i as usize]);
        [x.x, x.y, x.z, a]
    };
    for &l in large {
        let at = packed(l);
        let li = l as usize;
        let reach = reach_of(p, (g, search), skin, li);
        for_each_in_block(g, g.cell_of(&p.pos[li]), reach, |k, kat| {
            test_pair((l, &at), (k as u32, kat), (ly, skin), out);
        });
        for &m in search.large.iter().filter(|&&m| m > l) {
            test_pair((l, &at), (m, &packed(m)), (ly, skin), out);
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
