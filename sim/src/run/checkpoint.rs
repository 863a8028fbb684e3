//! Checkpoints of a run: the whole dynamic state of the [`World`] (grains, neighbour list with
//! its contact histories, wall histories, per-pair forces, clock, overlap record) and of the
//! runner, in the exact [`super::wire`] format, behind a header that names the scene it belongs
//! to. Restoring rebuilds the static parts (species, coefficients, plate) from the scene and
//! overwrites every dynamic field, so the continued run is bit-identical to an uninterrupted one.

use crate::dem::neighbor::{ContactHistory, ListKind};
use crate::dem::{Particles, World, forces::PairForce};
use crate::run::wire::{Reader, Writer};

/// First bytes of every checkpoint.
pub const MAGIC: &str = "kinkseg checkpoint v1";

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

fn hist(w: &mut Writer, h: &ContactHistory) {
    w.f64(h.xi.x);
    w.f64(h.xi.y);
    w.f64(h.xi.z);
    w.f64(h.gamma_n);
    w.u64(u64::from(h.active));
}

fn read_hist(r: &mut Reader) -> Option<ContactHistory> {
    Some(ContactHistory {
        xi: nalgebra::Vector3::new(r.f64()?, r.f64()?, r.f64()?),
        gamma_n: r.f64()?,
        active: r.u64()? == 1,
    })
}

/// Writes the dynamic state of `world`.
pub fn write_world(w: &mut Writer, world: &World) {
    let p = &world.particles;
    w.f64(world.time);
    w.u64(world.steps);
    for v in [
        &p.pos,
        &p.vel,
        &p.omega,
        &p.vel_pred,
        &p.omega_pred,
        &p.force,
        &p.torque,
    ] {
        w.vecs(v);
    }
    for v in [&p.radius, &p.mass, &p.inv_mass, &p.inv_inertia] {
        w.f64s(v);
    }
    w.ints(&p.species);
    w.ints(&p.image_y);
    let n = &world.neighbors;
    w.u64(u64::from(n.kind == ListKind::Half));
    w.f64(n.skin);
    w.ints(&n.start);
    w.ints(&n.j);
    w.ints(&n.shift);
    w.u64(n.contacts.len() as u64);
    n.contacts.iter().for_each(|h| hist(w, h));
    w.ints(&n.t_start);
    w.ints(&n.t_entry);
    w.vecs(&n.pos_at_build);
    w.u64(n.builds);
    w.u64(world.wall_hist.len() as u64);
    world.wall_hist.iter().flatten().for_each(|h| hist(w, h));
    w.u64(world.slots.len() as u64);
    for s in &world.slots {
        for v in [s.force, s.n_cross_ft] {
            w.f64(v.x);
            w.f64(v.y);
            w.f64(v.z);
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
        &mut p.vel_pred,
        &mut p.omega_pred,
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
        p.vel_pred.len(),
        p.omega_pred.len(),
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
    world.particles = particles;
    let n = world.particles.len();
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
    let k = r.u64().ok_or(c("contacts"))? as usize;
    if k > r.remaining() / 40 {
        return Err(c("contacts"));
    }
    nl.contacts = (0..k)
        .map(|_| read_hist(r))
        .collect::<Option<_>>()
        .ok_or(c("contacts"))?;
    nl.t_start = r.ints().ok_or(c("t_start"))?;
    nl.t_entry = r.ints().ok_or(c("t_entry"))?;
    nl.pos_at_build = r.vecs().ok_or(c("pos_at_build"))?;
    nl.builds = r.u64().ok_or(c("builds"))?;
    let k = r.u64().ok_or(c("wall histories"))? as usize;
    if k != n {
        return Err(c("wall histories"));
    }
    world.wall_hist = (0..k)
        .map(|_| Some([read_hist(r)?, read_hist(r)?, read_hist(r)?]))
        .collect::<Option<_>>()
        .ok_or(c("wall histories"))?;
    let k = r.u64().ok_or(c("slots"))? as usize;
    if k > r.remaining() / 48 {
        return Err(c("slots"));
    }
    let mut v3 = || Some(nalgebra::Vector3::new(r.f64()?, r.f64()?, r.f64()?));
    world.slots = (0..k)
        .map(|_| {
            Some(PairForce {
                force: v3()?,
                n_cross_ft: v3()?,
            })
        })
        .collect::<Option<_>>()
        .ok_or(c("slots"))?;
    world.plate_now = match r.u64().ok_or(c("plate"))? {
        1 => Some((r.f64().ok_or(c("plate"))?, r.f64().ok_or(c("plate"))?)),
        _ => None,
    };
    world.overlap_now.overlap = r.f64().ok_or(c("overlap"))?;
    world.overlap_now.i = r.u64().ok_or(c("overlap"))? as usize;
    let j = r.u64().ok_or(c("overlap"))?;
    world.overlap_now.j = (j != u64::MAX).then_some(j as usize);
    world.overlap_max = r.f64().ok_or(c("overlap"))?;
    Ok(())
}
