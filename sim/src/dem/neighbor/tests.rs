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

/// The half list (each pair found once, from pairs of cells) holds exactly the full list's
/// entries with j > i, shifts included, with and without large grains searched apart.
#[test]
fn half_list_is_the_full_lists_upper_half_shifts_included() {
    // Cells sized by the large grains (one in 5), large grains searched apart (one in 90), one
    // size (Ly down to 3 cuts of 1.2 σ).
    for (ly, big_every) in [(10.0, 5), (10.0, 90), (3.7, 0)] {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        let mut p = Particles::new();
        let big = Species {
            diameter: 3.0,
            density: 1.0,
        };
        for k in 0..800 {
            let x = Vector3::new(
                rng.random_range(0.0..16.0),
                rng.random_range(-1.0..ly + 1.0),
                rng.random_range(0.0..7.0),
            );
            let is_big = big_every > 0 && k % big_every == 4;
            let s = if is_big { big } else { Species::UNIT };
            p.push(&s, u16::from(is_big), x, Vector3::zeros());
        }
        let (mut half, mut full) = (
            NeighborList::new(ListKind::Half, 0.2),
            NeighborList::new(ListKind::Full, 0.2),
        );
        rebuild(&mut half, &mut p, ly);
        rebuild(&mut full, &mut p, ly);
        let upper = |l: &NeighborList| -> Vec<(u32, u32, i8)> {
            (0..l.start.len() - 1)
                .flat_map(|i| {
                    (l.start[i] as usize..l.start[i + 1] as usize)
                        .filter(move |&e| l.j[e] > i as u32)
                        .map(move |e| (i as u32, l.j[e], l.shift[e]))
                })
                .collect()
        };
        assert!(half.len() > 100, "{} entries", half.len());
        assert_eq!(upper(&half), upper(&full), "Ly = {ly}");
        assert_eq!(upper(&half).len(), half.len());
    }
}
