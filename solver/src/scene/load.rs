//! Reading a scene: TOML or JSON text, `--set` overrides, schema, then validation.
//!
//! Unknown keys are all collected (not just the first), then every value is
//! range-checked; each error names its key path and, for TOML, its line and column.

use super::Scene;
use super::locate::{line_column, locate, toml_to_json, value_to_json};
use super::validate::{SceneError, SceneErrors, validate};
use serde_json::Value;
use std::path::Path;

/// Text format of a scene file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SceneFormat {
    Toml,
    Json,
}

impl SceneFormat {
    /// Format from a file extension (`.json` is JSON, anything else TOML).
    pub fn from_path(path: &Path) -> Self {
        match path.extension().and_then(|e| e.to_str()) {
            Some("json") => SceneFormat::Json,
            _ => SceneFormat::Toml,
        }
    }
}

/// A scene that parsed and validated, with where it came from.
#[derive(Debug, Clone)]
pub struct LoadedScene {
    pub scene: Scene,
    pub format: SceneFormat,
    /// File name or label used in error messages.
    pub source_name: String,
}

/// Reads and validates a scene file, applying `key.path=value` overrides.
pub fn load_scene_file(path: &Path, overrides: &[String]) -> Result<LoadedScene, SceneErrors> {
    let source_name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| {
        SceneErrors::single(SceneError {
            source_name: Some(source_name.clone()),
            path: String::new(),
            line: None,
            column: None,
            message: format!("cannot read scene file: {e}"),
        })
    })?;
    load_scene_str(&text, SceneFormat::from_path(path), &source_name, overrides)
}

/// Parses, overrides and validates a scene given as text.
pub fn load_scene_str(
    text: &str,
    format: SceneFormat,
    source_name: &str,
    overrides: &[String],
) -> Result<LoadedScene, SceneErrors> {
    let located = |path: String, offset: Option<usize>, message: String| {
        let (line, column) = match offset {
            Some(o) => {
                let (l, c) = line_column(text, o);
                (Some(l), Some(c))
            }
            None => (None, None),
        };
        SceneError { source_name: Some(source_name.to_string()), path, line, column, message }
    };

    let (mut tree, doc) = match format {
        SceneFormat::Toml => match text.parse::<toml_edit::Document<String>>() {
            Ok(doc) => (toml_to_json(doc.as_table()), Some(doc)),
            Err(e) => {
                let offset = e.span().map(|s| s.start);
                let message = e.message().trim().to_string();
                return Err(SceneErrors::single(located(String::new(), offset, format!("invalid TOML: {message}"))));
            }
        },
        SceneFormat::Json => match serde_json::from_str::<Value>(text) {
            Ok(v) => (v, None),
            Err(e) => {
                return Err(SceneErrors::single(SceneError {
                    source_name: Some(source_name.to_string()),
                    path: String::new(),
                    line: Some(e.line() as u32),
                    column: Some(e.column() as u32),
                    message: format!("invalid JSON: {e}"),
                }));
            }
        },
    };
    let offset_of = |path: &str| doc.as_ref().and_then(|d| locate(d, path));

    let mut errors = Vec::new();
    let mut overridden = Vec::new();
    for raw in overrides {
        match parse_override(raw) {
            Ok((path, value)) => {
                if let Err(message) = set_path(&mut tree, &path, value) {
                    errors.push(SceneError::at(&path, format!("--set {raw}: {message}")));
                }
                overridden.push(path);
            }
            Err(message) => errors.push(SceneError::at("", message)),
        }
    }
    if !errors.is_empty() {
        return Err(SceneErrors(errors));
    }

    let mut unknown = Vec::new();
    let mut track = serde_path_to_error::Track::new();
    let parsed: Result<Scene, _> =
        serde_ignored::deserialize(serde_path_to_error::Deserializer::new(&tree, &mut track), |p| {
            unknown.push(p.to_string())
        });
    let in_override = |path: &str| overridden.iter().any(|o| path.starts_with(o.as_str()));
    for path in unknown {
        let path = normalise_path(&path);
        let message = format!("unknown key '{}'; check the spelling against the scene schema", last_segment(&path));
        let offset = if in_override(&path) { None } else { offset_of(&path) };
        errors.push(located(path, offset, message));
    }
    let scene = match parsed {
        Ok(scene) => scene,
        Err(e) => {
            let path = normalise_path(&track.path().to_string());
            let offset = if in_override(&path) { None } else { offset_of(&path) };
            errors.push(located(path, offset, e.to_string()));
            return Err(SceneErrors(errors));
        }
    };
    for mut error in validate(&scene) {
        if !in_override(&error.path)
            && let Some(o) = offset_of(&error.path)
        {
            let (l, c) = line_column(text, o);
            error.line = Some(l);
            error.column = Some(c);
        }
        error.source_name = Some(source_name.to_string());
        errors.push(error);
    }
    if errors.is_empty() {
        Ok(LoadedScene { scene, format, source_name: source_name.to_string() })
    } else {
        Err(SceneErrors(errors))
    }
}

/// Splits `key.path=value`; the value is read as a TOML value, or as a bare string.
pub fn parse_override(raw: &str) -> Result<(String, Value), String> {
    let (path, value) = raw.split_once('=').ok_or_else(|| format!("--set {raw}: expected key.path=value"))?;
    let path = normalise_path(path.trim());
    if path.is_empty() {
        return Err(format!("--set {raw}: empty key path"));
    }
    let value = value.trim();
    let json = match value.parse::<toml_edit::Value>() {
        Ok(v) => value_to_json(&v),
        Err(_) => Value::String(value.to_string()),
    };
    Ok((path, json))
}

/// `probes[2].x_m` and `probes.2.x_m` both become `probes.2.x_m`; serde's `?` markers go.
fn normalise_path(path: &str) -> String {
    path.replace('[', ".")
        .replace(']', "")
        .split('.')
        .filter(|s| !s.is_empty() && *s != "?")
        .collect::<Vec<_>>()
        .join(".")
}

fn last_segment(path: &str) -> &str {
    path.rsplit('.').next().unwrap_or(path)
}

fn set_path(tree: &mut Value, path: &str, value: Value) -> Result<(), String> {
    let segments: Vec<&str> = path.split('.').collect();
    let mut node = tree;
    for (i, seg) in segments.iter().enumerate() {
        let last = i + 1 == segments.len();
        node = match node {
            Value::Object(map) => {
                if last {
                    map.insert(seg.to_string(), value);
                    return Ok(());
                }
                map.entry(seg.to_string()).or_insert_with(|| Value::Object(Default::default()))
            }
            Value::Array(items) => {
                let index: usize = seg.parse().map_err(|_| format!("'{seg}' is not an array index"))?;
                let len = items.len();
                let slot = items
                    .get_mut(index)
                    .ok_or_else(|| format!("index {index} is out of range (array has {len} items)"))?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
            _ => return Err(format!("'{}' is not a table", segments[..i].join("."))),
        };
    }
    Ok(())
}
