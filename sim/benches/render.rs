//! Renderer throughput: kinematic 640 × 480 frames per second (the built-in `kin-still` scene,
//! 60 large grains, supersample 2 and 1), one thread and all threads, median of 5 runs of 8
//! frames each. Run: `cargo bench -p kinkseg-sim --bench render`.

use std::time::Instant;

use kinkseg_sim::kinematic::KinematicScene;
use kinkseg_sim::render::render_frame;
use rayon::prelude::*;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let text = include_str!("../../data/scenes/kin-still.toml");
    let frames = 8;
    for supersample in [2usize, 1] {
        let mut scene = KinematicScene::from_toml(text).expect("built-in scene");
        scene.frames = frames;
        scene.camera.supersample = supersample;
        let run = scene.run().expect("runs");
        let (cam, look, sensor) = (scene.camera(), scene.look(), scene.sensor());
        let one = |k: usize| {
            let (l, g) = run.spheres(k);
            render_frame(&cam, &look, &sensor, (&l, &g), supersample, k as u64).expect("renders")
        };
        for threads in [1, rayon::current_num_threads()] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let times: Vec<f64> = (0..5)
                .map(|_| {
                    let t = Instant::now();
                    pool.install(|| (0..frames).into_par_iter().map(one).count());
                    frames as f64 / t.elapsed().as_secs_f64()
                })
                .collect();
            println!(
                "render kinematic {}x{} supersample={supersample} threads={threads}: {:.1} frames/s (median of 5)",
                cam.width,
                cam.height,
                median(times)
            );
        }
    }
}
