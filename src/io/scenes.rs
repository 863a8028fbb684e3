//! The built-in scenes, embedded from `data/scenes/*.toml` so that the binary needs no data
//! folder at run time, and loading a scene by built-in name or file: [`load_dem`] (a DEM
//! scene, `kinkseg_sim::scene`) and [`load_kinematic`] (a kinematic scene for `render`).

/// A built-in scene: its name and TOML text.
#[derive(Debug, Clone, Copy)]
pub struct BuiltIn {
    /// Name (`kinkseg render --scene NAME`).
    pub name: &'static str,
    /// The scene file's text.
    pub toml: &'static str,
}

/// The kinematic scenes (`kinkseg render --list`).
pub const KINEMATIC: &[BuiltIn] = &[
    BuiltIn {
        name: "kin-still",
        toml: include_str!("../../data/scenes/kin-still.toml"),
    },
    BuiltIn {
        name: "kin-moving",
        toml: include_str!("../../data/scenes/kin-moving.toml"),
    },
    BuiltIn {
        name: "kin-raft",
        toml: include_str!("../../data/scenes/kin-raft.toml"),
    },
];

/// The built-in kinematic scene called `name`.
pub fn kinematic(name: &str) -> Option<&'static BuiltIn> {
    KINEMATIC.iter().find(|s| s.name == name)
}

/// The DEM scenes (`kinkseg simulate --list`).
pub const DEM: &[BuiltIn] = &[
    BuiltIn {
        name: "demo",
        toml: include_str!("../../data/scenes/demo.toml"),
    },
    BuiltIn {
        name: "paper-fig2",
        toml: include_str!("../../data/scenes/paper-fig2.toml"),
    },
    BuiltIn {
        name: "bidisperse-kink",
        toml: include_str!("../../data/scenes/bidisperse-kink.toml"),
    },
    BuiltIn {
        name: "bench-layer",
        toml: include_str!("../../data/scenes/bench-layer.toml"),
    },
    BuiltIn {
        name: "kink-steer",
        toml: include_str!("../../data/scenes/kink-steer.toml"),
    },
    BuiltIn {
        name: "fig4-narrow",
        toml: include_str!("../../data/scenes/fig4-narrow.toml"),
    },
    BuiltIn {
        name: "tradeoff-dem",
        toml: include_str!("../../data/scenes/tradeoff-dem.toml"),
    },
    BuiltIn {
        name: "tradeoff-fidelity",
        toml: include_str!("../../data/scenes/tradeoff-fidelity.toml"),
    },
];

/// The built-in DEM scene called `name`.
pub fn dem(name: &str) -> Option<&'static BuiltIn> {
    DEM.iter().find(|s| s.name == name)
}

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
    let text = std::fs::read_to_string(&path).map_err(|e| {
        anyhow::anyhow!(
            "{}: no scene.toml (not a simulation folder): {e}",
            dir.display()
        )
    })?;
    kinkseg_sim::scene::SceneFile::from_toml(&text)
        .map_err(|e| anyhow::anyhow!(e).context(format!("in {}", path.display())))
}
