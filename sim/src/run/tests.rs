//! The runner's contracts: a run cut by a checkpoint and resumed is bit-identical to one that
//! ran straight through; outputs come at the promised cadence; bad checkpoints are refused.

use std::sync::atomic::AtomicBool;

use super::*;
use crate::scene::{SceneFile, prepare};

const TINY: &str = include_str!("../../../data/fixtures/tiny-scene.toml");

#[derive(Default)]
struct Mem {
    series: Vec<SeriesRow>,
    strobes: Vec<(u64, u64)>,
    kink_frames: Vec<u64>,
    checkpoints: Vec<Vec<u8>>,
}

impl Observer for Mem {
    type Error = SceneError;
    fn series(&mut self, row: &SeriesRow) -> Result<(), SceneError> {
        self.series.push(*row);
        Ok(())
    }
    fn strobe(&mut self, frame: u64, world: &World) -> Result<(), SceneError> {
        self.strobes.push((frame, world.digest()));
        Ok(())
    }
    fn kinks(&mut self, frame: u64, _t: f64, _lines: &[KinkLine]) -> Result<(), SceneError> {
        self.kink_frames.push(frame);
        Ok(())
    }
    fn checkpoint(&mut self, bytes: Vec<u8>) -> Result<(), SceneError> {
        self.checkpoints.push(bytes);
        Ok(())
    }
    fn progress(&mut self, _done: f64, _steps: u64) {}
}

#[test]
fn resume_from_a_checkpoint_is_bit_identical() {
    let scene = SceneFile::from_toml(TINY).unwrap().resolve().unwrap();
    let (world, _) = prepare::prepare(&scene).unwrap();
    let stop = AtomicBool::new(false);
    let mut straight = RunState::start(&scene, world, 2.0);
    let mut a = Mem::default();
    assert_eq!(
        straight.run(&scene, &mut a, &stop).unwrap(),
        Ending::Finished
    );
    assert!(
        a.series.len() >= 40,
        "20 samples per T over 2 T: {}",
        a.series.len()
    );
    assert!(a.strobes.len() >= 2);
    assert_eq!(
        a.checkpoints.len(),
        2,
        "one checkpoint after the first cycle, one at the end"
    );
    // Resume from the checkpoint into a freshly built world of the same scene.
    let build = |p, t| prepare::driven(&scene, p, t);
    let mut resumed = RunState::from_bytes(&scene, build, &a.checkpoints[0]).unwrap();
    let mut b = Mem::default();
    resumed.run(&scene, &mut b, &stop).unwrap();
    assert_eq!(
        resumed.world.digest(),
        straight.world.digest(),
        "final state bit-identical"
    );
    let tail = &a.series[a.series.len() - b.series.len()..];
    assert_eq!(
        tail,
        &b.series[..],
        "the resumed series equals the straight one's tail"
    );
    assert_eq!(
        &a.strobes[a.strobes.len() - b.strobes.len()..],
        &b.strobes[..]
    );
    // Corrupt and foreign checkpoints are refused with a clear error.
    let mut bad = a.checkpoints[0].clone();
    bad.truncate(bad.len() / 2);
    assert!(matches!(
        RunState::from_bytes(&scene, build, &bad),
        Err(CheckpointError::Corrupt(_))
    ));
    let other = SceneFile::from_toml(&TINY.replace("a_max_g = 3.0", "a_max_g = 3.1"))
        .unwrap()
        .resolve()
        .unwrap();
    assert!(matches!(
        RunState::from_bytes(&other, build, &a.checkpoints[0]),
        Err(CheckpointError::Mismatch { .. })
    ));
}
