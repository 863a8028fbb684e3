//! Checkpoints of a run: the whole dynamic state of the [`World`] (grains, neighbour list with
//! its contact histories and their live flags, wall histories, clock, overlap record) and of the runner, in the exact [`super::wire`] format, behind a header that names
//! the scene it belongs to. Restoring rebuilds the static parts (species, coefficients, plate) from the scene and
//! overwrites every dynamic field, so the continued run is bit-identical to an uninterrupted one.

use crate::dem::neighbor::{ContactHistory, ListKind};
use crate::dem::{Particles, World};
use crate::run::wire::{Reader, Writer};

/// First bytes of every checkpoint.
/// v2: no predicted velocities and no per-pair forces (both are rewritten before they are
/// read: the kick writes the one, the pair stage every touching pair's share of the other,
/// and a pair not touching has a zero share); each history still carries its `active` flag.
pub const MAGIC: &str = "kinkseg checkpoint v2";

/// Why a checkpoint was refused.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CheckpointError {
    /// Not a checkpoint, or cut short.
    #[error("checkpoint is corrupt or truncated (at {0})")]
    Corrupt(&'static str),
    /// The world could not be rebuilt from its grains.
    #[error("checkpoint's grains could not be rebuilt into a world: {0}")]
    Rebuild(String),
    /// It belongs to another scene.
    #[error(
        "checkpoint belongs to another scene (digest {found:016x}, this scene's is {expected:016x}): resume with the scene.toml it was written with"
    )]
    Mismatch {
        /// Digest found.
        found: u64,
        /// Digest expected.
        expected: u64,
    },
}

fn hist(w: &mut Writer, h: &ContactHistory, active: bool) {
    w.f64(h.xi.x);
    w.f64(h.xi.y);
    w.f64(h.xi.z);
    w.f64(h.gamma_n);
    w.u64(u64::from(active));
}

fn read_hist(r: &mut Reader) -> Option<(ContactHistory, bool)> {
    Some((
        ContactHistory {
            xi: nalgebra::Vector3::new(r.f64()?, r.f64()?, r.f64()?),
            gamma_n: r.f64()?,
        },
        r.u64()? == 1,
    ))
}

/// Writes the dynamic state of `world`.
pub fn write_world(w: &mut Writer, world: &World) {
    write_particles(w, (world.time, world.steps), world.particles());
    let n = &world.neighbors;
    w.u64(u64::from(n.kind == ListKind::Half));
    w.f64(n.skin);
    w.ints(&n.start);
    w.ints(&n.j);
    w.ints(&n.shift);
    w.u64(n.contacts.len() as u64);
    for (h, &a) in n.contacts.iter().zip(&n.active) {
        hist(w, h, a);
    }
    w.ints(&n.t_start);
    w.ints(&n.t_pos);
    w.vecs(&n.pos_at_build);
    w.u64(n.builds);
    w.u64(world.wall_hist.len() as u64);
    for (hs, &bits) in world.wall_hist.iter().zip(&world.wall_active) {
        for (k, h) in hs.iter().enumerate() {
            hist(w, h, bits & (1 << k) != 0);
        }
    }
    match world.plate_now {
        Some((z, v)) => {
            w.u64(1);
            w.f64(z);
            w.f64(v);
        }
        None => w.u64(0),
    }
    w.f64(world.overlap_now.overlap);
    w.u64(world.overlap_now.i as u64);
    w.u64(world.overlap_now.j.map_or(u64::MAX, |j| j as u64));
    w.f64(world.overlap_max);
}

/// Writes a clock (time τ, steps) and grains in the layout [`read_particles`] reads.
pub fn write_particles(w: &mut Writer, (time, steps): (f64, u64), p: &Particles) {
    w.f64(time);
    w.u64(steps);
    for v in [&p.pos, &p.vel, &p.omega, &p.force, &p.torque] {
        w.vecs(v);
    }
    for v in [&p.radius, &p.mass, &p.inv_mass, &p.inv_inertia] {
        w.f64s(v);
    }
    w.ints(&p.species);
    w.ints(&p.image_y);
}

/// Reads the clock and the grains of a checkpoint: (time τ, steps, grains).
pub fn read_particles(r: &mut Reader) -> Result<(f64, u64, Particles), CheckpointError> {
    let c = CheckpointError::Corrupt;
    let time = r.f64().ok_or(c("time"))?;
    let steps = r.u64().ok_or(c("steps"))?;
    let mut p = Particles::new();
    for v in [
        &mut p.pos,
        &mut p.vel,
        &mut p.omega,
        &mut p.force,
        &mut p.torque,
    ] {
        *v = r.vecs().ok_or(c("grain vectors"))?;
    }
    for v in [
        &mut p.radius,
        &mut p.mass,
        &mut p.inv_mass,
        &mut p.inv_inertia,
    ] {
        *v = r.f64s().ok_or(c("grain scalars"))?;
    }
    p.species = r.ints().ok_or(c("species"))?;
    p.image_y = r.ints().ok_or(c("image_y"))?;
    let n = p.pos.len();
    let lens = [
        p.vel.len(),
        p.omega.len(),
        p.force.len(),
        p.torque.len(),
        p.radius.len(),
        p.mass.len(),
        p.inv_mass.len(),
        p.inv_inertia.len(),
        p.species.len(),
        p.image_y.len(),
    ];
    if lens.iter().any(|&k| k != n) {
        return Err(c("grain counts"));
    }
    Ok((time, steps, p))
}

