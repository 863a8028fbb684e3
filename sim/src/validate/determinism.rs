//! Thread-count determinism (docs/engine.md, "Validation", issue 3): the same driven layer stepped on rayon pools
//! of 1 and 3 threads, and again on 1, must give bit-identical positions, velocities and spins
//! (FNV digest of the f64 bits), for both force schemes. The layer starts compressed
//! ([`crate::scene::layer::LayerScene::pack_compressed`]) so that grains carry several contacts
//! and sums in another order would show: the two schemes, which sum in different orders, give
//! different digests (also a row), so equal digests across threads mean something.

use super::{Row, on_threads};
use crate::dem::ForceScheme;
use crate::scene::layer::builtin;

fn digest(threads: usize, scheme: ForceScheme, steps: u64) -> Result<u64, crate::dem::DemError> {
    on_threads(threads, || {
        let scene = builtin("bench-mini").expect("built-in");
        let mut w = scene.driven_world(scene.pack_compressed(0.0), scheme)?;
        w.run_steps(steps)?;
        Ok(w.digest())
    })
}

/// The digest of a 576-grain layer (24 σ × 6 σ, depth 4, compressed start) after `steps`
/// steps: one `step` at a time, or through `run_steps` (with more than one thread, the
/// stretches between rebuilds run as one parallel region).
fn region_digest(threads: usize, steps: u64, single: bool) -> Result<u64, crate::dem::DemError> {
    on_threads(threads, || {
        let scene = crate::scene::layer::LayerScene {
            lx: 24.0,
            ly: 6.0,
            depth: 4.0,
            ..builtin("bench-mini").expect("built-in")
        };
        let mut w = scene.driven_world(scene.pack_compressed(0.0), ForceScheme::HalfList)?;
        if single {
            for _ in 0..steps {
                w.step()?;
            }
        } else {
            w.run_steps(steps)?;
        }
        Ok(w.digest())
    })
}

/// Rows: 1 vs 3 threads and 1 vs 1 (rerun), per scheme, after 10,000 steps (40,000 in full);
/// and half list vs gather, which must differ (different summation orders).
pub fn thread_count(quick: bool) -> Vec<Row> {
    let steps = if quick { 10_000 } else { 40_000 };
    let mut rows = Vec::new();
    let mut first = Vec::new();
    for scheme in [ForceScheme::HalfList, ForceScheme::Gather] {
        let name = format!("determinism {scheme:?}, 96 grains, {steps} steps");
        let r = (|| {
            Ok::<_, crate::dem::DemError>((
                digest(1, scheme, steps)?,
                digest(3, scheme, steps)?,
                digest(1, scheme, steps)?,
            ))
        })();
        match r {
            Ok((a, b, c)) => {
                first.push(a);
                rows.push(Row::text(
                    &format!("{name}: 1 vs 3 threads"),
                    "bit-identical",
                    format!("{a:016x} vs {b:016x}"),
                    "exact",
                    a == b,
                ));
                rows.push(Row::text(
                    &format!("{name}: rerun"),
                    "bit-identical",
                    format!("{a:016x} vs {c:016x}"),
                    "exact",
                    a == c,
                ));
            }
            Err(e) => rows.push(Row::error(&name, &e)),
        }
    }
    let name = format!(
        "determinism: parallel region, 576 grains, {} steps",
        steps / 4
    );
    match region_digest(1, steps / 4, true)
        .and_then(|a| Ok((a, region_digest(2, steps / 4, false)?)))
    {
        Ok((a, b)) => rows.push(Row::text(
            &format!("{name}: steps on 1 thread vs run_steps on 2"),
            "bit-identical",
            format!("{a:016x} vs {b:016x}"),
            "exact",
            a == b,
        )),
        Err(e) => rows.push(Row::error(&name, &e)),
    }
    if let [h, g] = first[..] {
        rows.push(Row::text(
            "determinism: digest sees summation order (half list vs gather)",
            "different",
            format!("{h:016x} vs {g:016x}"),
            "must differ",
            h != g,
        ));
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn determinism_quick() {
        for r in thread_count(true) {
            assert_eq!(r.verdict, super::super::Verdict::Pass, "{r:?}");
        }
    }
}
