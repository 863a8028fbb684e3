//! The simulation's own kink detector.
//!
//! In the f/2 state every column of the layer moves with period 2T; the two domains move half a
//! 2T cycle apart. Over one 2T window each (x, y) bin accumulates the f/2 Fourier component of
//! its grains' mean height, A(x, y) = Σ h(t) e^{−iπft}. The two domains have opposite phases;
//! projecting A on the layer's dominant phase gives a signed field s(x, y) whose zero crossings
//! along x in each y strip are the kink's points (linear interpolation between bins: sub-bin).
//! Kinks are joined across strips by their order along x and keep their id from window to
//! window by nearest mean position.
//!
//! Units: whatever the caller uses for lengths and times (the DEM passes σ and τ); the
//! drive frequency in the same time unit.

use std::f64::consts::PI;

/// Accumulates the f/2 component of the mean height in (x, y) bins over a 2T window.
#[derive(Debug, Clone, PartialEq)]
pub struct F2Accumulator {
    /// Bins along x.
    pub nx: usize,
    /// Strips along y.
    pub ny: usize,
    /// Box length along x (bins cover [0, lx]).
    pub lx: f64,
    /// Box width along y (strips cover [0, ly), periodic).
    pub ly: f64,
    /// Drive frequency f (1/time unit).
    pub frequency: f64,
    re: Vec<f64>,
    im: Vec<f64>,
    samples: usize,
}

impl F2Accumulator {
    /// Bins of about `bin` along x and strips of about `strip` along y.
    pub fn new(lx: f64, ly: f64, bin: f64, strip: f64, frequency: f64) -> Self {
        let nx = ((lx / bin).round() as usize).max(2);
        let ny = ((ly / strip).round() as usize).max(1);
        Self {
            nx,
            ny,
            lx,
            ly,
            frequency,
            re: vec![0.0; nx * ny],
            im: vec![0.0; nx * ny],
            samples: 0,
        }
    }

    /// Adds one instant `t`: the mean height of the grains in each bin (grains given by x, y, z).
    pub fn add(&mut self, t: f64, x: &[f64], y: &[f64], z: &[f64]) {
        let mut sum = vec![0.0; self.nx * self.ny];
        let mut count = vec![0u32; self.nx * self.ny];
        for i in 0..x.len() {
            let b = self.bin(x[i], y[i]);
            sum[b] += z[i];
            count[b] += 1;
        }
        let (s, c) = (PI * self.frequency * t).sin_cos();
        for b in 0..sum.len() {
            if count[b] > 0 {
                let h = sum[b] / f64::from(count[b]);
                self.re[b] += h * c;
                self.im[b] -= h * s;
            }
        }
        self.samples += 1;
    }

    /// The index of the bin holding (x, y) (x clamped to the box, y periodic), as used by
    /// [`F2Accumulator::signed_field`].
    pub fn bin(&self, x: f64, y: f64) -> usize {
        let ix = ((x / self.lx * self.nx as f64).floor() as isize).clamp(0, self.nx as isize - 1)
            as usize;
        let iy =
            ((y.rem_euclid(self.ly) / self.ly * self.ny as f64).floor() as usize).min(self.ny - 1);
        iy * self.nx + ix
    }

    /// The accumulated sums (real, imaginary) and the count of instants, for checkpoints.
    pub fn raw(&self) -> (&[f64], &[f64], usize) {
        (&self.re, &self.im, self.samples)
    }

    /// Restores sums saved by [`F2Accumulator::raw`]; `None` if their size does not fit.
    pub fn set_raw(&mut self, re: Vec<f64>, im: Vec<f64>, samples: usize) -> Option<()> {
        if re.len() != self.nx * self.ny || im.len() != re.len() {
            return None;
        }
        self.re = re;
        self.im = im;
        self.samples = samples;
        Some(())
    }

