//! `kinkseg import lammps --dump FILE --scene SCENE --units lj|si --out SIMDIR`: a plain `dump
//! custom` of a user's own LAMMPS or LIGGGHTS run (no deck) read into a simulation folder.
//!
//! A dump records neither its units nor the drive, so the user gives both: `--units` (`lj`:
//! lengths in σ, times in τ = √(σ/g), velocities in √(gσ), with σ and the densities from the
//! scene; `si`: m, s, m/s) and a kinkseg scene file of the run (its σ, species, box and drive:
//! type k is species k − 1). Each snapshot is a strobe; they must be a whole number of periods
//! apart at one phase of the drive, and the box must be the scene's. `kinks.csv` comes from
//! kinkseg's own detector with the snapshots as its samples (so only when they are one T
//! apart: three samples over each 2T window); `series.csv` has one row per snapshot (not 20 a
//! period: a dump has no more), its largest overlap computed from the positions.

use std::io::Write as _;
use std::path::Path;

use anyhow::{Context, bail};
use kinkseg_sim::scene::{Scene, SceneFile};

use crate::io::atomic::write_atomic;
use crate::io::lammps::kink_windows::{KinkWindows, kink_rows};
use crate::io::lammps::read::{ReadError, Snapshot, read_dump};
use crate::io::outdir::{Existing, OutputDir};
use crate::io::simdir::{SPOOL, finish_strobe};

/// The files an imported simulation folder holds.
pub(crate) const SIM_FILES: [&str; 6] = [
    "scene.toml",
    "series.csv",
    "kinks.csv",
    "strobe.parquet",
    SPOOL,
    "run.toml",
];

/// SIMDIR/scene.toml of an import: the resolved scene after a `header` comment naming the
/// run's source.
pub(crate) fn write_scene(out: &Path, scene: &Scene, header: &str) -> anyhow::Result<()> {
    let text = format!("{header}{}", super::simulate::resolved_text(scene));
    write_atomic(&out.join("scene.toml"), |w| {
        Ok(w.write_all(text.as_bytes())?)
    })
}

/// What the import of a plain dump needs besides the file.
pub struct DumpImport<'a> {
    /// The dump.
    pub dump: &'a Path,
    /// The scene the run was (σ, species, box, drive).
    pub scene: &'a str,
    /// `lj` or `si`.
    pub units: &'a str,
    /// The run's step in its time unit, when the dump has no `ITEM: TIME`.
    pub timestep: Option<f64>,
    /// kinkseg's time (s) of the run's step 0.
    pub time_origin_s: f64,
    /// A drive sidecar whose drive replaces the scene's.
    pub drive: Option<&'a Path>,
    /// The simulation folder.
    pub out: &'a Path,
    /// Replace an earlier import.
    pub force: bool,
}

/// One snapshot in kinkseg's reduced units, grains in id order.
struct Frame {
    t: f64,
    species: Vec<usize>,
    radius: Vec<f64>,
    pos: Vec<[f64; 3]>,
    vel: Vec<[f64; 3]>,
}

fn fail(path: &Path, what: String) -> ReadError {
    ReadError::Format {
        path: path.to_path_buf(),
        line: 0,
        what,
    }
}

