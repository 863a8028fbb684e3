//! Contact laws (docs/physics.md) as pure kernels of named arguments, and their coefficients per
//! species pair. Reduced units throughout (σ, m, τ; forces in mg).
//!
//! - Normal: linear spring-dashpot, F_n = k_n δ − m_eff γ_n v_n (v_n < 0 approaching), tension
//!   allowed until the overlap δ returns to zero. From a contact time t_c and a restitution e:
//!   k_n = m_eff (π² + ln² e)/t_c², γ_n = −2 ln e/t_c.
//! - Velocity-dependent e(v_n), the rule of the paper's simulation (Bizon et al. 1998):
//!   e = 1 − B v^{3/4} below v0 = √(gσ) = 1, ε above, B = (1 − ε) v0^{−3/4}. The damping is fixed
//!   per contact from the approach speed at first touch; k_n stays at the ε value, so γ_n is the
//!   exact solution for that k_n ([`damping_for_restitution`]), and e is capped at `e_cap` so
//!   that enduring contacts (touching at ~zero speed) stay damped.
//! - Tangential: Cundall-Strack spring with history ξ, k_t = (2/7) k_n, dashpot m_eff γ_t,
//!   capped at μ max(F_n, 0) (LAMMPS `gran/hooke/history`'s rule for the history at the cap).
//!   Decision: no friction while the contact is in tension. LAMMPS caps at μ|F_n|, which lets
//!   the cap act on ∫|F_n| dt ≈ 1.02 J_n and puts Walton's sliding Δv_t = μ(1+e)v_n 2.2 % high
//!   (measured); with max(F_n, 0) it is 1.3 % high (`kinkseg validate`, oblique impact).
//! - Torque on each grain: −a n × F_t; no rolling or twisting resistance.
//! - Walls and the plate: the same laws with m_eff = m_i (infinite mass), so k_wall = m_i ω0² is
//!   twice a pair's k_n for equal masses and e, t_c come out the same as grain-grain.

use nalgebra::Vector3;

use super::neighbor::ContactHistory;

/// How the normal restitution is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Restitution {
    /// The same e for every impact.
    Constant(f64),
    /// The paper's rule: e(v) = 1 − (1 − ε) (v/v0)^{3/4} below v0, ε above; capped at `e_cap`.
    VelocityDependent {
        /// ε, the restitution of fast impacts.
        eps: f64,
        /// v0 (√(gσ)); the paper's is 1.
        v0: f64,
        /// The largest e a contact may get (the damping floor), < 1.
        e_cap: f64,
    },
}

impl Restitution {
    /// The paper's rule with ε = 0.7, v0 = √(gσ) and the default cap [`DEFAULT_E_CAP`].
    pub const PAPER: Restitution = Restitution::VelocityDependent {
        eps: 0.7,
        v0: 1.0,
        e_cap: DEFAULT_E_CAP,
    };

    /// The e that sets k_n (the constant e, or ε).
    pub fn stiffness_e(&self) -> f64 {
        match *self {
            Restitution::Constant(e) => e,
            Restitution::VelocityDependent { eps, .. } => eps,
        }
    }
}

/// Default cap of the velocity-dependent e (the damping floor of enduring contacts): 0.95,
/// i.e. at least 5 % of the relative speed is lost in every contact.
pub const DEFAULT_E_CAP: f64 = 0.95;

/// The material of a contact: t_c, the restitution rule, friction and the tangential ratios.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Contact time t_c (τ).
    pub t_c: f64,
    /// Restitution rule.
    pub restitution: Restitution,
    /// Coulomb friction coefficient μ.
    pub mu: f64,
    /// k_t / k_n (2/7 by default).
    pub kt_ratio: f64,
    /// γ_t / γ_n (1 for the paper's scenes, 1/2 for `bench-layer` as LAMMPS's default).
    pub gamma_t_ratio: f64,
}

impl Material {
    /// docs/physics.md's defaults with the paper's e(v) rule: t_c = 0.005 τ, μ = 0.5,
    /// k_t = 2/7 k_n, γ_t = γ_n.
    pub const PAPER: Material = Material {
        t_c: 5e-3,
        restitution: Restitution::PAPER,
        mu: 0.5,
        kt_ratio: 2.0 / 7.0,
        gamma_t_ratio: 1.0,
    };
}

