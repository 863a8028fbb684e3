//! Many half-list steps in one parallel region: each thread owns a fixed set of grain blocks
//! for the whole region and the stages are separated by spin barriers, as an OpenMP
//! `parallel` around the time loop. Used by [`World::run_steps`] with more than one thread.
//!
//! Why: a rayon region per stage (two per step) paid for waking the other worker every time.
//! On the 2-core test machine a woken worker starts tens of µs late (a 2-task `par_iter` of
//! 2 × 69 µs of arithmetic took 110 µs), against 50–400 µs of work per stage: the second
//! thread gained 1.3–1.55× where two independent single-thread processes gained 1.9×.
//!
//! Determinism: which thread computes a grain never changes how: each row's pair sums and
//! each grain's gather run in entry order inside one thread, exactly the kernels of
//! [`World::step`]; the reductions across threads (largest overlap, first non-finite value,
//! displacements since the build) are order-independent with ties to the lower index. So a region
//! gives the bits of the same number of [`World::step`] calls (tested).
//!
//! The one `unsafe` of the workspace (lint `unsafe_code = "deny"` elsewhere) is
//! [`PhaseShared`]: the bodies are read by every thread in the pair phase and written by their
//! owners in the gather phase, with a barrier between. Safe alternatives were measured or
//! weighed: relaxed-atomic bodies cost 25 % of the single-thread speed on `bench-layer`
//! (21.8 vs 28.9 M particle-steps/s), and per-block locks put an extra indirection in the pair
//! kernel's innermost load.
//!
//! Each thread takes one contiguous range of rows in the pair phase and one contiguous range of
//! grains in the gather phase ([`cuts`]), sized by its share of the list entries and of the
//! grains. The shares start equal and are learned ([`Balance`]): after each region every
//! thread's share is moved halfway towards what its busy time says it can do. With equal
//! shares, over 0.2 cycles of `paper-fig2` the other thread waited 0.14 s longer for the one
//! of the lower layers (more contacts) after the pair phase, and that one 0.07 s longer after
//! the gather: 12 % of the 1.5 s. Contiguous ranges, not interleaved
//! blocks: a body written by one core and read by the other costs a cache-line transfer, and
//! with contiguous ranges only the layer at a cut is read across (interleaved 128-grain blocks
//! and slabs in x both ran slower, 32–39 vs 44 M particle-steps/s on `paper-fig2`).

#![allow(unsafe_code)]

use std::marker::PhantomData;
use std::ops::Range;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use super::{StageTimes, World, guards, plate_stage};
use crate::dem::DemError;
use crate::dem::forces::{ListView, MaxOverlap, max_overlap, pair_rows};
use crate::dem::gather::{Closing, GatherChunk, gather_chunk};
use crate::dem::integrate::{NonFiniteAt, first_of};
use crate::dem::neighbor::{Moved, skin_exceeded};

/// The fewest grains for which a region is worth its barriers (below, [`World::step`]).
pub const MIN_GRAINS: usize = 512;

/// A per-grain array shared by the threads of a region in two kinds of phase, each element
/// touched by one thread at a time: the bodies are read by every thread in the pair phase and
/// written by their gather owners in the gather phase; the force and torque arrays are written
/// by the row owners in the pair phase (the row sums) and by the gather owners in the gather
/// phase. The barriers between phases (release/acquire) order the accesses.
struct PhaseShared<'a, T> {
    ptr: *mut T,
    len: usize,
    _life: PhantomData<&'a mut [T]>,
}

// SAFETY: the pointer comes from a `&'a mut [T]` held for the region; all access goes through
// `all` and `own`, whose contracts (within a phase, no element is written by one thread and
// touched by another; phases separated by barriers with release/acquire ordering) rule out a
// data race.
unsafe impl<T: Send> Sync for PhaseShared<'_, T> {}
unsafe impl<T: Send> Send for PhaseShared<'_, T> {}

impl<'a, T> PhaseShared<'a, T> {
    fn new(b: &'a mut [T]) -> Self {
        Self {
            ptr: b.as_mut_ptr(),
            len: b.len(),
            _life: PhantomData,
        }
    }

