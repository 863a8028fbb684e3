//! The paper's Fig. 5, internal avalanches, from strobes taken at one drive phase (all SI).
//!
//! In the f/2 state the two sides of a kink land on the plate in alternate periods. At a phase
//! where the plate pushes the landed side up, that side moves with the plate as a solid while the
//! other side, still in flight or just landing, is fluidised and cascades onto it along the
//! interface: the avalanches that drive the rolls. The picture needs the *instantaneous* velocity
//! v of each grain (the strobe's own velocity, not the 2T displacement of [`super::analyse`]):
//!
//! - grains within `half_window_m` of the kink (the mean kink x over the strobes used), binned on
//!   (x − x_k, h) cells of 1 σ, h = z − z_plate the height above the plate at that instant;
//! - averaged over y and over the strobes of one parity of the f/2 cycle (period number
//!   ⌊f t⌋ even or odd: the same side pushed in every strobe of a parity), each parity its own
//!   panel pair;
//! - once in the lab frame (v) and once in the container frame (v − v_plate ẑ, v_plate the
//!   plate's velocity at the strobe's instant);
//! - per parity, for each side (beyond 2 σ of the kink) its mean vertical velocity and the
//!   fraction of its grains on the plate (bottom within 0.5 σ of it): the side with more grains
//!   on the plate is the one the plate pushes (its bottom moves with the plate while a
//!   compaction front runs up through it); the other, still in flight, is the fluidised side.

use serde::Serialize;

use super::{FlowError, FlowField};

/// One strobe with the grains' velocities (m, m/s), in grain order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VelocityStrobe {
    /// Time (s).
    pub t_s: f64,
    /// x (m).
    pub x_m: Vec<f64>,
    /// z (m), lab frame.
    pub z_m: Vec<f64>,
    /// Radius (m).
    pub radius_m: Vec<f64>,
    /// v_x (m/s).
    pub vx_m_s: Vec<f64>,
    /// v_z (m/s), lab frame.
    pub vz_m_s: Vec<f64>,
}

/// The grid and the strobes to use.
#[derive(Debug, Clone, PartialEq)]
pub struct AvalancheParams {
    /// Small-grain diameter σ (m): the cell size.
    pub sigma_m: f64,
    /// Box width along y (m).
    pub ly_m: f64,
    /// The window's half-width around the kink (m).
    pub half_window_m: f64,
    /// Drive frequency f (Hz): the parity of a strobe is ⌊f t⌋ mod 2.
    pub frequency_hz: f64,
    /// Strobes left out at the start.
    pub skip: usize,
}

/// Which side of the kink.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// x < x_k.
    Left,
    /// x > x_k.
    Right,
}

/// One parity's picture: the two fields and what each side does.
#[derive(Debug, Clone, PartialEq)]
pub struct AvalanchePanel {
    /// 0 or 1: ⌊f t⌋ mod 2 of its strobes.
    pub parity: u8,
    /// Strobes averaged.
    pub strobes: usize,
    /// Lab-frame velocity on the (x − x_k + half window, h) grid.
    pub lab: FlowField,
    /// Container-frame velocity, same grid.
    pub container: FlowField,
    /// Mean plate velocity over its strobes (m/s).
    pub plate_vz_m_s: f64,
    /// Mean lab v_z of the left and right sides (m/s).
    pub side_vz_lab_m_s: [f64; 2],
    /// Mean container-frame v_z of the left and right sides (m/s).
    pub side_vz_container_m_s: [f64; 2],
    /// Fraction of each side's grains whose bottom is within 0.5 σ of the plate.
    pub side_on_plate: [f64; 2],
    /// The side the plate pushes (more of its grains on the plate), if either has any.
    pub pushed: Option<Side>,
}

/// Both parities, and the window they were drawn in.
#[derive(Debug, Clone, PartialEq)]
pub struct Avalanche {
    /// The kink x the window is centred on (m).
    pub kink_x_m: f64,
    /// The window's half-width (m): the grid's x runs from kink_x − this to kink_x + this.
    pub half_window_m: f64,
    /// Parity 0, then 1.
    pub panels: [AvalanchePanel; 2],
}

