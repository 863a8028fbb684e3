//! `kinkseg drive`: samples the plate drive of [`kinkseg_sim::drive`] into a WAV, CSV or
//! Keysight `.arb` file with its `<stem>.toml`, and optionally a plot. Everything is checked
//! before anything is written, so bad input leaves no file behind.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use kinkseg_sim::drive::{DEFAULT_SUB_RATIO, DphiProgram, PlateDrive, Strength, loop_length};

use crate::io::drive_files::{
    Samples, Scaling, Sidecar, WavFormat, sidecar_path, signal, sync_channel, write_arb, write_csv,
    write_sidecar, write_wav,
};

/// Arguments of `kinkseg drive` (SI units).
#[derive(Debug, Clone, Args)]
#[command(allow_negative_numbers = true)]
#[command(group(clap::ArgGroup::new("strength").required(true).args(["amp", "a_max_g", "a_max", "v_max"])))]
#[command(group(clap::ArgGroup::new("length").required(true).args(["duration", "loop_"])))]
pub struct DriveArgs {
    /// Drive frequency f (Hz).
    #[arg(long, value_name = "HZ")]
    pub freq: f64,
    /// Displacement amplitude A of the fundamental (m).
    #[arg(long, value_name = "M")]
    pub amp: Option<f64>,
    /// Peak acceleration a_max = A(2πf)² in units of g (9.80665 m/s²).
    #[arg(long, value_name = "G")]
    pub a_max_g: Option<f64>,
    /// Peak acceleration a_max = A(2πf)² (m/s²).
    #[arg(long, value_name = "M_S2")]
    pub a_max: Option<f64>,
    /// Peak velocity V_max = 2πAf (m/s).
    #[arg(long, value_name = "M_S")]
    pub v_max: Option<f64>,
    /// Ratio r of the subharmonic's amplitude to A.
    #[arg(long, default_value_t = DEFAULT_SUB_RATIO)]
    pub sub_ratio: f64,
    /// Δφ(t) program: const:PHI | step:T0,TO[,RAMP[,FROM]] | sine:FMS,FMR[,PHI0] | table:FILE.csv
    /// (phases in rad, or with a `deg` suffix).
    #[arg(long, default_value = "const:0", value_name = "PROGRAM")]
    pub dphi: String,
    /// Move a step's jump to the nearest instant where z stays continuous.
    #[arg(long)]
    pub continuous_step: bool,
    /// Duration (s).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Make a seamless loop: the shortest whole number of 2T periods (and of the modulation
    /// period) that is a whole number of samples.
    #[arg(long = "loop", id = "loop_")]
    pub loop_: bool,
    /// Sample rate (Hz); at least 20 f.
    #[arg(long, default_value_t = 48_000.0, value_name = "HZ")]
    pub rate: f64,
    /// Output file; its extension (.wav, .csv, .arb) picks the format unless --format does.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// File format (default: from the extension of --out).
    #[arg(long, value_enum)]
    pub format: Option<DriveFormat>,
    /// WAV integer PCM bits (default: 32-bit float).
    #[arg(long, value_name = "BITS")]
    pub pcm: Option<u16>,
    /// Volts per metre of plate displacement at f (V/m); with --full-scale-v, fixes the scale
    /// instead of putting peak |z| at 0.9 of full scale.
    #[arg(long, value_name = "V_PER_M", requires = "full_scale_v")]
    pub volts_per_m: Option<f64>,
    /// Volts per metre at f/2 (V/m), when the shaker's response there differs (default: as at f).
    #[arg(long, value_name = "V_PER_M", requires = "volts_per_m")]
    pub volts_per_m_sub: Option<f64>,
    /// Volts at digital full scale (V).
    #[arg(long, value_name = "V", requires = "volts_per_m")]
    pub full_scale_v: Option<f64>,
    /// WAV channel 2: a square wave at f/2 locked to the subharmonic's phase, with a marker
    /// pulse at each Δφ event (camera/strobe trigger).
    #[arg(long)]
    pub sync: bool,
    /// Also draw z(t) over the first 2T periods and Δφ(t) over the run into this PNG.
    #[arg(long, value_name = "FILE.png")]
    pub plot: Option<PathBuf>,
    /// Pre-compensate a shaker's transfer measured by `kinkseg drive-check --played`: the file
    /// gets A/G_f, r·G_f/G_sub and Δφ − δ, so that the plate receives the request (the sidecar
    /// records the correction and the request).
    #[arg(long, value_name = "drive-check.json")]
    pub transfer: Option<PathBuf>,
    /// Write a drive outside the usual ranges (a_max over 20 g, A over 1 cm, r over 0.5).
    #[arg(long)]
    pub allow_unusual: bool,
    /// Replace a drive file (and its sidecar and plot) that an earlier `kinkseg drive` wrote;
    /// a file that kinkseg did not write is never replaced.
    #[arg(long)]
    pub force: bool,
}