/// Reads every snapshot into reduced units, checking columns, box, ids and species.
fn read_frames(a: &DumpImport, scene: &Scene) -> anyhow::Result<Vec<Frame>> {
    let s = scene.scales;
    let (len, time, vel) = match a.units {
        "lj" => (1.0, 1.0, 1.0),
        _ => (1.0 / s.sigma_m, 1.0 / s.tau_s(), 1.0 / s.velocity_m_s()),
    };
    let mut ids: Option<Vec<i64>> = None;
    let mut frames = Vec::new();
    let path = a.dump;
    read_dump(path, |snap: Snapshot| {
        if let Some(u) = &snap.units
            && u != a.units
        {
            return Err(fail(
                path,
                format!("the dump says `units {u}`, --units says {}", a.units),
            ));
        }
        let need = |names: &[&str]| {
            names
                .iter()
                .find_map(|n| snap.column(n))
                .ok_or_else(|| {
                    fail(
                        path,
                        format!(
                            "step {}: no {} column (it has {}); dump `id type x y z vx vy vz` (or xu yu zu)",
                            snap.step,
                            names.join(" or "),
                            snap.columns.join(" ")
                        ),
                    )
                })
        };
        if snap.column("xs").is_some() && snap.column("x").is_none() {
            return Err(fail(
                path,
                "scaled coordinates (xs ys zs) are not read: dump x y z or xu yu zu".into(),
            ));
        }
        let (id, ty) = (need(&["id"])?, need(&["type"])?);
        let (x, y, z) = (
            need(&["xu", "x"])?,
            need(&["yu", "y"])?,
            need(&["zu", "z"])?,
        );
        let (vx, vy, vz) = (need(&["vx"])?, need(&["vy"])?, need(&["vz"])?);
        let iy = if snap.column("yu").is_some() {
            None
        } else {
            snap.column("iy")
        };
        let radius = snap.column("radius");
        let diameter = snap.column("diameter");
        // The box: x from the sidewall at 0 to Lx, y one period Ly (1e-6 relative).
        let [bx, by, _] = snap.bounds;
        let (lx, ly) = ((bx[1] - bx[0]) * len, (by[1] - by[0]) * len);
        if (bx[0] * len).abs() > 1e-6 * scene.lx
            || (lx - scene.lx).abs() > 1e-6 * scene.lx
            || (ly - scene.ly).abs() > 1e-6 * scene.ly
        {
            return Err(fail(
                path,
                format!(
                    "step {}: box x [{}, {}], y [{}, {}] in {} units; the scene's is x [0, {:e}] m, y {:e} m long (walls at x = 0 and Lx, y periodic)",
                    snap.step,
                    bx[0],
                    bx[1],
                    by[0],
                    by[1],
                    a.units,
                    scene.file.layer.lx_m,
                    scene.file.layer.ly_m
                ),
            ));
        }
        let t = match (snap.time, a.timestep) {
            (Some(t), _) => t * time,
            (None, Some(dt)) => snap.step as f64 * dt * time,
            (None, None) => {
                return Err(fail(
                    path,
                    "no ITEM: TIME in the dump: give --timestep (the run's step, in its time unit)"
                        .into(),
                ));
            }
        } + s.time_to_red(a.time_origin_s);
        let mut order: Vec<usize> = (0..snap.rows.len()).collect();
        order.sort_by_key(|&k| snap.rows[k][id] as i64);
        let these: Vec<i64> = order.iter().map(|&k| snap.rows[k][id] as i64).collect();
        match &ids {
            None => ids = Some(these),
            Some(first) if *first != these => {
                return Err(fail(
                    path,
                    format!(
                        "step {}: its atoms are not the first snapshot's ({} against {}): atoms lost or added",
                        snap.step,
                        these.len(),
                        first.len()
                    ),
                ));
            }
            Some(_) => {}
        }
        let mut f = Frame {
            t,
            species: Vec::with_capacity(order.len()),
            radius: Vec::with_capacity(order.len()),
            pos: Vec::with_capacity(order.len()),
            vel: Vec::with_capacity(order.len()),
        };
        for &k in &order {
            let r = &snap.rows[k];
            let sp = r[ty] as i64 - 1;
            if sp < 0 || sp as usize >= scene.species.len() {
                return Err(fail(
                    path,
                    format!(
                        "step {}: atom {} has type {}, the scene has {} species (type k is species k − 1)",
                        snap.step,
                        r[id],
                        r[ty],
                        scene.species.len()
                    ),
                ));
            }
            let sp = sp as usize;
            f.species.push(sp);
            f.radius.push(match (radius, diameter) {
                (Some(c), _) => r[c] * len,
                (None, Some(c)) => 0.5 * r[c] * len,
                _ => 0.5 * scene.species[sp].diameter,
            });
            let yy = r[y] + iy.map_or(0.0, |c| r[c] * (by[1] - by[0]));
            f.pos
                .push([(r[x] - bx[0]) * len, (yy - by[0]) * len, r[z] * len]);
            f.vel.push([r[vx] * vel, r[vy] * vel, r[vz] * vel]);
        }
        frames.push(f);
        Ok(())
    })?;
    if frames.is_empty() {
        bail!("{}: no snapshots", path.display());
    }
    Ok(frames)
}

/// Sets the scene's drive from a `kinkseg drive` sidecar: A, f, r and the Δφ program.
fn drive_from_sidecar(file: &mut SceneFile, path: &Path) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading --drive {}", path.display()))?;
    let t: toml::Table = toml::from_str(&text).with_context(|| format!("in {}", path.display()))?;
    let num = |k: &str| {
        t.get(k)
            .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
            .ok_or_else(|| {
                anyhow::anyhow!(
                    "{}: no number `{k}`: not a drive sidecar written by `kinkseg drive`",
                    path.display()
                )
            })
    };
    file.drive.frequency_hz = num("frequency_hz")?;
    file.drive.amplitude_m = Some(num("amplitude_m")?);
    file.drive.a_max_g = None;
    file.drive.v_max_m_s = None;
    file.drive.sub_ratio = num("sub_ratio")?;
    file.drive.dphi = t
        .get("dphi")
        .and_then(|v| v.as_str())
        .ok_or_else(|| anyhow::anyhow!("{}: no string `dphi`", path.display()))?
        .to_string();
    Ok(())
}

