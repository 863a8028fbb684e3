//! The machine's sustained bandwidth from each level of the memory hierarchy, for the cost
//! section of docs/engine.md ("What a step costs"): a STREAM-like triad a = b + s·c over f64
//! arrays sized to sit in L2, in L3 and in main memory, one thread, the best of several passes.
//!
//! `cargo bench -p kinkseg-sim --bench bandwidth` prints one line per size:
//! `bytes=B level=L triad_GB_per_s=X` (24 bytes counted per element: two reads, one write).

use std::hint::black_box;
use std::time::Instant;

fn triad(a: &mut [f64], b: &[f64], c: &[f64], s: f64) {
    for ((a, b), c) in a.iter_mut().zip(b).zip(c) {
        *a = b + s * c;
    }
}

fn main() {
    // Three arrays of this many bytes in all: well inside the 1 MiB L2, inside the 8 MiB L3
    // and far outside it (the sizes of the AMD EPYC VM this was written on; `lscpu` says yours).
    for (bytes, level) in [
        (384usize << 10, "L2"),
        (6 << 20, "L3"),
        (768 << 20, "memory"),
    ] {
        let n = bytes / 24;
        let b = vec![1.0f64; n];
        let c = vec![2.0f64; n];
        let mut a = vec![0.0f64; n];
        // Passes enough for about a second of work per size at ~20 GB/s.
        let passes = (20e9 / (24.0 * n as f64)).ceil() as usize;
        let mut best = f64::INFINITY;
        for _ in 0..5 {
            let t0 = Instant::now();
            for _ in 0..passes.div_ceil(5) {
                triad(
                    black_box(&mut a),
                    black_box(&b),
                    black_box(&c),
                    black_box(3.0),
                );
            }
            best = best.min(t0.elapsed().as_secs_f64() / passes.div_ceil(5) as f64);
        }
        black_box(&a);
        println!(
            "bytes={} level={level} triad_GB_per_s={:.1}",
            3 * n * 8,
            24.0 * n as f64 / best / 1e9
        );
    }
}