/// The file formats of `kinkseg drive`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DriveFormat {
    /// RIFF WAV, float32 or PCM 16/24.
    Wav,
    /// `t_s,z_m,v_m_s,a_m_s2,dphi_rad`.
    Csv,
    /// Keysight/Agilent 33500 arbitrary waveform text.
    Arb,
}

/// The most samples one drive file may hold (a float32 stereo WAV of this size is 32 GB; the
/// RIFF size field caps WAV at 4 GiB anyway, checked separately).
pub const MAX_SAMPLES: f64 = 4.0e9;

/// The fewest points a Keysight 33500-series arbitrary waveform holds (its manual,
/// "Arbitrary Waveforms": 8 to 1,000,000 points).
pub const ARB_MIN_POINTS: u64 = 8;

/// Everything `kinkseg drive` will write, resolved and checked.
#[derive(Debug, Clone)]
pub struct DrivePlan {
    /// The drive after any continuous-step move.
    pub drive: PlateDrive,
    /// The format.
    pub format: DriveFormat,
    /// Number of samples.
    pub samples: u64,
    /// Whole 2T periods of a loop, 0 if not a loop.
    pub loop_periods: u64,
    /// Where a continuous step was moved from and to (s).
    pub step_move: Option<(f64, f64)>,
    /// The correction applied (`--transfer`) and the request before it.
    pub transfer: Option<crate::io::drive_files::SidecarTransfer>,
}

fn positive(name: &str, v: f64) -> anyhow::Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        bail!("{name} = {v}: must be a finite number > 0")
    }
}

