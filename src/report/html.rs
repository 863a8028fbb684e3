//! Self-contained HTML pages: every plot embedded as a `data:` URI (base64 PNG), so that
//! `report.html` opens anywhere as one file, with no links to break.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context;

const B64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Standard base64 (RFC 4648, with padding).
pub fn base64(bytes: &[u8]) -> String {
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                s.push(B64[(n >> (18 - 6 * i)) as usize & 63] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// Escapes text for HTML.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// An `<img>` with the PNG at `path` embedded; a visible note instead if it is missing.
pub fn img(path: &Path, alt: &str) -> String {
    match std::fs::read(path) {
        Ok(bytes) => format!(
            "<p><img alt=\"{}\" src=\"data:image/png;base64,{}\"></p>",
            esc(alt),
            base64(&bytes)
        ),
        Err(_) => format!(
            "<p><em>(plot {} missing)</em></p>",
            esc(&path.display().to_string())
        ),
    }
}

/// A two-column table of (name, value) rows, values already HTML.
pub fn table(rows: &[(String, String)]) -> String {
    let mut s = String::from("<table>");
    for (k, v) in rows {
        let _ = write!(s, "<tr><th>{}</th><td>{v}</td></tr>", esc(k));
    }
    s.push_str("</table>");
    s
}

/// The page around `body`.
pub fn page(title: &str, body: &str) -> String {
    format!(
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>{}</title>\
<style>body{{font-family:sans-serif;max-width:1250px;margin:2em auto;padding:0 1em}}\
td,th{{padding:2px 10px;text-align:left;vertical-align:top}}th{{font-weight:600}}\
img{{max-width:100%;border:1px solid #ccc}}code,pre{{background:#f4f4f4}}\
.ok{{color:#070}}.bad{{color:#b00}}\
.verdict{{border:2px solid #333;background:#f7f7ee;padding:0.5em 1em;margin:1em 0}}</style></head><body>{body}</body></html>",
        esc(title)
    )
}

/// Writes `html` to `path` atomically.
pub fn write(path: &Path, html: &str) -> anyhow::Result<()> {
    crate::io::atomic::write_atomic(path, |w| Ok(std::io::Write::write_all(w, html.as_bytes())?))
        .with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }
}
