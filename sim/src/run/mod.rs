//! The production run of a prepared scene: the engine stepped period after period, with
//! series samples (at least 20 per T), strobes (every grain at a fixed drive phase), the sim's
//! own kink lines per strobe, and checkpoints, handed to an [`Observer`] that writes them.
//!
//! The run's clock is the drive's: strobes fall at t = (m + φ/2π) T. A sample is taken at the
//! first step at or after its instant (within one dt), so outputs never depend on how the run
//! was cut into pieces: a run resumed from a checkpoint is bit-identical to an uninterrupted one.
//!
//! Units: reduced inside ([`RunState`]); the observer receives reduced values and the scene's
//! [`crate::units::Scales`] to convert.

pub mod checkpoint;
pub mod wire;

use std::sync::atomic::{AtomicBool, Ordering};

use crate::dem::World;
use crate::observe::kinks::{F2Accumulator, KinkLine, join_kinks};
use crate::scene::{Scene, SceneError};
use checkpoint::{CheckpointError, MAGIC};
use wire::{Reader, Writer};

/// One row of `series.csv` (reduced units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeriesRow {
    /// Time (τ).
    pub t: f64,
    /// Plate height (σ).
    pub plate_z: f64,
    /// Layer centre of mass height (σ).
    pub com_z: f64,
    /// Kinetic energy (mgσ).
    pub kinetic_energy: f64,
    /// Largest overlap of the last force evaluation (σ).
    pub max_overlap: f64,
}

/// Where the runner stands: everything besides the world that a resume needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Progress {
    /// Time when production started (τ).
    pub t_start: f64,
    /// Time when production ends (τ).
    pub t_end: f64,
    /// Index of the next series sample.
    pub next_sample: u64,
    /// Index of the next strobe (m in t = (m + φ/2π) T).
    pub next_strobe: u64,
    /// Strobes written so far (the `frame` numbers).
    pub frames: u64,
    /// Checkpoints written so far.
    pub checkpoints: u64,
    /// The two overlapping 2T windows of the kink detector, with the strobe each started at.
    pub windows: [(u64, F2Accumulator); 2],
    /// The kink lines of the last strobe.
    pub kinks: Vec<KinkLine>,
    /// The next new kink id.
    pub next_kink_id: u32,
}

/// A run: the world and the runner's progress.
#[derive(Debug, Clone)]
pub struct RunState {
    /// The engine.
    pub world: World,
    /// The runner.
    pub progress: Progress,
}

/// What a run hands out. Errors stop the run.
pub trait Observer {
    /// The error type of the writer.
    type Error: From<SceneError>;
    /// One series sample.
    fn series(&mut self, row: &SeriesRow) -> Result<(), Self::Error>;
    /// One strobe: frame number, the world at the strobe instant.
    fn strobe(&mut self, frame: u64, world: &World) -> Result<(), Self::Error>;
    /// The kink lines seen over the 2T ending at strobe `frame` (time `t`, τ).
    fn kinks(&mut self, frame: u64, t: f64, lines: &[KinkLine]) -> Result<(), Self::Error>;
    /// A checkpoint's bytes (the observer adds its own state and writes it).
    fn checkpoint(&mut self, state_bytes: Vec<u8>) -> Result<(), Self::Error>;
    /// Progress: fraction done, and particle-steps since the last call.
    fn progress(&mut self, done: f64, particle_steps: u64);
}

/// How the run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ending {
    /// All cycles done.
    Finished,
    /// Stopped by the flag (a signal); a checkpoint was written first.
    Interrupted,
}

/// Strobe instant m (τ): (m + φ/2π) T, φ the scene's strobe phase.
pub fn strobe_time(scene: &Scene, m: u64) -> f64 {
    (m as f64
        + scene
            .file
            .output
            .strobe_phase_rad
            .rem_euclid(std::f64::consts::TAU)
            / std::f64::consts::TAU)
        * scene.period()
}

fn new_window(scene: &Scene) -> F2Accumulator {
    F2Accumulator::new(scene.lx, scene.ly, 1.0, 2.0, 1.0 / scene.period())
}

/// The index m of the first strobe of a run from `t_start` (τ): the first instant at or after
/// it, on a multiple of the strobe's period count.
pub fn first_strobe(scene: &Scene, t_start: f64) -> u64 {
    let every = u64::from(scene.file.output.strobe_every_periods.max(1));
    let mut m = (t_start / scene.period()).ceil().max(0.0) as u64;
    while strobe_time(scene, m) < t_start - 1e-12 {
        m += 1;
    }
    m.div_ceil(every) * every
}

