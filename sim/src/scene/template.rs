//! The scene reference at work: every key of a file checked against [`KEYS`] before it is
//! parsed, so that a file missing five keys hears of all five at once (with any unknown ones),
//! and a scene written out as a commented template (`kinkseg simulate --print-scene NAME`).

use std::fmt::Write as _;

use super::SceneError;
use super::SceneFile;
use super::reference::{KEYS, KeyDoc};

/// The sections of a scene file in order (`""` is the top level; `large` is an array of tables).
const SECTIONS: [&str; 7] = ["", "layer", "large", "drive", "contact", "kink", "output"];

fn section_of(key: &str) -> (&str, &str) {
    key.split_once('.').unwrap_or(("", key))
}

fn keys_in(section: &str) -> impl Iterator<Item = &'static KeyDoc> + '_ {
    KEYS.iter().filter(move |k| section_of(k.key).0 == section)
}

fn required(k: &KeyDoc) -> bool {
    k.default == "required"
}

/// Checks the keys of a parsed scene file: every unknown key and every missing required key,
/// all named in one error. Values are checked later, by the parser and [`SceneFile::resolve`].
pub fn check_keys(file: &toml::Table) -> Result<(), SceneError> {
    let mut unknown = Vec::new();
    let mut missing = Vec::new();
    let allowed = |section: &str| -> String {
        keys_in(section)
            .map(|k| section_of(k.key).1)
            .collect::<Vec<_>>()
            .join(", ")
    };
    let check_table = |t: &toml::Table,
                       section: &str,
                       shown: &str,
                       unknown: &mut Vec<String>,
                       missing: &mut Vec<String>| {
        for key in t.keys() {
            let top_table = section.is_empty() && SECTIONS[1..].contains(&key.as_str());
            if top_table {
                continue;
            }
            if !keys_in(section).any(|k| section_of(k.key).1 == key) {
                unknown.push(format!(
                    "`{shown}{key}` (allowed{}: {})",
                    if section.is_empty() {
                        String::new()
                    } else {
                        format!(" in [{section}]")
                    },
                    allowed(section)
                ));
            }
        }
        for k in keys_in(section).filter(|k| required(k)) {
            let name = section_of(k.key).1;
            if !t.contains_key(name) {
                missing.push(format!("`{shown}{name}` ({}: {})", k.unit, k.meaning));
            }
        }
    };
    check_table(file, "", "", &mut unknown, &mut missing);
    for section in &SECTIONS[1..] {
        match file.get(*section) {
            None if keys_in(section).any(required) && *section != "large" => {
                for k in keys_in(section).filter(|k| required(k)) {
                    missing.push(format!("`{}` ({}: {})", k.key, k.unit, k.meaning));
                }
            }
            None => {}
            Some(toml::Value::Table(t)) if *section != "large" => {
                check_table(
                    t,
                    section,
                    &format!("{section}."),
                    &mut unknown,
                    &mut missing,
                );
            }
            Some(toml::Value::Array(entries)) if *section == "large" => {
                for (i, e) in entries.iter().enumerate() {
                    match e {
                        toml::Value::Table(t) => check_table(
                            t,
                            "large",
                            &format!("large[{i}]."),
                            &mut unknown,
                            &mut missing,
                        ),
                        other => unknown.push(format!(
                            "`large[{i}]` is a {}, not a table ([[large]])",
                            other.type_str()
                        )),
                    }
                }
            }
            Some(other) => unknown.push(format!(
                "`{section}` is a {}, not a {}",
                other.type_str(),
                if *section == "large" {
                    "list of tables ([[large]])"
                } else {
                    "table"
                }
            )),
        }
    }
    if unknown.is_empty() && missing.is_empty() {
        return Ok(());
    }
    let mut msg = String::new();
    if !unknown.is_empty() {
        let _ = write!(msg, "unknown key(s): {}", unknown.join("; "));
    }
    if !missing.is_empty() {
        if !msg.is_empty() {
            msg.push_str("; ");
        }
        let _ = write!(
            msg,
            "missing {} required key(s): {}",
            missing.len(),
            missing.join(", ")
        );
    }
    msg.push_str(" (every key: docs/scenes.md, or `kinkseg simulate --print-scene demo`)");
    Err(SceneError::Parse(msg))
}

