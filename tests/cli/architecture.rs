//! The layout's properties, checked on the source itself (issue "The science as a library"):
//!
//! 1. `src/analysis` (the crate `kinkseg-analysis`) depends on serde and thiserror only: the
//!    compiler then keeps clap, polars and plotters out; this test keeps the list so, and keeps
//!    the filesystem, the environment and processes out of its code (`std::fs`, `std::path`,
//!    `std::env`, `std::process`, `std::net`, `include_str!`/`include_bytes!`).
//! 2. Layers of the root crate import only downwards: `io` reaches neither `report`,
//!    `commands` nor `cli`; `report` reaches neither `commands` nor `cli`; `commands` never
//!    `cli`.
//! 3. No cycle between the files of `src/`: each file's `crate::…`, `super::…` and child-module
//!    paths are resolved to the file that defines the module, and the graph must be acyclic.
//!    A `mod.rs` naming its own submodules (declaring, re-exporting, dispatching to them) is
//!    ownership, not a dependency, and is left out; a child using its parent's items counts.
//! 4. No `.rs` file of the workspace is over 800 lines.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<_> = entries.flatten().map(|e| e.path()).collect();
    entries.sort();
    for p in entries {
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if p.is_dir() {
            if !matches!(name, "target" | "target-iso" | ".git" | "fixtures") {
                rust_files(&p, out);
            }
        } else if name.ends_with(".rs") {
            out.push(p);
        }
    }
}

/// The code of a file without its comments (line comments and doc comments).
fn code(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) if !l[..i].contains('"') => &l[..i],
            _ => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn the_analysis_crate_reaches_no_cli_dataframe_plot_or_filesystem() {
    let manifest = std::fs::read_to_string(root().join("src/analysis/Cargo.toml")).unwrap();
    let table: toml::Table = toml::from_str(&manifest).unwrap();
    let deps: BTreeSet<&str> = table
        .get("dependencies")
        .and_then(|d| d.as_table())
        .map(|d| d.keys().map(String::as_str).collect())
        .unwrap_or_default();
    assert_eq!(
        deps,
        BTreeSet::from(["serde", "thiserror"]),
        "src/analysis/Cargo.toml: the science crate depends on serde and thiserror only"
    );
    let mut files = Vec::new();
    rust_files(&root().join("src/analysis"), &mut files);
    assert!(files.len() >= 8, "{files:?}");
    let banned = [
        "std::fs",
        "std::path",
        "std::env",
        "std::process",
        "std::net",
        "include_str!",
        "include_bytes!",
        "clap::",
        "polars::",
        "plotters::",
    ];
    for f in &files {
        let c = code(f);
        for b in banned {
            assert!(
                !c.contains(b),
                "{}: uses `{b}`: the science crate must not reach files, processes or the CLI",
                f.display()
            );
        }
    }
}

/// The module path of a file of `src/` (`src/commands/analyze/sim.rs` → [commands, analyze,
/// sim]; `mod.rs` and `lib.rs` name their folder).
fn module_of(rel: &Path) -> Vec<String> {
    let mut parts: Vec<String> = rel
        .iter()
        .map(|s| s.to_string_lossy().into_owned())
        .collect();
    let last = parts.pop().unwrap();
    let stem = last.trim_end_matches(".rs");
    if stem != "mod" && stem != "lib" {
        parts.push(stem.to_string());
    }
    parts
}

/// The root crate's files by module path (src/analysis is its own crate, src/main.rs the binary).
fn modules() -> BTreeMap<Vec<String>, PathBuf> {
    let src = root().join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files
        .into_iter()
        .filter(|f| !f.starts_with(src.join("analysis")) && !f.ends_with("main.rs"))
        .map(|f| (module_of(f.strip_prefix(&src).unwrap()), f))
        .collect()
}

/// The paths a file names: `crate::a::b`, `super::c` (resolved against the file's module),
/// and, in a folder module, its own children `child::x`; each as a module path.
fn references(
    module: &[String],
    is_dir_module: bool,
    code: &str,
    children: &BTreeSet<String>,
) -> Vec<Vec<String>> {
    // `super` is the module without its last segment, whatever the file layout.
    let parent: Vec<String> = module[..module.len().saturating_sub(1)].to_vec();
    let mut out = Vec::new();
    let bytes = code.as_bytes();
    let ident = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    let mut i = 0;
    while i < bytes.len() {
        if !ident(bytes[i]) || (i > 0 && (ident(bytes[i - 1]) || bytes[i - 1] == b':')) {
            i += 1;
            continue;
        }
        let start = i;
        // A path a::b::c (stopping at `{`, `*` or any other character).
        let mut segs: Vec<String> = Vec::new();
        let mut j = i;
        loop {
            let s = j;
            while j < bytes.len() && ident(bytes[j]) {
                j += 1;
            }
            segs.push(code[s..j].to_string());
            if code[j..].starts_with("::") && j + 2 < bytes.len() && ident(bytes[j + 2]) {
                j += 2;
            } else {
                break;
            }
        }
        i = j.max(start + 1);
        if segs.len() < 2 {
            // `use super::{a, b}` and `use crate::{a, b}`: the braces' first names.
            if (segs[0] == "super" || segs[0] == "crate") && code[j..].starts_with("::{") {
                let close = code[j..].find('}').map_or(code.len(), |k| j + k);
                let base = if segs[0] == "super" {
                    parent.clone()
                } else {
                    Vec::new()
                };
                for name in code[j + 3..close].split(',') {
                    let name = name.trim().split("::").next().unwrap_or("").trim();
                    if !name.is_empty() && name != "self" {
                        let mut p = base.clone();
                        p.push(name.to_string());
                        out.push(p);
                    }
                }
            }
            continue;
        }
        let path = match segs[0].as_str() {
            "crate" => segs[1..].to_vec(),
            "super" => {
                let mut base = module.to_vec();
                let mut k = 0;
                while k < segs.len() && segs[k] == "super" {
                    base.pop();
                    k += 1;
                }
                base.extend_from_slice(&segs[k..]);
                base
            }
            first if is_dir_module && children.contains(first) => {
                let mut p = module.to_vec();
                p.extend_from_slice(&segs);
                p
            }
            _ => continue,
        };
        out.push(path);
    }
    out
}

