//! Collision checks with known answers (docs/engine.md, "Validation"): binary head-on e and t_c at several e and
//! speeds, the paper's e(v) rule, grain-plate and grain-wall contacts (same e and t_c as
//! grain-grain), oblique wall impacts (Walton's sliding regime; β reported), and a sphere
//! sliding on the plate until it rolls. Reduced units; gravity off except for the last.
//!
//! Contact start and end times are interpolated linearly in the gap between steps, so t_c is
//! measured to much better than dt. Where a contact begins within a step changes e by up to
//! ~γ_n dt (the dashpot is sampled once per step); real collisions begin at every phase, so each
//! measurement is the mean over 8 onset phases (1/16, 3/16, … 15/16 of a step).

use nalgebra::Vector3;

use super::{Lab, Row};
use crate::dem::contact::restitution_at;
use crate::dem::{
    CoeffTable, DemError, Material, Particles, Plate, Restitution, Species, World, WorldConfig,
};

/// The result of one impact: contact duration and the velocities before and after.
struct Impact {
    t_c: f64,
    vel0: Vec<Vector3<f64>>,
    vel1: Vec<Vector3<f64>>,
    omega1: Vec<Vector3<f64>>,
}

/// Steps `w` through one contact, with `gap` > 0 while apart.
fn impact(mut w: World, gap: impl Fn(&World) -> f64) -> Result<Impact, DemError> {
    let dt = w.config.dt;
    let vel0 = w.particles().vel.clone();
    let mut g_prev = gap(&w);
    let mut t_start = None;
    for _ in 0..10_000_000u64 {
        w.step()?;
        let g = gap(&w);
        match t_start {
            None if g <= 0.0 => t_start = Some(w.time - dt * (-g) / (g_prev - g)),
            Some(t0) if g > 0.0 => {
                let t1 = w.time - dt * g / (g - g_prev);
                return Ok(Impact {
                    t_c: t1 - t0,
                    vel0,
                    vel1: w.particles().vel.clone(),
                    omega1: w.particles().omega.clone(),
                });
            }
            _ => {}
        }
        g_prev = g;
    }
    Err(DemError::BadScene {
        name: "validate".into(),
        reason: "the grains never separated".into(),
    })
}

fn constant(e: f64) -> Material {
    Material {
        restitution: Restitution::Constant(e),
        ..Material::PAPER
    }
}

/// The mean of `f(gap)` over 8 onset phases: `gap` is the initial surface gap (σ) that a
/// closing speed `v` crosses in 10 + phase steps of `dt`.
fn phase_mean<const K: usize>(
    v: f64,
    dt: f64,
    f: impl Fn(f64) -> Result<[f64; K], DemError>,
) -> Result<[f64; K], DemError> {
    let mut sum = [0.0; K];
    for k in 0..8 {
        let phase = (2 * k + 1) as f64 / 16.0;
        let r = f(v * dt * (10.0 + phase))?;
        for i in 0..K {
            sum[i] += r[i] / 8.0;
        }
    }
    Ok(sum)
}

/// Head-on collision of two unit grains at relative speed `v`: (e, t_c), phase mean.
fn binary(material: Material, dt: f64, v: f64) -> Result<(f64, f64), DemError> {
    let [e, t_c] = phase_mean(v, dt, |gap| binary_once(material, dt, v, gap))?;
    Ok((e, t_c))
}

fn binary_once(material: Material, dt: f64, v: f64, gap: f64) -> Result<[f64; 2], DemError> {
    let lab = Lab {
        dt,
        ..Lab::free(material)
    };
    let c = Vector3::new(5.0, 5.0, 5.0);
    let w = lab.world(&[
        (
            c - Vector3::x() * (0.5 + gap / 2.0),
            Vector3::x() * (0.5 * v),
        ),
        (
            c + Vector3::x() * (0.5 + gap / 2.0),
            -Vector3::x() * (0.5 * v),
        ),
    ])?;
    let im = impact(w, |w| {
        let p = w.particles();
        (p.pos[1] - p.pos[0]).norm() - 1.0
    })?;
    let e = (im.vel1[1].x - im.vel1[0].x) / (im.vel0[0].x - im.vel0[1].x);
    Ok([e, im.t_c])
}

