//! DEM frames for `kinkseg render SIMDIR`: the strobe snapshots of a simulation folder as
//! spheres for the renderer (species 0 the small grains, the others the tracked large grains),
//! with the sim's own kink lines as the kink truth and a camera that frames the whole box.

use std::path::Path;

use anyhow::bail;
use kinkseg_sim::render::{Camera, Spheres};

use crate::io::camera::CameraMeta;
use crate::io::simdir::{StrobeTable, read_kinks, read_strobes};

/// Default pixels per σ for DEM frames.
pub const DEFAULT_PX_PER_SIGMA: f64 = 4.0;

/// The strobes of a simulation folder, ready to render.
pub struct DemFrames {
    /// The camera framing the box.
    pub camera: Camera,
    /// What camera.toml records.
    pub meta: CameraMeta,
    /// σ (m).
    pub sigma_m: f64,
    /// The scene's seed.
    pub seed: u64,
    ly_m: f64,
    /// Row range of each strobe frame.
    ranges: Vec<(usize, usize)>,
    cols: [Vec<f64>; 4],
    id: Vec<u32>,
    species: Vec<u32>,
    /// Kink points (id, y, x) in m per frame.
    kinks: Vec<Vec<(u32, f64, f64)>>,
}

impl DemFrames {
    /// Loads `dir` (scene.toml, strobe.parquet, kinks.csv); at most `frames` frames.
    pub fn load(
        dir: &Path,
        frames: Option<usize>,
        px_per_sigma: Option<f64>,
    ) -> anyhow::Result<Self> {
        let scene = crate::io::scenes::read_simdir_scene(dir)?.resolve()?;
        // The one checked reader of strobes (finite numbers, no nulls, the footer checked).
        let table = read_strobes(dir)?;
        let f = &scene.file;
        table.check_in_box(&dir.join("strobe.parquet"), f.layer.lx_m, f.layer.ly_m)?;
        let mut ranges = crate::io::simdir::frame_ranges(&table.frame);
        if ranges.is_empty() {
            bail!("{}: strobe.parquet has no rows", dir.display());
        }
        if let Some(n) = frames {
            ranges.truncate(n);
        }
        // radius, x, y, z (m): what the renderer needs of each grain.
        let StrobeTable {
            id,
            species,
            radius_m,
            x_m,
            y_m,
            z_m,
            ..
        } = table;
        let cols = [radius_m, x_m, y_m, z_m];
        let f = &scene.file;
        let sigma = f.layer.sigma_m;
        let px = px_per_sigma.unwrap_or(DEFAULT_PX_PER_SIGMA);
        if !(px.is_finite() && px > 0.0) {
            bail!("--px-per-sigma {px}: must be > 0");
        }
        let m_per_px = sigma / px;
        let camera = Camera::new(
            (f.layer.lx_m / m_per_px).round() as usize,
            (f.layer.ly_m / m_per_px).round() as usize,
            m_per_px,
            [0.5 * m_per_px, 0.5 * m_per_px],
        )?;
        let mut kinks = vec![Vec::new(); ranges.len()];
        if dir.join("kinks.csv").exists() {
            for k in read_kinks(dir)? {
                if let Some(slot) = usize::try_from(k.frame).ok().and_then(|f| kinks.get_mut(f)) {
                    slot.push((k.kink, k.y_m, k.x_m));
                }
            }
        }
        let every = f64::from(f.output.strobe_every_periods);
        let meta = CameraMeta {
            frame_interval_s: every / f.drive.frequency_hz,
            drive_frequency_hz: f.drive.frequency_hz,
            strobe_phase_rad: f.output.strobe_phase_rad,
            strobe_parity: 0,
            layer_depth_m: f.layer.depth * sigma,
            source: format!("dem:{}", dir.display()),
            sigma_m: sigma,
            large_diameter_m: f.large.first().map_or(0.0, |g| g.diameter_m),
            tiles_y: true,
        };
        Ok(Self {
            camera,
            meta,
            sigma_m: sigma,
            seed: f.seed,
            ly_m: f.layer.ly_m,
            ranges,
            cols,
            id,
            species,
            kinks,
        })
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.ranges.len()
    }

    /// The small and large spheres of frame `k` (y wrapped into the periodic box), with the
    /// periodic images in y of every grain within [`image_margin_m`](Self::image_margin_m) of
    /// the top or bottom edge (same id: the renderer merges a grain's images), so that a grain
    /// crossing y = 0 shows at both edges, as it lies in the periodic box, and the frame (one
    /// period high) tiles in y.
    pub fn spheres(&self, k: usize) -> (Spheres, Spheres) {
        let (a, b) = self.ranges[k];
        let (mut small, mut large) = (Spheres::default(), Spheres::default());
        let margin = self.image_margin_m(k);
        for i in a..b {
            let y = self.cols[2][i].rem_euclid(self.ly_m);
            let target = if self.species[i] == 0 {
                &mut small
            } else {
                &mut large
            };
            let mut images = vec![y];
            if y < margin {
                images.push(y + self.ly_m);
            }
            if y > self.ly_m - margin {
                images.push(y - self.ly_m);
            }
            for y in images {
                target.push(
                    u64::from(self.id[i]),
                    self.species[i].min(1) as usize,
                    [self.cols[1][i], y, self.cols[3][i]],
                    self.cols[0][i],
                );
            }
        }
        (small, large)
    }

    /// How far from the top and bottom edges grains get a periodic image (m): a diameter of
    /// the largest grain of frame `k` (so every grain overlapping the frame is drawn) plus two
    /// σ (the shadows and the occlusion look that far).
    pub fn image_margin_m(&self, k: usize) -> f64 {
        let (a, b) = self.ranges[k];
        let largest = self.cols[0][a..b].iter().copied().fold(0.0, f64::max);
        2.0 * largest + 2.0 * self.sigma_m
    }

    /// The sim's kink points (id, y, x) of frame `k` (m).
    pub fn kink_points(&self, k: usize) -> Vec<(u32, f64, f64)> {
        self.kinks[k].clone()
    }
}