    /// Every element, to read.
    ///
    /// # Safety
    /// Only in a phase in which no thread writes any element; must not outlive the phase.
    unsafe fn all(&self) -> &[T] {
        // SAFETY: per the contract, nothing writes the elements while this lives.
        unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
    }

    /// The elements `r`, to read and write.
    ///
    /// # Safety
    /// Only for a range that no other thread touches in this phase; must not outlive it.
    #[allow(clippy::mut_from_ref)]
    unsafe fn own(&self, r: Range<usize>) -> &mut [T] {
        assert!(r.start <= r.end && r.end <= self.len);
        // SAFETY: in bounds (checked); per the contract no other reference to these elements
        // exists during the phase.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(r.start), r.len()) }
    }
}

/// A reusable barrier that spins (then yields) instead of sleeping: the threads of a region
/// arrive within microseconds of each other, far below a futex wake-up.
struct SpinBarrier {
    arrived: AtomicUsize,
    generation: AtomicUsize,
    threads: usize,
}

impl SpinBarrier {
    fn new(threads: usize) -> Self {
        Self {
            arrived: AtomicUsize::new(0),
            generation: AtomicUsize::new(0),
            threads,
        }
    }

    fn wait(&self) {
        let generation = self.generation.load(Ordering::Acquire);
        if self.arrived.fetch_add(1, Ordering::AcqRel) + 1 == self.threads {
            self.arrived.store(0, Ordering::Relaxed);
            self.generation.fetch_add(1, Ordering::Release);
            return;
        }
        let mut spins = 0u32;
        while self.generation.load(Ordering::Acquire) == generation {
            if spins < 1 << 14 {
                std::hint::spin_loop();
                spins += 1;
            } else {
                std::thread::yield_now();
            }
        }
    }
}

/// What one thread found in one step.
#[derive(Debug, Clone, Copy, Default)]
struct Found {
    pair: MaxOverlap,
    wall: MaxOverlap,
    bad: Option<NonFiniteAt>,
    disp: Moved,
}

impl Found {
    fn merge(self, o: Found) -> Found {
        Found {
            pair: max_overlap(self.pair, o.pair),
            wall: max_overlap(self.wall, o.wall),
            bad: first_of(self.bad, o.bad),
            disp: self.disp.merge(o.disp),
        }
    }
}

/// Per thread, the share of the pair phase's list entries and of the gather phase's grains it
/// takes in the next region. Learned from busy times, so it varies from run to run; the results
/// do not (which thread computes a row or a grain never changes how).
#[derive(Debug, Clone, Default)]
pub(super) struct Balance {
    pair: Vec<f64>,
    gather: Vec<f64>,
}

/// Regions shorter than this many steps teach [`Balance`] nothing (their times are noise).
const LEARN_STEPS: u64 = 16;

impl Balance {
    /// The shares for `threads` threads (equal after a change of thread count).
    fn shares(&mut self, threads: usize) -> (&[f64], &[f64]) {
        if self.pair.len() != threads {
            self.pair = vec![1.0 / threads as f64; threads];
            self.gather = self.pair.clone();
        }
        (&self.pair, &self.gather)
    }

    /// Moves each share halfway towards the one that would have made every thread as busy as
    /// the others, given its busy seconds in each phase.
    fn learn(&mut self, busy: &[(f64, f64)]) {
        fn towards(share: &mut [f64], busy: impl Iterator<Item = f64>) {
            let rate: Vec<f64> = share.iter().zip(busy).map(|(s, b)| s / b).collect();
            let total: f64 = rate.iter().sum();
            if !rate.iter().all(|r| r.is_finite() && *r > 0.0) || !total.is_finite() {
                return;
            }
            let n = share.len() as f64;
            for (s, r) in share.iter_mut().zip(&rate) {
                // Halfway, and never below a fifth of an equal share.
                *s = (0.5 * (*s + r / total)).max(0.2 / n);
            }
            let sum: f64 = share.iter().sum();
            share.iter_mut().for_each(|s| *s /= sum);
        }
        if busy.len() == self.pair.len() {
            towards(&mut self.pair, busy.iter().map(|b| b.0));
            towards(&mut self.gather, busy.iter().map(|b| b.1));
        }
    }
}

