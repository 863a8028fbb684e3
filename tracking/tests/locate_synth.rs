//! Locate on synthetic frames with exact truth (`kinkseg_tracking::synth`), the issue's
//! figures: isolated grains recall and precision ≥ 0.99, RMS ≤ 0.05 px clean and ≤ 0.2 px
//! grainy and noisy; rafts of touching grains recall ≥ 0.98 and RMS ≤ 0.3 px; the glass
//! highlight shifts the centre by < 0.05 px; grains half out of the frame; non-square frames
//! (so an x/y swap cannot pass). One body runs against every refine method that claims it.

use kinkseg_tracking::locate::estimate::auto_minmass;
use kinkseg_tracking::locate::{LocateParams, RefineMethod, candidates, locate};
use kinkseg_tracking::synth::{Grain, Style, raft, render, scatter, score};

const R: f64 = 7.0; // grain radius, px (diameter 14)
const W: usize = 360;
const H: usize = 232;

fn params(refine: RefineMethod, minmass: f64) -> LocateParams {
    LocateParams::granular(2.0 * R, minmass, true, refine)
}

fn truth(g: &[Grain]) -> Vec<(f64, f64)> {
    g.iter().map(|g| (g.x, g.y)).collect()
}

fn found(f: &kinkseg_tracking::locate::Features) -> Vec<(f64, f64)> {
    f.x.iter().copied().zip(f.y.iter().copied()).collect()
}

/// (recall, precision, rms) over `frames` renders.
fn measure(
    style: &Style,
    grains_of: &dyn Fn(u64) -> Vec<Grain>,
    p: &LocateParams,
    frames: u64,
) -> (f64, f64, f64) {
    let (mut nt, mut nf, mut nm, mut se) = (0.0, 0.0, 0.0, 0.0);
    for s in 0..frames {
        let g = grains_of(s);
        let frame = render(style, &g, 0, 1000 + s);
        let f = locate(&frame, p);
        let (t, fo) = (truth(&g), found(&f));
        let (rec, prec, rms, pairs) = score(&t, &fo, R);
        nt += t.len() as f64;
        nf += fo.len() as f64;
        nm += pairs.len() as f64;
        se += rms.powi(2) * pairs.len() as f64;
        let _ = (rec, prec);
    }
    (nm / nt, nm / nf, (se / nm).sqrt())
}

fn isolated(seed: u64) -> Vec<Grain> {
    // Random sub-pixel centres, at least two diameters apart, some at the edge.
    scatter(W, H, 40, R, 4.0 * R, 0.0, seed)
        .into_iter()
        .filter(|g| g.x >= 0.0 && g.y >= 0.0)
        .collect()
}

fn rafts(seed: u64) -> Vec<Grain> {
    let mut g = raft(40.0, 40.0, 8, 5, R, 2.0 * R, 0.5, seed);
    g.extend(raft(200.0, 120.0, 6, 5, R, 2.0 * R, 0.5, seed + 7));
    g
}

fn grainy() -> Style {
    Style::grainy(W, H)
}

#[test]
#[ignore = "prints the table of every method on every case (cargo test -- --ignored)"]
fn table_of_methods() {
    for m in [
        RefineMethod::Centroid,
        RefineMethod::Radial,
        RefineMethod::Fit,
    ] {
        for (name, style, grains) in [
            (
                "isolated clean",
                Style::clean(W, H),
                &isolated as &dyn Fn(u64) -> Vec<Grain>,
            ),
            ("isolated grainy", grainy(), &isolated),
            ("rafts clean", Style::clean(W, H), &rafts),
            ("rafts grainy", grainy(), &rafts),
        ] {
            let mut p = params(m, 0.0);
            let first = render(&style, &grains(99), 0, 99);
            p.minmass = auto_minmass(&candidates(&first, &p).0.mass);
            let (r, pr, rms) = measure(&style, grains, &p, 4);
            eprintln!("{m:?} {name} (minmass {:.0}): recall", p.minmass);
            eprintln!("   recall {r:.4} precision {pr:.4} rms {rms:.4} px");
        }
    }
}

fn check(name: &str, got: (f64, f64, f64), recall: f64, precision: f64, rms: f64) {
    eprintln!(
        "{name}: recall {:.4} precision {:.4} rms {:.4} px",
        got.0, got.1, got.2
    );
    assert!(got.0 >= recall, "{name}: recall {} < {recall}", got.0);
    assert!(
        got.1 >= precision,
        "{name}: precision {} < {precision}",
        got.1
    );
    assert!(got.2 <= rms, "{name}: rms {} > {rms} px", got.2);
}

#[test]
fn isolated_clean_fit_and_radial() {
    for m in [RefineMethod::Fit, RefineMethod::Radial] {
        let got = measure(&Style::clean(W, H), &isolated, &params(m, 0.0), 3);
        check(&format!("{m:?} isolated clean"), got, 0.99, 0.99, 0.05);
    }
}