    /// Number of instants added.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// The signed field s(x, y) (row per strip): A projected on the dominant phase, which is
    /// found from Σ A² (insensitive to the sign flip between domains). The domain at the left
    /// wall (x = 0) is made positive, so that signs are stable from window to window.
    pub fn signed_field(&self) -> Vec<f64> {
        let (mut sr, mut si) = (0.0, 0.0);
        for b in 0..self.re.len() {
            sr += self.re[b] * self.re[b] - self.im[b] * self.im[b];
            si += 2.0 * self.re[b] * self.im[b];
        }
        let phase = 0.5 * si.atan2(sr);
        let (c, s) = (phase.cos(), phase.sin());
        let mut field: Vec<f64> = (0..self.re.len())
            .map(|b| self.re[b] * c + self.im[b] * s)
            .collect();
        let left: f64 = (0..self.ny).map(|j| field[j * self.nx]).sum();
        if left < 0.0 {
            field.iter_mut().for_each(|v| *v = -*v);
        }
        field
    }

    /// The kink crossings of each strip: x positions where s changes sign between bins whose
    /// |s| both exceed `min_fraction` of the median |s| (noise and empty bins are skipped).
    pub fn crossings(&self, min_fraction: f64) -> Vec<Vec<f64>> {
        let s = self.signed_field();
        let mut mags: Vec<f64> = s.iter().map(|v| v.abs()).filter(|v| *v > 0.0).collect();
        mags.sort_by(f64::total_cmp);
        let floor = mags.get(mags.len() / 2).copied().unwrap_or(0.0) * min_fraction;
        let dx = self.lx / self.nx as f64;
        (0..self.ny)
            .map(|j| {
                let row = &s[j * self.nx..(j + 1) * self.nx];
                // Bins that carry a clear sign, with their centres.
                let strong: Vec<(f64, f64)> = row
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| v.abs() > floor)
                    .map(|(i, v)| ((i as f64 + 0.5) * dx, *v))
                    .collect();
                strong
                    .windows(2)
                    .filter(|w| w[0].1.signum() != w[1].1.signum())
                    .map(|w| {
                        let ((x0, s0), (x1, s1)) = (w[0], w[1]);
                        x0 + (x1 - x0) * s0 / (s0 - s1)
                    })
                    .collect()
            })
            .collect()
    }

    /// The y of strip `j`'s centre.
    pub fn strip_y(&self, j: usize) -> f64 {
        (j as f64 + 0.5) * self.ly / self.ny as f64
    }
}

/// A kink line: an id and one point per y strip, as (y, x).
#[derive(Debug, Clone, PartialEq)]
pub struct KinkLine {
    /// Persistent id.
    pub id: u32,
    /// Points (y, x).
    pub points: Vec<(f64, f64)>,
}

impl KinkLine {
    /// Mean x of the line.
    pub fn mean_x(&self) -> f64 {
        self.points.iter().map(|p| p.1).sum::<f64>() / self.points.len().max(1) as f64
    }
}