/// The avalanche picture of `strobes` (module docs); `plate[k]` is (z, v_z) of the plate at
/// strobe k (m, m/s), `kink_x_m` the kink line's x (m).
pub fn avalanche(
    strobes: &[VelocityStrobe],
    plate: &[(f64, f64)],
    kink_x_m: f64,
    p: &AvalancheParams,
) -> Result<Avalanche, FlowError> {
    let sigma = p.sigma_m;
    for (name, v) in [
        ("sigma_m", sigma),
        ("ly_m", p.ly_m),
        ("half_window_m", p.half_window_m),
        ("frequency_hz", p.frequency_hz),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(FlowError::Geometry {
                name,
                value: v,
                allowed: "must be a positive number".into(),
            });
        }
    }
    if !kink_x_m.is_finite() {
        return Err(FlowError::Geometry {
            name: "kink_x_m",
            value: kink_x_m,
            allowed: "must be a finite number (no kink line was seen)".into(),
        });
    }
    if strobes.len() <= p.skip {
        return Err(FlowError::TooFewStrobes {
            strobes: strobes.len(),
            skip: p.skip,
            lag: 0,
        });
    }
    let used = &strobes[p.skip..];
    let plate = &plate[p.skip.min(plate.len())..];
    let x_left = kink_x_m - p.half_window_m;
    let in_window = |x: f64| (x - kink_x_m).abs() < p.half_window_m;
    // The grid's height: the highest grain top above the plate in the window.
    let mut h1 = sigma;
    for (s, &(zp, _)) in used.iter().zip(plate) {
        for i in 0..s.x_m.len() {
            let h = s.z_m[i] + s.radius_m[i] - zp;
            if in_window(s.x_m[i]) && h.is_finite() {
                h1 = h1.max(h);
            }
        }
    }
    let width = 2.0 * p.half_window_m;
    let panel = |parity: u8| -> Result<AvalanchePanel, FlowError> {
        Ok(AvalanchePanel {
            parity,
            strobes: 0,
            lab: FlowField::new(width, p.ly_m, h1, sigma)?,
            container: FlowField::new(width, p.ly_m, h1, sigma)?,
            plate_vz_m_s: 0.0,
            side_vz_lab_m_s: [0.0; 2],
            side_vz_container_m_s: [0.0; 2],
            side_on_plate: [0.0; 2],
            pushed: None,
        })
    };
    let mut panels = [panel(0)?, panel(1)?];
    let mut side_n = [[0.0f64; 2]; 2];
    for (s, &(zp, vp)) in used.iter().zip(plate) {
        let parity = ((p.frequency_hz * s.t_s).floor() as i64).rem_euclid(2) as usize;
        let q = &mut panels[parity];
        q.strobes += 1;
        q.plate_vz_m_s += vp;
        for i in 0..s.x_m.len() {
            let x = s.x_m[i];
            if !in_window(x) {
                continue;
            }
            let (vx, vz) = (s.vx_m_s[i], s.vz_m_s[i]);
            let vol = 4.0 / 3.0 * std::f64::consts::PI * s.radius_m[i].powi(3);
            let (xi, h) = (x - x_left, s.z_m[i] - zp);
            q.lab.add((xi, xi), h, [vx, 0.0, vz], vol);
            q.container.add((xi, xi), h, [vx, 0.0, vz - vp], vol);
            let d = x - kink_x_m;
            if d.abs() > 2.0 * sigma {
                let side = usize::from(d > 0.0);
                q.side_vz_lab_m_s[side] += vz;
                q.side_vz_container_m_s[side] += vz - vp;
                if s.z_m[i] - s.radius_m[i] - zp < 0.5 * sigma {
                    q.side_on_plate[side] += 1.0;
                }
                side_n[parity][side] += 1.0;
            }
        }
    }
    for (k, q) in panels.iter_mut().enumerate() {
        if q.strobes == 0 {
            q.plate_vz_m_s = f64::NAN;
            q.side_vz_lab_m_s = [f64::NAN; 2];
            q.side_vz_container_m_s = [f64::NAN; 2];
            q.side_on_plate = [f64::NAN; 2];
            continue;
        }
        q.plate_vz_m_s /= q.strobes as f64;
        for (side, n) in side_n[k].iter().enumerate() {
            q.side_vz_lab_m_s[side] /= n;
            q.side_vz_container_m_s[side] /= n;
            q.side_on_plate[side] /= n;
        }
        let [l, r] = q.side_on_plate;
        if l.is_finite() && r.is_finite() && l.max(r) > 0.0 {
            q.pushed = Some(if l >= r { Side::Left } else { Side::Right });
        }
    }
    Ok(Avalanche {
        kink_x_m,
        half_window_m: p.half_window_m,
        panels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A constructed kink: left grains sit on the plate and ride it (v_z = v_plate), right grains
    /// fly 2.5 σ above it, falling at −0.2 m/s and sliding towards the kink at −0.05 m/s, in even
    /// periods; mirrored in odd ones.
    /// The panels find the pushed side, the container frame removes the plate's velocity, and
    /// the cells hold the grains' own mean velocity.
    #[test]
    fn the_pushed_side_moves_with_the_plate() {
        let sigma = 1e-3;
        let f = 10.0;
        let mut strobes = Vec::new();
        let mut plate = Vec::new();
        for k in 0..6 {
            let t = (k as f64 + 0.5) / f; // period k: parity k mod 2
            let vp = 0.3;
            let (mut s, even) = (
                VelocityStrobe {
                    t_s: t,
                    ..Default::default()
                },
                k % 2 == 0,
            );
            for j in 0..40 {
                let x = 0.1 + (j as f64 - 19.5) * 0.5 * sigma; // kink at 0.1 m
                let left = x < 0.1;
                let pushed = left == even;
                s.x_m.push(x);
                s.z_m.push(0.002 + if pushed { 0.5 } else { 3.0 } * sigma);
                s.radius_m.push(0.5 * sigma);
                s.vx_m_s.push(if pushed {
                    0.0
                } else if left {
                    0.05
                } else {
                    -0.05
                });
                s.vz_m_s.push(if pushed { vp } else { -0.2 });
            }
            strobes.push(s);
            plate.push((0.002, vp));
        }
        let p = AvalancheParams {
            sigma_m: sigma,
            ly_m: 3.0 * sigma,
            half_window_m: 15.0 * sigma,
            frequency_hz: f,
            skip: 0,
        };
        let a = avalanche(&strobes, &plate, 0.1, &p).unwrap();
        let [even, odd] = &a.panels;
        assert_eq!((even.strobes, odd.strobes), (3, 3));
        assert_eq!(even.pushed, Some(Side::Left));
        assert_eq!(odd.pushed, Some(Side::Right));
        assert!((even.side_vz_container_m_s[0]).abs() < 1e-12);
        assert!((even.side_vz_container_m_s[1] + 0.5).abs() < 1e-12);
        assert!((even.side_vz_lab_m_s[1] + 0.2).abs() < 1e-12);
        assert_eq!(even.side_on_plate, [1.0, 0.0]);
        // A cell on the falling right side, h = 3 σ: lab v = (−0.05, −0.2), container (−0.05, −0.5).
        let g = &even.lab;
        let ix = ((0.1 + 5.0 * sigma - (0.1 - 15.0 * sigma)) / g.dx) as usize;
        let b = 3 * g.nx + ix; // row 3
        assert!(g.count[b] > 0.0);
        assert!((g.ux[b] / g.count[b] + 0.05).abs() < 1e-12);
        assert!((g.uz[b] / g.count[b] + 0.2).abs() < 1e-12);
        let c = &even.container;
        assert!((c.uz[b] / c.count[b] + 0.5).abs() < 1e-12);
        // No kink line: refused, naming it.
        let e = avalanche(&strobes, &plate, f64::NAN, &p).unwrap_err();
        assert!(e.to_string().contains("kink_x_m"), "{e}");
    }
}
