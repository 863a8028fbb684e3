//! Engine-level tests: thread-count determinism (bitwise, both schemes), the gather's
//! look-ahead giving the bits of a separate kick+drift, the two schemes agreeing, the guards (non-finite, overlap, dt), and the memory bound per grain.

use nalgebra::Vector3;

use super::*;
use crate::scene::layer::{LayerScene, builtin};

fn mini() -> LayerScene {
    builtin("bench-mini").unwrap()
}

/// A small driven layer, `steps` steps on a pool of `threads`; returns the digest.
fn run_on(threads: usize, scheme: ForceScheme, steps: u64) -> (u64, World) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let scene = mini();
        // A compressed start: every grain carries several contacts from the first step.
        let p = scene.pack_compressed(0.0);
        let mut w = scene.driven_world(p, scheme).unwrap();
        w.run_steps(steps).unwrap();
        (w.digest(), w)
    })
}

#[test]
fn bit_identical_for_1_2_3_threads_and_reruns() {
    for scheme in [ForceScheme::HalfList, ForceScheme::Gather] {
        let (d1, w1) = run_on(1, scheme, 3000);
        let (d2, _) = run_on(2, scheme, 3000);
        let (d3, w3) = run_on(3, scheme, 3000);
        let (d1b, _) = run_on(1, scheme, 3000);
        assert!(w1.neighbors.builds > 1, "the run must rebuild its list");
        assert_eq!(d1, d2, "{scheme:?}: 1 vs 2 threads");
        assert_eq!(d1, d3, "{scheme:?}: 1 vs 3 threads");
        assert_eq!(d1, d1b, "{scheme:?}: rerun");
        assert_eq!(w1.particles().pos, w3.particles().pos);
    }
    // The digest sees summation order: the two schemes differ in it, and in the digest.
    assert_ne!(
        run_on(1, ForceScheme::HalfList, 3000).0,
        run_on(1, ForceScheme::Gather, 3000).0
    );
}

/// A layer big enough for [`World::run_steps`]' parallel region (≥ 512 grains): 24 σ × 6 σ,
/// depth 4, compressed start; `steps` steps on `threads`, either through `run_steps` in
/// stretches of `stretch` or one `step` at a time (`stretch` 0). Returns the digest.
fn region_run(threads: usize, steps: u64, stretch: u64) -> (u64, u64) {
    let (d, b, _) = region_run_widths(threads, steps, stretch);
    (d, b)
}

/// [`region_run`] with the regions run at each width (one thread, the pool).
fn region_run_widths(threads: usize, steps: u64, stretch: u64) -> (u64, u64, [u64; 2]) {
    region_run_fixed(threads, steps, stretch, None)
}

/// [`region_run_widths`] with the width fixed (`Some(0)`: one thread for regions and for the
/// steps between them).
fn region_run_fixed(
    threads: usize,
    steps: u64,
    stretch: u64,
    fixed: Option<usize>,
) -> (u64, u64, [u64; 2]) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let scene = LayerScene {
            lx: 24.0,
            ly: 6.0,
            depth: 4.0,
            ..mini()
        };
        let mut w = scene
            .driven_world(scene.pack_compressed(0.0), ForceScheme::HalfList)
            .unwrap();
        assert!(w.particles().len() >= 512);
        w.fix_width(fixed);
        let mut done = 0;
        while done < steps {
            if stretch == 0 {
                w.step().unwrap();
                done += 1;
            } else {
                let k = stretch.min(steps - done);
                w.run_steps(k).unwrap();
                done += k;
            }
        }
        assert_eq!(w.steps, steps);
        (w.digest(), w.neighbors.builds, w.width().regions)
    })
}

#[test]
fn parallel_region_gives_the_bits_of_single_steps_for_any_thread_count() {
    // One step at a time on 1 thread is the reference; run_steps on 2 and 3 threads runs the
    // stretches between rebuilds as one parallel region, with the state arrays written only at
    // a stretch's end (stretches of 700 and of 37 steps, the latter ending mid-region).
    let (reference, builds) = region_run(1, 1400, 0);
    assert!(
        builds > 2,
        "the run must rebuild its list ({builds} builds)"
    );
    for (threads, stretch) in [(2, 700), (3, 700), (2, 37), (1, 700)] {
        let (d, _, regions) = region_run_widths(threads, 1400, stretch);
        assert_eq!(d, reference, "{threads} threads, stretches of {stretch}");
        if threads > 1 && stretch == 700 {
            // The width policy probes one thread early: both widths ran, in one run.
            assert!(regions[0] > 0 && regions[1] > 0, "{regions:?}");
        }
    }
    // One thread fixed on a 2-thread pool: regions and the rebuild steps between them on one
    // thread (what a busy machine gets), the same bits.
    let (d, _, regions) = region_run_fixed(2, 1400, 700, Some(0));
    assert_eq!(d, reference, "one thread fixed on 2");
    assert!(regions[1] == 0 && regions[0] > 0, "{regions:?}");
}

#[test]
fn look_ahead_gives_the_bits_of_a_separate_kick_drift() {
    // The half-list gather does the next step's kick and drift; touching the grains through
    // `particles_mut` drops that look-ahead and the next step runs the separate kick+drift
    // stage. Both orders must give the same bits: every 7th step dropped vs none.
    let (straight, _) = run_on(1, ForceScheme::HalfList, 3000);
    let scene = mini();
    let mut w = scene
        .driven_world(scene.pack_compressed(0.0), ForceScheme::HalfList)
        .unwrap();
    for k in 0..3000 {
        if k % 7 == 3 {
            let _ = w.particles_mut();
        }
        w.step().unwrap();
    }
    assert!(w.neighbors.builds > 1, "the run must rebuild its list");
    assert_eq!(w.digest(), straight);
}