/// Steps of a probe region: the width not in use is measured on this many steps only, so a
/// probe of all threads on a busy machine (where a descheduled thread stalls the others at
/// every barrier) costs little.
const PROBE_STEPS: u64 = 48;
/// Regions between probes: from this many after a probe that changed the width ...
const PROBE_EVERY_MIN: u32 = 8;
/// ... doubling after each probe that confirmed it, up to this many.
const PROBE_EVERY_MAX: u32 = 128;

/// How much faster the width not in use must have measured to be taken: a margin against
/// the noise of single regions (a region that met an interrupt, a short one), far below the
/// gains it decides between (1.7x for the pool on two idle cores, several x for one thread
/// when another process holds a core).
const SWITCH_MARGIN: f64 = 1.25;
/// Steps at which a region's rate weighs as much as everything measured before it.
const RATE_MEMORY_STEPS: f64 = 256.0;

/// Which width the next region runs at: one thread or the whole pool. A region's result does
/// not depend on it (tested), so the choice is free to follow the machine: the measured
/// grain-steps per second of each width (a running average weighted by region length) decide,
/// with a margin ([`SWITCH_MARGIN`]), and the width not in use is probed now and then on a
/// short region. On an idle machine the pool wins and stays (a 48-step probe of one thread
/// every 128 regions costs well under 1 %); when another process takes a core, the spin
/// barriers make the pool slower than one thread (6.6x on two cores with one busy process,
/// before this), one thread wins, and the pool is probed again so that it is taken back when
/// the machine is free.
#[derive(Debug, Clone)]
pub struct Width {
    /// A width fixed by the user (0: one thread, 1: the pool), or `None` to measure.
    pub fixed: Option<usize>,
    /// Grain-steps per second of [one thread, the pool], if measured.
    rate: [Option<f64>; 2],
    /// The width in use (0: one thread, 1: the pool).
    current: usize,
    /// Regions since the last probe.
    since_probe: u32,
    /// Regions between probes now.
    probe_every: u32,
    /// The width of the region in flight, and whether it is a probe.
    pending: Option<(usize, bool)>,
    /// Regions run at each width (for reports and tests).
    pub regions: [u64; 2],
}

impl Default for Width {
    fn default() -> Self {
        Self {
            fixed: None,
            rate: [None, None],
            current: 1,
            since_probe: 0,
            probe_every: PROBE_EVERY_MIN,
            pending: None,
            regions: [0, 0],
        }
    }
}

impl Width {
    /// The width to use after a measurement: the other one only if it measured faster by the
    /// margin.
    fn decide(&mut self) {
        let (c, o) = (self.current, 1 - self.current);
        if let (Some(rc), Some(ro)) = (self.rate[c], self.rate[o])
            && ro > SWITCH_MARGIN * rc
        {
            self.current = o;
        }
    }

    /// Whether one thread is the width in use (for the steps outside regions too).
    pub fn one_thread(&self) -> bool {
        self.fixed.unwrap_or(self.current) == 0
    }

    /// The next region's threads (1 or `pool`) and its most steps, given `left` steps to go.
    pub fn choose(&mut self, pool: usize, left: u64) -> (usize, u64) {
        let (width, probe) = match self.rate {
            _ if self.fixed.is_some() => (self.fixed.unwrap_or(1), false),
            // Nothing measured yet: short regions first, the pool's (twice: its first wakes
            // its threads and is not counted), then one thread's. Full-length regions on the
            // pool before one thread was measured cost a busy machine dearly: 9 regions of
            // up to 580 steps, each barrier stalled by a descheduled thread, made a 6-cycle
            // `bench-layer` run beside one busy process 0.80-0.87x of one thread's speed.
            [_, None] => (1, true),
            [None, Some(_)] => (0, true),
            _ if self.since_probe >= self.probe_every => (1 - self.current, true),
            _ => (self.current, false),
        };
        self.pending = Some((width, probe));
        let threads = if width == 0 { 1 } else { pool };
        (threads, if probe { left.min(PROBE_STEPS) } else { left })
    }