/// Coefficients of one species pair (or species-wall), derived from a [`Material`] and m_eff.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairCoeffs {
    /// Effective mass m_eff (m).
    pub m_eff: f64,
    /// ω0² = k_n/m_eff (1/τ²).
    pub omega0_sq: f64,
    /// Normal stiffness k_n (mg/σ).
    pub k_n: f64,
    /// Tangential stiffness k_t (mg/σ).
    pub k_t: f64,
    /// Restitution rule.
    pub restitution: Restitution,
    /// γ_t/γ_n.
    pub gamma_t_ratio: f64,
    /// μ.
    pub mu: f64,
}

impl PairCoeffs {
    /// Coefficients of `material` for effective mass `m_eff` (m).
    pub fn new(material: &Material, m_eff: f64) -> Self {
        let l = material.restitution.stiffness_e().ln();
        let omega0_sq = (std::f64::consts::PI.powi(2) + l * l) / material.t_c.powi(2);
        let k_n = m_eff * omega0_sq;
        Self {
            m_eff,
            omega0_sq,
            k_n,
            k_t: material.kt_ratio * k_n,
            restitution: material.restitution,
            gamma_t_ratio: material.gamma_t_ratio,
            mu: material.mu,
        }
    }

    /// γ_n (1/τ) of a contact that began with normal approach speed `impact_speed` (√(gσ)).
    pub fn gamma_n_at_impact(&self, impact_speed: f64) -> f64 {
        let e = restitution_at(impact_speed, &self.restitution);
        damping_for_restitution(e, self.omega0_sq.sqrt())
    }
}

/// The restitution a contact gets for normal approach speed `impact_speed` (√(gσ), ≥ 0).
pub fn restitution_at(impact_speed: f64, rule: &Restitution) -> f64 {
    match *rule {
        Restitution::Constant(e) => e,
        Restitution::VelocityDependent { eps, v0, e_cap } => {
            let e = if impact_speed < v0 {
                1.0 - (1.0 - eps) * (impact_speed / v0).powf(0.75)
            } else {
                eps
            };
            e.min(e_cap)
        }
    }
}

/// The damping rate γ_n (1/τ) that gives restitution `e` to a linear spring of natural angular
/// frequency `omega0` = √(k_n/m_eff) (1/τ): γ = 2 L ω0/√(π² + L²), L = −ln e. At the e that set
/// k_n this is the design's −2 ln e/t_c exactly.
pub fn damping_for_restitution(e: f64, omega0: f64) -> f64 {
    let l = -e.ln();
    2.0 * l * omega0 / (std::f64::consts::PI.powi(2) + l * l).sqrt()
}

/// Inputs of the normal kernel.
#[derive(Debug, Clone, Copy)]
pub struct NormalArgs {
    /// Overlap δ (σ), > 0 in contact.
    pub overlap: f64,
    /// Normal relative velocity v_n = (v_i − v_j)·n (√(gσ)); negative while approaching.
    pub v_n: f64,
    /// k_n (mg/σ).
    pub k_n: f64,
    /// m_eff (m).
    pub m_eff: f64,
    /// γ_n (1/τ).
    pub gamma_n: f64,
}

/// Normal force magnitude on grain i along n (mg): k_n δ − m_eff γ_n v_n. May be negative
/// (tension) while δ > 0: clamping would raise e (0.7 → 0.718).
#[inline]
pub fn normal_force(a: &NormalArgs) -> f64 {
    a.k_n * a.overlap - a.m_eff * a.gamma_n * a.v_n
}

/// Inputs of the tangential kernel.
#[derive(Debug, Clone, Copy)]
pub struct TangentialArgs {
    /// The spring's history ξ (σ) from the previous step.
    pub xi: Vector3<f64>,
    /// Unit normal n, from the other body towards grain i.
    pub n: Vector3<f64>,
    /// Tangential relative velocity of the contact points over the step (√(gσ)), ⟂ n: moves
    /// the spring.
    pub v_t: Vector3<f64>,
    /// Tangential relative velocity at the force time (√(gσ)), ⟂ n: drives the dashpot.
    pub v_t_dash: Vector3<f64>,
    /// Time step (τ).
    pub dt: f64,
    /// k_t (mg/σ).
    pub k_t: f64,
    /// m_eff γ_t (m/τ).
    pub damping: f64,
    /// The Coulomb cap μ max(F_n, 0) (mg).
    pub cap: f64,
}

