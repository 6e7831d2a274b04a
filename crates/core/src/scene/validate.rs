//! Deserialisation with located errors, value checks, and `--set` overrides.

use super::{Scene, SceneError};

/// Collects `(field path, message)` validation errors.
#[derive(Debug, Default)]
pub struct Validator {
    /// Errors in the order found.
    pub errors: Vec<(String, String)>,
}

impl Validator {
    /// Records `msg()` for `field` unless `ok`.
    pub fn check(&mut self, field: &str, ok: bool, msg: impl FnOnce() -> String) {
        if !ok {
            self.errors.push((field.to_string(), msg()));
        }
    }
    /// `x` must be finite and > 0.
    pub fn positive(&mut self, field: &str, x: f64) {
        self.check(field, x.is_finite() && x > 0.0, || {
            format!("must be a finite number > 0, got {x}")
        });
    }
    /// `x` must be finite and ≥ 0.
    pub fn non_negative(&mut self, field: &str, x: f64) {
        self.check(field, x.is_finite() && x >= 0.0, || {
            format!("must be a finite number >= 0, got {x}")
        });
    }
    /// `x` must lie in `[lo, hi]`.
    pub fn in_range(&mut self, field: &str, x: f64, lo: f64, hi: f64) {
        self.check(field, x.is_finite() && x >= lo && x <= hi, || {
            format!("must be in [{lo}, {hi}], got {x}")
        });
    }
}

/// ron + serde_path_to_error: the error names line, column and field path.
pub(super) fn deserialize(text: &str, file: &str) -> Result<Scene, SceneError> {
    // Scenes may write `Some(x)` or just `x` for optional values.
    let options =
        ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME);
    let mut de =
        ron::de::Deserializer::from_str_with_options(text, options).map_err(|e| SceneError {
            file: file.to_string(),
            line: e.position.line,
            col: e.position.col,
            field: String::new(),
            message: e.code.to_string(),
        })?;
    let mut track = serde_path_to_error::Track::new();
    let result = {
        let tracked = serde_path_to_error::Deserializer::new(&mut de, &mut track);
        <Scene as serde::Deserialize>::deserialize(tracked)
    };
    match result {
        Ok(scene) => {
            de.end().map_err(|e| {
                let s = de.span_error(e);
                SceneError {
                    file: file.to_string(),
                    line: s.position.line,
                    col: s.position.col,
                    field: String::new(),
                    message: format!("{} (trailing characters after the scene)", s.code),
                }
            })?;
            Ok(scene)
        }
        Err(e) => {
            let path = track.path().to_string();
            let s = de.span_error(e);
            let path = path.replace(".?", "");
            let field = if path == "?" || path == "." || path.is_empty() {
                String::new()
            } else {
                path
            };
            Err(SceneError {
                file: file.to_string(),
                line: s.position.line,
                col: s.position.col,
                field,
                message: s.code.to_string(),
            })
        }
    }
}

/// Finds the line and column of a dotted field path in RON text: each path component is
/// searched (as `name:`) after the previous one; indices `[k]` and enum variant names are
/// skipped. Falls back to the last component found.
pub(super) fn locate(text: &str, field: &str) -> (usize, usize) {
    let mut at = 0usize;
    let mut found = None;
    for comp in field.split('.') {
        let name = comp.split('[').next().unwrap_or("");
        if name.is_empty() || name.starts_with(|c: char| c.is_ascii_uppercase()) {
            continue;
        }
        if let Some(s) = find_field(text, at, name) {
            found = Some(s);
            at = s + name.len();
        }
    }
    match found {
        Some(pos) => {
            let line = text[..pos].matches('\n').count() + 1;
            let col = pos - text[..pos].rfind('\n').map(|i| i + 1).unwrap_or(0) + 1;
            (line, col)
        }
        None => (0, 0),
    }
}

/// Byte offset of the first `name:` (as a whole word followed by a colon) at or after `from`.
fn find_field(text: &str, from: usize, name: &str) -> Option<usize> {
    let mut search = from;
    while let Some(off) = text[search..].find(name) {
        let s = search + off;
        let before_ok = s == 0
            || !text[..s]
                .chars()
                .next_back()
                .is_some_and(|c| c.is_alphanumeric() || c == '_');
        if before_ok && text[s + name.len()..].trim_start().starts_with(':') {
            return Some(s);
        }
        search = s + name.len();
    }
    None
}

/// Byte offset of the last component of a dotted path when every named component is found in
/// order (`name:`); None when one is missing or the path indexes a list.
fn find_path(text: &str, field: &str) -> Option<usize> {
    let mut at = 0usize;
    let mut found = None;
    for comp in field.split('.') {
        if comp.is_empty() || comp.chars().all(|c| c.is_ascii_digit()) || comp.contains('[') {
            return None;
        }
        if comp.starts_with(|c: char| c.is_ascii_uppercase()) {
            continue;
        }
        let s = find_field(text, at, comp)?;
        at = s + comp.len();
        found = Some(s);
    }
    found
}

