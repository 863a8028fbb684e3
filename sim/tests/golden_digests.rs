//! Golden digests of the engine: a checksum of every grain's position, velocity and spin
//! after a short driven run of each built-in engine scene, on one thread and on two. A
//! restructuring of the step (the stage functions, the parallel region, the timers) must keep
//! them; a change that alters the rounding (SIMD, FMA, a new summation order) regenerates them
//! in its own commit, with the reason, after `kinkseg validate` and the thread-count and resume
//! determinism tests pass (docs/engine.md, "Golden digests").
//!
//! Regenerate: `KINKSEG_PRINT_DIGESTS=1 cargo test --release -p kinkseg-sim --test golden_digests --
//! --include-ignored --nocapture`.

use kinkseg_sim::dem::{ForceScheme, World};
use kinkseg_sim::scene::layer::builtin;

/// Driven steps after the settled start: enough for several neighbour rebuilds and, on the
/// larger scenes, the parallel region's learning phase.
const STEPS: u64 = 400;

/// Digests of `bench-mini`, `bench-layer` and `paper-fig2` (the same on one thread and on two).
const GOLDEN_MINI: u64 = 0xb90f_b4aa_e025_2aa3;
const GOLDEN_LAYER: u64 = 0x1614_e9d9_f31c_5477;
const GOLDEN_FIG2: u64 = 0xc849_7e89_a61b_bc09;

/// FNV-1a over the bits of x, v and ω of every grain, in grain order.
fn digest(w: &World) -> u64 {
    let p = w.particles();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |v: f64| {
        for b in v.to_bits().to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    for i in 0..p.len() {
        for v in [p.pos[i], p.vel[i], p.omega[i]] {
            eat(v.x);
            eat(v.y);
            eat(v.z);
        }
    }
    h
}

/// The digests after [`STEPS`] driven steps from the scene's settled start (settled once, on
/// one thread), run on one thread and on two.
fn digests(name: &str) -> (u64, u64) {
    let scene = builtin(name).expect("a built-in engine scene");
    let pool = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
    };
    let settled = pool(1).install(|| scene.settle().expect("settles"));
    let run = |threads| {
        pool(threads).install(|| {
            let mut w = scene
                .driven_world(settled.clone(), ForceScheme::HalfList)
                .expect("a driven world");
            w.run_steps(STEPS).expect("runs");
            digest(&w)
        })
    };
    (run(1), run(2))
}

fn check(name: &str, want: u64) {
    let (one, two) = digests(name);
    if std::env::var_os("KINKSEG_PRINT_DIGESTS").is_some() {
        println!("(\"{name}\", {one:#018x}), // two threads: {two:#018x}");
        return;
    }
    assert_eq!(one, two, "{name}: one and two threads differ");
    assert_eq!(
        one, want,
        "{name}: the digest changed ({one:#018x}, golden {want:#018x})"
    );
}

#[test]
fn the_small_engine_scenes_keep_their_digests() {
    check("bench-mini", GOLDEN_MINI);
    check("bench-layer", GOLDEN_LAYER);
}

/// paper-fig2's settling of 12,800 grains takes about a minute: a slow check (docs/testing.md).
#[test]
#[ignore]
fn paper_fig2_keeps_its_digest() {
    check("paper-fig2", GOLDEN_FIG2);
}
