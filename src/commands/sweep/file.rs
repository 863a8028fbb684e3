//! The sweep file (TOML, SI keys) and its points.
//!
//! Stages: [`SweepFile`] (raw) → [`SweepFile::resolve`] (the base scene read and completed with
//! every default, every grid key checked against the scene's numeric keys, every point's scene
//! resolved by `kinkseg-sim`, so a bad value is refused before anything runs) → [`Sweep`] with
//! its [`Point`]s (the Cartesian product of the grid axes, the first axis slowest).
//!
//! A resolved sweep is written as `DIR/sweep.toml` with the base scene inlined (`[base_scene]`),
//! so a sweep folder is self-contained: a cluster task needs nothing but the folder and the
//! binary.

use std::path::{Path, PathBuf};

use kinkseg_sim::scene::{SceneError, SceneFile};
use serde::{Deserialize, Serialize};

/// The three ways a scene gives the drive's strength; a point sets exactly one.
pub const STRENGTH_KEYS: [&str; 3] = ["drive.amplitude_m", "drive.a_max_g", "drive.v_max_m_s"];

/// Short names accepted for grid keys, with the scene key they stand for.
pub const ALIASES: [(&str, &str); 4] = [
    ("a_max_g", "drive.a_max_g"),
    ("frequency_hz", "drive.frequency_hz"),
    ("f_hz", "drive.frequency_hz"),
    ("v_max_m_s", "drive.v_max_m_s"),
];

/// The most points a sweep may hold.
pub const MAX_POINTS: usize = 10_000;

/// Errors of a sweep file, each naming the file, the key, the value and what is allowed.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The file cannot be read.
    #[error("{file}: {source}")]
    Read {
        /// The file.
        file: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file does not parse, or has an unknown key (serde names it and the allowed ones).
    #[error("{file}: {message}")]
    Parse {
        /// The file.
        file: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// A key's value is out of range.
    #[error("{file}: `{key}` = {value}: {allowed}")]
    Field {
        /// The file.
        file: PathBuf,
        /// The key (`grid[1].values`).
        key: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// The base scene is neither a built-in scene nor a file, or does not parse.
    #[error("{file}: scene = {spec:?}: {message}")]
    Scene {
        /// The sweep file.
        file: PathBuf,
        /// The `scene` value.
        spec: String,
        /// Why.
        message: String,
    },
    /// One point's scene is refused by the simulator.
    #[error("{file}: point {point} ({values}): {source}")]
    Point {
        /// The sweep file.
        file: PathBuf,
        /// The point's name.
        point: String,
        /// Its grid values.
        values: String,
        /// The scene's error (it names the scene field and what is allowed).
        source: SceneError,
    },
    /// One point's drive is outside the usual ranges (`PlateDrive::unusual`).
    #[error(
        "{file}: point {point} ({values}): {reason}; a sweep runs the usual ranges only: run this point alone with `kinkseg simulate --allow-unusual`"
    )]
    Unusual {
        /// The sweep file.
        file: PathBuf,
        /// The point's name.
        point: String,
        /// Its grid values.
        values: String,
        /// What is unusual, and why.
        reason: String,
    },
}

/// One axis of the grid: a scene key and its values (in the key's unit).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridAxis {
    /// A numeric scene key, dotted (`drive.a_max_g`, `layer.lx_m`, `seed`) or an alias
    /// (`a_max_g`, `frequency_hz`, `f_hz`, `v_max_m_s`).
    pub key: String,
    /// Its values, in the key's unit.
    pub values: Vec<f64>,
}

/// What a sweep keeps and writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepOutput {
    /// Keep each point's `strobe.parquet` after its analysis (false deletes it: large sweeps).
    #[serde(default = "yes")]
    pub keep_strobe: bool,
    /// Keep each point's `checkpoint.bin` after its analysis.
    #[serde(default = "yes")]
    pub keep_checkpoint: bool,
    /// File name of the width-against-V_max plot that `gather` writes in DIR.
    #[serde(default = "default_plot")]
    pub plot_png: String,
}

fn yes() -> bool {
    true
}
fn default_plot() -> String {
    "fig4.png".into()
}

impl Default for SweepOutput {
    fn default() -> Self {
        Self {
            keep_strobe: true,
            keep_checkpoint: true,
            plot_png: default_plot(),
        }
    }
}

