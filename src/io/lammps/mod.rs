//! The LAMMPS bridge's file formats: a deck that runs a kinkseg scene in LAMMPS
//! (`kinkseg export lammps`), and the files that run writes, read back into a simulation
//! folder (`kinkseg import lammps`). docs/lammps.md is the user's page.
//!
//! | module | job |
//! |---|---|
//! | [`coeffs`] | the scene's contact law as `pair_style granular` / `wall/gran granular` coefficients, and which e a constant-e deck uses |
//! | [`data_file`] | a `read_data` file of grains (atom_style sphere), shared with `bench dem --write-lammps` |
//! | [`deck`] | the deck's numbers (`deck.toml`: time origin, step, strobe and sample steps) and its input script, README and batch script |
//! | [`kink_windows`] | kinkseg's runner's kink windows for an import's samples and strobes |
//! | [`lattice`] | the deck's own preparation (settling, f/2 state, kink) for scenes too large to prepare here |
//! | [`script`] | the script's shared pieces: Δφ(t) and z(t) as LAMMPS variables, the coefficients, the walls |
//! | [`read`] | the run's outputs: `dump custom` snapshots, `fix ave/time` and `fix ave/chunk` files |
//!
//! Reduced units inside a deck, as in the engine (`units lj`: σ = 1, the small grain's mass 1,
//! g = 1, so τ = √(σ/g) is the time unit); SI only in deck.toml's `_m`/`_s` keys and in the
//! simulation folder an import writes.

pub mod coeffs;
pub mod data_file;
pub mod deck;
pub mod kink_windows;
pub mod lattice;
pub mod read;
pub mod script;