/// The largest overlap (σ) of a frame: grain pairs by a cell list (y periodic), the plate at
/// `plate_z` and the sidewalls.
fn largest_overlap(f: &Frame, lx: f64, ly: f64, plate_z: f64) -> f64 {
    let dmax = f
        .radius
        .iter()
        .fold(0.0f64, |m, r| m.max(2.0 * r))
        .max(1e-9);
    let nx = ((lx / dmax).floor() as usize).max(1);
    let ny = ((ly / dmax).floor() as usize).max(1);
    let zmin = f.pos.iter().fold(f64::INFINITY, |m, p| m.min(p[2]));
    let zmax = f.pos.iter().fold(f64::NEG_INFINITY, |m, p| m.max(p[2]));
    let nz = (((zmax - zmin) / dmax).floor() as usize + 1).max(1);
    let cell = |p: &[f64; 3]| {
        let ix = ((p[0] / lx * nx as f64).floor() as isize).clamp(0, nx as isize - 1) as usize;
        let iy = ((p[1].rem_euclid(ly) / ly * ny as f64).floor() as usize).min(ny - 1);
        let iz = (((p[2] - zmin) / dmax).floor() as usize).min(nz - 1);
        (ix, iy, iz)
    };
    let mut cells: Vec<Vec<usize>> = vec![Vec::new(); nx * ny * nz];
    for (i, p) in f.pos.iter().enumerate() {
        let (ix, iy, iz) = cell(p);
        cells[(iz * ny + iy) * nx + ix].push(i);
    }
    let mut worst = 0.0f64;
    for (i, p) in f.pos.iter().enumerate() {
        let r = f.radius[i];
        worst = worst
            .max(r - (p[2] - plate_z))
            .max(r - p[0])
            .max(r - (lx - p[0]));
        let (ix, iy, iz) = cell(p);
        for dz in -1i64..=1 {
            let kz = iz as i64 + dz;
            if kz < 0 || kz >= nz as i64 {
                continue;
            }
            for dy in -1i64..=1 {
                let ky = (iy as i64 + dy).rem_euclid(ny as i64) as usize;
                for dx in -1i64..=1 {
                    let kx = ix as i64 + dx;
                    if kx < 0 || kx >= nx as i64 {
                        continue;
                    }
                    for &j in &cells[(kz as usize * ny + ky) * nx + kx as usize] {
                        if j <= i {
                            continue;
                        }
                        let q = f.pos[j];
                        let mut d = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
                        d[1] -= ly * (d[1] / ly).round();
                        let dist = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                        worst = worst.max(r + f.radius[j] - dist);
                    }
                }
            }
        }
    }
    worst.max(0.0)
}