impl RunState {
    /// Production from a prepared world: `cycles` periods T from now.
    pub fn start(scene: &Scene, world: World, cycles: f64) -> Self {
        let t_start = world.time;
        let period = scene.period();
        let every = u64::from(scene.file.output.strobe_every_periods);
        let m = first_strobe(scene, t_start);
        let progress = Progress {
            t_start,
            t_end: t_start + cycles * period,
            next_sample: 0,
            next_strobe: m,
            frames: 0,
            checkpoints: 0,
            windows: [
                (m, new_window(scene)),
                (m + every.max(1), new_window(scene)),
            ],
            kinks: Vec::new(),
            next_kink_id: 0,
        };
        Self { world, progress }
    }

    fn sample_time(&self, scene: &Scene, k: u64) -> f64 {
        self.progress.t_start
            + k as f64 * scene.period() / f64::from(scene.file.output.series_per_period)
    }

    /// Runs to the end (or until `stop` is raised), handing everything to `obs`.
    pub fn run<O: Observer>(
        &mut self,
        scene: &Scene,
        obs: &mut O,
        stop: &AtomicBool,
    ) -> Result<Ending, O::Error> {
        let period = scene.period();
        let every = u64::from(scene.file.output.strobe_every_periods);
        let ckpt_every = scene.file.output.checkpoint_every_cycles * period;
        let grains = self.world.particles().len() as u64;
        let total = (self.progress.t_end - self.progress.t_start).max(1e-300);
        let mut next_ckpt =
            self.progress.t_start + (self.progress.checkpoints + 1) as f64 * ckpt_every;
        let mut last_report = self.world.steps;
        loop {
            let t = self.world.time;
            let eps = 1e-9 * self.world.config.dt;
            // Everything due at this step, in a fixed order: sample, strobe (+ kinks), checkpoint.
            if self.sample_time(scene, self.progress.next_sample) <= t + eps {
                let row = self.sample();
                let (x, y, z) = self.columns();
                // Only windows that have started: the second one starts a strobe after the
                // first, and filling it from the start of production made it span 3T (its
                // kink line, the third strobe's, sat 4–16 σ off).
                for (start, acc) in &mut self.progress.windows {
                    if strobe_time(scene, *start) <= t + eps {
                        acc.add(t, &x, &y, &z);
                    }
                }
                obs.series(&row)?;
                self.progress.next_sample += 1;
            }
            if strobe_time(scene, self.progress.next_strobe) <= t + eps {
                let m = self.progress.next_strobe;
                obs.strobe(self.progress.frames, &self.world)?;
                // The window that started 2T ago is complete: its kinks belong to this strobe.
                if let Some(w) = self
                    .progress
                    .windows
                    .iter()
                    .position(|(start, _)| m >= start + 2)
                {
                    let acc =
                        std::mem::replace(&mut self.progress.windows[w], (m, new_window(scene))).1;
                    let lines = join_kinks(
                        &acc,
                        &acc.crossings(0.2),
                        &self.progress.kinks,
                        8.0,
                        &mut self.progress.next_kink_id,
                    );
                    obs.kinks(self.progress.frames, t, &lines)?;
                    self.progress.kinks = lines;
                }
                self.progress.frames += 1;
                self.progress.next_strobe += every;
            }
            if t >= self.progress.t_end - eps {
                // A last checkpoint, so that the finished state can be inspected or extended.
                self.progress.checkpoints += 1;
                obs.checkpoint(self.to_bytes(scene))?;
                return Ok(Ending::Finished);
            }
            if t >= next_ckpt - eps || stop.load(Ordering::Relaxed) {
                self.progress.checkpoints += 1;
                next_ckpt =
                    self.progress.t_start + (self.progress.checkpoints + 1) as f64 * ckpt_every;
                obs.checkpoint(self.to_bytes(scene))?;
                if stop.load(Ordering::Relaxed) {
                    return Ok(Ending::Interrupted);
                }
            }
            // Up to the step before the next event, in one call (the engine runs such a
            // stretch as one parallel region); the last steps before it one at a time, so that
            // every event still fires at the first step at or after its time.
            let next_event = [
                self.sample_time(scene, self.progress.next_sample),
                strobe_time(scene, self.progress.next_strobe),
                next_ckpt,
                self.progress.t_end,
            ]
            .into_iter()
            .fold(f64::INFINITY, f64::min);
            let dt = self.world.config.dt;
            let stretch = ((next_event - self.world.time) / dt).floor() - 2.0;
            let stretch = if stretch >= 2.0 {
                stretch.min(1e6) as u64
            } else {
                1
            };
            self.world.run_steps(stretch).map_err(SceneError::from)?;
            if self.world.steps - last_report >= 2000 {
                obs.progress(
                    (self.world.time - self.progress.t_start) / total,
                    (self.world.steps - last_report) * grains,
                );
                last_report = self.world.steps;
            }
        }
    }