/// One `key = value` line with its reference above it; an optional key left unset is shown
/// commented out (`# key = `).
fn entry(out: &mut String, k: &KeyDoc, name: &str, v: Option<&toml::Value>) {
    let _ = writeln!(out, "# {}", k.meaning);
    let _ = writeln!(
        out,
        "# unit: {}; default: {}; allowed: {}",
        k.unit, k.default, k.allowed
    );
    let _ = match v {
        Some(v) => writeln!(out, "{name} = {v}"),
        None => writeln!(out, "# {name} = "),
    };
}

/// `file` as a commented template: every key the parser accepts, in file order, each with its
/// meaning, unit, default and allowed range above it, the values filled in (a key left out of
/// `file` because it is optional and unset is shown commented out).
pub fn template(file: &SceneFile, title: &str) -> String {
    let value = toml::Value::try_from(file).expect("a scene serialises");
    let table = value.as_table().expect("a scene is a table");
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# {title}\n# Every key of a kinkseg scene (docs/scenes.md), with its unit, default and allowed range.\n# Save as FILE.toml, edit, and run: kinkseg simulate --scene FILE.toml --out DIR\n"
    );
    let section = |out: &mut String, t: &toml::Table, s: &str| {
        for k in keys_in(s) {
            let name = section_of(k.key).1;
            entry(out, k, name, t.get(name));
        }
    };
    section(&mut out, table, "");
    for s in &SECTIONS[1..] {
        match table.get(*s) {
            Some(toml::Value::Array(entries)) => {
                for e in entries {
                    let _ = writeln!(out, "\n[[{s}]]");
                    if let Some(t) = e.as_table() {
                        section(&mut out, t, s);
                    }
                }
                if entries.is_empty() {
                    let _ = writeln!(
                        out,
                        "\n# [[{s}]]: none in this scene; one table per species of large grains:"
                    );
                    for k in keys_in(s) {
                        let _ = writeln!(
                            out,
                            "# {} = ...   # {}; unit: {}; default: {}; allowed: {}",
                            section_of(k.key).1,
                            k.meaning,
                            k.unit,
                            k.default,
                            k.allowed
                        );
                    }
                }
            }
            Some(toml::Value::Table(t)) => {
                let _ = writeln!(out, "\n[{s}]");
                section(&mut out, t, s);
            }
            _ => {}
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const TINY: &str = include_str!("../../../data/fixtures/tiny-kink-scene.toml");

    #[test]
    fn every_missing_key_is_named_at_once_with_the_unknown_ones() {
        // The five keys a new user missed one round trip each.
        let text = TINY
            .replace("sigma_m = 165e-6\n", "")
            .replace("density_kg_m3 = 8300\n", "")
            .replace("seed = true\n", "")
            .replace("depth = 3", "depht = 3");
        let err = SceneFile::from_toml(&text).unwrap_err().to_string();
        for want in [
            "`layer.sigma_m`",
            "`layer.density_kg_m3`",
            "`layer.depth`",
            "`kink.seed`",
            "`layer.depht`",
        ] {
            assert!(err.contains(want), "{want} not in: {err}");
        }
        let with_large = format!("{TINY}\n[[large]]\ndiameter_m = 6.6e-4\ncount = 3\n");
        let err = SceneFile::from_toml(&with_large).unwrap_err().to_string();
        assert!(
            err.contains("`large[0].name`") && err.contains("`large[0].density_kg_m3`"),
            "{err}"
        );
    }

    #[test]
    fn a_template_parses_back_to_the_same_scene() {
        let file = SceneFile::from_toml(TINY).unwrap();
        let text = template(&file, "test");
        let back = SceneFile::from_toml(&text).unwrap();
        assert_eq!(back, file);
        for k in KEYS {
            assert!(
                text.contains(k.meaning),
                "{} not documented in the template",
                k.key
            );
        }
    }
}
