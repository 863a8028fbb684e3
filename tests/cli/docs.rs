//! The documentation holds: the scene reference covers every key the parser accepts (and
//! nothing else), `--print-scene` templates read back as the same scenes, missing values are
//! named all at once, and every command in the README parses as written (the quick ones run).

use std::collections::BTreeSet;
use std::path::Path;

use clap::Parser;
use kinkseg_sim::scene::SceneFile;
use kinkseg_sim::scene::reference::KEYS;

use crate::common::{kinkseg, rendered_frames, scratch, text};

fn repo(path: &str) -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The dotted keys of a serialised scene (`large.X` for each `[[large]]` field).
fn keys_of(v: &toml::Value, prefix: &str, out: &mut BTreeSet<String>) {
    match v {
        toml::Value::Table(t) => {
            for (k, v) in t {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                match v {
                    toml::Value::Table(_) => keys_of(v, &key, out),
                    toml::Value::Array(a) if a.iter().all(|e| e.is_table()) && !a.is_empty() => {
                        a.iter().for_each(|e| keys_of(e, &key, out))
                    }
                    _ => {
                        out.insert(key);
                    }
                }
            }
        }
        _ => unreachable!("a scene serialises to a table"),
    }
}

#[test]
fn the_scene_reference_covers_every_key_the_parser_accepts() {
    // A scene with every optional key set, so that serde writes every field it knows.
    let mut f = SceneFile::from_toml(&repo("data/scenes/demo.toml")).unwrap();
    assert!(!f.large.is_empty(), "the demo scene has large grains");
    for l in &mut f.large {
        l.x_min_m = Some(0.0);
        l.x_max_m = Some(f.layer.lx_m);
        l.bands_m = Some(vec![[0.0, f.layer.lx_m]]);
    }
    f.drive.amplitude_m = Some(1e-4);
    f.drive.a_max_g = Some(5.0);
    f.drive.v_max_m_s = Some(0.1);
    f.contact.contact_time_s = Some(2e-5);
    f.contact.force_dt = true;
    f.kink.x_m = Some(0.5 * f.layer.lx_m);
    let mut parsed = BTreeSet::new();
    keys_of(&toml::Value::try_from(&f).unwrap(), "", &mut parsed);
    let documented: BTreeSet<String> = KEYS.iter().map(|k| k.key.to_string()).collect();
    let undocumented: Vec<_> = parsed.difference(&documented).collect();
    let unknown: Vec<_> = documented.difference(&parsed).collect();
    assert!(
        undocumented.is_empty(),
        "keys the parser accepts that docs/scenes.md and reference::KEYS lack: {undocumented:?}"
    );
    assert!(
        unknown.is_empty(),
        "documented keys the parser does not know: {unknown:?}"
    );
    // The page repeats the table cell for cell.
    let page = repo("docs/scenes.md");
    for k in KEYS {
        let row = format!(
            "| `{}` | {} | {} | {} | {} |",
            k.key, k.unit, k.default, k.allowed, k.meaning
        );
        assert!(page.contains(&row), "docs/scenes.md lacks the row\n{row}");
    }
}

#[test]
fn print_scene_templates_read_back_as_the_same_scenes() {
    let dir = scratch("docs-print-scene");
    for name in [
        "demo",
        "paper-fig2",
        "bidisperse-kink",
        "bench-layer",
        "kink-steer",
        "fig4-narrow",
        "tradeoff-dem",
        "tradeoff-fidelity",
    ] {
        let out = kinkseg(&dir, &["simulate", "--print-scene", name]);
        assert!(out.status.success(), "{name}: {}", text(&out));
        let template = String::from_utf8(out.stdout).unwrap();
        let original = SceneFile::from_toml(&repo(&format!("data/scenes/{name}.toml")))
            .unwrap()
            .resolve()
            .unwrap()
            .file;
        let back = SceneFile::from_toml(&template)
            .unwrap_or_else(|e| panic!("{name}: the template does not parse: {e}"));
        assert_eq!(back, original, "{name}");
        assert!(template.contains("# unit: "), "{name}: no comments");
    }
    let listed = kinkseg(&dir, &["simulate", "--list"]);
    assert_eq!(
        String::from_utf8_lossy(&listed.stdout).lines().count(),
        9,
        "{}",
        text(&listed)
    );
}