/// The file that defines the longest prefix of `path` that is a module.
fn resolve<'a>(
    path: &[String],
    mods: &'a BTreeMap<Vec<String>, PathBuf>,
) -> Option<&'a Vec<String>> {
    (1..=path.len())
        .rev()
        .find_map(|n| mods.get_key_value(&path[..n]).map(|(k, _)| k))
}

fn graph() -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let mods = modules();
    let mut g: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for (m, file) in &mods {
        let is_dir = file.ends_with("mod.rs") || file.ends_with("lib.rs");
        let children: BTreeSet<String> = mods
            .keys()
            .filter(|k| k.len() == m.len() + 1 && k.starts_with(m))
            .map(|k| k[m.len()].clone())
            .collect();
        let edges = g.entry(m.clone()).or_default();
        for r in references(m, is_dir, &code(file), &children) {
            if let Some(target) = resolve(&r, &mods) {
                // Ownership: a folder module naming its own descendants is no dependency.
                let descendant = is_dir && target.len() > m.len() && target.starts_with(m);
                if target != m && !descendant && !target.is_empty() {
                    edges.insert(target.clone());
                }
            }
        }
    }
    g
}

#[test]
fn layers_of_the_root_crate_import_only_downwards() {
    let g = graph();
    let rank = |m: &[String]| match m.first().map(String::as_str) {
        Some("cli") => 3,
        Some("commands") => 2,
        Some("report") => 1,
        Some("io") => 0,
        _ => 4,
    };
    let mut wrong = Vec::new();
    for (m, edges) in &g {
        for t in edges {
            let (a, b) = (rank(m), rank(t));
            // report may read typed summaries through io; io and report never reach up.
            if b > a && a < 4 {
                wrong.push(format!("{} → {}", m.join("::"), t.join("::")));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "imports that reach up a layer:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn no_cycle_between_the_files_of_src() {
    let g = graph();
    assert!(g.len() > 40, "found only {} modules", g.len());
    // Sanity: the checker sees the edges it should.
    let commands_compare = vec!["commands".to_string(), "compare".to_string()];
    assert!(
        g[&commands_compare].contains(&vec![
            "commands".to_string(),
            "analyze".to_string(),
            "track".to_string()
        ]),
        "{:?}",
        g[&commands_compare]
    );
    // Depth-first search for a back edge.
    fn visit(
        n: &Vec<String>,
        g: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        state: &mut BTreeMap<Vec<String>, u8>,
        stack: &mut Vec<Vec<String>>,
    ) -> Option<Vec<Vec<String>>> {
        match state.get(n) {
            Some(2) => return None,
            Some(1) => {
                let i = stack.iter().position(|s| s == n).unwrap();
                let mut c = stack[i..].to_vec();
                c.push(n.clone());
                return Some(c);
            }
            _ => {}
        }
        state.insert(n.clone(), 1);
        stack.push(n.clone());
        for m in g.get(n).into_iter().flatten() {
            if let Some(c) = visit(m, g, state, stack) {
                return Some(c);
            }
        }
        stack.pop();
        state.insert(n.clone(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in g.keys() {
        if let Some(c) = visit(n, &g, &mut state, &mut Vec::new()) {
            let names: Vec<String> = c.iter().map(|m| m.join("::")).collect();
            panic!("import cycle: {}", names.join(" → "));
        }
    }
}

#[test]
fn no_file_is_over_800_lines() {
    let mut files = Vec::new();
    for d in ["src", "sim", "tracking", "tests", "fuzz"] {
        rust_files(&root().join(d), &mut files);
    }
    let long: Vec<String> = files
        .iter()
        .filter_map(|f| {
            let n = std::fs::read_to_string(f).unwrap().lines().count();
            (n > 800).then(|| format!("{} ({n} lines)", f.display()))
        })
        .collect();
    assert!(
        long.is_empty(),
        "files over 800 lines:\n{}",
        long.join("\n")
    );
}
