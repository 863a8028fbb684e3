//! A quick look before a long run (`kinkseg track --preview`): the automatic parameters
//! resolved as a run resolves them (invert and the diameter on the first frame, the minmass on
//! the first [`POOLED_FRAMES`] frames' candidates pooled), then locate on a few frames spread
//! over the selection, with the candidates the
//! mass cut rejected and, for brightness-only kinks, the kink lines; no linking. Positions in px
//! (x = column, y = row down, origin at the centre of pixel (0, 0)), masses in input counts.

use crate::error::{Result, TrackError};
use crate::frame::Frame;
use crate::frame_input::FrameReader;
use crate::kinks::{KinkLine, detect, profile};
use crate::locate::estimate::{MinmassEvidence, POOLED_FRAMES, choose_minmass_pooled};
use crate::locate::periodic::{locate_tiled, pad_rows, tiles, wrapped};
use crate::locate::{Features, LocateParams, candidates};
use crate::pipeline::{TrackConfig, resolve_run};

/// One previewed frame.
#[derive(Debug, Clone)]
pub struct PreviewFrame {
    /// The frame.
    pub frame: Frame,
    /// The features locate keeps.
    pub found: Features,
    /// Candidates (x, y, mass) at or under `minmass`.
    pub rejected: Vec<(f64, f64, f64)>,
    /// Kink lines (brightness only: none when the run demodulates over periods).
    pub kinks: Vec<KinkLine>,
}

/// What a preview gives.
#[derive(Debug, Clone)]
pub struct Preview {
    /// The parameters a run would use.
    pub params: LocateParams,
    /// Diameter estimated, minmass automatic, invert automatic.
    pub automatic: (bool, bool, bool),
    /// The automatic minmass's evidence (`None` with `--minmass`).
    pub evidence: Option<MinmassEvidence>,
    /// Candidate masses of the pooled frames (what the histogram shows).
    pub masses: Vec<f64>,
    /// The frames whose candidates were pooled.
    pub pooled_frames: Vec<usize>,
    /// The previewed frames.
    pub frames: Vec<PreviewFrame>,
}

/// Every frame `reader` gives, bad ones skipped (with a warning) under `--skip-bad`.
fn read_all(reader: &mut FrameReader, cfg: &TrackConfig) -> Result<Vec<Frame>> {
    let mut frames = Vec::new();
    loop {
        let batch = reader.next_batch(cfg.batch);
        if batch.is_empty() {
            break;
        }
        for fr in batch {
            match fr.result {
                Ok(f) => frames.push(f),
                Err(e) if cfg.skip_bad => eprintln!("warning: skipping {e}"),
                Err(e) => return Err(e),
            }
        }
    }
    Ok(frames)
}

/// Previews every frame `reader` gives (open it on the few frames wanted), with the automatic
/// parameters resolved on the frames `first` gives (open it on the selection's first
/// [`POOLED_FRAMES`], as a run reads them).
pub fn preview(
    reader: &mut FrameReader,
    first: &mut FrameReader,
    cfg: &TrackConfig,
) -> Result<Preview> {
    let frames = read_all(reader, cfg)?;
    let mut pool = read_all(first, cfg)?;
    pool.truncate(POOLED_FRAMES);
    let pool: Vec<&Frame> = if pool.is_empty() {
        frames.iter().take(1).collect()
    } else {
        pool.iter().collect()
    };
    if pool.is_empty() {
        return Err(TrackError::NoFrames {
            input: format!("{reader:?}: no readable frame"),
        });
    }
    let (params, de, ma, ia, evidence) = resolve_run(&pool, cfg)?;
    // As a run sees them: frames that tile in y wrapped (the choice's masses and locate). The
    // automatic choice kept its masses; a given --minmass has none, so they are found here.
    let tile_period = cfg.link.period_y.filter(|_| cfg.tile_y);
    let masses = match &evidence {
        Some(ev) => ev.masses.clone(),
        None if tiles(pool[0].height, tile_period) => {
            let w: Vec<Frame> = pool.iter().map(|f| wrapped(f, pad_rows(&params))).collect();
            choose_minmass_pooled(&w.iter().collect::<Vec<_>>(), &params).masses
        }
        None => choose_minmass_pooled(&pool, &params).masses,
    };
    let pooled_frames = pool.iter().map(|f| f.number).collect();
    let kp = &cfg.kinks;
    let frames = frames
        .into_iter()
        .map(|frame| {
            let (all, _) = candidates(&frame, &params);
            let rejected = (0..all.len())
                .filter(|&i| all.mass[i] <= params.minmass)
                .map(|i| (all.x[i], all.y[i], all.mass[i]))
                .collect();
            let found = locate_tiled(&frame, &params, tile_period);
            let kinks = if kp.enabled && kp.period_frames == 0 {
                let grains: Vec<(f64, f64)> = found
                    .y
                    .iter()
                    .copied()
                    .zip(found.x.iter().copied())
                    .collect();
                detect(&profile(&frame, kp, &grains, 0.5 * params.diameter), kp)
            } else {
                Vec::new()
            };
            PreviewFrame {
                frame,
                found,
                rejected,
                kinks,
            }
        })
        .collect();
    Ok(Preview {
        params,
        automatic: (de, ma, ia),
        evidence,
        masses,
        pooled_frames,
        frames,
    })
}
