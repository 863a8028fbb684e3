//! A LAMMPS `read_data` file of grains (`atom_style sphere`: id, type, diameter, density,
//! x, y, z, image flags; a Velocities section with v and ω), in reduced units. Atom id i + 1 is
//! kinkseg grain i and type s + 1 its species s, so that an import maps them back.
//!
//! Written by `kinkseg export lammps` and `kinkseg bench dem --write-lammps` (one writer).

use std::fmt::Write as _;

use kinkseg_sim::dem::{Particles, Species};

/// The box of a data file (σ): x between the sidewalls, y periodic, z from below the plate's
/// lowest point to above the highest grain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DataBox {
    /// Lx (sidewalls at 0 and Lx).
    pub lx: f64,
    /// Ly (periodic).
    pub ly: f64,
    /// Lowest z.
    pub zlo: f64,
    /// Highest z.
    pub zhi: f64,
}

/// The file's text. Positions and velocities are written with 17 significant digits, so
/// that LAMMPS reads back the engine's f64 values exactly.
pub fn data_file(title: &str, p: &Particles, species: &[Species], b: &DataBox) -> String {
    let mut d = String::with_capacity(120 * p.len() + 512);
    let _ = write!(
        d,
        "{title}\n\n{} atoms\n{} atom types\n\n0 {:e} xlo xhi\n0 {:e} ylo yhi\n{:e} {:e} zlo zhi\n\nAtoms # sphere\n\n",
        p.len(),
        species.len().max(1),
        b.lx,
        b.ly,
        b.zlo,
        b.zhi
    );
    for i in 0..p.len() {
        let s = &species[p.species[i] as usize];
        let x = p.pos[i];
        let _ = writeln!(
            d,
            "{} {} {:e} {:e} {:e} {:e} {:e} 0 {} 0",
            i + 1,
            p.species[i] + 1,
            s.diameter,
            s.density,
            x.x,
            x.y,
            x.z,
            p.image_y[i]
        );
    }
    d.push_str("\nVelocities\n\n");
    for i in 0..p.len() {
        let (v, w) = (p.vel[i], p.omega[i]);
        let _ = writeln!(
            d,
            "{} {:e} {:e} {:e} {:e} {:e} {:e}",
            i + 1,
            v.x,
            v.y,
            v.z,
            w.x,
            w.y,
            w.z
        );
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn one_grain_round_trips_its_bits() {
        let mut p = Particles::new();
        let x = Vector3::new(1.0 / 3.0, 2.5, 0.1 + 0.2);
        p.push(&Species::UNIT, 0, x, Vector3::new(0.0, 0.0, -1.0 / 7.0));
        p.image_y[0] = -2;
        let b = DataBox {
            lx: 10.0,
            ly: 5.0,
            zlo: -3.0,
            zhi: 40.0,
        };
        let t = data_file("t", &p, &[Species::UNIT], &b);
        let atom = t.lines().find(|l| l.starts_with("1 1 ")).unwrap();
        let w: Vec<&str> = atom.split_whitespace().collect();
        assert_eq!(w.len(), 10);
        assert_eq!(w[4].parse::<f64>().unwrap(), x.x);
        assert_eq!(w[6].parse::<f64>().unwrap(), x.z);
        assert_eq!(w[8], "-2");
        let vel = t.lines().skip_while(|l| *l != "Velocities").nth(2).unwrap();
        assert_eq!(
            vel.split_whitespace()
                .nth(3)
                .unwrap()
                .parse::<f64>()
                .unwrap(),
            -1.0 / 7.0
        );
    }
}
