//! Linking and kink details the scene tests do not isolate: the assignment is optimal, not
//! greedy; a grain crossing a periodic edge keeps its id; an oversize subnetwork is split (and counted) instead of failing, and its links stay
//! right; memory bridges a gap; the period-difference kink method finds a kink whose domains
//! swap brightness from one period to the next, with the same brightness levels on average.

use kinkseg_tracking::kinks::{KinkParams, KinkTracker, detect, profile};
use kinkseg_tracking::link::{LinkParams, Linker, filter_stubs};
use kinkseg_tracking::synth::{KinkShape, Style, render};

fn linker(sr: f64, memory: usize, max_subnet: usize) -> Linker {
    Linker::new(LinkParams {
        search_range: sr,
        memory,
        predict: false,
        max_subnet,
        period_y: None,
        gap_close: 0,
    })
}

/// A grain that leaves through the top of a view one period high (y = 58 → 3 in a 60 px period)
/// keeps its id when the linker knows the period, and starts a new track when it does not; a
/// predicted velocity across the seam is the short way round (+5 px a frame, not −55).
#[test]
fn a_grain_crossing_the_periodic_edge_keeps_its_id() {
    let run = |period_y: Option<f64>| {
        let mut l = Linker::new(LinkParams {
            search_range: 8.0,
            memory: 0,
            predict: true,
            max_subnet: 100,
            period_y,
            gap_close: 0,
        });
        let ys = [48.0, 53.0, 58.0, 3.0, 8.0];
        ys.iter()
            .enumerate()
            .map(|(f, &y)| l.push(f, &[y], &[20.0])[0])
            .collect::<Vec<_>>()
    };
    assert_eq!(run(Some(60.0)), vec![0; 5]);
    let plain = run(None);
    assert_eq!(plain[2], 0);
    assert_ne!(plain[3], 0, "{plain:?}");
}

#[test]
fn assignment_is_optimal_not_greedy() {
    // A at x = 0, B at x = 3; then a at 1.1 and b at −1.2 (B–b = 4.2 is beyond the range).
    // Greedy nearest-first links A→a (1.1) and loses B; the optimum is A→b (1.2), B→a (1.9).
    let mut l = linker(2.5, 0, 100);
    let a = l.push(0, &[0.0, 0.0], &[0.0, 3.0]);
    let b = l.push(1, &[0.0, 0.0], &[1.1, -1.2]);
    // Optimal: A→b (1.44) + B→a (3.61) = 5.05 < A→a (1.21) + B unlinked (6.25) = 7.46.
    assert_eq!(b[1], a[0], "A goes to b");
    assert_eq!(b[0], a[1], "B goes to a");
}

#[test]
fn oversize_subnetwork_is_split_and_reported() {
    // A 20 × 20 lattice of spacing 2 px moving by (0.3, 0.2) px, search range 2.5 px: one
    // subnetwork of 400 sources, above max_subnet = 50.
    let (mut y, mut x) = (Vec::new(), Vec::new());
    for i in 0..20 {
        for j in 0..20 {
            y.push(2.0 * i as f64);
            x.push(2.0 * j as f64);
        }
    }
    let mut l = linker(2.5, 0, 50);
    let a = l.push(0, &y, &x);
    let y1: Vec<f64> = y.iter().map(|v| v + 0.3).collect();
    let x1: Vec<f64> = x.iter().map(|v| v + 0.2).collect();
    let b = l.push(1, &y1, &x1);
    assert!(l.stats.oversize_subnets > 0, "{:?}", l.stats);
    assert_eq!(a, b, "every grain keeps its id");
}

#[test]
fn memory_bridges_a_gap_and_stubs_are_filtered() {
    let mut l = linker(3.0, 2, 100);
    let a = l.push(0, &[10.0], &[10.0]);
    let _ = l.push(1, &[], &[]);
    let _ = l.push(2, &[], &[]);
    let b = l.push(3, &[10.5], &[10.5]);
    assert_eq!(a, b, "memory 2 bridges two empty frames");
    let c = l.push(7, &[10.5], &[10.5]);
    assert_ne!(b, c, "beyond memory a new id");
    assert_eq!(
        filter_stubs(&[0, 0, 1, 2, 2, 2], 2),
        vec![true, true, false, true, true, true]
    );
}