#[test]
fn a_scene_missing_five_keys_names_all_five() {
    let dir = scratch("docs-missing-keys");
    let tiny = repo("data/fixtures/tiny-scene.toml");
    let text_in = tiny
        .replace("sigma_m = 165e-6\n", "")
        .replace("density_kg_m3 = 8300\n", "")
        .replace("seed = false\n", "")
        .replace("frequency_hz = 69\n", "");
    std::fs::write(dir.join("s.toml"), text_in).unwrap();
    let out = kinkseg(&dir, &["simulate", "--scene", "s.toml", "--out", "x"]);
    assert!(!out.status.success());
    let e = text(&out);
    for key in [
        "layer.sigma_m",
        "layer.density_kg_m3",
        "kink.seed",
        "drive.frequency_hz",
    ] {
        assert!(e.contains(key), "{key} not named\n{e}");
    }
    assert!(!dir.join("x").exists());
}

#[test]
fn analyze_names_every_missing_calibration_value_at_once() {
    let dir = scratch("docs-calibration");
    rendered_frames(&dir, "fr");
    std::fs::remove_file(dir.join("fr/camera.toml")).unwrap();
    let t = kinkseg(&dir, &["track", "fr", "--out", "tr", "--diameter", "15"]);
    assert!(t.status.success(), "{}", text(&t));
    let a = kinkseg(&dir, &["analyze", "tr"]);
    assert!(!a.status.success());
    let e = text(&a);
    for key in [
        "m_per_px",
        "frame_interval_s",
        "drive_frequency_hz",
        "layer_depth_m",
    ] {
        assert!(e.contains(key), "{key} not named\n{e}");
    }
    // The frame height comes from track.toml: not asked for.
    assert!(!e.contains("height_px"), "{e}");
}

/// Splits a shell command line on blanks, honouring '…' and "…" quoting.
fn shell_words(line: &str) -> Vec<String> {
    let (mut words, mut cur, mut quote, mut any) = (Vec::new(), String::new(), None, false);
    for c in line.chars() {
        match (quote, c) {
            (None, '\'' | '"') => {
                quote = Some(c);
                any = true;
            }
            (Some(q), c) if c == q => quote = None,
            (None, c) if c.is_whitespace() => {
                if any {
                    words.push(std::mem::take(&mut cur));
                    any = false;
                }
            }
            (_, c) => {
                cur.push(c);
                any = true;
            }
        }
    }
    if any {
        words.push(cur);
    }
    words
}

/// The `kinkseg …` command lines of the README's `sh` blocks (continuations joined, comments
/// and redirections dropped).
fn readme_commands() -> Vec<Vec<String>> {
    let readme = repo("README.md");
    let (mut out, mut block, mut pending) = (Vec::new(), false, String::new());
    for line in readme.lines() {
        let t = line.trim();
        if t.starts_with("```") {
            block = t == "```sh";
            continue;
        }
        if !block {
            continue;
        }
        let code = t.split(" #").next().unwrap_or("").trim();
        if let Some(head) = code.strip_suffix('\\') {
            pending.push_str(head);
            pending.push(' ');
            continue;
        }
        pending.push_str(code);
        let full = std::mem::take(&mut pending);
        let full = full.split(" > ").next().unwrap_or("").to_string();
        if full.starts_with("kinkseg ") {
            out.push(shell_words(&full));
        }
    }
    out
}

#[test]
fn every_readme_command_parses_and_the_quick_ones_run() {
    let commands = readme_commands();
    assert!(commands.len() >= 15, "{commands:?}");
    for argv in &commands {
        if let Err(e) = kinkseg::cli::Cli::try_parse_from(argv) {
            panic!("README: `{}` does not parse:\n{e}", argv.join(" "));
        }
    }
    // The ones that take a second or less run as written, in a scratch folder.
    let dir = scratch("docs-readme");
    let quick: Vec<&Vec<String>> = commands
        .iter()
        .filter(|a| {
            // (a drive with --transfer needs a drive-check's output first)
            (a[1] == "drive" && !a.iter().any(|w| w == "--transfer"))
                || a[1..] == ["simulate", "--list"]
                || a.get(2).is_some_and(|w| w == "--print-scene")
        })
        .collect();
    assert!(quick.len() >= 3, "{quick:?}");
    for argv in quick {
        let words: Vec<&str> = argv[1..].iter().map(String::as_str).collect();
        let out = kinkseg(&dir, &words);
        assert!(
            out.status.success(),
            "README: `{}`\n{}",
            argv.join(" "),
            text(&out)
        );
    }
}