    /// Records the region just run: `steps` steps of `grains` grains in `seconds`.
    pub fn record(&mut self, steps: u64, grains: usize, seconds: f64) {
        let Some((width, probe)) = self.pending.take() else {
            return;
        };
        self.regions[width] += 1;
        let grain_steps = steps as f64 * grains as f64;
        if !(seconds > 0.0 && grain_steps > 0.0) {
            return;
        }
        // The pool's first region pays for waking its threads and runs on equal shares before
        // [`Balance`] has learned any: it measures nothing about the machine.
        if width == 1 && self.regions[1] == 1 {
            return;
        }
        let before = self.current;
        let r = grain_steps / seconds;
        // A long region weighs more than a short one; a probe's width was last measured long
        // ago, under another load, so its figure replaces the old one.
        let w = steps as f64 / (steps as f64 + RATE_MEMORY_STEPS);
        self.rate[width] = Some(match self.rate[width] {
            Some(old) if !probe => old + w * (r - old),
            _ => r,
        });
        self.decide();
        if probe {
            self.since_probe = 0;
            self.probe_every = if self.current != before {
                PROBE_EVERY_MIN
            } else {
                (2 * self.probe_every).min(PROBE_EVERY_MAX)
            };
        } else {
            self.since_probe += 1;
        }
    }
}

/// How a region ended, as thread 0 saw it (every thread sees the same).
#[derive(Debug, Clone, Copy)]
struct RegionEnd {
    steps: u64,
    time: f64,
    plate_now: Option<(f64, f64)>,
    last: Found,
    overlap_max: f64,
    /// This thread's stage times (plate, pairs, gather_walls), steps included.
    times: StageTimes,
}

