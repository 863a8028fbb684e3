//! `track.toml`: every parameter a `kinkseg track` run used, its automatic choices with their
//! evidence, what the linker and the kink finder did, and the stage timings
//! (docs/file-formats.md).

use kinkseg_tracking::kinks::KinkParams;
use kinkseg_tracking::link::LinkParams;
use kinkseg_tracking::pipeline::{TrackConfig, TrackOutput};

/// What `track.toml` records of the command line beyond the configuration.
pub(crate) struct RunInputs<'a> {
    /// The input as given.
    pub input: &'a str,
    /// `--frames`, as given.
    pub frames: Option<&'a str>,
    /// `--channel`.
    pub channel: Option<usize>,
    /// `csv` or `parquet`.
    pub format: &'static str,
    /// Worker threads used.
    pub threads: usize,
}

#[derive(serde::Serialize)]
struct TrackToml<'a> {
    kinkseg_version: &'static str,
    input: &'a str,
    input_description: &'a str,
    input_kind: kinkseg_tracking::frame_input::InputKind,
    frames_selected: Option<&'a str>,
    frames_tracked: usize,
    width_px: usize,
    height_px: usize,
    channel: Option<usize>,
    skipped_frames: Vec<usize>,
    format: &'a str,
    threads: usize,
    diameter_estimated: bool,
    invert_auto: bool,
    minmass_auto: bool,
    minmass_rule: &'static str,
    locate: &'a kinkseg_tracking::locate::LocateParams,
    minmass_evidence: Option<&'a kinkseg_tracking::locate::estimate::MinmassEvidence>,
    link: LinkParams,
    min_length: usize,
    kinks: &'a KinkParams,
    kink_frames_found_by: KinkFoundBy,
    link_stats: &'a kinkseg_tracking::link::LinkStats,
    /// The frames were located wrapped in y (their camera.toml says `tiles_y = true` and the
    /// period is their height).
    located_wrapped_y: bool,
    camera_toml_copied: bool,
    cine: Option<CineToml>,
    timings_s: Timings,
}

/// Frames whose kink lines the crossing's one threshold, its local-step fallback and the ramp
/// method found (docs/tracking.md): with `--kink-method auto`, its choice frame by frame.
#[derive(serde::Serialize)]
struct KinkFoundBy {
    level: usize,
    local_step: usize,
    ramp: usize,
}

#[derive(serde::Serialize)]
struct CineToml {
    real_bpp: u32,
    bit_count: u16,
    frame_rate_hz: u32,
    first_image_no: i32,
    first_timestamp_s: Option<f64>,
}

#[derive(serde::Serialize)]
struct Timings {
    read: f64,
    resolve: f64,
    locate: f64,
    kink_profiles: f64,
    link: f64,
    kinks: f64,
    write: f64,
    total: f64,
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn track_toml(
    args: &RunInputs,
    cfg: &TrackConfig,
    out: &TrackOutput,
    description: &str,
    kind: kinkseg_tracking::frame_input::InputKind,
    cine: Option<&kinkseg_tracking::frame_cine::CineInfo>,
    camera_copied: bool,
    write_s: f64,
    total_s: f64,
) -> anyhow::Result<String> {
    let p = out.params.as_ref().expect("params");
    let mut link = cfg.link.clone();
    if link.search_range <= 0.0 {
        link.search_range = 0.5 * p.diameter;
    }
    let t = &out.timings;
    let doc = TrackToml {
        kinkseg_version: env!("CARGO_PKG_VERSION"),
        input: args.input,
        input_description: description,
        input_kind: kind,
        frames_selected: args.frames,
        frames_tracked: out.frames.len(),
        width_px: out.size.0,
        height_px: out.size.1,
        channel: args.channel,
        skipped_frames: out.bad_frames.iter().map(|b| b.0).collect(),
        format: args.format,
        threads: args.threads,
        diameter_estimated: out.diameter_estimated,
        invert_auto: out.invert_auto,
        minmass_auto: out.minmass_auto,
        minmass_rule: "the deepest valley of the smoothed log-mass histogram of the candidates of the first 8 frames (pooled) below a grain-like class (interquartile range under a factor 2, mode 3x the lower one); without one, the foot of the single mode if its median mass is at least 1.25x the reference (the mask filled at the bandpassed RMS), else above every candidate (texture only); see [minmass_evidence]",
        locate: p,
        minmass_evidence: out.minmass_evidence.as_ref(),
        link,
        min_length: cfg.min_length,
        kinks: &cfg.kinks,
        kink_frames_found_by: KinkFoundBy {
            level: out.kinks.found_by_level,
            local_step: out.kinks.found_by_local_step,
            ramp: out.kinks.found_by_ramp,
        },
        link_stats: &out.link_stats,
        located_wrapped_y: cfg.tile_y
            && kinkseg_tracking::locate::periodic::tiles(out.size.1, cfg.link.period_y),
        camera_toml_copied: camera_copied,
        cine: cine.map(|c| CineToml {
            real_bpp: c.real_bpp,
            bit_count: c.bit_count,
            frame_rate_hz: c.frame_rate_hz,
            first_image_no: c.first_image_no,
            first_timestamp_s: c.timestamps_s.first().copied(),
        }),
        timings_s: Timings {
            read: t.read_s,
            resolve: t.resolve_s,
            locate: t.locate_s,
            kink_profiles: t.profiles_s,
            link: t.link_s,
            kinks: t.kinks_s,
            write: write_s,
            total: total_s,
        },
    };
    Ok(toml::to_string(&doc)?)
}
