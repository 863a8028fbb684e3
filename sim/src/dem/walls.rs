//! The container's walls as contacts of infinite mass (docs/physics.md): the plate (a horizontal
//! plane at z_p(t) moving with v_p(t), normal +z), and the rigid sidewalls at x = 0 (normal +x)
//! and x = Lx (normal −x). y is periodic and the top is open. Reduced units.
//!
//! The same contact composition as grain-grain ([`super::contact::contact_force`]; only the
//! geometry differs: a plane's normal and distance, the wall's velocity, no spin of its own)
//! with the species-wall coefficients (m_eff = m_i), so e and t_c equal grain-grain's.

use nalgebra::Vector3;

use super::contact::{ContactGeometry, PairCoeffs, contact_force};
use super::neighbor::ContactHistory;

/// Which wall: index into a grain's wall histories.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wall {
    /// The vibrating plate (bottom).
    Plate = 0,
    /// The sidewall at x = 0.
    Left = 1,
    /// The sidewall at x = Lx.
    Right = 2,
}

/// Where the walls are at this instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallsNow {
    /// Plate height z_p (σ) and velocity v_p (√(gσ)); `None` without a plate.
    pub plate: Option<(f64, f64)>,
    /// Lx (σ) when there are sidewalls.
    pub sidewalls: Option<f64>,
}

/// One grain's kinematics, as the wall kernel needs them.
#[derive(Debug, Clone, Copy)]
pub struct GrainKin {
    /// Position (σ).
    pub pos: Vector3<f64>,
    /// Velocity (√(gσ)).
    pub vel: Vector3<f64>,
    /// Angular velocity (1/τ).
    pub omega: Vector3<f64>,
    /// Velocity predicted to the force time (√(gσ)), for the dashpots.
    pub vel_pred: Vector3<f64>,
    /// Angular velocity predicted to the force time (1/τ).
    pub omega_pred: Vector3<f64>,
    /// Radius (σ).
    pub radius: f64,
}

impl GrainKin {
    /// From a grain's packed kinematics.
    #[inline]
    pub fn of(b: &crate::dem::state::Body) -> Self {
        Self {
            pos: b.pos,
            vel: b.vel,
            omega: b.omega,
            vel_pred: b.vel_pred,
            omega_pred: b.omega_pred,
            radius: b.radius,
        }
    }
}

/// A wall as a plane: unit normal into the box, the grain centre's distance from the plane
/// along it, the wall's velocity.
#[derive(Debug, Clone, Copy)]
pub struct Plane {
    /// Unit normal pointing into the box (σ⁰).
    pub normal: Vector3<f64>,
    /// Signed distance of the grain's centre from the plane (σ).
    pub distance: f64,
    /// Velocity of the wall (√(gσ)).
    pub velocity: Vector3<f64>,
}

/// Force (mg) and torque (mgσ) on a grain touching a wall, plus the overlap (σ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallOut {
    /// Force on the grain.
    pub force: Vector3<f64>,
    /// Torque on the grain.
    pub torque: Vector3<f64>,
    /// Overlap δ = a − distance.
    pub overlap: f64,
}

/// Grain-plane contact: updates the history and its `active` flag (cleared when apart) and
/// returns the force if touching.
#[inline]
pub fn plane_contact(
    g: &GrainKin,
    plane: &Plane,
    c: &PairCoeffs,
    dt: f64,
    (hist, active): (&mut ContactHistory, &mut bool),
) -> Option<WallOut> {
    let overlap = g.radius - plane.distance;
    if overlap <= 0.0 {
        *active = false;
        return None;
    }
    let geometry = ContactGeometry {
        n: plane.normal,
        overlap,
        v_rel: g.vel - plane.velocity,
        v_rel_pred: g.vel_pred - plane.velocity,
        // Contact point at −a n from the centre: its velocity v − a ω × n.
        spin: g.omega * g.radius,
        spin_pred: g.omega_pred * g.radius,
    };
    let f = contact_force(&geometry, c, dt, (hist, active));
    Some(WallOut {
        force: f.force,
        torque: -(f.n_cross_ft * g.radius),
        overlap,
    })
}