impl World {
    /// Runs up to `max_steps` steps as one parallel region on the current rayon pool; stops
    /// early after a step whose displacements call for a neighbour rebuild (the next
    /// [`World::step`] does it) or that failed a guard. Needs the look-ahead; returns the steps
    /// run.
    pub(super) fn run_region(&mut self, max_steps: u64, threads: usize) -> Result<u64, DemError> {
        // One thread, or the whole pool (the tasks are cut for every pool thread).
        let threads = if threads <= 1 {
            1
        } else {
            rayon::current_num_threads()
        };
        let dt = self.config.dt;
        let n = self.particles.len();
        let limit = self.config.overlap_limit;
        let (time0, overlap_max0, steps0) = (self.time, self.overlap_max, self.steps);
        let (plate, config) = (&self.plate, self.config);
        let (coeffs, table) = (&self.coeffs, &self.table);
        let p = &mut self.particles;
        let species = &p.species[..];
        let (builds, skin) = (self.neighbors.builds, self.neighbors.skin);
        let (view, mut h, mut a) = ListView::split(&mut self.neighbors);
        let (t_start, pos_at_build) = (view.t_start, view.pos_at_build);
        let bodies = PhaseShared::new(&mut self.bodies[..]);
        let force = PhaseShared::new(&mut p.force[..]);
        let torque = PhaseShared::new(&mut p.torque[..]);
        let partner = &self.partner;
        let (rows, grains) = if threads == 1 {
            cuts(view.start, &[1.0], &[1.0])
        } else {
            let (pair, gather) = self.balance.shares(threads);
            cuts(view.start, pair, gather)
        };
        // Each thread's own slices: its rows' histories and live flags, its grains' walls and
        // state arrays.
        let mut tasks = Vec::with_capacity(threads);
        {
            let (mut wh, mut wa) = (&mut self.wall_hist[..], &mut self.wall_active[..]);
            let (mut x, mut v, mut w) = (&mut p.pos[..], &mut p.vel[..], &mut p.omega[..]);
            macro_rules! cut {
                ($s:ident, $k:expr) => {{
                    let (head, tail) = std::mem::take(&mut $s).split_at_mut($k);
                    $s = tail;
                    head
                }};
            }
            for k in 0..threads {
                let (r, g) = (rows[k].clone(), grains[k].clone());
                let entries = (view.start[r.end] - view.start[r.start]) as usize;
                let len = g.len();
                let own = (cut!(h, entries), cut!(a, entries));
                let state = (cut!(wh, len), cut!(wa, len), cut!(x, len), cut!(v, len));
                tasks.push(Mutex::new(Some((r, g, own, state, cut!(w, len)))));
            }
        }
        let barrier = SpinBarrier::new(threads);
        // Each step's findings, double-buffered by step parity so that a thread can publish
        // step s + 1 while another still reads step s.
        let found: [Vec<Mutex<Found>>; 2] =
            std::array::from_fn(|_| (0..threads).map(|_| Mutex::new(Found::default())).collect());
        let body = |k: usize| {
            let (r, g, (hist, active), (wh, wa, x, v), w) = tasks[k]
                .lock()
                .expect("only this thread locks its task")
                .take()
                .expect("each task runs once");
            let (mut time, mut overlap_max) = (time0, overlap_max0);
            let mut times = StageTimes::default();
            // This thread's busy seconds in the pair and the gather phases (waits excluded).
            let mut busy = (0.0, 0.0);
            let mut end = None;
            for s in 0..max_steps {
                let t0 = Instant::now();
                let plate_now;
                (time, plate_now) = plate_stage(plate, time, dt);
                let env = config.env(coeffs, table, plate_now);
                let t1 = Instant::now();
                let mut mine = Found::default();
                {
                    // SAFETY: the pair phase: nobody writes a body (the gather phase's own
                    // ranges ended at the last barrier), and this thread alone writes the row
                    // sums of its rows. The references end with this block.
                    let (all, rf, rn) =
                        unsafe { (bodies.all(), force.own(r.clone()), torque.own(r.clone())) };
                    mine.pair = pair_rows(
                        r.start,
                        (&mut *hist, &mut *active),
                        (rf, rn),
                        (all, species),
                        &view,
                        &env,
                        partner,
                    );
                }
                busy.0 += t1.elapsed().as_secs_f64();
                barrier.wait();
                let t2 = Instant::now();
                let closing = Closing::KickDrift {
                    dt,
                    pos_at_build,
                    copies: s + 1 == max_steps,
                };
                let have_build = pos_at_build.len() == n;
                {
                    // SAFETY: the gather phase: the pair phase's references ended before the
                    // barrier, and the grain range is this thread's own.
                    let (bs, f, tq) = unsafe {
                        (
                            bodies.own(g.clone()),
                            force.own(g.clone()),
                            torque.own(g.clone()),
                        )
                    };
                    let (m, bad, top) = gather_chunk(
                        g.start,
                        (&species[g.start..], &t_start[g.start..]),
                        (&env, partner, closing, have_build),
                        GatherChunk {
                            f,
                            tq,
                            wh: &mut *wh,
                            wa: &mut *wa,
                            x: &mut *x,
                            v: &mut *v,
                            w: &mut *w,
                            bs,
                        },
                    );
                    mine.wall = m;
                    mine.bad = bad;
                    mine.disp = top;
                }
                if !have_build {
                    mine.disp = Moved::UNKNOWN;
                }
                let slot = &found[(s % 2) as usize];
                *slot[k].lock().expect("no thread panics holding a slot") = mine;
                busy.1 += t2.elapsed().as_secs_f64();
                barrier.wait();
                let all = slot
                    .iter()
                    .map(|m| *m.lock().expect("no thread panics holding a slot"))
                    .fold(Found::default(), Found::merge);
                let t3 = Instant::now();
                times += StageTimes {
                    plate: (t1 - t0).as_secs_f64(),
                    pairs: (t2 - t1).as_secs_f64(),
                    gather_walls: (t3 - t2).as_secs_f64(),
                    steps: 1,
                    ..StageTimes::default()
                };
                let m = max_overlap(all.pair, all.wall);
                overlap_max = overlap_max.max(m.overlap);
                let stop = guards(steps0 + s + 1, all.bad, m, limit).is_err()
                    || skin_exceeded((builds, skin), &all.disp);
                if stop || s + 1 == max_steps {
                    end = Some(RegionEnd {
                        steps: s + 1,
                        time,
                        plate_now,
                        last: all,
                        overlap_max,
                        times,
                    });
                    break;
                }
            }
            (end, busy)
        };
        // One thread: the same body on this thread, no other woken (the narrow width that
        // [`Width`] picks when the machine is busy).
        let ends = if threads == 1 {
            vec![body(0)]
        } else {
            rayon::broadcast(|ctx| body(ctx.index()))
        };
        let end = ends
            .first()
            .and_then(|e| e.0)
            .expect("a region runs at least one step");
        if end.steps >= LEARN_STEPS && threads > 1 {
            let busy: Vec<(f64, f64)> = ends.iter().map(|e| e.1).collect();
            self.balance.learn(&busy);
        }
        self.steps += end.steps;
        self.time = end.time;
        self.plate_now = end.plate_now;
        self.overlap_now = max_overlap(end.last.pair, end.last.wall);
        self.overlap_max = end.overlap_max;
        debug_assert_eq!(end.times.steps, end.steps);
        self.timings += end.times;
        self.lookahead = Some(super::Lookahead {
            dt,
            disp: end.last.disp,
        });
        let result = self.guard(end.last.bad);
        if result.is_err() {
            self.lookahead = None;
        }
        result.map(|()| end.steps)
    }
}

