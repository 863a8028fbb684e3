//! `cargo bench -p kinkseg-tracking`: locate on one synthetic 1024×1024 frame of 300 glass
//! grains (d = 16 px) on a grainy bronze layer, each refine method, per-stage wall time and
//! accuracy against the exact truth. No criterion: a plain harness that prints a table.
//!
//! `cargo bench -p kinkseg-tracking --bench locate -- fit 1` times one method with one repeat
//! (the form to run under `valgrind --tool=callgrind`).

use std::time::Instant;

use kinkseg_tracking::locate::estimate::auto_minmass;
use kinkseg_tracking::locate::{LocateParams, RefineMethod, candidates, locate};
use kinkseg_tracking::synth::{Style, raft, render, scatter, score};

fn main() {
    // Arguments after `--`: an optional method name and an optional repeat count (cargo may
    // also pass `--bench`, which is skipped).
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let only: Option<RefineMethod> = args.iter().find_map(|a| a.parse().ok());
    let reps: usize = args.iter().find_map(|a| a.parse().ok()).unwrap_or(10);
    let (side, r) = (1024usize, 8.0);
    let mut g = raft(480.0, 400.0, 4, 5, r, 2.0 * r, 0.3, 1);
    g.extend(
        scatter(side, side, 2000, r, 3.5 * r, r, 7)
            .into_iter()
            .filter(|q| q.x < 420.0 || q.x > 620.0)
            .take(280),
    );
    let style = Style {
        highlight: 90.0,
        ..Style::grainy(side, side)
    };
    let frame = render(&style, &g, 0, 1);
    let truth: Vec<(f64, f64)> = g.iter().map(|q| (q.x, q.y)).collect();
    println!(
        "locate, 1024×1024, {} grains, d = 16 px, 1 thread, mean of {reps}",
        g.len()
    );
    println!("| refine | ms/frame | recall | precision | RMS px | raft recall |");
    println!("|---|---|---|---|---|---|");
    for m in [
        RefineMethod::Centroid,
        RefineMethod::Radial,
        RefineMethod::Fit,
    ] {
        if only.is_some_and(|o| o != m) {
            continue;
        }
        let mut p = LocateParams::granular(2.0 * r, 0.0, true, m);
        p.minmass = auto_minmass(&candidates(&frame, &p).0.mass);
        let t = Instant::now();
        let mut f = locate(&frame, &p);
        for _ in 1..reps {
            f = locate(&frame, &p);
        }
        let ms = t.elapsed().as_secs_f64() * 1e3 / reps as f64;
        let found: Vec<(f64, f64)> = f.x.iter().copied().zip(f.y.iter().copied()).collect();
        let (rec, prec, rms, pairs) = score(&truth, &found, r);
        let raft = pairs.iter().filter(|&&(i, _)| i < 20).count() as f64 / 20.0;
        println!("| {m:?} | {ms:.1} | {rec:.4} | {prec:.4} | {rms:.4} | {raft:.3} |");
    }
}
