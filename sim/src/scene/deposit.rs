//! The settled deposit of a scene, reusable across a sweep's points.
//!
//! Steps 1 and 2 of the preparation ([`super::prepare`]: the seeded packing and its settling
//! on the plate at rest) depend on the box, the grains, the seed, the plate's height at t = 0
//! and the contact settings, not on a_max or f (z(0) = rA sin Δφ(0) is 0 for every point
//! with Δφ(0) = 0). A sweep's points over a_max × f therefore settle the same deposit; settled
//! once and stored, it is reused, and the points only differ from their f/2 periods on.
//!
//! [`key`] is a digest of everything the settling reads: the packed grains (their f64 bits:
//! seed, box, species and lattice all enter through them), the species, the settling world's
//! configuration, the plate height, the settling material and rule, and [`VERSION`]. A
//! reused deposit is bit-for-bit the grains the settling would give, so a prepared world, and
//! the run from it, are the same with and without the cache (tested). [`VERSION`] must change
//! with any engine change that alters the settling's rounding, so that an old deposit is not
//! taken for a new one.

use crate::dem::Particles;
use crate::run::checkpoint::{CheckpointError, read_particles, write_particles};
use crate::run::wire::{Reader, Writer};
use crate::scene::Scene;

/// First bytes of a deposit file.
pub const MAGIC: &str = "kinkseg deposit v1";

/// Bumped when the settling's result changes for the same inputs (engine rounding, settling
/// rule): part of [`key`].
pub const VERSION: u64 = 1;

/// FNV-1a over bytes.
struct Fnv(u64);

impl Fnv {
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= u64::from(x);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn f64s(&mut self, v: impl IntoIterator<Item = f64>) {
        for x in v {
            self.bytes(&x.to_bits().to_le_bytes());
        }
    }
}

/// The digest of everything the settling of `scene` reads (module docs), from its packed
/// grains `packed` above the plate's height `z0` (σ).
pub fn key(scene: &Scene, packed: &Particles, z0: f64) -> u64 {
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    h.bytes(MAGIC.as_bytes());
    h.bytes(&VERSION.to_le_bytes());
    h.f64s(packed.pos.iter().flat_map(|v| [v.x, v.y, v.z]));
    h.f64s(packed.vel.iter().flat_map(|v| [v.x, v.y, v.z]));
    for v in [
        &packed.radius,
        &packed.mass,
        &packed.inv_mass,
        &packed.inv_inertia,
    ] {
        h.f64s(v.iter().copied());
    }
    h.bytes(
        &packed
            .species
            .iter()
            .flat_map(|s| s.to_le_bytes())
            .collect::<Vec<_>>(),
    );
    h.f64s([z0]);
    // Debug prints every field, f64s in their shortest exact form.
    h.bytes(format!("{:?}", scene.species).as_bytes());
    h.bytes(format!("{:?}", super::prepare::settle_config(scene)).as_bytes());
    h.bytes(
        format!(
            "{:?} {}",
            super::prepare::SETTLE,
            super::prepare::SETTLED_KE
        )
        .as_bytes(),
    );
    h.0
}

/// A deposit file's bytes: the header, its key, the settled grains.
pub fn to_bytes(key: u64, settled: &Particles) -> Vec<u8> {
    let mut w = Writer::default();
    w.str(MAGIC);
    w.u64(key);
    write_particles(&mut w, (0.0, 0), settled);
    w.bytes
}

/// Why a deposit file was not used.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum DepositError {
    /// Not a deposit file, or cut short.
    #[error("not a deposit kinkseg wrote, or cut short: {0}")]
    Corrupt(String),
    /// A deposit of other inputs.
    #[error("a deposit of other inputs (key {found:016x}, wanted {wanted:016x})")]
    OtherKey {
        /// Key in the file.
        found: u64,
        /// Key wanted.
        wanted: u64,
    },
}

/// The settled grains of a deposit file, if its key is `wanted`.
pub fn from_bytes(wanted: u64, bytes: &[u8]) -> Result<Particles, DepositError> {
    let mut r = Reader::new(bytes);
    if r.str().as_deref() != Some(MAGIC) {
        return Err(DepositError::Corrupt("header".into()));
    }
    let found = r.u64().ok_or_else(|| DepositError::Corrupt("key".into()))?;
    if found != wanted {
        return Err(DepositError::OtherKey { found, wanted });
    }
    let (_, _, p) = read_particles(&mut r)
        .map_err(|e: CheckpointError| DepositError::Corrupt(e.to_string()))?;
    if r.remaining() != 0 {
        return Err(DepositError::Corrupt("trailing bytes".into()));
    }
    Ok(p)
}