/// A sweep file as written (SI; see docs/sweeps.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Name (used for the Slurm job name).
    pub name: String,
    /// What it is for.
    #[serde(default)]
    pub description: String,
    /// The base scene: a built-in DEM scene name (`kinkseg simulate --list`) or a scene file,
    /// relative to the sweep file's folder. Optional when `[base_scene]` is given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scene: Option<String>,
    /// Production periods T of every point (default: the base scene's `cycles`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cycles: Option<f64>,
    /// Strobes that `kinkseg analyze` skips at the start of each point (`--skip`).
    #[serde(default)]
    pub skip_strobes: usize,
    /// The grid axes (`[[grid]]` tables), the first varying slowest.
    pub grid: Vec<GridAxis>,
    /// What is kept and written.
    #[serde(default)]
    pub output: SweepOutput,
    /// The base scene inline (the resolved `DIR/sweep.toml` carries it, every default filled);
    /// it takes the place of `scene`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_scene: Option<toml::Table>,
}

/// One point of the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Index 0…N−1 (the Slurm array task id).
    pub index: usize,
    /// Folder name, stable: `p000_amax4.90g_f86.0hz`.
    pub name: String,
    /// The grid values, one per axis (resolved keys).
    pub values: Vec<(String, f64)>,
    /// The point's scene (base scene with the values set).
    pub scene: toml::Table,
    /// The point's drive.
    pub drive: PointDrive,
}

/// A sweep point's drive, as its resolved scene runs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointDrive {
    /// Peak acceleration a_max (g).
    pub a_max_g: f64,
    /// Frequency f (Hz).
    pub frequency_hz: f64,
    /// V_max = A 2πf (m/s).
    pub v_max_m_s: f64,
}

/// A resolved sweep: the file (with `base_scene` filled) and its points.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The file, resolved: `scene` names where the base scene came from, `base_scene` holds it.
    pub file: SweepFile,
    /// The grid keys, resolved from aliases.
    pub keys: Vec<String>,
    /// Every point.
    pub points: Vec<Point>,
}

fn numeric_leaves(table: &toml::Table, prefix: &str, out: &mut Vec<(String, bool)>) {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Float(_) => out.push((key, false)),
            toml::Value::Integer(_) => out.push((key, true)),
            toml::Value::Table(t) => numeric_leaves(t, &key, out),
            _ => {}
        }
    }
}

fn set_path(table: &mut toml::Table, key: &str, value: toml::Value) {
    let mut parts: Vec<&str> = key.split('.').collect();
    let leaf = parts.pop().expect("a key has a leaf");
    let mut t = table;
    for p in parts {
        t = t
            .entry(p)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .expect("a table on the path");
    }
    t.insert(leaf.to_string(), value);
}

fn remove_path(table: &mut toml::Table, key: &str) {
    let mut parts: Vec<&str> = key.split('.').collect();
    let leaf = parts.pop().expect("a key has a leaf");
    let mut t = table;
    for p in parts {
        match t.get_mut(p).and_then(|v| v.as_table_mut()) {
            Some(next) => t = next,
            None => return,
        }
    }
    t.remove(leaf);
}

