//! The scene's contact law in LAMMPS's `granular` model.
//!
//! kinkseg's contact (docs/physics.md) is a linear spring-dashpot with k_n = m_eff (π² + ln² e)/t_c²
//! and the force m_eff γ_n v_n, a Cundall-Strack tangential spring k_t with history and dashpot
//! m_eff γ_t, capped at μ F_n. LAMMPS's `hooke` normal model with `damping mass_velocity` and the
//! `linear_history` tangential model are the same law: `hooke k_n γ_n`, `tangential
//! linear_history k_t γ_t/γ_n μ` (LAMMPS scales both dashpots by m_eff). A head-on pair at
//! e = 0.7, t_c = 0.005 τ, dt = t_c/50 leaves with e = 0.7076 in LAMMPS 2021 (the design's
//! value at t_c/50).
//!
//! What LAMMPS cannot do: a damping set per contact from its impact speed (the paper's
//! e(v) rule). A deck uses one e for every contact, the rule's value at the plate's peak
//! speed V_max ([`deck_restitution`]); constant-e scenes keep their e.

use kinkseg_sim::dem::PairCoeffs;
use kinkseg_sim::dem::contact::{damping_for_restitution, restitution_at};
use kinkseg_sim::scene::Scene;

/// The coefficients of one LAMMPS `granular` contact (reduced units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Granular {
    /// k_n (mg/σ).
    pub k_n: f64,
    /// γ_n (1/τ): LAMMPS's damping η_n0 under `damping mass_velocity`.
    pub gamma_n: f64,
    /// k_t (mg/σ).
    pub k_t: f64,
    /// γ_t/γ_n (LAMMPS's x_γ,t).
    pub x_gamma_t: f64,
    /// μ.
    pub mu: f64,
}

impl Granular {
    /// The contact of `c` at the constant restitution `e`.
    pub fn from_coeffs(c: &PairCoeffs, e: f64) -> Self {
        let gamma_n = damping_for_restitution(e, c.omega0_sq.sqrt());
        Self {
            k_n: c.k_n,
            gamma_n,
            k_t: c.k_t,
            x_gamma_t: c.gamma_t_ratio,
            mu: c.mu,
        }
    }

    /// The model's words after `pair_coeff I J` or `wall/gran[/region] ... granular`.
    pub fn words(&self) -> String {
        format!(
            "hooke {:e} {:e} tangential linear_history {:e} {} {} damping mass_velocity",
            self.k_n, self.gamma_n, self.k_t, self.x_gamma_t, self.mu
        )
    }
}

/// The one e a deck uses, with the speed (√(gσ)) it was taken at: a constant e is itself;
/// the paper's e(v) is taken at the plate's peak speed V_max, the scale of the layer's impact
/// on the plate (above √(gσ) it is ε).
pub fn deck_restitution(scene: &Scene) -> (f64, f64) {
    let v = scene
        .scales
        .velocity_to_red(scene.drive.amplitude_m * scene.drive.omega());
    (restitution_at(v, &scene.material.restitution), v)
}

/// Every species pair (a ≤ b, 0-based) and every species-wall contact at the deck's e.
pub fn table(scene: &Scene) -> (Vec<(usize, usize, Granular)>, Vec<Granular>) {
    let (e, _) = deck_restitution(scene);
    let n = scene.coeffs.n_species;
    let mut pairs = Vec::new();
    for a in 0..n {
        for b in a..n {
            pairs.push((
                a,
                b,
                Granular::from_coeffs(&scene.coeffs.pair[a * n + b], e),
            ));
        }
    }
    let walls = scene
        .coeffs
        .wall
        .iter()
        .map(|c| Granular::from_coeffs(c, e))
        .collect();
    (pairs, walls)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use kinkseg_sim::dem::{Material, Restitution};

    #[test]
    fn the_designs_hand_values() {
        // docs/physics.md's hand computation: e = 0.7, t_c = 0.005, m_eff = 0.5 →
        // k_n = 199 936.4, γ_n = 142.670; the wall (m_eff = 1) twice the k_n, the same γ_n.
        let m = Material {
            restitution: Restitution::Constant(0.7),
            ..Material::PAPER
        };
        let g = Granular::from_coeffs(&PairCoeffs::new(&m, 0.5), 0.7);
        assert_relative_eq!(g.k_n, 199_936.4, max_relative = 1e-6);
        assert_relative_eq!(g.gamma_n, 142.670, max_relative = 1e-5);
        assert_relative_eq!(g.k_t, g.k_n * 2.0 / 7.0, max_relative = 1e-12);
        let w = Granular::from_coeffs(&PairCoeffs::new(&m, 1.0), 0.7);
        assert_relative_eq!(w.k_n, 2.0 * g.k_n, max_relative = 1e-12);
        assert_relative_eq!(w.gamma_n, g.gamma_n, max_relative = 1e-12);
        assert!(g.words().starts_with("hooke 1.99936"));
        assert!(g.words().ends_with("1 0.5 damping mass_velocity"));
    }

    #[test]
    fn paper_rule_taken_at_v_max() {
        let scene = kinkseg_sim::scene::SceneFile::from_toml(
            crate::io::scenes::DEM
                .iter()
                .find(|s| s.name == "paper-fig2")
                .unwrap()
                .toml,
        )
        .unwrap()
        .resolve()
        .unwrap();
        let (e, v) = deck_restitution(&scene);
        // 5.2 g at 69 Hz: V_max = 0.1176 m/s = 2.92 √(gσ), above v0 = 1: e = ε = 0.7.
        assert_relative_eq!(v, 0.1176 / 0.04023, max_relative = 5e-3);
        assert_eq!(e, 0.7);
    }
}
