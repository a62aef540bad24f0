//! A scene as the commands take it: a name of the registry, or a TOML scene file whose `scene`
//! key names one and whose other keys set its parameters; then the `--set` overrides.

use super::io;
use crate::error::{Error, Result};
use crate::scene::params::split_assignment;
use crate::scene::registry::{self, SceneEntry};
use std::path::Path;

/// The scene `scene` (a name or a TOML file) and its `key=value` pairs: the file's, then `set`'s.
pub fn resolve(scene: &str, set: &[String]) -> Result<(&'static SceneEntry, Vec<(String, String)>)> {
    let (name, mut pairs) =
        if scene.ends_with(".toml") || Path::new(scene).is_file() { read(scene)? } else { (scene.to_string(), Vec::new()) };
    for s in set {
        let (k, v) = split_assignment(s)?;
        pairs.push((k.to_string(), v.to_string()));
    }
    Ok((registry::find(&name)?, pairs))
}

/// A TOML scene file's scene name and pairs.
fn read(path: &str) -> Result<(String, Vec<(String, String)>)> {
    let text = io::read_text(Path::new(path), "the scene file")?;
    let table: toml::Table = toml::from_str(&text).map_err(|e| syntax_error(path, &text, &e))?;
    let mut name = None;
    let mut pairs = Vec::new();
    for (k, v) in table {
        let value = match v {
            toml::Value::String(s) => s,
            toml::Value::Integer(n) => n.to_string(),
            // A whole number written as a float (`count = 3e2`) is that number.
            toml::Value::Float(x) if x.fract() == 0.0 && x.abs() < 1e15 => format!("{}", x as i64),
            toml::Value::Float(x) => crate::scene::params::fmt_real(x),
            toml::Value::Boolean(b) => b.to_string(),
            other => {
                return Err(Error::Scene(format!("scene file {path}: `{k}` = {other}: a key takes one number, word or true/false")));
            }
        };
        if k == "scene" {
            name = Some(value);
        } else {
            pairs.push((k, value));
        }
    }
    let name = name.ok_or_else(|| {
        Error::Scene(format!(
            "scene file {path}: no `scene` key; the first line names the scene, e.g. scene = \"silo\" (valid: {})",
            registry::names()
        ))
    })?;
    Ok((name, pairs))
}

/// A scene file's syntax error, with the line and column where it is.
fn syntax_error(scene: &str, text: &str, e: &toml::de::Error) -> Error {
    let message = e.message().trim();
    match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
            // The text the error points at, when it is a short one-line token (a key, a value).
            let at = text.get(span.clone()).filter(|t| !t.is_empty() && t.len() <= 40 && !t.contains('\n'));
            let at = at.map_or(String::new(), |t| format!(" (`{t}`)"));
            Error::Scene(format!("scene file {scene}, line {line}, column {column}{at}: {message}"))
        }
        None => Error::Scene(format!("scene file {scene}: {message}")),
    }
}
