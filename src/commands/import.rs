//! `kinkseg import lammps DECK --out SIMDIR`: a LAMMPS run of a deck that `kinkseg export
//! lammps` wrote, read back into a simulation folder with the contract of `simulate`'s
//! (scene.toml, series.csv, kinks.csv, strobe.parquet, run.toml; docs/file-formats.md), so that
//! `analyze`, `render`, `track` and `compare` run on it unchanged.
//!
//! - series.csv from the run's series.txt, converted to SI;
//! - strobe.parquet from strobe.dump (atom id i + 1 → grain i, type s + 1 → species s, y
//!   unwrapped by the image flag), every snapshot checked to be on the deck's strobe steps;
//! - kinks.csv by kinkseg's own kink detector ([`kinkseg_sim::observe::kinks`]) on the
//!   height field of height.txt, which LAMMPS averaged in the detector's own columns, with the
//!   runner's 2T windows, so that the same run gives the same kink lines.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use kinkseg_sim::scene::Scene;

use super::import_dump::{SIM_FILES, write_scene};
use crate::io::atomic::write_atomic;
use crate::io::lammps::deck::{DECK_FORMAT, DeckToml};
use crate::io::lammps::kink_windows::{KinkWindows, kink_rows};
use crate::io::lammps::read::{read_ave_chunk, read_ave_time, read_dump};
use crate::io::outdir::{Existing, OutputDir};
use crate::io::simdir::{SPOOL, finish_strobe};

/// Arguments of `kinkseg import`.
#[derive(Debug, Clone, Args)]
pub struct ImportArgs {
    /// What to import from.
    #[command(subcommand)]
    pub from: ImportFrom,
}

/// The sources of `kinkseg import`.
#[derive(Debug, Clone, Subcommand)]
pub enum ImportFrom {
    /// A LAMMPS run of a deck written by `kinkseg export lammps`.
    Lammps(ImportLammpsArgs),
}

/// Arguments of `kinkseg import lammps`.
#[derive(Debug, Clone, Args)]
pub struct ImportLammpsArgs {
    /// The deck's folder, after LAMMPS ran in it (or --dump, for a run without a deck).
    #[arg(required_unless_present = "dump")]
    pub deck: Option<PathBuf>,
    /// A plain `dump custom` text file of your own LAMMPS or LIGGGHTS run (no deck): give
    /// --scene (σ, species, box, drive) and --units; each snapshot becomes a strobe.
    #[arg(long, conflicts_with = "deck", requires_all = ["scene", "units"])]
    pub dump: Option<PathBuf>,
    /// With --dump: the kinkseg scene (name or file) that describes the run.
    #[arg(long, requires = "dump")]
    pub scene: Option<String>,
    /// With --dump: the drive of the run, from the sidecar `<stem>.toml` that `kinkseg drive`
    /// wrote for the lab's or the run's drive file (its A, f, r and Δφ program replace the
    /// scene's).
    #[arg(long, requires = "dump", value_name = "SIDECAR.toml")]
    pub drive: Option<PathBuf>,
    /// With --dump: the run's units, `lj` (σ, τ, √(gσ) of the scene) or `si` (m, s, m/s).
    #[arg(long, requires = "dump", value_parser = ["lj", "si"])]
    pub units: Option<String>,
    /// With --dump and no `ITEM: TIME` in it: the run's step, in its time unit.
    #[arg(long, requires = "dump")]
    pub timestep: Option<f64>,
    /// With --dump: kinkseg's time (s) at the run's step 0 (the drive's phase there).
    #[arg(long, requires = "dump", default_value_t = 0.0)]
    pub time_origin_s: f64,
    /// The simulation folder to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace a simulation folder an earlier import wrote.
    #[arg(long)]
    pub force: bool,
}

/// The command's name in a folder's manifest.
const COMMAND: &str = "import lammps";

/// Runs `kinkseg import`.
pub fn run(args: &ImportArgs) -> anyhow::Result<()> {
    match &args.from {
        ImportFrom::Lammps(a) => lammps(a),
    }
}

/// Reads `deck.toml`, naming the file in every error.
pub fn read_deck_toml(deck: &Path) -> anyhow::Result<DeckToml> {
    let path = deck.join("deck.toml");
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "{}: no deck.toml: not a deck written by `kinkseg export lammps`",
            deck.display()
        )
    })?;
    let d: DeckToml = toml::from_str(&text).with_context(|| format!("in {}", path.display()))?;
    if d.format != DECK_FORMAT {
        bail!(
            "{}: format = {}, this kinkseg reads format {DECK_FORMAT}: export the deck again",
            path.display(),
            d.format
        );
    }
    Ok(d)
}