/// Overwrites the rest of the dynamic state of `world` (built from the same scene and the
/// grains of [`read_particles`]) from `r`.
pub fn read_world(
    r: &mut Reader,
    world: &mut World,
    (time, steps, particles): (f64, u64, Particles),
) -> Result<(), CheckpointError> {
    let c = CheckpointError::Corrupt;
    world.time = time;
    world.steps = steps;
    *world.particles_mut() = particles;
    let n = world.particles().len();
    let nl = &mut world.neighbors;
    nl.kind = if r.u64().ok_or(c("list kind"))? == 1 {
        ListKind::Half
    } else {
        ListKind::Full
    };
    nl.skin = r.f64().ok_or(c("skin"))?;
    nl.start = r.ints().ok_or(c("list start"))?;
    nl.j = r.ints().ok_or(c("list j"))?;
    nl.shift = r.ints().ok_or(c("list shift"))?;
    // The nearest image only (the pair stage's table knows −1, 0 and 1).
    if nl.shift.iter().any(|s| !(-1..=1).contains(s)) {
        return Err(c("list shift"));
    }
    let rows_ok = nl.start.len() == n + 1
        && nl.start.first() == Some(&0)
        && nl.start.windows(2).all(|w| w[0] <= w[1])
        && nl.start.last().map(|&e| e as usize) == Some(nl.j.len());
    if !rows_ok {
        return Err(c("list start"));
    }
    nl.index_rows();
    let k = r.u64().ok_or(c("contacts"))? as usize;
    if k > r.remaining() / 40 {
        return Err(c("contacts"));
    }
    (nl.contacts, nl.active) = (0..k)
        .map(|_| read_hist(r))
        .collect::<Option<(Vec<_>, Vec<_>)>>()
        .ok_or(c("contacts"))?;
    if nl.active.len() != nl.j.len() || nl.shift.len() != nl.j.len() {
        return Err(c("list lengths"));
    }
    nl.t_start = r.ints().ok_or(c("t_start"))?;
    nl.t_pos = r.ints().ok_or(c("t_pos"))?;
    nl.pos_at_build = r.vecs().ok_or(c("pos_at_build"))?;
    nl.builds = r.u64().ok_or(c("builds"))?;
    let k = r.u64().ok_or(c("wall histories"))? as usize;
    if k != n {
        return Err(c("wall histories"));
    }
    (world.wall_hist, world.wall_active) = (0..k)
        .map(|_| {
            let (a, b, c) = (read_hist(r)?, read_hist(r)?, read_hist(r)?);
            let bits = u8::from(a.1) | u8::from(b.1) << 1 | u8::from(c.1) << 2;
            Some(([a.0, b.0, c.0], bits))
        })
        .collect::<Option<(Vec<_>, Vec<_>)>>()
        .ok_or(c("wall histories"))?;
    world.partner.reset(nl.j.len(), n);
    world.plate_now = match r.u64().ok_or(c("plate"))? {
        1 => Some((r.f64().ok_or(c("plate"))?, r.f64().ok_or(c("plate"))?)),
        _ => None,
    };
    world.overlap_now.overlap = r.f64().ok_or(c("overlap"))?;
    world.overlap_now.i = r.u64().ok_or(c("overlap"))? as usize;
    let j = r.u64().ok_or(c("overlap"))?;
    world.overlap_now.j = (j != u64::MAX).then_some(j as usize);
    world.overlap_max = r.f64().ok_or(c("overlap"))?;
    world
        .refresh_table()
        .map_err(|e| CheckpointError::Rebuild(e.to_string()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{SceneFile, prepare};

    const TINY: &str = include_str!("../../../data/fixtures/tiny-scene.toml");

    #[test]
    fn a_list_entry_beyond_the_nearest_image_is_refused() {
        let scene = SceneFile::from_toml(TINY).unwrap().resolve().unwrap();
        let (mut world, _) = prepare::prepare(&scene).unwrap();
        world.step().unwrap();
        let restore = |from: &World| {
            let mut w = Writer::default();
            write_world(&mut w, from);
            let (mut fresh, _) = prepare::prepare(&scene).unwrap();
            let mut r = Reader::new(&w.bytes);
            let head = read_particles(&mut r)?;
            read_world(&mut r, &mut fresh, head).map(|()| fresh.digest())
        };
        assert_eq!(restore(&world), Ok(world.digest()));
        world.neighbors.shift[0] = 2;
        assert_eq!(restore(&world), Err(CheckpointError::Corrupt("list shift")));
    }
}
