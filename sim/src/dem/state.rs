//! Particle state as plain data: a struct of `Vec`s, one entry per grain (reduced units: σ, m, τ).
//!
//! Positions are in the lab frame, z up. `pos.y` is kept in [0, Ly) at every neighbour rebuild
//! and `image_y` counts the wraps, so the unwrapped y is `pos.y + image_y·Ly` (docs/file-formats.md's
//! `y_m` is the unwrapped one).

use nalgebra::Vector3;

/// A grain species: diameter (σ) and density (m/σ³; a small grain has 6/π, so its mass is 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Species {
    /// Diameter (σ).
    pub diameter: f64,
    /// Density (m/σ³).
    pub density: f64,
}

impl Species {
    /// The small grain that defines the units: diameter 1, mass 1.
    pub const UNIT: Species = Species {
        diameter: 1.0,
        density: 6.0 / std::f64::consts::PI,
    };

    /// Mass (m) of one grain.
    pub fn mass(&self) -> f64 {
        self.density * std::f64::consts::PI * self.diameter.powi(3) / 6.0
    }

    /// Moment of inertia of a solid sphere, I = (2/5) m a² (m σ²).
    pub fn inertia(&self) -> f64 {
        0.4 * self.mass() * (0.5 * self.diameter).powi(2)
    }
}

/// All grains, struct of Vecs (reduced units). Every Vec has one entry per grain, in id order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Particles {
    /// Position (σ), y wrapped into [0, Ly) at rebuilds.
    pub pos: Vec<Vector3<f64>>,
    /// Velocity (√(gσ)).
    pub vel: Vec<Vector3<f64>>,
    /// Angular velocity (1/τ).
    pub omega: Vec<Vector3<f64>>,
    /// Force of the last evaluation (mg). Between the half kick and the new evaluation it also
    /// gives the velocity the dashpots see, v + (dt/2) F/m ([`super::integrate`]).
    pub force: Vec<Vector3<f64>>,
    /// Torque of the last evaluation (mgσ).
    pub torque: Vec<Vector3<f64>>,
    /// Radius a (σ).
    pub radius: Vec<f64>,
    /// Mass (m).
    pub mass: Vec<f64>,
    /// 1/mass (1/m).
    pub inv_mass: Vec<f64>,
    /// 1/I (1/(mσ²)).
    pub inv_inertia: Vec<f64>,
    /// Index into the species list.
    pub species: Vec<u16>,
    /// How many times y has been wrapped by +Ly (unwrapped y = pos.y + image_y·Ly).
    pub image_y: Vec<i32>,
}

impl Particles {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of grains.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there is no grain.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Adds a grain of `species` (index `species_index`) at `pos` with velocity `vel`, at rest
    /// in rotation.
    pub fn push(
        &mut self,
        species: &Species,
        species_index: u16,
        pos: Vector3<f64>,
        vel: Vector3<f64>,
    ) {
        self.pos.push(pos);
        self.vel.push(vel);
        self.omega.push(Vector3::zeros());
        self.force.push(Vector3::zeros());
        self.torque.push(Vector3::zeros());
        self.radius.push(0.5 * species.diameter);
        self.mass.push(species.mass());
        self.inv_mass.push(1.0 / species.mass());
        self.inv_inertia.push(1.0 / species.inertia());
        self.species.push(species_index);
        self.image_y.push(0);
    }

