//! The built-in scenes, embedded from `data/scenes/*.toml` so that the binary needs no data
//! folder at run time, and loading a scene by built-in name or file: [`load_dem`] (a DEM
//! scene, `kinkseg_sim::scene`) and [`load_kinematic`] (a kinematic scene for `render`).

pub use kinkseg_sim::scene::builtin::{BuiltIn, DEM, KINEMATIC, dem, kinematic};

/// The text of a scene given as a built-in name from `list` (of `kind`, for the error) or a
/// file path, with where it came from (for error context).
pub fn scene_text(spec: &str, list: &[BuiltIn], kind: &str) -> anyhow::Result<(String, String)> {
    if let Some(b) = list.iter().find(|s| s.name == spec) {
        return Ok((b.toml.to_string(), format!("built-in scene {spec}")));
    }
    let path = std::path::Path::new(spec);
    if !path.is_file() {
        let names: Vec<&str> = list.iter().map(|s| s.name).collect();
        anyhow::bail!(
            "--scene {spec}: neither a built-in {kind} scene ({}) nor a file",
            names.join(", ")
        );
    }
    let text = std::fs::read_to_string(path)
        .map_err(|e| anyhow::anyhow!("reading {}: {e}", path.display()))?;
    Ok((text, path.display().to_string()))
}

/// Loads a DEM scene by built-in name or path.
pub fn load_dem(spec: &str) -> anyhow::Result<kinkseg_sim::scene::SceneFile> {
    let (text, from) = scene_text(spec, DEM, "DEM")?;
    kinkseg_sim::scene::SceneFile::from_toml(&text)
        .map_err(|e| anyhow::anyhow!(e).context(format!("in {from}")))
}

/// Loads a kinematic scene by built-in name or path.
pub fn load_kinematic(spec: &str) -> anyhow::Result<kinkseg_sim::kinematic::KinematicScene> {
    let (text, from) = scene_text(spec, KINEMATIC, "kinematic")?;
    kinkseg_sim::kinematic::KinematicScene::from_toml(&text)
        .map_err(|e| anyhow::anyhow!(e).context(format!("in {from}")))
}

/// Reads `dir/scene.toml`, the scene a simulation folder ran.
pub fn read_simdir_scene(dir: &std::path::Path) -> anyhow::Result<kinkseg_sim::scene::SceneFile> {
    let path = dir.join("scene.toml");
    let text = read_scene_toml(&path)?;
    kinkseg_sim::scene::SceneFile::from_toml(&text)
        .map_err(|e| anyhow::anyhow!(e).context(format!("in {}", path.display())))
}

/// The text of a simulation folder's `scene.toml`: an error that says whether the file is
/// missing (not a simulation folder) or unreadable (not UTF-8, no permission).
pub fn read_scene_toml(path: &std::path::Path) -> anyhow::Result<String> {
    let dir = path.parent().unwrap_or(std::path::Path::new("."));
    match std::fs::read(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            anyhow::bail!("{}: no scene.toml (not a simulation folder)", dir.display())
        }
        Err(e) => anyhow::bail!("{}: cannot read it: {e}", path.display()),
        Ok(bytes) => String::from_utf8(bytes).map_err(|e| {
            anyhow::anyhow!(
                "{}: not UTF-8 text (byte {} is not valid UTF-8): a scene is a TOML file",
                path.display(),
                e.utf8_error().valid_up_to()
            )
        }),
    }
}