/// Head-on collision of species `a` and `b` (`b = None`: `a` on the plate at rest) at closing
/// speed `v` (√(gσ)), dt = t_c/50: [e, t_c (τ)] of one onset. The box's periodic width is
/// 3 (largest diameter + skin) + 1 σ, the least the cell list allows, plus room.
fn mixed_once(
    material: Material,
    (a, b): (Species, Option<Species>),
    v: f64,
    gap: f64,
) -> Result<[f64; 2], DemError> {
    let species: Vec<Species> = std::iter::once(a).chain(b).collect();
    let coeffs = CoeffTable::uniform(&species, &material);
    let ra = 0.5 * a.diameter;
    let max_d = species.iter().map(|s| s.diameter).fold(0.0, f64::max);
    let ly = 3.0 * (max_d + WorldConfig::DEFAULT.skin) + 1.0;
    let mut p = Particles::new();
    let c = Vector3::new(2.0 * max_d, 0.5 * ly, 2.0 * max_d);
    let plate = match b {
        Some(b) => {
            let rb = 0.5 * b.diameter;
            // Equal and opposite momenta: closing speed v.
            let (ma, mb) = (a.mass(), b.mass());
            let (va, vb) = (v * mb / (ma + mb), v * ma / (ma + mb));
            p.push(
                &a,
                0,
                c - Vector3::x() * (ra + gap / 2.0),
                Vector3::x() * va,
            );
            p.push(
                &b,
                1,
                c + Vector3::x() * (rb + gap / 2.0),
                -Vector3::x() * vb,
            );
            Plate::None
        }
        None => {
            p.push(&a, 0, Vector3::new(c.x, c.y, ra + gap), -Vector3::z() * v);
            Plate::Static { z: 0.0 }
        }
    };
    let config = WorldConfig {
        dt: material.t_c / 50.0,
        gravity: 0.0,
        ly,
        ..WorldConfig::DEFAULT
    };
    let w = World::new(p, species, coeffs, config, plate)?;
    let two = b.is_some();
    let sum = ra + b.map_or(0.0, |b| 0.5 * b.diameter);
    let im = impact(w, |w| {
        let p = w.particles();
        if two {
            (p.pos[1] - p.pos[0]).norm() - sum
        } else {
            p.pos[0].z - ra
        }
    })?;
    let e = if two {
        (im.vel1[1].x - im.vel1[0].x) / (im.vel0[0].x - im.vel0[1].x)
    } else {
        im.vel1[0].z / v
    };
    Ok([e, im.t_c])
}

/// Head-on collision of a grain of species `a` with one of species `b` (`None`: with the plate
/// at rest), both built from one `material` by [`CoeffTable::uniform`], at closing speed `v`
/// (√(gσ)), dt = t_c/50, no gravity: (e, t_c in τ), the mean over 8 onset phases (module
/// docs). The harness behind [`mixture`]; public for the extreme-range tests.
pub fn species_head_on(
    material: Material,
    a: Species,
    b: Option<Species>,
    v: f64,
) -> Result<(f64, f64), DemError> {
    let [e, t_c] = phase_mean(v, material.t_c / 50.0, |gap| {
        mixed_once(material, (a, b), v, gap)
    })?;
    Ok((e, t_c))
}

/// Head-on collision of two unit grains at closing speed `v` (√(gσ)) with time step `dt` (τ),
/// no gravity: (e, t_c in τ), the mean over 8 onset phases. The harness behind [`head_on`].
pub fn unit_head_on(material: Material, dt: f64, v: f64) -> Result<(f64, f64), DemError> {
    binary(material, dt, v)
}

/// What an oblique impact on the plate changed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObliqueImpact {
    /// Normal restitution.
    pub e: f64,
    /// Contact time (τ).
    pub t_c: f64,
    /// Loss of tangential velocity of the centre, Δv_t (√(gσ)).
    pub dv_t: f64,
    /// Spin gained about the axis the sliding drives, |Δω| (1/τ).
    pub d_omega: f64,
    /// Tangential restitution of the contact point, β = −g_t'/g_t (Walton's convention).
    pub beta: f64,
}