#[test]
fn period_difference_finds_a_kink_of_swapping_domains() {
    let (w, h) = (240, 160);
    let kink = KinkShape {
        x0: 101.3,
        amplitude: 4.0,
        wavelength: 120.0,
        phase: 0.0,
    };
    // Frames one period apart: the domains swap brightness; the average brightness is the same
    // on both sides, so a single frame's levels are weak and the difference is what shows it.
    let base = Style {
        kinks: vec![kink],
        texture: 40.0,
        noise: 6.0,
        ..Style::clean(w, h)
    };
    let f0 = render(
        &Style {
            domain_contrast: 20.0,
            ..base.clone()
        },
        &[],
        0,
        1,
    );
    let f1 = render(
        &Style {
            domain_contrast: -20.0,
            ..base
        },
        &[],
        1,
        2,
    );
    let p = KinkParams {
        period_frames: 1,
        ..KinkParams::default()
    };
    let d = profile(&f1, &p, &[], 0.0).minus(&profile(&f0, &p, &[], 0.0));
    let lines = detect(&d, &p);
    assert_eq!(lines.len(), 1);
    let l = &lines[0];
    let rms =
        (l.y.iter()
            .zip(&l.x)
            .map(|(y, x)| (x - kink.x_at(*y)).powi(2))
            .sum::<f64>()
            / l.y.len() as f64)
            .sqrt();
    eprintln!(
        "period-difference kink RMS {rms:.3} px over {} points",
        l.y.len()
    );
    assert!(rms <= 1.0, "{rms}");
    let mut t = KinkTracker::default();
    assert_eq!(t.push(&lines, 40.0), vec![0]);
    assert_eq!(t.push(&[], 40.0), Vec::<usize>::new());
    assert_eq!(
        t.push(&lines, 40.0),
        vec![0],
        "a kink missed in one frame keeps its id"
    );
}

/// The ramp method's centred window puts a moving kink at the frame's own time: profiles of a
/// step moving 3 px a period whose two domains swap every period, over a fixed texture,
/// demodulated over 16 periods as the pipeline forms them (17 profiles, the ends at half
/// weight). By symmetry the demodulated step sits where the kink is at the frame itself; the
/// 16 profiles of before (−7…+8) put it half a period's travel (1.5 px) ahead.
#[test]
fn the_centred_window_has_no_lead_on_a_moving_kink() {
    use kinkseg_tracking::kinks::{KinkMethod, Profile};
    let (x0, speed, cols) = (100.5, 3.0, 200usize);
    let texture = |c: usize| 0.3 * ((c as f64) * 0.37).sin();
    let at = |j: i64| Profile {
        rows: 1,
        cols,
        v: (0..cols)
            .map(|c| {
                let domain = if (c as f64) < x0 + speed * j as f64 {
                    -1.0
                } else {
                    1.0
                };
                let swap = if j % 2 == 0 { 1.0 } else { -1.0 };
                (swap * domain + texture(c)) as f32
            })
            .collect(),
        block_x: 1,
        block_y: 1,
    };
    // The demodulated step's mean position, px: Σ (1 − v)/2 over the columns counts those on
    // the left domain's side (a sharp step at x0 = n + ½ gives n + 1), less ½; a staircase of
    // steps gives the mean of their positions.
    let crossing = |p: &Profile| p.v.iter().map(|&v| (1.0 - v as f64) / 2.0).sum::<f64>() - 0.5;
    let kp = KinkParams {
        method: KinkMethod::Ramp,
        period_frames: 1,
        periods: 16,
        ..KinkParams::default()
    };
    let (back, ahead) = kp.window();
    assert_eq!((back, ahead), (8, 8));
    let profiles: Vec<(i64, Profile)> = (-8..=8).map(|j| (j, at(j))).collect();
    let centred: Vec<(i64, f32, &Profile)> = profiles
        .iter()
        .map(|(j, p)| (*j, kp.end_weight(*j), p))
        .collect();
    let x = crossing(&Profile::demodulate_weighted(&centred).unwrap());
    assert!(
        (x - x0).abs() < 0.01,
        "centred window: kink at {x:.3}, truth {x0}"
    );
    let before: Vec<(i64, &Profile)> = profiles[1..].iter().map(|(j, p)| (*j, p)).collect();
    let x_before = crossing(&Profile::demodulate_at(&before).unwrap());
    assert!(
        (x_before - (x0 + 0.5 * speed)).abs() < 0.01,
        "the old window's lead: kink at {x_before:.2}, expected about {}",
        x0 + 0.5 * speed
    );
}