/// The threads' ranges: rows cut at the shares `pair` of the list entries (`start` holds the
/// row offsets), grains at the shares `gather` of the grains; contiguous, in thread order,
/// covering everything.
fn cuts(start: &[u32], pair: &[f64], gather: &[f64]) -> (Vec<Range<usize>>, Vec<Range<usize>>) {
    let n = start.len() - 1;
    let entries = start[n] as f64;
    let bounds = |shares: &[f64], at: &dyn Fn(f64) -> usize| -> Vec<Range<usize>> {
        let mut cum = 0.0;
        let mut lo = 0;
        let threads = shares.len();
        (0..threads)
            .map(|k| {
                cum += shares[k];
                let hi = if k + 1 == threads {
                    n
                } else {
                    at(cum).clamp(lo, n)
                };
                let r = lo..hi;
                lo = hi;
                r
            })
            .collect()
    };
    let row_at = |f: f64| start.partition_point(|&e| (e as f64) < entries * f).min(n);
    let grain_at = |f: f64| (n as f64 * f) as usize;
    (bounds(pair, &row_at), bounds(gather, &grain_at))
}

#[cfg(test)]
mod tests {
    use super::Width;

    /// Runs `regions` regions of the policy on a machine where one thread does `one` and the
    /// pool `pool` grain-steps per second; returns the regions at each width.
    fn drive(w: &mut Width, regions: usize, one: f64, pool: f64) -> [u64; 2] {
        let before = w.regions;
        for _ in 0..regions {
            let (threads, steps) = w.choose(2, 1000);
            let rate = if threads == 1 { one } else { pool };
            w.record(steps, 1000, steps as f64 * 1000.0 / rate);
        }
        [w.regions[0] - before[0], w.regions[1] - before[1]]
    }

    #[test]
    fn width_is_not_thrown_off_the_pool_by_single_slow_regions() {
        // Idle, but every 7th pool region meets a hiccup (an interrupt, a page fault storm)
        // and runs at an eighth of its speed: the pool must keep nearly every region.
        let mut w = Width::default();
        let mut k = 0u64;
        for _ in 0..1000 {
            let (threads, steps) = w.choose(2, 300);
            k += 1;
            let rate = match threads {
                1 => 1.0e7,
                _ if k % 7 == 0 => 0.2e7,
                _ => 1.7e7,
            };
            w.record(steps, 1000, steps as f64 * 1000.0 / rate);
        }
        assert!(w.regions[0] <= 25, "{:?}", w.regions);
    }

    #[test]
    fn width_keeps_the_pool_when_idle_takes_one_thread_when_busy_and_returns() {
        let mut w = Width::default();
        // Idle two cores: the pool (1.8x) wins; one thread only in probes, ever rarer.
        let idle = drive(&mut w, 1000, 1.0e7, 1.8e7);
        assert!(idle[0] <= 20 && idle[1] >= 980, "{idle:?}");
        // Another process takes a core: the pool stalls at its barriers (6.6x slower).
        let busy = drive(&mut w, 1000, 1.0e7, 0.15e7);
        assert!(busy[1] <= 20, "{busy:?}");
        // Free again: the pool is taken back within a few probes.
        let back = drive(&mut w, 300, 1.0e7, 1.8e7);
        assert!(back[1] >= 300 - 70, "{back:?}");
    }

