//! Optimal assignment within one subnetwork: the Hungarian method (shortest augmenting paths
//! with potentials, O(n²m)) on a dense rows × columns cost matrix, rows ≤ columns. Costs are
//! finite; forbidden pairs carry a large cost and are rejected by the caller.
//!
//! Shared by the frame-to-frame linker and gap closing: candidate edges (row, column, cost)
//! split into connected [`subnetworks`], each matched by [`match_subnetwork`] with trackpy's
//! cost of leaving a row unmatched.

use std::collections::BTreeMap;

/// An edge: (row, column, cost).
pub type Edge = (usize, usize, f64);

/// `edges` split into connected subnetworks (rows and columns joined by an edge), in order of
/// their smallest row.
pub fn subnetworks(edges: &[Edge]) -> Vec<Vec<Edge>> {
    let Some(nr) = edges.iter().map(|e| e.0 + 1).max() else {
        return Vec::new();
    };
    let nc = edges.iter().map(|e| e.1 + 1).max().unwrap_or(0);
    // Union–find over rows 0..nr and columns nr..nr + nc; a root is its set's smallest node.
    let mut parent: Vec<usize> = (0..nr + nc).collect();
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for &(r, c, _) in edges {
        let (a, b) = (find(&mut parent, r), find(&mut parent, nr + c));
        if a != b {
            parent[a.max(b)] = a.min(b);
        }
    }
    let mut comps: BTreeMap<usize, Vec<Edge>> = BTreeMap::new();
    for &e in edges {
        let root = find(&mut parent, e.0);
        comps.entry(root).or_default().push(e);
    }
    comps.into_values().collect()
}

/// The minimum-cost matching of one subnetwork, a row left unmatched costing `unmatched`
/// (every edge's cost should be below it): the matched (row, column) pairs.
pub fn match_subnetwork(comp: &[Edge], unmatched: f64) -> Vec<(usize, usize)> {
    let mut rows: Vec<usize> = comp.iter().map(|e| e.0).collect();
    rows.sort_unstable();
    rows.dedup();
    let mut cols: Vec<usize> = comp.iter().map(|e| e.1).collect();
    cols.sort_unstable();
    cols.dedup();
    let (r, c) = (rows.len(), cols.len());
    if r == 1 && c == 1 {
        return if comp[0].2 < unmatched {
            vec![(rows[0], cols[0])]
        } else {
            Vec::new()
        };
    }
    // Columns: the subnetwork's, then one "unmatched" column per row.
    let width = c + r;
    let forbidden = 1e6 * unmatched + 1.0;
    let mut cost = vec![forbidden; r * width];
    for i in 0..r {
        for k in 0..r {
            cost[i * width + c + k] = unmatched;
        }
    }
    for &(a, b, w) in comp {
        let i = rows.binary_search(&a).unwrap();
        let j = cols.binary_search(&b).unwrap();
        cost[i * width + j] = w;
    }
    hungarian(&cost, r, width)
        .iter()
        .enumerate()
        .filter(|&(i, &j)| j < c && cost[i * width + j] < forbidden)
        .map(|(i, &j)| (rows[i], cols[j]))
        .collect()
}

/// Minimises Σ cost[i][col[i]] over injective `col`; returns the column of every row.
pub fn hungarian(cost: &[f64], rows: usize, cols: usize) -> Vec<usize> {
    assert!(rows <= cols, "hungarian: {rows} rows > {cols} columns");
    let (n, m) = (rows, cols);
    let inf = f64::INFINITY;
    // 1-based arrays as in the classic formulation; p[j] = row matched to column j.
    let mut u = vec![0.0f64; n + 1];
    let mut v = vec![0.0f64; m + 1];
    let mut p = vec![0usize; m + 1];
    let mut way = vec![0usize; m + 1];
    let mut minv = vec![inf; m + 1];
    let mut used = vec![false; m + 1];
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0usize;
        minv.iter_mut().for_each(|x| *x = inf);
        used.iter_mut().for_each(|x| *x = false);
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = inf;
            let mut j1 = 0usize;
            for j in 1..=m {
                if !used[j] {
                    let cur = cost[(i0 - 1) * m + (j - 1)] - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=m {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut col = vec![0usize; n];
    for j in 1..=m {
        if p[j] != 0 {
            col[p[j] - 1] = j - 1;
        }
    }
    col
}