#[test]
fn half_list_and_gather_agree_to_rounding() {
    // Different summation orders: not bitwise, but chaos needs many steps to amplify rounding.
    let (_, a) = run_on(2, ForceScheme::HalfList, 300);
    let (_, b) = run_on(2, ForceScheme::Gather, 300);
    for i in 0..a.particles().len() {
        assert!(
            (a.particles().pos[i] - b.particles().pos[i]).norm() < 1e-9,
            "grain {i}"
        );
    }
}

#[test]
fn dt_above_tc_over_10_is_refused_unless_forced() {
    let species = vec![Species::UNIT];
    let coeffs = CoeffTable::uniform(&species, &Material::PAPER);
    let mut p = Particles::new();
    p.push(
        &Species::UNIT,
        0,
        Vector3::new(1.0, 1.0, 1.0),
        Vector3::zeros(),
    );
    let config = WorldConfig {
        dt: 6e-4,
        ..WorldConfig::DEFAULT
    };
    let err = World::new(
        p.clone(),
        species.clone(),
        coeffs.clone(),
        config,
        Plate::None,
    )
    .unwrap_err();
    assert_eq!(
        err,
        DemError::TimeStepTooLarge {
            dt: 6e-4,
            t_c: 5e-3
        }
    );
    assert!(err.to_string().contains("t_c/10"));
    let forced = WorldConfig {
        force_dt: true,
        ..config
    };
    assert!(World::new(p, species, coeffs, forced, Plate::None).is_ok());
}

#[test]
fn overlap_past_the_limit_stops_with_advice() {
    // A grain hitting the plate at 40 √(gσ) with t_c = 0.005: δ_max ≈ v t_c/π ≈ 0.06 > 0.05.
    let species = vec![Species::UNIT];
    let coeffs = CoeffTable::uniform(&species, &Material::PAPER);
    let mut p = Particles::new();
    p.push(
        &Species::UNIT,
        0,
        Vector3::new(1.0, 1.0, 0.52),
        Vector3::new(0.0, 0.0, -40.0),
    );
    let mut w = World::new(
        p,
        species,
        coeffs,
        WorldConfig::DEFAULT,
        Plate::Static { z: 0.0 },
    )
    .unwrap();
    let err = w.run_steps(200).unwrap_err();
    match &err {
        DemError::Overlap {
            particle, other, ..
        } => assert_eq!((*particle, *other), (0, None)),
        e => panic!("{e}"),
    }
    assert!(err.to_string().contains("lower dt or stiffen"));
}

#[test]
fn non_finite_stops_naming_step_particle_field() {
    let species = vec![Species::UNIT];
    let coeffs = CoeffTable::uniform(&species, &Material::PAPER);
    let mut p = Particles::new();
    p.push(
        &Species::UNIT,
        0,
        Vector3::new(1.0, 1.0, 3.0),
        Vector3::zeros(),
    );
    p.push(
        &Species::UNIT,
        0,
        Vector3::new(5.0, 1.0, 3.0),
        Vector3::zeros(),
    );
    let mut w = World::new(p, species, coeffs, WorldConfig::DEFAULT, Plate::None).unwrap();
    w.run_steps(3).unwrap();
    w.particles_mut().vel[1].x = f64::NAN;
    let err = w.step().unwrap_err();
    assert!(
        matches!(
            err,
            DemError::NonFinite {
                step: 4,
                particle: 1,
                field: "position",
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn memory_per_grain_is_under_1_kb() {
    let (_, w) = run_on(1, ForceScheme::HalfList, 200);
    let per = w.heap_bytes() as f64 / w.particles().len() as f64;
    assert!(per < 1024.0, "{per} bytes per grain");
}

#[test]
fn a_driven_layer_never_has_a_touching_pair_outside_its_list() {
    // bench-mini (96 grains, Γ = 5) from a compressed start over one period T: it is pressed
    // by the plate, flies, lands. After every step each touching pair (brute force, nearest
    // image in y) must be listed. The list is rebuilt only by the displacement criterion.
    let scene = mini();
    let mut w = scene
        .driven_world(scene.pack_compressed(0.0), ForceScheme::HalfList)
        .unwrap();
    let (ly, n) = (scene.ly, w.particles().len());
    let steps = scene.steps_per_cycle().ceil() as u64;
    let (mut touching, builds0) = (0usize, w.neighbors.builds);
    for _ in 0..steps {
        w.step().unwrap();
        let l = &w.neighbors;
        let mut listed: Vec<(usize, usize)> = (0..n)
            .flat_map(|i| {
                (l.start[i] as usize..l.start[i + 1] as usize)
                    .map(move |e| (i.min(l.j[e] as usize), i.max(l.j[e] as usize)))
            })
            .collect();
        listed.sort_unstable();
        let p = w.particles();
        for i in 0..n {
            for j in i + 1..n {
                let mut d = p.pos[i] - p.pos[j];
                d.y -= (d.y / ly).round() * ly;
                if d.norm() < p.radius[i] + p.radius[j] {
                    touching += 1;
                    assert!(
                        listed.binary_search(&(i, j)).is_ok(),
                        "step {}: touching pair ({i}, {j}) not listed",
                        w.steps
                    );
                }
            }
        }
    }
    let builds = w.neighbors.builds - builds0;
    assert!(builds >= 3, "{builds} rebuilds: the criterion must act");
    assert!(
        touching > steps as usize,
        "{touching} touching pairs checked"
    );
}
