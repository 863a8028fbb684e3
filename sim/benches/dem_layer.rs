//! The DEM alone on a built-in layer scene: settles (untimed, cached in the target dir), then
//! times the driven steps for each force scheme and thread count asked.
//!
//! `cargo bench -p kinkseg-sim --bench dem_layer -- [SCENE] [CYCLES] [THREADS,..] [half,gather]`
//! (defaults: bench-layer 0.25 1,2 half,gather). Prints one line per run:
//! `scheme=S threads=T grains=N steps=K particle_steps_per_s=X per_cpu_s=Y` and the stage
//! shares (Y: particle-steps per CPU second of all threads; the clock tick is 1/100 s).

use std::time::Instant;

use kinkseg_sim::dem::ForceScheme;
use kinkseg_sim::scene::layer::{builtin, start_from_text, start_to_text};

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let scene =
        builtin(args.first().map_or("bench-layer", |s| s.as_str())).expect("a built-in scene");
    let cycles: f64 = args.get(1).map_or(0.25, |s| s.parse().expect("cycles"));
    let threads: Vec<usize> = args
        .get(2)
        .map_or("1,2", |s| s.as_str())
        .split(',')
        .map(|t| t.parse().expect("threads"))
        .collect();
    let schemes: Vec<ForceScheme> = args
        .get(3)
        .map_or("half,gather", |s| s.as_str())
        .split(',')
        .map(|s| match s {
            "half" => ForceScheme::HalfList,
            "gather" => ForceScheme::Gather,
            _ => panic!("scheme half or gather"),
        })
        .collect();
    let cache = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../target-sim")
        .join(format!("{}-start-v1.txt", scene.name));
    let start = match std::fs::read_to_string(&cache)
        .ok()
        .and_then(|t| start_from_text(&scene, &t))
    {
        Some(p) => p,
        None => {
            eprintln!("settling {} (untimed)...", scene.name);
            let p = scene.settle().expect("settles");
            if let Some(dir) = cache.parent() {
                let _ = std::fs::create_dir_all(dir);
            }
            let _ = std::fs::write(&cache, start_to_text(&scene, &p));
            p
        }
    };
    let steps = (cycles * scene.steps_per_cycle()).round() as u64;
    for &scheme in &schemes {
        for &t in &threads {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap();
            let (rate, w) = pool.install(|| {
                let mut w = scene.driven_world(start.clone(), scheme).expect("world");
                let (t0, c0) = (Instant::now(), cpu_seconds());
                // Stepped in pieces of 100 to sample the list: entries and pairs in contact.
                let (mut entries, mut touching, mut samples) = (0usize, 0usize, 0usize);
                let mut done = 0;
                while done < steps {
                    let k = 100.min(steps - done);
                    w.run_steps(k).expect("runs");
                    done += k;
                    entries += w.neighbors.len();
                    touching += w.neighbors.active.iter().filter(|a| **a).count();
                    samples += 1;
                }
                let (s, c) = (t0.elapsed().as_secs_f64(), cpu_seconds() - c0);
                let per = |x: usize| x as f64 / (samples.max(1) * w.particles().len()) as f64;
                eprintln!(
                    "mean per grain: {:.2} listed pairs, {:.2} in contact",
                    per(entries),
                    per(touching)
                );
                let ps = w.particles().len() as f64 * steps as f64;
                ((ps / s, ps / c), w)
            });
            let (rate, cpu_rate) = rate;
            let total = w.timings.total();
            let shares: Vec<String> = w
                .timings
                .named()
                .iter()
                .map(|(n, s)| format!("{n} {:.0}%", 100.0 * s / total))
                .collect();
            println!(
                "scheme={scheme:?} threads={t} grains={} steps={steps} particle_steps_per_s={rate:.0} per_cpu_s={cpu_rate:.0} rebuilds={} bytes_per_grain={:.0} | {}",
                w.particles().len(),
                w.neighbors.builds,
                w.heap_bytes() as f64 / w.particles().len() as f64,
                shares.join(", ")
            );
        }
    }
}

/// CPU seconds (user + system, all threads) of this process so far, from `/proc/self/stat`
/// (Linux; 0 elsewhere). On a loaded machine the CPU rate (particle-steps per CPU second)
/// shows the engine's cost where the wall-clock rate shows the machine's load.
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the `(comm)`: state is field 3, utime 14, stime 15 (1-based).
    let rest = stat.rsplit_once(')').map_or("", |r| r.1);
    let f: Vec<f64> = rest
        .split_whitespace()
        .skip(11)
        .take(2)
        .filter_map(|x| x.parse().ok())
        .collect();
    f.iter().sum::<f64>() / 100.0
}