/// The byte range of the value of `field` in RON text: from after `name:` to the `,` or closing
/// bracket that ends it at nesting depth 0 (strings and comments respected).
fn value_span(text: &str, field: &str) -> Option<(usize, usize)> {
    let name_at = find_path(text, field)?;
    let colon = name_at + text[name_at..].find(':')? + 1;
    let bytes = text.as_bytes();
    let mut i = colon;
    while i < bytes.len() && bytes[i].is_ascii_whitespace() {
        i += 1;
    }
    let start = i;
    let mut depth = 0i32;
    let mut in_str = false;
    while i < bytes.len() {
        let c = bytes[i];
        if in_str {
            if c == b'\\' {
                i += 1;
            } else if c == b'"' {
                in_str = false;
            }
        } else if c == b'"' {
            in_str = true;
        } else if c == b'/' && bytes.get(i + 1) == Some(&b'/') {
            break;
        } else if matches!(c, b'(' | b'[' | b'{') {
            depth += 1;
        } else if matches!(c, b')' | b']' | b'}') {
            if depth == 0 {
                break;
            }
            depth -= 1;
        } else if c == b',' && depth == 0 {
            break;
        }
        i += 1;
    }
    let end = start + text[start..i].trim_end().len();
    (end > start).then_some((start, end))
}

/// Rewrites the scene text for every `path=value` whose field is written in the file (the value
/// replaces the written one, so enum values like `Velocity(0.05)` work); returns the new text
/// and the overrides that could not be placed (defaulted fields, list indices).
pub(super) fn apply_sets_text(text: &str, sets: &[String]) -> (String, Vec<String>) {
    let mut out = text.to_string();
    let mut rest = Vec::new();
    for s in sets {
        match s.split_once('=') {
            Some((path, value)) => match value_span(&out, path.trim()) {
                Some((a, b)) => out.replace_range(a..b, value.trim()),
                None => rest.push(s.clone()),
            },
            None => rest.push(s.clone()),
        }
    }
    (out, rest)
}

/// Applies `path=value` overrides (value in RON syntax) to a parsed scene, then re-validates.
///
/// Paths are dotted field names; enum variant levels may be omitted (`method.young` reaches
/// `method.Dem.young`), list items are addressed as `effects.1.lambda`.
pub(super) fn apply_sets(scene: Scene, sets: &[String], file: &str) -> Result<Scene, SceneError> {
    let err = |field: &str, message: String| SceneError {
        file: format!("{file} (--set)"),
        line: 0,
        col: 0,
        field: field.to_string(),
        message,
    };
    let mut json = serde_json::to_value(&scene).map_err(|e| err("", e.to_string()))?;
    for s in sets {
        let (path, value) = s
            .split_once('=')
            .ok_or_else(|| err(s, format!("expected path=value, got `{s}`")))?;
        let new: serde_json::Value = match ron::from_str::<ron::Value>(value) {
            Ok(v) => serde_json::to_value(v).map_err(|e| err(path, e.to_string()))?,
            Err(_) => serde_json::Value::String(value.to_string()),
        };
        let slot = lookup(&mut json, path).ok_or_else(|| err(path, "no such field".into()))?;
        // Keep integers integral where the target is an integer.
        *slot = match (&*slot, new) {
            (serde_json::Value::Number(old), serde_json::Value::Number(n))
                if old.is_u64() && n.as_f64().is_some_and(|f| f.fract() == 0.0 && f >= 0.0) =>
            {
                serde_json::Value::from(n.as_f64().unwrap_or(0.0) as u64)
            }
            (_, n) => n,
        };
    }
    let scene: Scene = serde_json::from_value(json)
        .map_err(|e| err(&sets.join(" "), format!("invalid value: {e}")))?;
    let mut v = Validator::default();
    scene.validate(&mut v);
    if let Some((field, message)) = v.errors.into_iter().next() {
        return Err(err(&field, message));
    }
    Ok(scene)
}

fn lookup<'a>(v: &'a mut serde_json::Value, path: &str) -> Option<&'a mut serde_json::Value> {
    let mut cur = v;
    for comp in path.split('.') {
        cur = step(cur, comp)?;
    }
    Some(cur)
}

fn step<'a>(v: &'a mut serde_json::Value, comp: &str) -> Option<&'a mut serde_json::Value> {
    use serde_json::Value;
    let has_direct = match &*v {
        Value::Object(m) => m.contains_key(comp),
        Value::Array(a) => comp.parse::<usize>().is_ok_and(|k| k < a.len()),
        _ => false,
    };
    if has_direct {
        return match v {
            Value::Object(m) => m.get_mut(comp),
            Value::Array(a) => a.get_mut(comp.parse::<usize>().ok()?),
            _ => None,
        };
    }
    // Descend through a single-key externally tagged enum variant.
    match v {
        Value::Object(m) if m.len() == 1 => {
            let inner = m.values_mut().next()?;
            step(inner, comp)
        }
        _ => None,
    }
}
