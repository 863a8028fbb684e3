//! A quick look before a long run (`kinkseg track --preview`): the automatic parameters
//! resolved on the first of a few frames, then locate on each of them, with the candidates the
//! mass cut rejected and, for brightness-only kinks, the kink lines; no linking. Positions in px
//! (x = column, y = row down, origin at the centre of pixel (0, 0)), masses in input counts.

use crate::error::{Result, TrackError};
use crate::frame::Frame;
use crate::frame_input::FrameReader;
use crate::kinks::{KinkLine, detect, profile};
use crate::locate::estimate::MinmassEvidence;
use crate::locate::{Features, LocateParams, candidates, locate};
use crate::pipeline::{TrackConfig, resolve};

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
    /// Candidate masses of the first frame (what the histogram shows).
    pub masses: Vec<f64>,
    /// The previewed frames.
    pub frames: Vec<PreviewFrame>,
}

/// Previews every frame `reader` gives (open it on the few frames wanted).
pub fn preview(reader: &mut FrameReader, cfg: &TrackConfig) -> Result<Preview> {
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
    let Some(first) = frames.first() else {
        return Err(TrackError::NoFrames {
            input: format!("{reader:?}: no readable frame"),
        });
    };
    let (params, de, ma, ia, evidence) = resolve(first, &cfg.locate)?;
    let masses = candidates(first, &params).0.mass;
    let kp = &cfg.kinks;
    let frames = frames
        .into_iter()
        .map(|frame| {
            let (all, _) = candidates(&frame, &params);
            let rejected = (0..all.len())
                .filter(|&i| all.mass[i] <= params.minmass)
                .map(|i| (all.x[i], all.y[i], all.mass[i]))
                .collect();
            let found = locate(&frame, &params);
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
        frames,
    })
}
