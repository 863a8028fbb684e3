//! Every file contract of the project, read into the plain structs of [`crate::analysis`] (or
//! of the simulator and tracker) and written from them; errors name the file, the field and the
//! value.
//!
//! | module | job |
//! |---|---|
//! | [`atomic`] | write-to-temporary-then-rename, so no half file ever has a final name |
//! | [`outdir`] | output folders: manifest, lock, replace only the tool's own files |
//! | [`columns`] | a CSV with a header as named columns of finite numbers (the one CSV reader) |
//! | [`summary`] | the typed JSON summaries (analysis.json, compare.json, fit.json): read and written |
//! | [`simdir`] | a simulation folder: series, kinks, the strobe spool and parquet, the checkpoint; the one strobe reader |
//! | [`spool_back`] | a finished run's strobe.parquet back into its spool, to extend the run |
//! | [`trackdir`] | a track folder: tracks and kink lines in SI by the calibration of camera.toml / track.toml |
//! | [`tracers`] | the layer's surface grains as tracks, the reference for the large grains' trapping |
//! | [`camera`] | `camera.toml`, the description of frames that render and calibrate write, and who wrote one |
//! | [`dem_frames`] | a simulation folder's strobes as spheres to render |
//! | [`frames`] | frame files: PNG/TIFF 8/16-bit, multi-page TIFF |
//! | [`drive_files`] | the WAV, CSV and Keysight .arb writers and the `<stem>.toml` sidecar |
//! | [`recording`] | a recording of the plate for `drive-check`: a WAV channel or a CSV column, its rate and clipping |
//! | [`sync_recording`] | the one WAV reader (PCM 8–32, float 32/64, EXTENSIBLE), and a lab's recording of the sync channel and the camera's triggers (WAV or CSV) for `calibrate` |
//! | [`lammps`] | the LAMMPS bridge: a deck's data file, input script and numbers; the run's dumps and averages read back |
//! | [`scenes`] | the built-in scenes embedded from `data/scenes/`, and loading a scene by name or file |

pub mod atomic;
pub mod camera;
pub mod columns;
pub mod dem_frames;
pub mod drive_files;
pub mod frames;
pub mod lammps;
pub mod outdir;
pub mod recording;
pub mod scenes;
pub mod simdir;
pub mod spool_back;
pub mod summary;
pub mod sync_recording;
pub mod tracers;
pub mod trackdir;