/// The planes a grain at `pos` may touch now, with their wall index.
#[inline]
pub fn planes(walls: &WallsNow, pos: &Vector3<f64>) -> [(Wall, Option<Plane>); 3] {
    let plate = walls.plate.map(|(z, v)| Plane {
        normal: Vector3::z(),
        distance: pos.z - z,
        velocity: Vector3::new(0.0, 0.0, v),
    });
    let (left, right) = match walls.sidewalls {
        Some(lx) => (
            Some(Plane {
                normal: Vector3::x(),
                distance: pos.x,
                velocity: Vector3::zeros(),
            }),
            Some(Plane {
                normal: -Vector3::x(),
                distance: lx - pos.x,
                velocity: Vector3::zeros(),
            }),
        ),
        None => (None, None),
    };
    [
        (Wall::Plate, plate),
        (Wall::Left, left),
        (Wall::Right, right),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::contact::{Material, Restitution};
    use approx::assert_relative_eq;

    #[test]
    fn plate_contact_hand_value() {
        // Grain radius 0.5 at z = 0.49 above a plate at 0 moving up at 0.2, grain falling at
        // −0.3: δ = 0.01, v_n = −0.5. k_n = m ω0² with e = 0.7, t_c = 0.005, m = 1:
        // 399 872.8 · 0.01 = 3998.73; γ_n = 142.670, damping m γ v = 71.335 → F = 4070.06.
        let m = Material {
            restitution: Restitution::Constant(0.7),
            ..Material::PAPER
        };
        let c = PairCoeffs::new(&m, 1.0);
        let g = GrainKin {
            pos: Vector3::new(1.0, 1.0, 0.49),
            vel: Vector3::new(0.0, 0.0, -0.3),
            omega: Vector3::zeros(),
            vel_pred: Vector3::new(0.0, 0.0, -0.3),
            omega_pred: Vector3::zeros(),
            radius: 0.5,
        };
        let w = WallsNow {
            plate: Some((0.0, 0.2)),
            sidewalls: Some(10.0),
        };
        let ps = planes(&w, &g.pos);
        let (mut h, mut on) = (ContactHistory::default(), false);
        let out = plane_contact(&g, &ps[0].1.unwrap(), &c, 1e-4, (&mut h, &mut on)).unwrap();
        assert_relative_eq!(out.force.z, 3998.728 + 71.335, max_relative = 1e-5);
        assert_relative_eq!(out.overlap, 0.01, max_relative = 1e-12);
        assert!(on);
        // The sidewalls are far: no contact, history stays clear.
        let (mut h2, mut on2) = (ContactHistory::default(), false);
        assert!(plane_contact(&g, &ps[1].1.unwrap(), &c, 1e-4, (&mut h2, &mut on2)).is_none());
        assert!(!on2);
    }

    #[test]
    fn sliding_on_a_wall_gives_torque_of_the_right_sign() {
        // A grain sliding in +x on the plate: friction in −x at the contact point below the
        // centre turns it so that it starts rolling in +x: ω_y > 0 (ω × (−a z) = +x for ω_y > 0).
        let c = PairCoeffs::new(&Material::PAPER, 1.0);
        let g = GrainKin {
            pos: Vector3::new(1.0, 1.0, 0.49999),
            vel: Vector3::new(1.0, 0.0, 0.0),
            omega: Vector3::zeros(),
            vel_pred: Vector3::new(1.0, 0.0, 0.0),
            omega_pred: Vector3::zeros(),
            radius: 0.5,
        };
        let plane = planes(
            &WallsNow {
                plate: Some((0.0, 0.0)),
                sidewalls: None,
            },
            &g.pos,
        )[0]
        .1
        .unwrap();
        let (mut h, mut on) = (ContactHistory::default(), false);
        let out = plane_contact(&g, &plane, &c, 1e-4, (&mut h, &mut on)).unwrap();
        assert!(out.force.x < 0.0);
        assert!(out.torque.y > 0.0);
        // Sliding from the first step: at the cap μ F_n.
        assert_relative_eq!(-out.force.x, 0.5 * out.force.z, max_relative = 1e-12);
    }
}