/// A deck's import: its folder and the output.
struct DeckImport<'a> {
    deck: &'a Path,
    out: &'a Path,
    force: bool,
}

/// Checks that a LAMMPS output's titles carry this deck's id.
fn check_title(path: &Path, titles: &[String], id: &str) -> anyhow::Result<()> {
    let want = format!("kinkseg deck {id}");
    if titles.first().map(String::as_str) != Some(want.as_str()) {
        bail!(
            "{}: its title is `{}`, not `{want}`: the output of another deck or run; run LAMMPS on this deck again",
            path.display(),
            titles.first().map_or("(none)", String::as_str)
        );
    }
    Ok(())
}

fn lammps(args: &ImportLammpsArgs) -> anyhow::Result<()> {
    let Some(deck) = &args.deck else {
        let dump = args.dump.as_deref().expect("clap: a deck or --dump");
        return super::import_dump::import(&super::import_dump::DumpImport {
            dump,
            scene: args
                .scene
                .as_deref()
                .expect("clap: --dump requires --scene"),
            units: args
                .units
                .as_deref()
                .expect("clap: --dump requires --units"),
            timestep: args.timestep,
            time_origin_s: args.time_origin_s,
            drive: args.drive.as_deref(),
            out: &args.out,
            force: args.force,
        });
    };
    let a = DeckImport {
        deck,
        out: &args.out,
        force: args.force,
    };
    let d = read_deck_toml(a.deck)?;
    let scene = super::export::deck_scene(a.deck)?;
    for name in ["series.txt", "height.txt", "strobe.dump"] {
        let p = a.deck.join(name);
        if !p.is_file() {
            bail!(
                "{}: missing; run LAMMPS in {} first (`lmp -in in.kinkseg`, README.md there)",
                p.display(),
                a.deck.display()
            );
        }
    }
    // The series is read whole (small) and checked before the output folder is touched.
    let series_path = a.deck.join("series.txt");
    let series = read_ave_time(&series_path, 5)?;
    check_title(&series_path, &series.titles, &d.deck_id)?;
    if series.rows.is_empty() {
        bail!("{}: no rows: the run did not start", series_path.display());
    }
    // height.txt's title too, from its first line, before anything is written.
    let height_path = a.deck.join("height.txt");
    let mut first = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(
            std::fs::File::open(&height_path)
                .with_context(|| format!("reading {}", height_path.display()))?,
        ),
        &mut first,
    )
    .with_context(|| format!("reading {}", height_path.display()))?;
    let first = first
        .trim_start()
        .strip_prefix('#')
        .unwrap_or("")
        .trim()
        .to_string();
    check_title(&height_path, &[first], &d.deck_id)?;
    if a.out.exists() && same_folder(a.out, a.deck) {
        bail!(
            "--out {}: that is the deck's own folder; import into another",
            a.out.display()
        );
    }
    let mut od = OutputDir::claim(a.out, COMMAND, Existing::RefuseUnlessForced, a.force)?;
    od.files(SIM_FILES)?;
    let out = a.out;
    let log = std::fs::read_to_string(a.deck.join("log.lammps")).unwrap_or_default();
    let version = log
        .lines()
        .find(|l| l.starts_with("LAMMPS ("))
        .unwrap_or("LAMMPS (version not in log.lammps)")
        .to_string();
    let header = format!(
        "# imported by kinkseg {} from the LAMMPS deck {} (deck {}, {version}): the run's source is LAMMPS, not kinkseg's engine; README.md there lists the departures\n",
        env!("CARGO_PKG_VERSION"),
        a.deck.display(),
        d.deck_id
    );
    write_scene(out, &scene, &header)?;
    let largest_overlap = write_series(out, &scene, &d, &series.rows)?;
    let (strobes, grains) = write_strobes(a.deck, out, &scene, &d)?;
    od.forget(SPOOL)?;
    let kinks = write_kinks(a.deck, out, &scene, &d, &strobes)?;
    let (wall_s, ranks) = loop_time(&log);
    let rows = strobes.len() as u64 * grains as u64;
    let psteps = grains as f64 * d.run_steps as f64;
    let run_toml = format!(
        "grains = {}\nframes = {}\nstrobe_rows = {rows}\nwall_s = {wall_s}\nparticle_steps_per_s = {}\nthreads = {ranks}\nlargest_overlap_m = {largest_overlap}\nsource = \"lammps\"\ndeck_id = \"{}\"\nlammps = \"{}\"\n",
        grains,
        strobes.len(),
        if wall_s > 0.0 { psteps / wall_s } else { 0.0 },
        d.deck_id,
        version.replace('"', "'")
    );
    write_atomic(&out.join("run.toml"), |w| {
        Ok(w.write_all(run_toml.as_bytes())?)
    })?;
    println!(
        "import: {} strobes of {} grains, {} series rows, {kinks} kink frames from {} into {} (LAMMPS: {wall_s:.1} s on {ranks} ranks)",
        strobes.len(),
        grains,
        series.rows.len(),
        a.deck.display(),
        out.display()
    );
    Ok(())
}

