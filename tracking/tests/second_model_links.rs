//! Trajectories on the second frame model (`support/model.rs`, issue 20): 30 frames of each
//! case, grains moving up to 1.5 px a frame, located with the diameter only (automatic
//! minmass) and linked with the library's defaults (search range d/2, memory 3, velocity
//! predictor). Target: ≤ 1.1 trajectories a true grain. The model's grains move on straight
//! lines through each other, which a layer's grains cannot; two disks passing through each
//! other may swap ids in any tracker, so the target is held over the grains that never come
//! within 1.2 d of another (and over the rafts, which move as one), and the count over all
//! grains is printed beside it, and both again after gap closing over 10 frames (which only
//! joins). Measured (2026-12-24): 1.000 a grain in every case over those; over all grains
//! sparse 1.083, noisy 1.083, rafts 1.000, glass 1.417, 16-bit 1.250; with gap closing 1.083,
//! 1.056, 1.000, 1.361, 1.222.
//! `--nocapture` prints the table.

mod support;

use kinkseg_tracking::TrackConfig;
use kinkseg_tracking::link::Linker;
use kinkseg_tracking::link::gaps::{GapParams, close_gaps};
use kinkseg_tracking::locate::estimate::choose_minmass;
use kinkseg_tracking::locate::{LocateParams, RefineMethod, locate};
use support::model::Model;

/// Trajectories a true grain, over all grains and over those that never come within 1.2 d of
/// another (the model's grains pass through each other, which a layer's do not, and a crossing
/// may swap two ids); the counts of grains in each: for the linker's ids, then for those ids
/// joined across gaps of up to `gap_close` frames ([`close_gaps`]).
type PerGrain = ((f64, usize), (f64, usize));
/// A located feature: slot, y, x, the linker's id, and the true grain it lies on.
type Row = (usize, f64, f64, usize, Option<usize>);
fn trajectories(m: &Model, frames: usize, gap_close: usize) -> (PerGrain, PerGrain) {
    let truth = m.render(frames);
    let n = truth
        .iter()
        .flat_map(|tr| tr.ids.iter())
        .max()
        .map_or(0, |&k| k + 1);
    let mut crossing = vec![false; n];
    for tr in &truth {
        for (a, &ga) in tr.grains.iter().zip(&tr.ids) {
            if tr
                .grains
                .iter()
                .zip(&tr.ids)
                .any(|(b, &gb)| gb != ga && (a.0 - b.0).hypot(a.1 - b.1) < 1.2 * m.diameter)
            {
                crossing[ga] = true;
            }
        }
    }
    let mut p = LocateParams::granular(m.diameter, 0.0, true, RefineMethod::Fit);
    p.minmass = choose_minmass(&truth[0].frame, &p).cut;
    let mut lp = TrackConfig::default().link;
    lp.search_range = 0.5 * m.diameter;
    let mut linker = Linker::new(lp.clone());
    // Per feature: slot, y, x, the linker's id, and the true grain it lies on.
    let mut rows: Vec<Row> = Vec::new();
    for (t, tr) in truth.iter().enumerate() {
        let f = locate(&tr.frame, &p);
        let id = linker.push(t, &f.y, &f.x);
        for ((&x, &y), &idk) in f.x.iter().zip(&f.y).zip(&id) {
            // The first true grain within d/2 (two only where grains pass through each other).
            let g = tr
                .grains
                .iter()
                .position(|g| (g.0 - x).hypot(g.1 - y) < 0.5 * m.diameter)
                .map(|g| tr.ids[g]);
            rows.push((t, y, x, idk, g));
        }
    }
    let linked: Vec<usize> = rows.iter().map(|r| r.3).collect();
    let col = |k: fn(&Row) -> f64| -> Vec<f64> { rows.iter().map(k).collect() };
    let slot: Vec<usize> = rows.iter().map(|r| r.0).collect();
    let gp = GapParams {
        max_gap: gap_close,
        search_range: lp.search_range,
        period_y: None,
    };
    let joined = close_gaps(&slot, &col(|r| r.1), &col(|r| r.2), &linked, &gp).0;
    let count = |particle: &[usize]| {
        let mut ids = vec![std::collections::BTreeSet::new(); n];
        for (r, &idk) in rows.iter().zip(particle) {
            if let Some(g) = r.4 {
                ids[g].insert(idk);
            }
        }
        let per = |keep: &dyn Fn(usize) -> bool| {
            let seen: Vec<usize> = (0..n).filter(|&g| keep(g) && !ids[g].is_empty()).collect();
            let total: usize = seen.iter().map(|&g| ids[g].len()).sum();
            (total as f64 / seen.len().max(1) as f64, seen.len())
        };
        (per(&|_| true), per(&|g| !crossing[g]))
    };
    (count(&linked), count(&joined))
}

#[test]
fn about_one_trajectory_a_grain_on_the_second_model() {
    for (name, m) in Model::cases() {
        let (((all, n_all), (apart, n_apart)), ((all_gc, _), (apart_gc, _))) =
            trajectories(&m, 30, 10);
        println!(
            "second model, {name}: {all:.3} trajectories a grain ({n_all} grains), {apart:.3} over the {n_apart} that cross no other; with gap closing over 10 frames {all_gc:.3} and {apart_gc:.3}"
        );
        // Rafts move as one (their members touch throughout): all of them count.
        let (per, per_gc, n) = if name == "rafts" {
            (all, all_gc, n_all)
        } else {
            (apart, apart_gc, n_apart)
        };
        assert!(n >= 15, "{name}: {n} grains to score");
        assert!(per <= 1.1, "{name}: {per:.3} trajectories a grain");
        // Gap closing only joins: never more trajectories a grain.
        assert!(
            per_gc <= per + 1e-12 && all_gc <= all + 1e-12,
            "{name}: gap closing split"
        );
    }
}