    /// Kinetic energy, translational + rotational (mgσ), summed in id order.
    pub fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..self.len() {
            e += 0.5 * self.mass[i] * self.vel[i].norm_squared()
                + 0.5 * self.omega[i].norm_squared() / self.inv_inertia[i];
        }
        e
    }

    /// Centre of mass height (σ), summed in id order.
    pub fn com_z(&self) -> f64 {
        let (mut mz, mut m) = (0.0, 0.0);
        for i in 0..self.len() {
            mz += self.mass[i] * self.pos[i].z;
            m += self.mass[i];
        }
        mz / m
    }

    /// Bytes held by these Vecs (capacity, not length).
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        let v3 = size_of::<Vector3<f64>>();
        (self.pos.capacity()
            + self.vel.capacity()
            + self.omega.capacity()
            + self.force.capacity()
            + self.torque.capacity())
            * v3
            + (self.radius.capacity()
                + self.mass.capacity()
                + self.inv_mass.capacity()
                + self.inv_inertia.capacity())
                * 8
            + self.species.capacity() * 2
            + self.image_y.capacity() * 4
    }
}

/// One grain's kinematics as the pair kernel reads them, packed in two cache lines (128 B):
/// written by the kick+drift stage for every grain each step, so that a pair costs two loads
/// of contiguous data instead of one per field and Vec. Derived data, never the state: the
/// world rebuilds it from [`Particles`] each step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C, align(64))]
pub struct Body {
    /// Position (σ).
    pub pos: Vector3<f64>,
    /// Radius (σ).
    pub radius: f64,
    /// Half-step velocity v_half (√(gσ)): moves the tangential springs.
    pub vel: Vector3<f64>,
    /// Velocity predicted to the force time, v_half + (dt/2) F/m (√(gσ)): for the dashpots.
    pub vel_pred: Vector3<f64>,
    /// Half-step angular velocity (1/τ).
    pub omega: Vector3<f64>,
    /// Angular velocity predicted to the force time (1/τ).
    pub omega_pred: Vector3<f64>,
}

/// Per-species radius, mass and inverses, read by the hot loops instead of the per-grain Vecs
/// (2 bytes of species index per grain instead of 32 bytes of copies). Built from the grains,
/// so it always agrees with them ([`SpeciesTable::of`] checks that it does).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SpeciesTable {
    /// Radius a (σ) per species index.
    pub radius: Vec<f64>,
    /// Mass (m).
    pub mass: Vec<f64>,
    /// 1/mass (1/m).
    pub inv_mass: Vec<f64>,
    /// 1/I (1/(mσ²)).
    pub inv_inertia: Vec<f64>,
}

impl SpeciesTable {
    /// The table of `p`'s grains, or the first grain whose radius, mass or inertia differs from
    /// an earlier grain of its species (every grain of a species must carry the same values).
    pub fn of(p: &Particles) -> Result<Self, usize> {
        let n = p.species.iter().map(|&s| s as usize + 1).max().unwrap_or(0);
        let mut t = SpeciesTable {
            radius: vec![f64::NAN; n],
            mass: vec![f64::NAN; n],
            inv_mass: vec![f64::NAN; n],
            inv_inertia: vec![f64::NAN; n],
        };
        let mut seen = vec![false; n];
        for i in 0..p.len() {
            let s = p.species[i] as usize;
            let v = [p.radius[i], p.mass[i], p.inv_mass[i], p.inv_inertia[i]];
            if !seen[s] {
                seen[s] = true;
                (t.radius[s], t.mass[s], t.inv_mass[s], t.inv_inertia[s]) =
                    (v[0], v[1], v[2], v[3]);
            } else if [t.radius[s], t.mass[s], t.inv_mass[s], t.inv_inertia[s]]
                .iter()
                .zip(v)
                .any(|(a, b)| a.to_bits() != b.to_bits())
            {
                return Err(i);
            }
        }
        Ok(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn unit_species_has_unit_mass_and_two_fifths_inertia() {
        assert_relative_eq!(Species::UNIT.mass(), 1.0, max_relative = 1e-15);
        // I = 2/5 · 1 · 0.5² = 0.1
        assert_relative_eq!(Species::UNIT.inertia(), 0.1, max_relative = 1e-15);
        let big = Species {
            diameter: 2.0,
            density: Species::UNIT.density,
        };
        assert_relative_eq!(big.mass(), 8.0, max_relative = 1e-15);
    }
}