/// The short label of one grid value in a point's folder name.
fn label(key: &str, v: f64) -> String {
    let s = match key {
        "drive.a_max_g" => format!("amax{v:.2}g"),
        "drive.frequency_hz" => format!("f{v:.1}hz"),
        "drive.v_max_m_s" => format!("vmax{v:.4}ms"),
        "drive.amplitude_m" => format!("amp{:.2}um", v * 1e6),
        _ => {
            let leaf = key.rsplit('.').next().unwrap_or(key).replace('_', "");
            format!("{leaf}{v}")
        }
    };
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

impl SweepFile {
    /// Reads and parses a sweep file (unknown keys are errors naming the allowed ones).
    pub fn read(path: &Path) -> Result<Self, SweepError> {
        let text = std::fs::read_to_string(path).map_err(|source| SweepError::Read {
            file: path.to_path_buf(),
            source,
        })?;
        toml::from_str(&text).map_err(|e| SweepError::Parse {
            file: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })
    }

    /// The resolved file as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a sweep serialises")
    }

    fn base_scene(&self, path: &Path) -> Result<(String, toml::Table), SweepError> {
        let scene_err = |spec: &str, message: String| SweepError::Scene {
            file: path.to_path_buf(),
            spec: spec.to_string(),
            message,
        };
        let (origin, text) = match (&self.base_scene, &self.scene) {
            (Some(t), spec) => (
                spec.clone().unwrap_or_else(|| "inline".into()),
                toml::to_string(t).expect("a table serialises"),
            ),
            (None, None) => {
                return Err(SweepError::Field {
                    file: path.to_path_buf(),
                    key: "scene".into(),
                    value: "(missing)".into(),
                    allowed: "a built-in DEM scene name or a scene file (or a [base_scene] table)"
                        .into(),
                });
            }
            (None, Some(spec)) => {
                if let Some(b) = crate::io::scenes::dem(spec) {
                    (spec.clone(), b.toml.to_string())
                } else {
                    let rel = path.parent().unwrap_or(Path::new(".")).join(spec);
                    let file = if rel.is_file() {
                        rel
                    } else {
                        PathBuf::from(spec)
                    };
                    if !file.is_file() {
                        let names: Vec<&str> =
                            crate::io::scenes::DEM.iter().map(|s| s.name).collect();
                        return Err(scene_err(
                            spec,
                            format!(
                                "neither a built-in DEM scene ({}) nor a file",
                                names.join(", ")
                            ),
                        ));
                    }
                    let text = std::fs::read_to_string(&file)
                        .map_err(|e| scene_err(spec, format!("{}: {e}", file.display())))?;
                    (spec.clone(), text)
                }
            }
        };
        let parsed = SceneFile::from_toml(&text).map_err(|e| scene_err(&origin, e.to_string()))?;
        // Every default filled in, so every numeric key can be gridded.
        let full: toml::Table = toml::from_str(&parsed.to_toml()).expect("a scene round-trips");
        Ok((origin, full))
    }

    /// Checks every key and value and builds every point (see the module docs).
    pub fn resolve(&self, path: &Path) -> Result<Sweep, SweepError> {
        let field = |key: String, value: String, allowed: &str| SweepError::Field {
            file: path.to_path_buf(),
            key,
            value,
            allowed: allowed.to_string(),
        };
        if self.name.trim().is_empty()
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
        {
            return Err(field(
                "name".into(),
                format!("{:?}", self.name),
                "a non-empty name of letters, digits, '-', '_', '.'",
            ));
        }
        if let Some(c) = self.cycles
            && !(c.is_finite() && c > 0.0)
        {
            return Err(field("cycles".into(), c.to_string(), "a finite number > 0"));
        }
        let plot = &self.output.plot_png;
        if !plot.ends_with(".png") || plot.contains('/') || plot.contains('\\') {
            return Err(field(
                "output.plot_png".into(),
                format!("{plot:?}"),
                "a file name ending in .png (no folder)",
            ));
        }
        let (origin, mut base) = self.base_scene(path)?;
        if let Some(c) = self.cycles {
            base.insert("cycles".into(), toml::Value::Float(c));
        }
        let mut leaves = Vec::new();
        numeric_leaves(&base, "", &mut leaves);
        for k in STRENGTH_KEYS {
            if !leaves.iter().any(|l| l.0 == k) {
                leaves.push((k.to_string(), false));
            }
        }
        leaves.sort();
        let allowed_keys = || {
            let mut names: Vec<String> = leaves.iter().map(|l| l.0.clone()).collect();
            names.extend(ALIASES.iter().map(|a| a.0.to_string()));
            format!("a numeric scene key: {}", names.join(", "))
        };
        if self.grid.is_empty() {
            return Err(field(
                "grid".into(),
                "[]".into(),
                "at least one [[grid]] axis with `key` and `values`",
            ));
        }
        let mut keys: Vec<String> = Vec::new();
        let mut total = 1usize;
        for (n, axis) in self.grid.iter().enumerate() {
            let key = ALIASES
                .iter()
                .find(|a| a.0 == axis.key)
                .map_or(axis.key.clone(), |a| a.1.to_string());
            let Some(integer) = leaves.iter().find(|l| l.0 == key).map(|l| l.1) else {
                return Err(field(
                    format!("grid[{n}].key"),
                    format!("{:?}", axis.key),
                    &allowed_keys(),
                ));
            };
            if keys.contains(&key) {
                return Err(field(
                    format!("grid[{n}].key"),
                    format!("{:?}", axis.key),
                    "each key on one axis only",
                ));
            }
            if STRENGTH_KEYS.contains(&key.as_str())
                && let Some(other) = keys.iter().find(|k| STRENGTH_KEYS.contains(&k.as_str()))
            {
                return Err(field(
                    format!("grid[{n}].key"),
                    format!("{:?}", axis.key),
                    &format!(
                        "one of amplitude_m, a_max_g, v_max_m_s per sweep ({other} is already an axis)"
                    ),
                ));
            }
            if axis.values.is_empty() {
                return Err(field(
                    format!("grid[{n}].values"),
                    "[]".into(),
                    "at least one value",
                ));
            }
            for (j, &v) in axis.values.iter().enumerate() {
                if !v.is_finite() || (integer && (v.fract() != 0.0 || v < 0.0)) {
                    return Err(field(
                        format!("grid[{n}].values[{j}]"),
                        v.to_string(),
                        if integer {
                            "a whole number ≥ 0 (this scene key is an integer)"
                        } else {
                            "a finite number"
                        },
                    ));
                }
                if axis.values[..j].contains(&v) {
                    return Err(field(
                        format!("grid[{n}].values[{j}]"),
                        v.to_string(),
                        "values that differ (this one is repeated)",
                    ));
                }
            }
            total = total.saturating_mul(axis.values.len());
            keys.push(key);
        }
        if total > MAX_POINTS {
            return Err(field(
                "grid".into(),
                format!("{total} points"),
                &format!("at most {MAX_POINTS} points"),
            ));
        }
        let int_keys: Vec<bool> = keys
            .iter()
            .map(|k| leaves.iter().any(|l| &l.0 == k && l.1))
            .collect();
        let width = (total.saturating_sub(1)).to_string().len().max(3);
        let mut points = Vec::with_capacity(total);
        for index in 0..total {
            let mut rest = index;
            let mut values = vec![(String::new(), 0.0); keys.len()];
            for a in (0..keys.len()).rev() {
                let n = self.grid[a].values.len();
                values[a] = (keys[a].clone(), self.grid[a].values[rest % n]);
                rest /= n;
            }
            let mut scene = base.clone();
            for (a, (k, v)) in values.iter().enumerate() {
                if STRENGTH_KEYS.contains(&k.as_str()) {
                    for other in STRENGTH_KEYS {
                        remove_path(&mut scene, other);
                    }
                }
                let value = if int_keys[a] {
                    toml::Value::Integer(*v as i64)
                } else {
                    toml::Value::Float(*v)
                };
                set_path(&mut scene, k, value);
            }
            let mut name = format!("p{index:0width$}");
            for (k, v) in &values {
                name.push('_');
                name.push_str(&label(k, *v));
            }
            let shown: Vec<String> = values.iter().map(|(k, v)| format!("{k} = {v}")).collect();
            let point_err = |source: SceneError| SweepError::Point {
                file: path.to_path_buf(),
                point: name.clone(),
                values: shown.join(", "),
                source,
            };
            let text = toml::to_string(&scene).expect("a table serialises");
            let resolved = SceneFile::from_toml(&text)
                .and_then(|f| f.resolve())
                .map_err(point_err)?;
            let d = &resolved.drive;
            let unusual = d.unusual();
            if !unusual.is_empty() {
                return Err(SweepError::Unusual {
                    file: path.to_path_buf(),
                    point: name,
                    values: shown.join(", "),
                    reason: unusual.join("; "),
                });
            }
            points.push(Point {
                index,
                name,
                values,
                scene,
                drive: PointDrive {
                    a_max_g: d.gamma(),
                    frequency_hz: d.frequency_hz,
                    v_max_m_s: d.v_max_m_s(),
                },
            });
        }
        let mut file = self.clone();
        file.scene = Some(origin);
        file.base_scene = Some(base);
        Ok(Sweep { file, keys, points })
    }
}