/// Resolves and checks the arguments; writes nothing.
pub fn plan(args: &DriveArgs) -> anyhow::Result<DrivePlan> {
    let strength = Strength::choose(args.amp, args.a_max_g, args.a_max, args.v_max)?;
    let program = DphiProgram::parse(&args.dphi, None)?;
    let mut drive = PlateDrive::new(args.freq, strength, args.sub_ratio, program)?;
    let mut unusual = drive.unusual();
    let transfer = match &args.transfer {
        Some(path) => {
            let t = crate::commands::drive_check::read_transfer(path)?;
            if (t.frequency_hz - args.freq).abs() > 0.01 * args.freq {
                bail!(
                    "--transfer {}: measured at f = {} Hz, not at --freq {} Hz: a shaker's transfer holds at the frequencies it was measured at",
                    path.display(),
                    t.frequency_hz,
                    args.freq
                );
            }
            let target = crate::io::drive_files::SidecarTransfer {
                file: path.display().to_string(),
                gain_f: t.gain_f,
                gain_sub: t.gain_sub,
                phase_rad: t.phase_rad,
                target_amplitude_m: drive.amplitude_m,
                target_sub_ratio: drive.sub_ratio,
                target_dphi: drive.dphi.to_program_string(),
            };
            drive.amplitude_m /= t.gain_f;
            drive.sub_ratio *= t.gain_f / t.gain_sub;
            drive.sub_phase_offset_rad = -t.phase_rad;
            unusual.extend(
                drive
                    .unusual()
                    .into_iter()
                    .map(|u| format!("after the --transfer correction: {u}")),
            );
            Some(target)
        }
        None => None,
    };
    if !unusual.is_empty() && !args.allow_unusual {
        bail!(
            "{}; give --allow-unusual to write it anyway",
            unusual.join("; ")
        );
    }
    positive("--rate", args.rate)?;
    // The rule is rate ≥ 20 f; 20 f computed in floating point can land one ulp above the
    // decimal the user typed (20 × 10.06 = 201.20000000000002), so equality is taken to within
    // rounding. rate = f, the subharmonic at the Nyquist limit, is far below.
    if args.rate < 20.0 * args.freq * (1.0 - 4.0 * f64::EPSILON) {
        bail!(
            "--rate {} Hz is under 20 f = {} Hz: too few samples per period for a clean waveform",
            args.rate,
            20.0 * args.freq
        );
    }
    let format = match args.format {
        Some(f) => f,
        None => match args
            .out
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("wav") => DriveFormat::Wav,
            Some("csv") => DriveFormat::Csv,
            Some("arb") => DriveFormat::Arb,
            other => bail!(
                "--out {}: extension {:?} does not name a format; use .wav, .csv or .arb, or --format",
                args.out.display(),
                other.unwrap_or("")
            ),
        },
    };
    if args.out.extension().is_some_and(|e| e == "toml") {
        bail!(
            "--out {}: the .toml name is the sidecar's; choose another",
            args.out.display()
        );
    }
    if format != DriveFormat::Wav {
        if args.sync {
            bail!(
                "--sync needs a .wav output (channel 2); {:?} files hold one channel",
                format
            );
        }
        if args.pcm.is_some() {
            bail!("--pcm applies to .wav output only");
        }
    }
    if let Some(bits) = args.pcm.filter(|b| ![16, 24].contains(b)) {
        bail!("--pcm {bits}: allowed 16 or 24 (default: 32-bit float)");
    }
    if format == DriveFormat::Wav && args.rate.fract() != 0.0 {
        bail!(
            "--rate {} Hz: a WAV file needs a whole number of samples per second",
            args.rate
        );
    }
    if let Some(v) = args.volts_per_m {
        positive("--volts-per-m", v)?;
    }
    if let Some(v) = args.volts_per_m_sub {
        positive("--volts-per-m-sub", v)?;
    }
    if let Some(v) = args.full_scale_v {
        positive("--full-scale-v", v)?;
    }
    let mut step_move = None;
    if args.continuous_step {
        let before = match drive.dphi {
            DphiProgram::Step { t0_s, .. } => t0_s,
            _ => f64::NAN,
        };
        let (moved, t_new) = drive.with_continuous_step()?;
        drive = moved;
        step_move = Some((before, t_new));
    }
    let (samples, loop_periods) = if args.loop_ {
        let l = loop_length(&drive, args.rate)?;
        (l.samples, l.double_periods)
    } else {
        let d = positive("--duration", args.duration.unwrap_or(f64::NAN))?;
        let n = (d * args.rate).round();
        if n > MAX_SAMPLES {
            bail!(
                "--duration {d} s at {} Hz is {n:e} samples, more than the {MAX_SAMPLES:e} a drive file may hold; shorten it or lower --rate",
                args.rate
            );
        }
        if n < 1.0 {
            bail!(
                "--duration {d} s at {} Hz is less than one sample",
                args.rate
            );
        }
        (n as u64, 0)
    };
    if let DphiProgram::Step { t0_s, .. } = drive.dphi {
        let end_s = samples as f64 / args.rate;
        if t0_s >= end_s {
            bail!(
                "--dphi {}: the step starts at t0 = {t0_s} s, at or after the file's end ({end_s} s): the file would hold no step; lengthen --duration or start the step earlier",
                args.dphi
            );
        }
    }
    if format == DriveFormat::Arb && samples < ARB_MIN_POINTS {
        bail!(
            "{samples} sample(s): a Keysight 33500 arbitrary waveform holds at least {ARB_MIN_POINTS} points; lengthen --duration or raise --rate"
        );
    }
    if samples as f64 > MAX_SAMPLES {
        bail!(
            "{samples} samples is more than the {MAX_SAMPLES} a drive file may hold; shorten it or lower --rate"
        );
    }
    if format == DriveFormat::Wav {
        let channels = if args.sync { 2 } else { 1 };
        let bytes = samples * channels * u64::from(args.pcm.unwrap_or(32)) / 8;
        if bytes > u64::from(u32::MAX) - 64 {
            bail!(
                "{bytes} bytes of audio exceeds the 4 GiB a WAV file can hold; shorten it or lower --rate"
            );
        }
    }
    Ok(DrivePlan {
        drive,
        format,
        samples,
        loop_periods,
        step_move,
        transfer,
    })
}