#[test]
fn isolated_grainy_noisy_with_highlight_fit() {
    let style = grainy();
    let mut p = params(RefineMethod::Fit, 0.0);
    p.minmass = auto_minmass(&candidates(&render(&style, &isolated(99), 0, 99), &p).0.mass);
    assert!(p.minmass > 0.0, "automatic minmass finds the noise peaks");
    let got = measure(&style, &isolated, &p, 4);
    check("Fit isolated grainy+noisy+highlight", got, 0.99, 0.99, 0.2);
}

#[test]
fn rafts_on_a_grainy_noisy_layer_fit() {
    let style = Style {
        highlight: 0.0,
        ..grainy()
    };
    let mut p = params(RefineMethod::Fit, 0.0);
    p.minmass = auto_minmass(&candidates(&render(&style, &rafts(99), 0, 99), &p).0.mass);
    let got = measure(&style, &rafts, &p, 4);
    check("Fit rafts grainy+noisy", got, 0.98, 0.98, 0.3);
}

#[test]
fn highlight_does_not_pull_the_centre() {
    // Same grains, same (absent) noise, with and without the glass highlight: the mean shift
    // (a bias, the highlight always on the same side) must stay below 0.05 px.
    let g = isolated(5);
    let p = params(RefineMethod::Fit, 0.0);
    let plain = locate(&render(&Style::clean(W, H), &g, 0, 1), &p);
    let lit = locate(
        &render(
            &Style {
                highlight: 150.0,
                ..Style::clean(W, H)
            },
            &g,
            0,
            1,
        ),
        &p,
    );
    let (_, _, _, pairs) = score(&found(&plain), &found(&lit), R);
    assert!(pairs.len() as f64 >= 0.99 * g.len() as f64);
    let (mut sx, mut sy) = (0.0, 0.0);
    for &(i, j) in &pairs {
        sx += lit.x[j] - plain.x[i];
        sy += lit.y[j] - plain.y[i];
    }
    let n = pairs.len() as f64;
    let shift = ((sx / n).powi(2) + (sy / n).powi(2)).sqrt();
    eprintln!("highlight shift of the centre: {shift:.4} px (fit)");
    assert!(shift < 0.05, "highlight shifts the centre by {shift} px");
    // trackpy's centroid is pulled: the test can fail.
    let pc = params(RefineMethod::Centroid, 0.0);
    let a = locate(&render(&Style::clean(W, H), &g, 0, 1), &pc);
    let b = locate(
        &render(
            &Style {
                highlight: 150.0,
                ..Style::clean(W, H)
            },
            &g,
            0,
            1,
        ),
        &pc,
    );
    let (_, _, _, pairs) = score(&found(&a), &found(&b), R);
    let n = pairs.len() as f64;
    let cx: f64 = pairs.iter().map(|&(i, j)| b.x[j] - a.x[i]).sum::<f64>() / n;
    let cy: f64 = pairs.iter().map(|&(i, j)| b.y[j] - a.y[i]).sum::<f64>() / n;
    eprintln!(
        "highlight shift of the centre: {:.4} px (centroid)",
        (cx * cx + cy * cy).sqrt()
    );
    assert!(
        (cx * cx + cy * cy).sqrt() > 0.1,
        "the centroid should show the highlight's pull"
    );
}

#[test]
fn grains_half_out_of_the_frame() {
    // Centres on the top and right borders, some a little outside: a grain counts when at least
    // half of it is visible, i.e. its centre is inside the frame (the truth files' rule).
    let mut g = Vec::new();
    for k in 0..10 {
        let t = 20.0 + 31.0 * k as f64 + 0.37 * k as f64;
        g.push(Grain {
            x: t,
            y: 0.3 * (k as f64) - 0.2,
            radius: R,
        });
        g.push(Grain {
            x: W as f64 - 1.0 - 0.25 * k as f64,
            y: 15.0 + 20.0 * k as f64 + 0.41,
            radius: R,
        });
    }
    let style = Style {
        noise: 2.0,
        ..Style::clean(W, H)
    };
    let mut p = params(RefineMethod::Fit, 0.0);
    let frame = render(&style, &g, 0, 2);
    p.minmass = auto_minmass(&candidates(&frame, &p).0.mass);
    let f = locate(&frame, &p);
    let truth: Vec<(f64, f64)> = truth(&g)
        .into_iter()
        .filter(|&(x, y)| x >= -0.5 && y >= -0.5)
        .collect();
    let got = score(&truth, &found(&f), R);
    check(
        "Fit grains half out of the frame",
        (got.0, got.1, got.2),
        0.99,
        0.95,
        0.2,
    );
}

#[test]
fn positions_are_columns_and_rows() {
    // A single grain far from the diagonal of a non-square frame: x is its column, y its row.
    let g = [Grain {
        x: 300.25,
        y: 40.75,
        radius: R,
    }];
    for m in [
        RefineMethod::Centroid,
        RefineMethod::Radial,
        RefineMethod::Fit,
    ] {
        let mut p = params(m, 0.0);
        p.edges = true;
        let f = locate(&render(&Style::clean(W, H), &g, 0, 1), &p);
        assert_eq!(f.len(), 1, "{m:?}");
        assert!(
            (f.x[0] - 300.25).abs() < 0.3 && (f.y[0] - 40.75).abs() < 0.3,
            "{m:?}: ({}, {})",
            f.x[0],
            f.y[0]
        );
    }
}