    fn columns(&self) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let p = self.world.particles();
        (
            p.pos.iter().map(|v| v.x).collect(),
            p.pos.iter().map(|v| v.y).collect(),
            p.pos.iter().map(|v| v.z).collect(),
        )
    }

    fn sample(&self) -> SeriesRow {
        let p = self.world.particles();
        SeriesRow {
            t: self.world.time,
            plate_z: self.world.plate_now.map_or(0.0, |(z, _)| z),
            com_z: p.com_z(),
            kinetic_energy: p.kinetic_energy(),
            max_overlap: self.world.overlap_now.overlap,
        }
    }

    /// Whether the run has reached its end (what [`RunState::run`] stops at).
    pub fn finished(&self) -> bool {
        self.world.time >= self.progress.t_end - 1e-9 * self.world.config.dt
    }

    /// The run's checkpoint bytes (header with the scene's digest, world, progress).
    pub fn to_bytes(&self, scene: &Scene) -> Vec<u8> {
        let mut w = Writer::default();
        w.str(MAGIC);
        w.u64(scene_digest(scene));
        checkpoint::write_world(&mut w, &self.world);
        let p = &self.progress;
        for v in [p.t_start, p.t_end] {
            w.f64(v);
        }
        for v in [
            p.next_sample,
            p.next_strobe,
            p.frames,
            p.checkpoints,
            u64::from(p.next_kink_id),
        ] {
            w.u64(v);
        }
        for (start, acc) in &p.windows {
            w.u64(*start);
            let (re, im, n) = acc.raw();
            w.f64s(re);
            w.f64s(im);
            w.u64(n as u64);
        }
        w.u64(p.kinks.len() as u64);
        for k in &p.kinks {
            w.u64(u64::from(k.id));
            w.f64s(
                &k.points
                    .iter()
                    .flat_map(|(y, x)| [*y, *x])
                    .collect::<Vec<_>>(),
            );
        }
        w.bytes
    }

    /// Restores a run of `scene` from checkpoint bytes. `build` makes a world of the scene from
    /// the checkpoint's grains (e.g. [`crate::scene::prepare::driven`]); its static parts are
    /// kept and every dynamic field is overwritten from the checkpoint.
    pub fn from_bytes<B>(scene: &Scene, build: B, bytes: &[u8]) -> Result<Self, CheckpointError>
    where
        B: FnOnce(crate::dem::Particles, f64) -> Result<World, SceneError>,
    {
        let c = CheckpointError::Corrupt;
        let mut r = Reader::new(bytes);
        if r.str().as_deref() != Some(MAGIC) {
            return Err(c("header"));
        }
        let found = r.u64().ok_or(c("digest"))?;
        let expected = scene_digest(scene);
        if found != expected {
            return Err(CheckpointError::Mismatch { found, expected });
        }
        let grains = checkpoint::read_particles(&mut r)?;
        let mut world = build(grains.2.clone(), grains.0)
            .map_err(|e| CheckpointError::Rebuild(e.to_string()))?;
        checkpoint::read_world(&mut r, &mut world, grains)?;
        let t_start = r.f64().ok_or(c("progress"))?;
        let t_end = r.f64().ok_or(c("progress"))?;
        let mut u = || r.u64().ok_or(c("progress"));
        let (next_sample, next_strobe, frames, checkpoints, next_kink_id) =
            (u()?, u()?, u()?, u()?, u()? as u32);
        let mut windows = [(0, new_window(scene)), (0, new_window(scene))];
        for (start, acc) in &mut windows {
            *start = r.u64().ok_or(c("windows"))?;
            let re = r.f64s().ok_or(c("windows"))?;
            let im = r.f64s().ok_or(c("windows"))?;
            let n = r.u64().ok_or(c("windows"))? as usize;
            acc.set_raw(re, im, n).ok_or(c("windows"))?;
        }
        let nk = r.u64().ok_or(c("kinks"))? as usize;
        let mut kinks = Vec::new();
        for _ in 0..nk.min(1024) {
            let id = r.u64().ok_or(c("kinks"))? as u32;
            let flat = r.f64s().ok_or(c("kinks"))?;
            kinks.push(KinkLine {
                id,
                points: flat.chunks(2).map(|p| (p[0], p[1])).collect(),
            });
        }
        if r.remaining() != 0 {
            return Err(c("trailing bytes"));
        }
        Ok(Self {
            world,
            progress: Progress {
                t_start,
                t_end,
                next_sample,
                next_strobe,
                frames,
                checkpoints,
                windows,
                kinks,
                next_kink_id,
            },
        })
    }
}

/// A digest of the resolved scene (FNV-1a of its TOML), tying a checkpoint to its scene.
pub fn scene_digest(scene: &Scene) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in scene.file.to_toml().bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

#[cfg(test)]
mod tests;