/// The sidecar at `side`, if it is one that kinkseg wrote.
fn own_sidecar(side: &Path) -> Option<toml::Table> {
    let text = std::fs::read_to_string(side).ok()?;
    let t: toml::Table = toml::from_str(&text).ok()?;
    (t.contains_key("kinkseg_version") && t.get("file").is_some_and(|f| f.is_str())).then_some(t)
}

/// Whether `a` and `b` name files in the same folder.
fn same_folder(a: &Path, b: &Path) -> bool {
    let dir = |p: &Path| {
        let d = p
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        d.canonicalize().unwrap_or_else(|_| d.to_path_buf())
    };
    dir(a) == dir(b)
}

/// The files `drive` writes (--out, its sidecar, --plot), checked before any is written:
/// each either does not exist or was written by an earlier `kinkseg drive` for this same
/// --out (its sidecar says so) and --force is given. Returns the plot's name for the sidecar.
fn check_outputs(args: &DriveArgs) -> anyhow::Result<Option<String>> {
    let side = sidecar_path(&args.out);
    let name = |p: &Path| {
        p.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let out_name = name(&args.out);
    if let Some(file) = args
        .out
        .ancestors()
        .skip(1)
        .find(|a| !a.as_os_str().is_empty() && a.exists() && !a.is_dir())
    {
        bail!(
            "--out {}: {} is a file, not a folder",
            args.out.display(),
            file.display()
        );
    }
    if args.out.is_dir() {
        bail!(
            "--out {}: is a folder; give a file name",
            args.out.display()
        );
    }
    let own = own_sidecar(&side);
    let owns = |t: &toml::Table, key: &str, value: &str| {
        t.get(key).and_then(|v| v.as_str()) == Some(value)
    };
    let forced = |what: &Path| -> anyhow::Result<()> {
        if args.force {
            Ok(())
        } else {
            bail!(
                "{}: exists (written by an earlier kinkseg drive): give --force to replace it",
                what.display()
            )
        }
    };
    if side.exists() {
        match &own {
            Some(t) if owns(t, "file", &out_name) => forced(&side)?,
            Some(t) => bail!(
                "{}: is the sidecar of {} (written by kinkseg drive), and --out {} would need the same name: choose another --out name",
                side.display(),
                t.get("file").and_then(|v| v.as_str()).unwrap_or("?"),
                args.out.display()
            ),
            None => bail!(
                "{}: exists and was not written by kinkseg (it is not a drive sidecar); --out {} writes its sidecar there: move it away or choose another --out",
                side.display(),
                args.out.display()
            ),
        }
    }
    if args.out.exists() {
        match &own {
            Some(t) if owns(t, "file", &out_name) => forced(&args.out)?,
            _ => bail!(
                "{}: exists and was not written by kinkseg (no sidecar {} names it); refusing to replace it",
                args.out.display(),
                side.display()
            ),
        }
    }
    let Some(png) = &args.plot else {
        return Ok(None);
    };
    if png.is_dir() {
        bail!(
            "--plot {}: is a folder; give a .png file name",
            png.display()
        );
    }
    if !png
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"))
    {
        bail!("--plot {}: give a .png file name", png.display());
    }
    if let Some(dir) = png.parent().filter(|d| !d.as_os_str().is_empty())
        && !dir.is_dir()
    {
        bail!(
            "--plot {}: its folder {} does not exist",
            png.display(),
            dir.display()
        );
    }
    let beside = same_folder(png, &args.out);
    if png.exists() {
        match &own {
            Some(t) if beside && owns(t, "plot", &name(png)) => forced(png)?,
            _ => bail!(
                "{}: exists and was not written by kinkseg drive for {}; refusing to replace it",
                png.display(),
                args.out.display()
            ),
        }
    }
    Ok(beside.then(|| name(png)))
}

/// The phases of a `const:` or `step:` program written in rad (no `deg`) that exceed 2π in
/// size: most likely degrees with the unit left out (`step:2,120` is 120 rad).
pub fn phase_warnings(program: &str) -> Vec<String> {
    let phases: Vec<&str> = match program.split_once(':') {
        Some(("const", rest)) => vec![rest],
        Some(("step", rest)) => rest.split(',').nth(1).into_iter().collect(),
        _ => Vec::new(),
    };
    phases
        .into_iter()
        .map(str::trim)
        .filter(|p| !p.ends_with("deg"))
        .filter_map(|p| p.parse::<f64>().ok().map(|v| (p, v)))
        .filter(|(_, v)| v.abs() > 2.0 * PI)
        .map(|(p, v)| {
            format!(
                "--dphi {program}: the phase {p} is read as {v} rad ({:.1}° after reduction mod 2π); if you meant degrees, write {p}deg",
                v.rem_euclid(2.0 * PI).to_degrees()
            )
        })
        .collect()
}

/// Runs `kinkseg drive`.
pub fn run(args: &DriveArgs) -> anyhow::Result<()> {
    let plan = plan(args)?;
    for w in phase_warnings(&args.dphi) {
        eprintln!("warning: {w}");
    }
    let plot_name = check_outputs(args)?;
    let drive = &plan.drive;
    for (t, dz) in drive.unplaced_jumps() {
        eprintln!(
            "warning: the phase jump at t = {t} s moves the plate by {dz:.3e} m in one sample: a shaker cannot follow it (and kinkseg simulate refuses it); add --continuous-step to place it where z stays continuous, or give the step a ramp"
        );
    }
    let samples = Samples::take(drive, args.rate, plan.samples as usize);
    let duration_s = plan.samples as f64 / args.rate;
    let scaling = match (args.volts_per_m, args.full_scale_v) {
        (Some(v), Some(fs)) => Scaling::Volts {
            volts_per_m: v,
            volts_per_m_sub: args.volts_per_m_sub.unwrap_or(v),
            full_scale_v: fs,
        },
        _ => Scaling::Peak,
    };
    let channel1 = signal(&samples, scaling)?;
    let events = drive.dphi.events(duration_s);
    let (sample_format, wav_format) = match (plan.format, args.pcm) {
        (DriveFormat::Wav, Some(16)) => ("pcm16", Some(WavFormat::Pcm16)),
        (DriveFormat::Wav, Some(24)) => ("pcm24", Some(WavFormat::Pcm24)),
        (DriveFormat::Wav, _) => ("float32", Some(WavFormat::Float32)),
        (DriveFormat::Csv, _) => ("text", None),
        (DriveFormat::Arb, _) => ("short", None),
    };
    let sidecar = Sidecar {
        amplitude_m: drive.amplitude_m,
        frequency_hz: drive.frequency_hz,
        a_max_g: drive.gamma(),
        v_max_m_s: drive.v_max_m_s(),
        sub_ratio: drive.sub_ratio,
        dphi: drive.dphi.to_program_string(),
        sample_rate_hz: args.rate,
        samples: plan.samples,
        duration_s,
        loop_periods: plan.loop_periods,
        file: args
            .out
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        format: format!("{:?}", plan.format).to_lowercase(),
        sample_format: sample_format.into(),
        scaling: match scaling {
            Scaling::Peak => "peak".into(),
            Scaling::Volts { .. } => "volts".into(),
        },
        volts_per_m: args
            .volts_per_m
            .filter(|_| matches!(scaling, Scaling::Volts { .. })),
        volts_per_m_sub: match scaling {
            Scaling::Volts {
                volts_per_m_sub, ..
            } => Some(volts_per_m_sub),
            Scaling::Peak => None,
        },
        full_scale_v: args
            .full_scale_v
            .filter(|_| matches!(scaling, Scaling::Volts { .. })),
        m_per_full_scale: match scaling {
            Scaling::Peak => Some(samples.peak_z() / crate::io::drive_files::PEAK_FRACTION),
            Scaling::Volts { .. } => None,
        },
        sync_channel: args.sync,
        events_s: events.clone(),
        step_requested_at_s: plan.step_move.map(|(from, _)| from),
        kinkseg_version: env!("CARGO_PKG_VERSION").into(),
        plot: plot_name,
        sub_phase_offset_rad: plan.transfer.as_ref().map(|_| drive.sub_phase_offset_rad),
        transfer: plan.transfer.clone(),
    };
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    // The plot is drawn first, under a temporary name, so that a plot that cannot be written
    // leaves no drive file behind; it is renamed into place last.
    let plot_tmp = match &args.plot {
        Some(png) => {
            let tmp = crate::io::atomic::temp_path(png);
            if let Err(e) = crate::report::plot::drive_plot(&tmp, drive, duration_s) {
                let _ = std::fs::remove_file(&tmp);
                return Err(e.context(format!("--plot {}", png.display())));
            }
            Some((tmp, png))
        }
        None => None,
    };
    let written = write_drive(
        args, &plan, &samples, channel1, &events, wav_format, scaling, &sidecar,
    );
    if let Err(e) = written {
        if let Some((tmp, _)) = &plot_tmp {
            let _ = std::fs::remove_file(tmp);
        }
        return Err(e);
    }
    if let Some((tmp, png)) = plot_tmp {
        crate::io::atomic::finish_atomic(&tmp, png)?;
    }
    print_summary(args, &plan, &sidecar, &sidecar_path(&args.out));
    Ok(())
}

/// Writes the drive file and its sidecar (each through a temporary name).
#[allow(clippy::too_many_arguments)]
fn write_drive(
    args: &DriveArgs,
    plan: &DrivePlan,
    samples: &Samples,
    channel1: Vec<f64>,
    events: &[f64],
    wav_format: Option<WavFormat>,
    scaling: Scaling,
    sidecar: &Sidecar,
) -> anyhow::Result<()> {
    match plan.format {
        DriveFormat::Wav => {
            let mut channels = vec![channel1];
            if args.sync {
                channels.push(sync_channel(samples, events));
            }
            write_wav(
                &args.out,
                args.rate as u32,
                wav_format.expect("wav"),
                &channels,
            )?;
        }
        DriveFormat::Csv => write_csv(&args.out, samples)?,
        DriveFormat::Arb => write_arb(
            &args.out,
            args.rate,
            &channel1,
            args.full_scale_v
                .filter(|_| matches!(scaling, Scaling::Volts { .. })),
        )?,
    }
    write_sidecar(&sidecar_path(&args.out), sidecar)
}

fn print_summary(args: &DriveArgs, plan: &DrivePlan, s: &Sidecar, side: &Path) {
    let d = &plan.drive;
    println!(
        "drive: f = {} Hz, A = {:.6e} m, a_max = {:.4} g ({:.4} m/s²), V_max = {:.6} m/s, r = {}, dphi = {}",
        d.frequency_hz,
        d.amplitude_m,
        d.gamma(),
        d.a_max_m_s2(),
        d.v_max_m_s(),
        d.sub_ratio,
        s.dphi
    );
    if let Some(t) = &plan.transfer {
        println!(
            "transfer ({}): the file holds A/{:.4}, r·{:.4}/{:.4} and Δφ {:+.4} rad, so that the plate gets A = {:.6e} m, r = {}, Δφ = {}{}",
            t.file,
            t.gain_f,
            t.gain_f,
            t.gain_sub,
            d.sub_phase_offset_rad,
            t.target_amplitude_m,
            t.target_sub_ratio,
            t.target_dphi,
            if s.scaling == "peak" {
                " (peak scaling: the file's level is fixed, so the fundamental's gain is the amplifier's to set; r and Δφ are corrected in the file)"
            } else {
                ""
            }
        );
    }
    if let Some((from, to)) = plan.step_move {
        let theta = (PI * d.frequency_hz * to).rem_euclid(PI);
        println!(
            "continuous step: jump moved from {from} s to {to:.9} s (subharmonic phase {:.3}° mod 180°, z continuous)",
            theta.to_degrees()
        );
    }
    println!(
        "file: {} ({}, {} ch, {}), {} Hz, {} samples, duration {} s",
        args.out.display(),
        s.format,
        if s.sync_channel { 2 } else { 1 },
        s.sample_format,
        s.sample_rate_hz,
        s.samples,
        s.duration_s
    );
    if plan.loop_periods > 0 {
        println!(
            "loop: {} periods of 2T = {} s, {} samples; the sample after the last equals the first",
            plan.loop_periods, s.duration_s, s.samples
        );
    } else {
        println!("loop: no");
    }
    if !s.events_s.is_empty() {
        let shown: Vec<String> = s.events_s.iter().take(8).map(|t| format!("{t}")).collect();
        println!(
            "events: {} at t = {} s{}",
            s.events_s.len(),
            shown.join(", "),
            if s.events_s.len() > 8 { ", …" } else { "" }
        );
    }
    println!("sidecar: {}", side.display());
    if let Some(p) = &args.plot {
        println!("plot: {}", p.display());
    }
}