fn same_folder(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// LAMMPS's `Loop time of S on P procs` (0 s and 1 rank when the log lacks it).
fn loop_time(log: &str) -> (f64, usize) {
    log.lines()
        .filter_map(|l| l.strip_prefix("Loop time of "))
        .filter_map(|rest| {
            let w: Vec<&str> = rest.split_whitespace().collect();
            Some((w.first()?.parse().ok()?, w.get(2)?.parse().ok()?))
        })
        .next_back()
        .unwrap_or((0.0, 1))
}

/// series.csv in SI; returns the largest overlap (m).
fn write_series(out: &Path, scene: &Scene, d: &DeckToml, rows: &[Vec<f64>]) -> anyhow::Result<f64> {
    let s = &scene.scales;
    let energy = s.mass_kg * s.gravity_m_s2 * s.sigma_m;
    let mut largest = 0.0f64;
    write_atomic(&out.join("series.csv"), |w| {
        writeln!(w, "t_s,plate_z_m,com_z_m,kinetic_energy_j,max_overlap_m")?;
        for r in rows {
            largest = largest.max(s.length_to_si(r[5]));
            // The time from the step (exact), not from the printed v_t.
            let t = d.t0_tau + r[0] * d.dt_tau;
            writeln!(
                w,
                "{},{},{},{},{}",
                s.time_to_si(t),
                s.length_to_si(r[2]),
                s.length_to_si(r[3]),
                r[4] * energy,
                s.length_to_si(r[5])
            )?;
        }
        Ok(())
    })?;
    Ok(largest)
}

/// One strobe as imported: its step and kinkseg time (τ).
#[derive(Debug, Clone, Copy)]
struct StrobeAt {
    step: u64,
    t: f64,
}

/// strobe.parquet from strobe.dump, through kinkseg's spool; returns the strobes and the
/// grains a strobe.
fn write_strobes(
    deck: &Path,
    out: &Path,
    scene: &Scene,
    d: &DeckToml,
) -> anyhow::Result<(Vec<StrobeAt>, usize)> {
    let path = deck.join("strobe.dump");
    let s = scene.scales;
    let vel = s.velocity_m_s();
    let spool_path = out.join(SPOOL);
    let mut spool = std::io::BufWriter::new(
        std::fs::File::create(&spool_path)
            .with_context(|| format!("creating {}", spool_path.display()))?,
    );
    let mut strobes = Vec::new();
    let mut expected: Option<usize> = None;
    let mut failure: Option<anyhow::Error> = None;
    let result = read_dump(&path, |snap| {
        let j = strobes.len() as u64;
        let want = d.strobe_first_step + j * d.strobe_every_steps;
        let fail = |what: String| crate::io::lammps::read::ReadError::Format {
            path: path.clone(),
            line: 0,
            what,
        };
        if snap.step != want {
            return Err(fail(format!(
                "snapshot {j} is at step {}, not at the deck's strobe step {want}: a dump this deck did not write",
                snap.step
            )));
        }
        // A deck that seeds its own kink deletes grains at the seam: its count is the dump's.
        let grains = if d.start == "lattice" && j == 0 {
            snap.rows.len()
        } else {
            expected.unwrap_or(d.grains)
        };
        expected = Some(grains);
        if snap.rows.len() != grains {
            return Err(fail(format!(
                "step {}: {} atoms, the deck has {} grains (atoms lost?)",
                snap.step,
                snap.rows.len(),
                grains
            )));
        }
        let col = |name: &str| {
            snap.column(name)
                .ok_or_else(|| fail(format!("no `{name}` column")))
        };
        let (id, ty, rad) = (col("id")?, col("type")?, col("radius")?);
        let (x, y, z) = (col("x")?, col("y")?, col("z")?);
        let (vx, vy, vz, iy) = (col("vx")?, col("vy")?, col("vz")?, col("iy")?);
        let t = d.t0_tau + snap.step as f64 * d.dt_tau;
        let mut buf = Vec::with_capacity(snap.rows.len() * 88);
        for (k, r) in snap.rows.iter().enumerate() {
            if r[id] as usize != k + 1 {
                return Err(fail(format!(
                    "step {}: row {} holds atom {}, not {}: the dump is not sorted by id",
                    snap.step,
                    k + 1,
                    r[id],
                    k + 1
                )));
            }
            let row = [
                j as f64,
                s.time_to_si(t),
                k as f64,
                r[ty] - 1.0,
                s.length_to_si(r[rad]),
                s.length_to_si(r[x]),
                s.length_to_si(r[y] + r[iy] * scene.ly),
                s.length_to_si(r[z]),
                r[vx] * vel,
                r[vy] * vel,
                r[vz] * vel,
            ];
            row.iter()
                .for_each(|v| buf.extend_from_slice(&v.to_le_bytes()));
        }
        if let Err(e) = spool.write_all(&buf) {
            failure = Some(e.into());
        }
        strobes.push(StrobeAt { step: snap.step, t });
        Ok(())
    });
    result?;
    if let Some(e) = failure {
        return Err(e.context(format!("writing {}", spool_path.display())));
    }
    spool.flush()?;
    drop(spool);
    if strobes.is_empty() {
        bail!("{}: no snapshots", path.display());
    }
    finish_strobe(out)?;
    Ok((strobes, expected.unwrap_or(0)))
}

/// kinks.csv by the simulation's own detector over the run's height field, with the runner's
/// windows (sim/src/run: two windows a strobe apart, each complete 2T after it began, its
/// kinks belonging to the strobe that completes it). Returns the frames with kink lines.
fn write_kinks(
    deck: &Path,
    out: &Path,
    scene: &Scene,
    d: &DeckToml,
    strobes: &[StrobeAt],
) -> anyhow::Result<usize> {
    let every = u64::from(scene.file.output.strobe_every_periods.max(1));
    let m0 = d.strobe_first_index;
    let mut windows = KinkWindows::new(scene, m0, every, 1e-9 * d.dt_tau);
    if windows.bins() != (d.bins_x, d.bins_y) {
        let (nx, ny) = windows.bins();
        bail!(
            "{}: bins_x, bins_y = {}, {}, but the scene's detector has {nx} × {ny} columns: a deck of another scene",
            deck.join("deck.toml").display(),
            d.bins_x,
            d.bins_y
        );
    }
    let mut next_strobe = 0usize;
    let mut frames_with_kinks = 0usize;
    let mut text = String::from("frame,t_s,kink,y_m,x_m\n");
    let mut emit = |j: usize, t: f64, windows: &mut KinkWindows| {
        if let Some(lines) = windows.strobe(m0 + j as u64 * every) {
            kink_rows(&mut text, scene, j, t, lines);
            frames_with_kinks += usize::from(!lines.is_empty());
        }
    };
    let path = deck.join("height.txt");
    let titles = read_ave_chunk(&path, |block| {
        // Strobes before this sample's step fire first; one at the same step after it (the
        // runner's order within a step: sample, then strobe).
        while next_strobe < strobes.len() && strobes[next_strobe].step < block.step {
            emit(next_strobe, strobes[next_strobe].t, &mut windows);
            next_strobe += 1;
        }
        if block.chunks.len() != d.bins_x * d.bins_y {
            return Err(crate::io::lammps::read::ReadError::Format {
                path: path.clone(),
                line: 0,
                what: format!(
                    "step {}: {} columns, the deck's detector has {} × {}",
                    block.step,
                    block.chunks.len(),
                    d.bins_x,
                    d.bins_y
                ),
            });
        }
        let t = d.t0_tau + block.step as f64 * d.dt_tau;
        let (mut x, mut y, mut z) = (Vec::new(), Vec::new(), Vec::new());
        for c in block.chunks.iter().filter(|c| c[2] > 0.0) {
            x.push(c[0]);
            y.push(c[1]);
            z.push(c[3]);
        }
        windows.sample(t, &x, &y, &z);
        Ok(())
    })?;
    check_title(&path, &titles, &d.deck_id)?;
    while next_strobe < strobes.len() {
        emit(next_strobe, strobes[next_strobe].t, &mut windows);
        next_strobe += 1;
    }
    write_atomic(
        &out.join("kinks.csv"),
        |w| Ok(w.write_all(text.as_bytes())?),
    )?;
    Ok(frames_with_kinks)
}