    #[test]
    fn width_on_a_machine_busy_from_the_start_measures_both_on_short_regions_first() {
        // Before one thread has been measured, the pool runs short regions only: on a busy
        // machine its stalled barriers then cost two short regions, not eight long ones.
        let mut w = Width::default();
        let mut pool_steps = 0;
        for k in 0..3 {
            let (threads, steps) = w.choose(2, 1000);
            assert_eq!(steps, PROBE_STEPS, "region {k}");
            assert_eq!(threads, if k < 2 { 2 } else { 1 }, "region {k}");
            let rate = if threads == 1 { 1.0e7 } else { 0.15e7 };
            if threads == 2 {
                pool_steps += steps;
            }
            w.record(steps, 1000, steps as f64 * 1000.0 / rate);
        }
        assert_eq!(pool_steps, 2 * PROBE_STEPS);
        // One thread now, at full length.
        assert_eq!(w.choose(2, 1000), (1, 1000));
    }

    use super::*;

    #[test]
    fn cuts_cover_every_row_and_grain_in_order_for_any_shares() {
        // 10 rows with 0..9 entries each (45 in all).
        let mut start = vec![0u32];
        for k in 0..10 {
            start.push(start[k] + k as u32);
        }
        for shares in [
            vec![1.0],
            vec![0.5, 0.5],
            vec![0.2, 0.3, 0.5],
            vec![0.9, 0.05, 0.05],
        ] {
            let (rows, grains) = cuts(&start, &shares, &shares);
            for r in [&rows, &grains] {
                assert_eq!(r.len(), shares.len());
                assert_eq!(r[0].start, 0);
                assert_eq!(r[r.len() - 1].end, 10);
                assert!(r.windows(2).all(|w| w[0].end == w[1].start), "{r:?}");
            }
        }
        // Equal shares of 45 entries: the cut is at the first row that starts at or past 22.5
        // entries (row 7 starts at 21, row 8 at 28).
        let (rows, grains) = cuts(&start, &[0.5, 0.5], &[0.5, 0.5]);
        assert_eq!(rows, vec![0..8, 8..10]);
        assert_eq!(grains, vec![0..5, 5..10]);
    }

    #[test]
    fn skewed_shares_give_the_same_bits() {
        // A 576-grain layer, 600 steps one at a time on 1 thread, against regions on 2 threads
        // that start from lopsided shares (the learning then moves them): the same bits.
        let scene = crate::scene::layer::LayerScene {
            lx: 24.0,
            ly: 6.0,
            depth: 4.0,
            ..crate::scene::layer::builtin("bench-mini").unwrap()
        };
        let world = || {
            scene
                .driven_world(
                    scene.pack_compressed(0.0),
                    crate::dem::ForceScheme::HalfList,
                )
                .unwrap()
        };
        let mut one = world();
        for _ in 0..600 {
            one.step().unwrap();
        }
        for (pair, gather) in [([0.9, 0.1], [0.1, 0.9]), ([0.15, 0.85], [0.8, 0.2])] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(2)
                .build()
                .unwrap();
            let two = pool.install(|| {
                let mut w = world();
                w.balance = Balance {
                    pair: pair.to_vec(),
                    gather: gather.to_vec(),
                };
                w.run_steps(600).unwrap();
                w
            });
            assert_eq!(two.digest(), one.digest(), "shares {pair:?} {gather:?}");
        }
    }

    #[test]
    fn balance_moves_work_to_the_thread_that_finishes_first() {
        let mut b = Balance::default();
        assert_eq!(b.shares(2), (&[0.5, 0.5][..], &[0.5, 0.5][..]));
        // Busy in proportion to the shares: already balanced, nothing moves.
        b.learn(&[(1.0, 2.0), (1.0, 2.0)]);
        assert_eq!(b.pair, vec![0.5, 0.5]);
        // Thread 0 took 3 s for the pair phase, thread 1 1 s: the balanced shares would be
        // 1/4 and 3/4, and the shares go halfway there.
        b.learn(&[(3.0, 2.0), (1.0, 2.0)]);
        assert!((b.pair[0] - 0.375).abs() < 1e-12, "{:?}", b.pair);
        assert!((b.pair[1] - 0.625).abs() < 1e-12);
        assert_eq!(b.gather, vec![0.5, 0.5]);
        // A zero or non-finite time teaches nothing; another thread count starts equal again.
        b.learn(&[(0.0, 1.0), (1.0, 1.0)]);
        assert!((b.pair[0] - 0.375).abs() < 1e-12);
        assert_eq!(b.shares(3).0, &[1.0 / 3.0; 3][..]);
    }
}
