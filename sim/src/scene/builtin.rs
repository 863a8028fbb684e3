//! The built-in scenes, embedded from the workspace's `data/scenes/*.toml` so that a binary
//! needs no data folder at run time: the DEM scenes (`simulate --scene NAME`, and the engine's
//! benchmark layers of [`super::layer`], built from the same files) and the kinematic ones
//! (`render --scene NAME`). One definition of each scene: its TOML file.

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
        toml: include_str!("../../../data/scenes/kin-still.toml"),
    },
    BuiltIn {
        name: "kin-moving",
        toml: include_str!("../../../data/scenes/kin-moving.toml"),
    },
    BuiltIn {
        name: "kin-raft",
        toml: include_str!("../../../data/scenes/kin-raft.toml"),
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
        toml: include_str!("../../../data/scenes/demo.toml"),
    },
    BuiltIn {
        name: "paper-fig2",
        toml: include_str!("../../../data/scenes/paper-fig2.toml"),
    },
    BuiltIn {
        name: "bidisperse-kink",
        toml: include_str!("../../../data/scenes/bidisperse-kink.toml"),
    },
    BuiltIn {
        name: "bench-layer",
        toml: include_str!("../../../data/scenes/bench-layer.toml"),
    },
    BuiltIn {
        name: "kink-steer",
        toml: include_str!("../../../data/scenes/kink-steer.toml"),
    },
    BuiltIn {
        name: "fig4-narrow",
        toml: include_str!("../../../data/scenes/fig4-narrow.toml"),
    },
    BuiltIn {
        name: "tradeoff-dem",
        toml: include_str!("../../../data/scenes/tradeoff-dem.toml"),
    },
    BuiltIn {
        name: "tradeoff-fidelity",
        toml: include_str!("../../../data/scenes/tradeoff-fidelity.toml"),
    },
    BuiltIn {
        name: "whole-cell",
        toml: include_str!("../../../data/scenes/whole-cell.toml"),
    },
];

/// The built-in DEM scene called `name`.
pub fn dem(name: &str) -> Option<&'static BuiltIn> {
    DEM.iter().find(|s| s.name == name)
}
