//! kinkseg's runner's kink windows (sim/src/run) for an import, whose samples and strobes come
//! from files: two f/2 windows a strobe apart, each filled by the samples from its starting
//! strobe's instant on, complete at the strobe 2 indices later, its kink lines (kinkseg's own
//! detector, `join_kinks` with the runner's thresholds) belonging to that strobe.

use std::fmt::Write as _;

use kinkseg_sim::observe::kinks::{F2Accumulator, KinkLine, join_kinks};
use kinkseg_sim::run::strobe_time;
use kinkseg_sim::scene::Scene;

/// The two windows and the kink ids they carry on.
pub struct KinkWindows<'a> {
    scene: &'a Scene,
    windows: [(u64, F2Accumulator); 2],
    previous: Vec<KinkLine>,
    next_id: u32,
    eps: f64,
}

impl<'a> KinkWindows<'a> {
    /// Windows starting at strobes `m0` and `m0 + every`; a sample at t counts for a window once
    /// t + `eps` (τ) reaches its starting instant.
    pub fn new(scene: &'a Scene, m0: u64, every: u64, eps: f64) -> Self {
        Self {
            scene,
            windows: [(m0, Self::window(scene)), (m0 + every, Self::window(scene))],
            previous: Vec::new(),
            next_id: 0,
            eps,
        }
    }

    fn window(scene: &Scene) -> F2Accumulator {
        F2Accumulator::new(scene.lx, scene.ly, 1.0, 2.0, 1.0 / scene.period())
    }

    /// The detector's columns along x and y.
    pub fn bins(&self) -> (usize, usize) {
        (self.windows[0].1.nx, self.windows[0].1.ny)
    }

    /// One sample at `t` (τ): heights `z` at (x, y) (σ), grains or column centres.
    pub fn sample(&mut self, t: f64, x: &[f64], y: &[f64], z: &[f64]) {
        for (start, acc) in &mut self.windows {
            if strobe_time(self.scene, *start) <= t + self.eps {
                acc.add(t, x, y, z);
            }
        }
    }

    /// Strobe `m`: the kink lines of the window it completes, if it completes one.
    pub fn strobe(&mut self, m: u64) -> Option<&[KinkLine]> {
        let w = self.windows.iter().position(|(start, _)| m >= start + 2)?;
        let acc = std::mem::replace(&mut self.windows[w], (m, Self::window(self.scene))).1;
        self.previous = join_kinks(
            &acc,
            &acc.crossings(0.2),
            &self.previous,
            8.0,
            &mut self.next_id,
        );
        Some(&self.previous)
    }
}

/// kinks.csv rows (`frame,t_s,kink,y_m,x_m`, SI) of `lines` at strobe `frame`, time `t` (τ).
pub fn kink_rows(out: &mut String, scene: &Scene, frame: usize, t: f64, lines: &[KinkLine]) {
    let s = scene.scales;
    for k in lines {
        for (y, x) in &k.points {
            let _ = writeln!(
                out,
                "{frame},{},{},{},{}",
                s.time_to_si(t),
                k.id,
                s.length_to_si(*y),
                s.length_to_si(*x)
            );
        }
    }
}