/// Cundall-Strack tangential force on grain i (mg) and the updated history ξ (σ).
///
/// ξ is first projected into the current tangent plane, then advanced by v_t dt.
/// F_t = −k_t ξ − m_eff γ_t v_t (the dashpot's v_t at the force time); past the cap F_t is scaled to μ|F_n| and ξ is set to the
/// spring length that, with the dashpot, gives exactly that force (as LAMMPS).
#[inline]
pub fn tangential_force(a: &TangentialArgs) -> (Vector3<f64>, Vector3<f64>) {
    // Into the current tangent plane (projection, as LAMMPS `gran/hooke/history`; the length
    // lost is second order in the rotation per step).
    let mut xi = a.xi - a.n * a.xi.dot(&a.n);
    xi += a.v_t * a.dt;
    let damp = a.v_t_dash * a.damping;
    let mut f = -(xi * a.k_t) - damp;
    let f2 = f.norm_squared();
    if f2 > a.cap * a.cap && f2 > 0.0 {
        f *= a.cap / f2.sqrt();
        xi = -(f + damp) / a.k_t;
    }
    (f, xi)
}

/// The geometry of one contact, the only part in which a grain pair and a grain-wall contact
/// differ: each computes these and hands them to [`contact_force`] (as LAMMPS's
/// `GranularModel::calculate_forces()` serves pairs, walls and region walls).
#[derive(Debug, Clone, Copy)]
pub struct ContactGeometry {
    /// Unit normal n, from the other body towards grain i.
    pub n: Vector3<f64>,
    /// Overlap δ (σ), > 0.
    pub overlap: f64,
    /// Relative velocity v_i − v_j over the step (√(gσ)): moves the tangential spring.
    pub v_rel: Vector3<f64>,
    /// Relative velocity at the force time (√(gσ)): drives the dashpots.
    pub v_rel_pred: Vector3<f64>,
    /// a_i ω_i + a_j ω_j over the step (√(gσ)), a wall's term zero: the contact point's
    /// relative velocity is v_rel − spin × n.
    pub spin: Vector3<f64>,
    /// The same at the force time.
    pub spin_pred: Vector3<f64>,
}

/// A contact's force on grain i (mg; the other body gets −force) and n × F_t (mg), from
/// which each body's torque follows (−a n × F_t).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactForce {
    /// Force on grain i.
    pub force: Vector3<f64>,
    /// n × F_t.
    pub n_cross_ft: Vector3<f64>,
}