/// A unit grain without spin hitting the plate at rest with normal speed `v_n` and tangential
/// speed `v_t` (√(gσ)), dt = t_c/50, no gravity: the mean over 8 onset phases. The harness
/// behind [`oblique`]; public for the extreme-friction tests.
pub fn oblique_plate_impact(
    material: Material,
    v_n: f64,
    v_t: f64,
) -> Result<ObliqueImpact, DemError> {
    let [e, t_c, dv_t, d_omega] = on_wall(material, "plate", v_n, v_t)?;
    // Contact-point slip after: v_t' − a ω' (ω about n × t = z × x = y, a = 1/2).
    let g1 = v_t - dv_t - 0.5 * d_omega;
    Ok(ObliqueImpact {
        e,
        t_c,
        dv_t,
        d_omega,
        beta: if v_t != 0.0 { -g1 / v_t } else { f64::NAN },
    })
}

/// Mixtures (docs/physics.md): per-pair coefficients make e and t_c the same for bronze-bronze,
/// glass-bronze, glass-glass and glass-plate contacts. Glass: 650 µm, 2,500 kg/m³ against
/// bronze σ = 165 µm, 8,300 kg/m³ (diameter 3.94 σ, mass 18.4 m). Constant e = 0.7, within
/// 1.5 % (e) and 1 % (t_c).
pub fn mixture(_quick: bool) -> Vec<Row> {
    let m = constant(0.7);
    let glass = Species {
        diameter: 650.0 / 165.0,
        density: Species::UNIT.density * 2500.0 / 8300.0,
    };
    let bronze = Species::UNIT;
    let mut rows = Vec::new();
    for (name, a, b) in [
        ("glass-bronze", glass, Some(bronze)),
        ("glass-glass", glass, Some(glass)),
        ("glass-plate", glass, None),
    ] {
        let check = format!("mixture {name} v=1");
        match species_head_on(m, a, b, 1.0) {
            Ok((e, tc)) => {
                rows.push(Row::relative(format!("{check}: e"), 0.7, e, 0.015));
                rows.push(Row::relative(format!("{check}: t_c (τ)"), m.t_c, tc, 0.01));
            }
            Err(err) => rows.push(Row::error(&check, &err)),
        }
    }
    rows
}

/// Binary head-on e and t_c for e ∈ {0.1, 0.5, 0.7, 0.9, 1.0} at several impact speeds
/// (constant e); e within 1.5 % at dt = t_c/50 and 0.6 % at t_c/100 (docs/engine.md, "Validation", LAMMPS gives
/// 0.7076 and 0.7037 for 0.7), t_c within 1 %.
pub fn head_on(quick: bool) -> Vec<Row> {
    let mut rows = Vec::new();
    for e in [0.1, 0.5, 0.7, 0.9, 1.0] {
        let speeds: &[f64] = if quick && e != 0.7 {
            &[1.0]
        } else {
            &[0.1, 1.0, 5.0]
        };
        let m = constant(e);
        let mut cases: Vec<(f64, f64, f64)> = speeds.iter().map(|&v| (50.0, v, 0.015)).collect();
        if !quick {
            cases.push((100.0, 1.0, 0.006));
        }
        for (div, v, tol) in cases {
            let name = format!("head-on e={e} v={v} dt=t_c/{div}");
            match binary(m, m.t_c / div, v) {
                Ok((em, tc)) => {
                    rows.push(Row::relative(format!("{name}: e"), e, em, tol));
                    rows.push(Row::relative(format!("{name}: t_c (τ)"), m.t_c, tc, 0.01));
                }
                Err(err) => rows.push(Row::error(&name, &err)),
            }
        }
    }
    rows
}

/// The paper's e(v) = 1 − 0.3 v^{3/4} (v < √(gσ)), 0.7 above, capped at 0.95: measured e of
/// head-on collisions against the rule at the impact speed, within 1.5 %.
pub fn velocity_dependent(quick: bool) -> Vec<Row> {
    let speeds: &[f64] = if quick {
        &[0.2, 0.5, 2.0]
    } else {
        &[0.02, 0.1, 0.2, 0.5, 0.8, 2.0]
    };
    let m = Material::PAPER;
    speeds
        .iter()
        .map(|&v| {
            let name = format!("e(v) rule, head-on v={v}: e");
            match binary(m, m.t_c / 50.0, v) {
                Ok((e, _)) => Row::relative(name, restitution_at(v, &m.restitution), e, 0.015),
                Err(err) => Row::error(&name, &err),
            }
        })
        .collect()
}