impl Sweep {
    /// Reads and resolves the sweep file at `path`.
    pub fn load(path: &Path) -> Result<Self, SweepError> {
        SweepFile::read(path)?.resolve(path)
    }

    /// `DIR/sweep.toml`'s text: a header, then the resolved file.
    pub fn resolved_text(&self) -> String {
        format!(
            "# resolved sweep, written by kinkseg {} (git {}): {} points; the base scene is inlined\n\
             # with every default filled in. Rerun `kinkseg sweep <this file> --out <its folder>` to resume.\n{}",
            env!("CARGO_PKG_VERSION"),
            env!("KINKSEG_GIT_HASH"),
            self.points.len(),
            self.file.to_toml()
        )
    }

    /// `DIR/points.csv`: index, name, the grid keys, then a_max_g, f_hz, v_max_m_s of each point.
    pub fn points_csv(&self) -> String {
        let mut s = String::from("index,name");
        for k in &self.keys {
            s.push(',');
            s.push_str(k);
        }
        s.push_str(",a_max_g,f_hz,v_max_m_s\n");
        for p in &self.points {
            s.push_str(&format!("{},{}", p.index, p.name));
            for (_, v) in &p.values {
                s.push_str(&format!(",{v}"));
            }
            s.push_str(&format!(
                ",{},{},{}\n",
                p.drive.a_max_g, p.drive.frequency_hz, p.drive.v_max_m_s
            ));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep(text: &str) -> Result<Sweep, SweepError> {
        let f: SweepFile = toml::from_str(text).map_err(|e| SweepError::Parse {
            file: "t.toml".into(),
            message: e.to_string(),
        })?;
        f.resolve(Path::new("t.toml"))
    }

    const GRID: &str = "name = \"t\"\nscene = \"demo\"\ncycles = 2\n\
        [[grid]]\nkey = \"a_max_g\"\nvalues = [4.9, 5.3]\n\
        [[grid]]\nkey = \"drive.frequency_hz\"\nvalues = [86, 69, 52]\n";

    #[test]
    fn points_are_the_product_first_axis_slowest() {
        let s = sweep(GRID).unwrap();
        assert_eq!(s.points.len(), 6);
        assert_eq!(s.points[0].name, "p000_amax4.90g_f86.0hz");
        assert_eq!(s.points[5].name, "p005_amax5.30g_f52.0hz");
        let p = &s.points[4];
        assert_eq!(p.drive.frequency_hz, 69.0);
        assert!((p.drive.a_max_g - 5.3).abs() < 1e-12);
        let v = 5.3 * 9.80665 / (2.0 * std::f64::consts::PI * 69.0);
        assert!((p.drive.v_max_m_s - v).abs() < 1e-12);
        assert_eq!(p.scene["cycles"].as_float(), Some(2.0));
        assert!(s.points_csv().starts_with(
            "index,name,drive.a_max_g,drive.frequency_hz,a_max_g,f_hz,v_max_m_s\n0,p000_amax4.90g_f86.0hz,4.9,86,"
        ));
    }

    #[test]
    fn resolved_text_round_trips() {
        let s = sweep(GRID).unwrap();
        let again: SweepFile = toml::from_str(&s.resolved_text()).unwrap();
        assert_eq!(again, s.file);
        let s2 = again.resolve(Path::new("DIR/sweep.toml")).unwrap();
        assert_eq!(s2.points, s.points);
    }

    #[test]
    fn strength_keys_replace_each_other_and_integers_stay_integers() {
        let s = sweep(
            "name = \"t\"\nscene = \"demo\"\n[[grid]]\nkey = \"v_max_m_s\"\nvalues = [0.1]\n\
             [[grid]]\nkey = \"seed\"\nvalues = [1, 2]\n",
        )
        .unwrap();
        let d = s.points[1].scene["drive"].as_table().unwrap();
        assert!(d.get("a_max_g").is_none() && d.get("v_max_m_s").is_some());
        assert_eq!(s.points[1].scene["seed"].as_integer(), Some(2));
        assert_eq!(s.points[1].name, "p001_vmax0.1000ms_seed2");
    }

    #[test]
    fn the_committed_sweeps_resolve() {
        for (name, text, n) in [
            (
                "fig4-reduced",
                include_str!("../../../data/sweeps/fig4-reduced/sweep.toml"),
                9,
            ),
            (
                "fig4-full",
                include_str!("../../../data/sweeps/fig4-full/sweep.toml"),
                25,
            ),
        ] {
            let s = sweep(text).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(s.points.len(), n, "{name}");
        }
    }

    #[test]
    fn bad_files_name_the_key_and_what_is_allowed() {
        let e = sweep(&GRID.replace("a_max_g", "a_maks_g"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("grid[0].key") && e.contains("a_maks_g") && e.contains("drive.frequency_hz"),
            "{e}"
        );
        let e = sweep(&GRID.replace("cycles = 2", "cycels = 2"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("cycels") && e.contains("skip_strobes"), "{e}");
        let e = sweep(&GRID.replace("4.9, 5.3", "4.9, -5.3"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("p003") && e.contains("a_max_g = -5.3"), "{e}");
        let e = sweep(&GRID.replace("\"demo\"", "\"nowhere\""))
            .unwrap_err()
            .to_string();
        assert!(e.contains("nowhere") && e.contains("paper-fig2"), "{e}");
        let e = sweep(&GRID.replace("[86, 69, 52]", "[86, 86]"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("grid[1].values[1]") && e.contains("repeated"),
            "{e}"
        );
        let e = sweep(&format!("{GRID}[[grid]]\nkey = \"seed\"\nvalues = [1.5]\n"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("grid[2].values[0]") && e.contains("whole number"),
            "{e}"
        );
        let e = sweep(&format!(
            "{GRID}[[grid]]\nkey = \"drive.amplitude_m\"\nvalues = [1e-4]\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("one of amplitude_m"), "{e}");
    }
}