/// The contact composition, written once for pairs and walls: activation (the damping fixed
/// from the approach speed at first touch, the spring reset), the normal force, the
/// tangential force with its cap, and their sum. Updates the history; `active` is set.
#[inline(always)]
pub fn contact_force(
    g: &ContactGeometry,
    c: &PairCoeffs,
    dt: f64,
    (hist, active): (&mut ContactHistory, &mut bool),
) -> ContactForce {
    let n = g.n;
    let v_n = g.v_rel_pred.dot(&n);
    if !*active {
        *active = true;
        hist.gamma_n = c.gamma_n_at_impact((-v_n).max(0.0));
        hist.xi = Vector3::zeros();
    }
    let fn_mag = normal_force(&NormalArgs {
        overlap: g.overlap,
        v_n,
        k_n: c.k_n,
        m_eff: c.m_eff,
        gamma_n: hist.gamma_n,
    });
    let v_c = g.v_rel - g.spin.cross(&n);
    let v_t = v_c - n * v_c.dot(&n);
    let v_cf = g.v_rel_pred - g.spin_pred.cross(&n);
    let (f_t, xi) = tangential_force(&TangentialArgs {
        xi: hist.xi,
        n,
        v_t,
        v_t_dash: v_cf - n * v_cf.dot(&n),
        dt,
        k_t: c.k_t,
        damping: c.m_eff * c.gamma_t_ratio * hist.gamma_n,
        cap: c.mu * fn_mag.max(0.0),
    });
    hist.xi = xi;
    ContactForce {
        force: n * fn_mag + f_t,
        n_cross_ft: n.cross(&f_t),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn stiffness_and_damping_from_tc_and_e() {
        // Hand computation: e = 0.7, t_c = 0.005, m_eff = 0.5:
        // ln 0.7 = −0.356675, π² + ln² = 9.869604 + 0.127217 = 9.996821,
        // k_n = 0.5 · 9.996821 / 2.5e-5 = 199 936.4; γ_n = 0.713350/0.005 = 142.670.
        let m = Material {
            restitution: Restitution::Constant(0.7),
            ..Material::PAPER
        };
        let c = PairCoeffs::new(&m, 0.5);
        assert_relative_eq!(c.k_n, 199_936.4, max_relative = 1e-6);
        assert_relative_eq!(c.k_t, 199_936.4 * 2.0 / 7.0, max_relative = 1e-6);
        assert_relative_eq!(c.gamma_n_at_impact(3.0), 142.670, max_relative = 1e-5);
        // The wall (m_eff = m = 1): twice the pair's stiffness, the same γ_n.
        let w = PairCoeffs::new(&m, 1.0);
        assert_relative_eq!(w.k_n, 2.0 * c.k_n, max_relative = 1e-15);
        assert_relative_eq!(
            w.gamma_n_at_impact(0.1),
            c.gamma_n_at_impact(0.1),
            max_relative = 1e-15
        );
    }

    #[test]
    fn damping_gives_the_asked_restitution_for_fixed_stiffness() {
        // A damped oscillator x'' = −ω0² x − γ x' leaves with e = exp(−γ π / (2 ω_d)),
        // ω_d = √(ω0² − γ²/4). Check the inverse for a few e at a fixed ω0.
        let omega0 = 630.0;
        for e in [0.1, 0.5, 0.7, 0.9, 0.99] {
            let g = damping_for_restitution(e, omega0);
            let wd = (omega0 * omega0 - g * g / 4.0).sqrt();
            assert_relative_eq!(
                (-g * std::f64::consts::PI / (2.0 * wd)).exp(),
                e,
                max_relative = 1e-12
            );
        }
        assert_eq!(damping_for_restitution(1.0, omega0), 0.0);
    }

    #[test]
    fn paper_restitution_rule() {
        let r = Restitution::PAPER;
        // Below v0: 1 − 0.3 v^{3/4}; v = 0.5: 0.5^0.75 = 0.594604 → 0.821619.
        assert_relative_eq!(restitution_at(0.5, &r), 0.821_619, max_relative = 1e-6);
        assert_eq!(restitution_at(2.0, &r), 0.7);
        assert_eq!(restitution_at(1.0, &r), 0.7);
        // Slow contacts are capped (damping floor).
        assert_eq!(restitution_at(1e-4, &r), DEFAULT_E_CAP);
        assert_eq!(restitution_at(0.3, &Restitution::Constant(0.4)), 0.4);
    }

    #[test]
    fn normal_force_hand_value() {
        // k δ − m γ v_n = 1000·0.01 − 0.5·20·(−0.3) = 10 + 3 = 13; separating: 10 − 3 = 7.
        let mut a = NormalArgs {
            overlap: 0.01,
            v_n: -0.3,
            k_n: 1000.0,
            m_eff: 0.5,
            gamma_n: 20.0,
        };
        assert_relative_eq!(normal_force(&a), 13.0, max_relative = 1e-15);
        a.v_n = 0.3;
        assert_relative_eq!(normal_force(&a), 7.0, max_relative = 1e-15);
        // Tension while the overlap closes fast.
        a.v_n = 2.0;
        assert!(normal_force(&a) < 0.0);
    }

    #[test]
    fn tangential_spring_dashpot_and_cap_hand_values() {
        let n = Vector3::z();
        // Spring from ξ = (0.001, 0, 0) advanced by v_t dt = (0.1·0.01) → ξ = 0.002;
        // F = −100·0.002 − 2·0.1 = −0.4 in x, below the cap 1.
        let a = TangentialArgs {
            xi: Vector3::new(0.001, 0.0, 0.0),
            n,
            v_t: Vector3::new(0.1, 0.0, 0.0),
            v_t_dash: Vector3::new(0.1, 0.0, 0.0),
            dt: 0.01,
            k_t: 100.0,
            damping: 2.0,
            cap: 1.0,
        };
        let (f, xi) = tangential_force(&a);
        assert_relative_eq!(f.x, -0.4, max_relative = 1e-12);
        assert_relative_eq!(xi.x, 0.002, max_relative = 1e-12);
        // Capped at 0.25: F = −0.25, ξ = −(F + damp)/k_t = −(−0.25 + 0.2)/100 = 5e-4.
        let (f, xi) = tangential_force(&TangentialArgs { cap: 0.25, ..a });
        assert_relative_eq!(f.x, -0.25, max_relative = 1e-12);
        assert_relative_eq!(xi.x, 5e-4, max_relative = 1e-12);
        // History projected into the new tangent plane: ξ = (0.003, 0, 0.004) → (0.003, 0, 0)
        // for n = z, no velocity.
        let (_, xi) = tangential_force(&TangentialArgs {
            xi: Vector3::new(0.003, 0.0, 0.004),
            v_t: Vector3::zeros(),
            v_t_dash: Vector3::zeros(),
            ..a
        });
        assert_relative_eq!(xi.x, 0.003, max_relative = 1e-12);
        assert_eq!(xi.z, 0.0);
    }
}