/// A unit grain hitting a wall plane at normal speed `v` with tangential speed `vt`, spin 0:
/// (e, t_c, Δv_t, Δω about the axis that the sliding drives), phase mean.
fn on_wall(material: Material, wall: &str, v: f64, vt: f64) -> Result<[f64; 4], DemError> {
    phase_mean(v, material.t_c / 50.0, |gap| {
        on_wall_once(material, wall, (v, vt), gap)
    })
}

fn on_wall_once(
    material: Material,
    wall: &str,
    (v, vt): (f64, f64),
    gap: f64,
) -> Result<[f64; 4], DemError> {
    let mut lab = Lab::free(material);
    let a = 0.5 + gap;
    let (pos, vel, n) = match wall {
        "plate" => {
            lab.plate = Plate::Static { z: 0.0 };
            (
                Vector3::new(5.0, 5.0, a),
                Vector3::new(vt, 0.0, -v),
                Vector3::z(),
            )
        }
        "left" => {
            lab.sidewalls = Some(20.0);
            (
                Vector3::new(a, 5.0, 5.0),
                Vector3::new(-v, 0.0, vt),
                Vector3::x(),
            )
        }
        _ => {
            lab.sidewalls = Some(20.0);
            (
                Vector3::new(20.0 - a, 5.0, 5.0),
                Vector3::new(v, 0.0, vt),
                -Vector3::x(),
            )
        }
    };
    let w = lab.world(&[(pos, vel)])?;
    let im = impact(w, |w| {
        let x = w.particles().pos[0];
        match wall {
            "plate" => x.z - 0.5,
            "left" => x.x - 0.5,
            _ => 19.5 - x.x,
        }
    })?;
    let e = im.vel1[0].dot(&n) / v;
    // Tangential direction t and the spin axis n × t that friction drives.
    let t = (vel - n * vel.dot(&n))
        .try_normalize(1e-12)
        .unwrap_or(Vector3::zeros());
    let dvt = (im.vel0[0] - im.vel1[0]).dot(&t);
    let dw = im.omega1[0].dot(&n.cross(&t)).abs();
    Ok([e, im.t_c, dvt, dw])
}

/// Grain-plate and grain-wall e and t_c equal grain-grain's (k_wall = 2 k_pair).
pub fn walls(quick: bool) -> Vec<Row> {
    let mut rows = Vec::new();
    let es: &[f64] = if quick { &[0.7] } else { &[0.1, 0.7, 0.9] };
    let speeds: &[f64] = if quick { &[1.0] } else { &[0.2, 1.0, 3.0] };
    for &e in es {
        for wall in ["plate", "left", "right"] {
            for &v in speeds {
                let name = format!("grain-{wall} e={e} v={v}");
                let m = constant(e);
                match on_wall(m, wall, v, 0.0) {
                    Ok(r) => {
                        rows.push(Row::relative(format!("{name}: e"), e, r[0], 0.015));
                        rows.push(Row::relative(format!("{name}: t_c (τ)"), m.t_c, r[1], 0.01));
                    }
                    Err(err) => rows.push(Row::error(&name, &err)),
                }
            }
        }
    }
    rows
}