/// Joins per-strip crossings into kink lines: the number of kinks is the most common count of
/// crossings per strip; strips with that count give their k-th crossing to the k-th kink, the
/// others give each crossing to the nearest kink. Ids continue from `previous` (nearest mean x
/// within `max_jump`), new ids from `next_id`.
pub fn join_kinks(
    acc: &F2Accumulator,
    crossings: &[Vec<f64>],
    previous: &[KinkLine],
    max_jump: f64,
    next_id: &mut u32,
) -> Vec<KinkLine> {
    let mut counts = [0usize; 16];
    for c in crossings {
        if c.len() < counts.len() {
            counts[c.len()] += 1;
        }
    }
    let n = (0..counts.len())
        .max_by_key(|&k| (counts[k], usize::MAX - k))
        .unwrap_or(0);
    if n == 0 {
        return Vec::new();
    }
    let mut lines: Vec<Vec<(f64, f64)>> = vec![Vec::new(); n];
    for (j, c) in crossings.iter().enumerate() {
        if c.len() == n {
            for (k, &x) in c.iter().enumerate() {
                lines[k].push((acc.strip_y(j), x));
            }
        }
    }
    let means: Vec<f64> = lines
        .iter()
        .map(|l| l.iter().map(|p| p.1).sum::<f64>() / l.len().max(1) as f64)
        .collect();
    for (j, c) in crossings.iter().enumerate() {
        if c.len() != n {
            for &x in c {
                let k = (0..n)
                    .min_by(|&a, &b| (means[a] - x).abs().total_cmp(&(means[b] - x).abs()))
                    .unwrap();
                lines[k].push((acc.strip_y(j), x));
            }
        }
    }
    let mut used = vec![false; previous.len()];
    lines
        .into_iter()
        .map(|mut points| {
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            let line = KinkLine { id: 0, points };
            let mx = line.mean_x();
            let best = (0..previous.len())
                .filter(|&p| !used[p] && (previous[p].mean_x() - mx).abs() <= max_jump)
                .min_by(|&a, &b| {
                    (previous[a].mean_x() - mx)
                        .abs()
                        .total_cmp(&(previous[b].mean_x() - mx).abs())
                });
            let id = match best {
                Some(p) => {
                    used[p] = true;
                    previous[p].id
                }
                None => {
                    *next_id += 1;
                    *next_id - 1
                }
            };
            KinkLine { id, ..line }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Synthetic f/2 layer: columns left of x_k(y) move as sin(πft), right of it as −sin(πft);
    /// the detector finds x_k within a fraction of a bin in every strip.
    #[test]
    fn finds_a_kink_between_antiphase_domains() {
        let (lx, ly, f) = (160.0, 10.0, 0.287);
        let kink = |y: f64| 70.3 + 1.5 * (2.0 * PI * y / ly).sin();
        let mut acc = F2Accumulator::new(lx, ly, 1.0, 2.0, f);
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for i in 0..1600 {
            for j in 0..10 {
                x.push(i as f64 * 0.1 + 0.05);
                y.push(j as f64 + 0.5);
            }
        }
        let period = 2.0 / f;
        for k in 0..20 {
            let t = k as f64 * period / 20.0;
            let z: Vec<f64> = x
                .iter()
                .zip(&y)
                .map(|(&xi, &yi)| {
                    // a smooth tanh transition, 2 σ wide, as the real layer has
                    let s = ((xi - kink(yi)) / 2.0).tanh();
                    4.0 + 3.0 * (PI * f * t).sin() * -s + 0.2 * (2.0 * PI * f * t).sin()
                })
                .collect();
            acc.add(t, &x, &y, &z);
        }
        let c = acc.crossings(0.2);
        assert!(c.iter().all(|strip| strip.len() == 1), "{c:?}");
        let mut next = 0;
        let lines = join_kinks(&acc, &c, &[], 5.0, &mut next);
        assert_eq!(lines.len(), 1);
        for (y, xk) in &lines[0].points {
            // each strip averages x_k(y) over its 2 σ: compare with the strip-mean kink
            let mean: f64 = (0..20)
                .map(|q| kink(y - 1.0 + 0.1 * q as f64 + 0.05))
                .sum::<f64>()
                / 20.0;
            assert!((xk - mean).abs() < 0.3, "strip at y = {y}: {xk} vs {mean}");
        }
        // the next window keeps the id; a far line gets a new one
        let again = join_kinks(&acc, &c, &lines, 5.0, &mut next);
        assert_eq!(again[0].id, lines[0].id);
        let far = join_kinks(
            &acc,
            &c,
            &[KinkLine {
                id: 9,
                points: vec![(1.0, 140.0)],
            }],
            5.0,
            &mut next,
        );
        assert_ne!(far[0].id, 9);
    }

    #[test]
    fn a_layer_in_phase_everywhere_has_no_kink() {
        let mut acc = F2Accumulator::new(40.0, 10.0, 1.0, 2.0, 0.3);
        let x: Vec<f64> = (0..400).map(|i| i as f64 * 0.1).collect();
        let y: Vec<f64> = (0..400).map(|i| (i % 10) as f64).collect();
        for k in 0..20 {
            let t = k as f64 * (2.0 / 0.3) / 20.0;
            let z: Vec<f64> = x
                .iter()
                .map(|xi| 3.0 + (PI * 0.3 * t).sin() * (1.0 + 0.01 * xi))
                .collect();
            acc.add(t, &x, &y, &z);
        }
        assert!(acc.crossings(0.2).iter().all(|s| s.is_empty()));
    }
}