/// Runs the import of a plain dump.
pub fn import(a: &DumpImport) -> anyhow::Result<()> {
    if !matches!(a.units, "lj" | "si") {
        bail!("--units {}: lj or si", a.units);
    }
    if let Some(dt) = a.timestep
        && !(dt.is_finite() && dt > 0.0)
    {
        bail!("--timestep {dt}: the run's step must be a positive number");
    }
    let mut file: SceneFile = crate::io::scenes::load_dem(a.scene)?;
    if let Some(path) = a.drive {
        drive_from_sidecar(&mut file, path)?;
    }
    let scene0 = file.resolve()?;
    let frames = read_frames(a, &scene0)?;
    let period = scene0.period();
    // One phase of the drive, whole periods apart.
    let phase = |t: f64| (t / period).rem_euclid(1.0);
    let p0 = phase(frames[0].t);
    for f in &frames {
        let d = (phase(f.t) - p0 + 0.5).rem_euclid(1.0) - 0.5;
        if d.abs() > 0.01 {
            bail!(
                "{}: the snapshot at t = {:.6} s is {:.3} T off the first one's phase: each snapshot becomes a strobe, so they must be at one phase of the drive (dump every whole number of periods; check --timestep and --time-origin-s)",
                a.dump.display(),
                scene0.scales.time_to_si(f.t),
                d
            );
        }
    }
    let every = if frames.len() > 1 {
        ((frames[1].t - frames[0].t) / period).round().max(1.0) as u32
    } else {
        1
    };
    file.output.strobe_phase_rad = std::f64::consts::TAU * p0;
    file.output.strobe_every_periods = every;
    file.cycles = (frames.len() as u32 * every) as f64;
    let scene = file.resolve()?;
    let mut od = OutputDir::claim(
        a.out,
        "import lammps",
        Existing::RefuseUnlessForced,
        a.force,
    )?;
    od.files(SIM_FILES)?;
    let out = a.out;
    let header = format!(
        "# imported by kinkseg {} from the LAMMPS dump {} (--units {}): the run's source is that run, not kinkseg's engine; series.csv has one row per snapshot\n",
        env!("CARGO_PKG_VERSION"),
        a.dump.display(),
        a.units
    );
    write_scene(out, &scene, &header)?;
    let s = scene.scales;
    let (mut spool, mut series) = (
        Vec::new(),
        String::from("t_s,plate_z_m,com_z_m,kinetic_energy_j,max_overlap_m\n"),
    );
    let mut largest = 0.0f64;
    for (j, f) in frames.iter().enumerate() {
        let (mut mz, mut m, mut ke) = (0.0, 0.0, 0.0);
        for (i, p) in f.pos.iter().enumerate() {
            let mass = scene.species[f.species[i]].mass();
            mz += mass * p[2];
            m += mass;
            let v = f.vel[i];
            ke += 0.5 * mass * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            let row = [
                j as f64,
                s.time_to_si(f.t),
                i as f64,
                f.species[i] as f64,
                s.length_to_si(f.radius[i]),
                s.length_to_si(p[0]),
                s.length_to_si(p[1]),
                s.length_to_si(p[2]),
                s.velocity_to_si(v[0]),
                s.velocity_to_si(v[1]),
                s.velocity_to_si(v[2]),
            ];
            row.iter()
                .for_each(|v| spool.extend_from_slice(&v.to_le_bytes()));
        }
        let ts = s.time_to_si(f.t);
        let plate = s.length_to_red(scene.drive.z(ts));
        let overlap = largest_overlap(f, scene.lx, scene.ly, plate);
        largest = largest.max(overlap);
        series.push_str(&format!(
            "{ts},{},{},{},{}\n",
            scene.drive.z(ts),
            s.length_to_si(mz / m),
            ke * s.mass_kg * s.gravity_m_s2 * s.sigma_m,
            s.length_to_si(overlap)
        ));
    }
    std::fs::write(out.join(SPOOL), &spool)
        .with_context(|| format!("writing {}", out.join(SPOOL).display()))?;
    finish_strobe(out)?;
    od.forget(SPOOL)?;
    write_atomic(&out.join("series.csv"), |w| {
        Ok(w.write_all(series.as_bytes())?)
    })?;
    let kink_frames = kinks(out, &scene, &frames, every)?;
    let grains = frames[0].pos.len();
    let run_toml = format!(
        "grains = {grains}\nframes = {}\nstrobe_rows = {}\nwall_s = 0\nparticle_steps_per_s = 0\nthreads = 0\nlargest_overlap_m = {}\nsource = \"lammps-dump\"\ndump = \"{}\"\n",
        frames.len(),
        frames.len() * grains,
        s.length_to_si(largest),
        a.dump.display().to_string().replace('"', "'")
    );
    write_atomic(&out.join("run.toml"), |w| {
        Ok(w.write_all(run_toml.as_bytes())?)
    })?;
    println!(
        "import: {} snapshots of {grains} grains from {} (every {every} T, strobe phase {:.3} rad), {kink_frames} kink frames, into {}",
        frames.len(),
        a.dump.display(),
        std::f64::consts::TAU * p0,
        out.display()
    );
    Ok(())
}

/// kinks.csv by kinkseg's detector with the snapshots as samples (the runner's windows);
/// snapshots more than one T apart leave no f/2 signal in a window, so the file holds only
/// its header then, with a note.
fn kinks(out: &Path, scene: &Scene, frames: &[Frame], every: u32) -> anyhow::Result<usize> {
    let mut text = String::from("frame,t_s,kink,y_m,x_m\n");
    let mut found = 0;
    if every == 1 {
        // Snapshot j is strobe m0 + j (the scene's strobe phase is the snapshots'); they lie
        // within 0.01 T of their instants, so a sample counts from 0.02 T before one.
        let period = scene.period();
        let phase = scene.file.output.strobe_phase_rad / std::f64::consts::TAU;
        let m0 = (frames[0].t / period - phase).round().max(0.0) as u64;
        let mut windows = KinkWindows::new(scene, m0, 1, 0.02 * period);
        for (j, f) in frames.iter().enumerate() {
            let x: Vec<f64> = f.pos.iter().map(|p| p[0]).collect();
            let y: Vec<f64> = f.pos.iter().map(|p| p[1]).collect();
            let z: Vec<f64> = f.pos.iter().map(|p| p[2]).collect();
            windows.sample(f.t, &x, &y, &z);
            if let Some(lines) = windows.strobe(m0 + j as u64) {
                kink_rows(&mut text, scene, j, f.t, lines);
                found += usize::from(!lines.is_empty());
            }
        }
    } else {
        eprintln!(
            "note: the snapshots are {every} T apart; the kink detector needs them one T apart, so kinks.csv holds no lines"
        );
    }
    write_atomic(
        &out.join("kinks.csv"),
        |w| Ok(w.write_all(text.as_bytes())?),
    )?;
    Ok(found)
}