/// Oblique impact on the plate, ψ = g_t/g_n: in the sliding regime (ψ ≥ 3) Walton's
/// Δv_t = μ(1+e)v_n and Δω = (5/2)μ(1+e)v_n/a within 2 %; for ψ ≤ 2 the tangential
/// restitution β = −g_t'/g_t is reported against Walton's β0 = 0.35 (γ_t = γ_n, constant
/// e = 0.7; docs/physics.md expects ≈ 0.33 for small ψ, 0.28–0.24 at ψ = 1–2).
pub fn oblique(quick: bool) -> Vec<Row> {
    let m = constant(0.7);
    let (e, mu, vn) = (0.7, m.mu, 1.0);
    let mut rows = Vec::new();
    let psis: &[f64] = if quick { &[5.0] } else { &[3.0, 5.0, 10.0] };
    for &psi in psis {
        let name = format!("oblique plate impact ψ={psi}");
        match on_wall(m, "plate", vn, psi * vn) {
            Ok(r) => {
                let dv = mu * (1.0 + e) * vn;
                rows.push(Row::relative(format!("{name}: Δv_t"), dv, r[2], 0.02));
                rows.push(Row::relative(
                    format!("{name}: Δω"),
                    2.5 * dv / 0.5,
                    r[3],
                    0.02,
                ));
            }
            Err(err) => rows.push(Row::error(&name, &err)),
        }
    }
    if !quick {
        for psi in [0.5, 1.0, 2.0] {
            let name = format!("oblique plate impact ψ={psi}: β");
            match on_wall(m, "plate", vn, psi * vn) {
                Ok(r) => {
                    // Contact-point slip after: v_t' − a ω' (ω about n × t = z × x = y).
                    let gt0 = psi * vn;
                    let gt1 = gt0 - r[2] - 0.5 * r[3];
                    let beta = -gt1 / gt0;
                    rows.push(Row {
                        check: name,
                        expected: "0.35 (Walton β0)".into(),
                        measured: format!("{beta:.4}"),
                        tolerance: "reported".into(),
                        verdict: super::Verdict::Info,
                    });
                }
                Err(err) => rows.push(Row::error(&name, &err)),
            }
        }
    }
    rows
}

/// A sphere set sliding at v0 on the plate at rest (gravity on, resting at its equilibrium
/// overlap): rolls from t* = 2v0/(7μg) at v = 5v0/7. t* within 2 % (first zero of the slip
/// a ω − v, interpolated), v within 1 %.
pub fn sliding_to_rolling(_quick: bool) -> Vec<Row> {
    let m = constant(0.7);
    let v0 = 1.0;
    let mut lab = Lab::free(m);
    lab.gravity = 1.0;
    lab.plate = Plate::Static { z: 0.0 };
    let k_wall = crate::dem::PairCoeffs::new(&m, 1.0).k_n;
    let z = 0.5 - 1.0 / k_wall;
    let name = "sliding → rolling, v0=1";
    let mut w = match lab.world(&[(Vector3::new(5.0, 5.0, z), Vector3::x() * v0)]) {
        Ok(w) => w,
        Err(e) => return vec![Row::error(name, &e)],
    };
    let t_expect = 2.0 * v0 / (7.0 * m.mu);
    let slip = |w: &World| w.particles().vel[0].x - 0.5 * w.particles().omega[0].y;
    let (mut s_prev, mut t_star) = (slip(&w), None);
    let (mut v_sum, mut v_n) = (0.0, 0usize);
    while w.time < 2.5 * t_expect {
        if let Err(e) = w.step() {
            return vec![Row::error(name, &e)];
        }
        let s = slip(&w);
        if t_star.is_none() && s <= 0.0 {
            t_star = Some(w.time - w.config.dt * (-s) / (s_prev - s));
        }
        s_prev = s;
        if w.time > 1.5 * t_expect {
            v_sum += w.particles().vel[0].x;
            v_n += 1;
        }
    }
    vec![
        Row::relative(
            format!("{name}: t* (τ)"),
            t_expect,
            t_star.unwrap_or(f64::NAN),
            0.02,
        ),
        Row::relative(
            format!("{name}: v rolling"),
            5.0 * v0 / 7.0,
            v_sum / v_n as f64,
            0.01,
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::super::Verdict;
    use super::*;

    fn all_pass(rows: &[Row]) {
        for r in rows {
            assert_ne!(r.verdict, Verdict::Fail, "{r:?}");
        }
    }

    #[test]
    fn mixture_all() {
        all_pass(&mixture(false));
    }
    #[test]
    fn head_on_quick() {
        all_pass(&head_on(true));
    }
    #[test]
    fn velocity_dependent_quick() {
        all_pass(&velocity_dependent(true));
    }
    #[test]
    fn walls_quick() {
        all_pass(&walls(true));
    }
    #[test]
    fn oblique_quick() {
        all_pass(&oblique(true));
    }
    #[test]
    fn sliding_to_rolling_all() {
        all_pass(&sliding_to_rolling(false));
    }
    /// The full collision set: `cargo test -p kinkseg-sim -- --ignored collisions`.
    #[test]
    #[ignore]
    fn collisions_full() {
        all_pass(&head_on(false));
        all_pass(&velocity_dependent(false));
        all_pass(&walls(false));
        all_pass(&oblique(false));
    }
}
