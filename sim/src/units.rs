//! Reduced units of the DEM and the one type that converts them to and from SI.
//!
//! Inside the DEM every quantity is reduced: length in σ (the small grains' diameter), mass in m
//! (a small grain's mass), time in τ = √(σ/g), so that g = 1 (docs/physics.md, "Conventions"). Velocities are then in
//! √(gσ), accelerations in g, forces in mg, stiffnesses in mg/σ. Kernels never convert; only
//! the boundaries (scenes, drive, output) call [`Scales`].

use crate::drive::STANDARD_GRAVITY;

/// The SI size of the reduced units: σ (m), m (kg) and g (m/s²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scales {
    /// σ, the small grains' diameter (m).
    pub sigma_m: f64,
    /// m, a small grain's mass (kg).
    pub mass_kg: f64,
    /// g (m/s²); [`STANDARD_GRAVITY`] unless a scene says otherwise.
    pub gravity_m_s2: f64,
}

impl Scales {
    /// Scales from the small grains' diameter (m) and density (kg/m³), standard gravity.
    pub fn from_grain(diameter_m: f64, density_kg_m3: f64) -> Self {
        let mass_kg = density_kg_m3 * std::f64::consts::PI * diameter_m.powi(3) / 6.0;
        Self {
            sigma_m: diameter_m,
            mass_kg,
            gravity_m_s2: STANDARD_GRAVITY,
        }
    }

    /// τ = √(σ/g) (s).
    pub fn tau_s(&self) -> f64 {
        (self.sigma_m / self.gravity_m_s2).sqrt()
    }

    /// The velocity unit √(gσ) (m/s).
    pub fn velocity_m_s(&self) -> f64 {
        (self.gravity_m_s2 * self.sigma_m).sqrt()
    }

    /// Reduced length (σ) from metres.
    pub fn length_to_red(&self, m: f64) -> f64 {
        m / self.sigma_m
    }
    /// Metres from a reduced length (σ).
    pub fn length_to_si(&self, red: f64) -> f64 {
        red * self.sigma_m
    }
    /// Reduced time (τ) from seconds.
    pub fn time_to_red(&self, s: f64) -> f64 {
        s / self.tau_s()
    }
    /// Seconds from a reduced time (τ).
    pub fn time_to_si(&self, red: f64) -> f64 {
        red * self.tau_s()
    }
    /// Reduced velocity (√(gσ)) from m/s.
    pub fn velocity_to_red(&self, m_s: f64) -> f64 {
        m_s / self.velocity_m_s()
    }
    /// m/s from a reduced velocity (√(gσ)).
    pub fn velocity_to_si(&self, red: f64) -> f64 {
        red * self.velocity_m_s()
    }
    /// Reduced acceleration (g) from m/s².
    pub fn accel_to_red(&self, m_s2: f64) -> f64 {
        m_s2 / self.gravity_m_s2
    }
    /// Reduced mass (m) from kg.
    pub fn mass_to_red(&self, kg: f64) -> f64 {
        kg / self.mass_kg
    }
    /// Reduced density (m/σ³) from kg/m³.
    pub fn density_to_red(&self, kg_m3: f64) -> f64 {
        kg_m3 * self.sigma_m.powi(3) / self.mass_kg
    }
    /// Joules from a reduced energy (mgσ).
    pub fn energy_to_si(&self, red: f64) -> f64 {
        red * self.mass_kg * self.gravity_m_s2 * self.sigma_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn design_numbers_for_165_um() {
        // docs/physics.md: σ = 165 µm gives τ = 4.101 ms and √(gσ) = 4.023 cm/s.
        let s = Scales::from_grain(165e-6, 8300.0);
        assert_relative_eq!(s.tau_s(), 4.1019e-3, max_relative = 1e-4);
        assert_relative_eq!(s.velocity_m_s(), 0.040225, max_relative = 1e-4);
        // 70 Hz: one cycle is 3.48 τ.
        assert_relative_eq!(s.time_to_red(1.0 / 70.0), 3.4827, max_relative = 1e-4);
        // The small grain's own density is 6/π m/σ³ (so that its mass is 1).
        assert_relative_eq!(
            s.density_to_red(8300.0),
            6.0 / std::f64::consts::PI,
            max_relative = 1e-12
        );
        assert_relative_eq!(
            s.length_to_si(s.length_to_red(0.3)),
            0.3,
            max_relative = 1e-15
        );
    }
}
