//! Deserialisation with located errors, value checks, and `--set` overrides.

use super::{EffectEntry, MethodSpec, Scene, SceneError};

/// Collects `(field path, message)` validation errors and plausibility warnings.
#[derive(Debug, Default)]
pub struct Validator {
    /// Errors in the order found.
    pub errors: Vec<(String, String)>,
    /// Plausibility warnings in the order found ([`super::plausible`]); they do not refuse.
    pub warnings: Vec<(String, String)>,
}

impl Validator {
    /// Records a warning for `field` when `x` is outside the plausible range of `rule`.
    pub fn plausible(&mut self, rule: &super::plausible::Plausible, field: &str, x: f64) {
        if let Some(w) = rule.warning(x) {
            self.warnings.push((field.to_string(), w));
        }
    }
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
pub(super) fn deserialize<M: MethodSpec, E: EffectEntry>(
    text: &str,
    file: &str,
) -> Result<Scene<M, E>, SceneError> {
    deserialize_as(text, file)
}

/// Deserialises RON text into `T` with located errors (line, column, field path).
pub(super) fn deserialize_as<T: serde::de::DeserializeOwned>(
    text: &str,
    file: &str,
) -> Result<T, SceneError> {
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
        <T as serde::Deserialize>::deserialize(tracked)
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
            let mut err = SceneError {
                file: file.to_string(),
                line: s.position.line,
                col: s.position.col,
                field,
                message: s.code.to_string(),
            };
            integer_hint(text, &mut err);
            Err(err)
        }
    }
}

/// Byte offset of a 1-based (line, column) position in `text` (columns count characters).
fn offset_of(text: &str, line: usize, col: usize) -> Option<usize> {
    let start = if line <= 1 {
        0
    } else {
        text.match_indices('\n').nth(line - 2)?.0 + 1
    };
    let rest = &text[start..];
    let k = rest
        .char_indices()
        .nth(col.saturating_sub(1))
        .map_or(rest.len(), |(k, _)| k);
    Some(start + k)
}

/// Rewrites ron's "Expected integer" / "Expected comma" at a number that is not a
/// non-negative integer (`count: 500.5`, `seed: -7`, `max_steps: 2e5`) as "expected an integer,
/// got VALUE", naming the field written before the value when the path stopped short of it.
fn integer_hint(text: &str, err: &mut SceneError) {
    let code = err.message.as_str();
    if code != "Expected integer" && code != "Expected comma" {
        return;
    }
    let Some(mut at) = offset_of(text, err.line, err.col) else {
        return;
    };
    // ron reports the position at the start of the value or just after its integer part.
    let numeric = |c: char| c.is_ascii_alphanumeric() || matches!(c, '.' | '+' | '-' | '_');
    while let Some(c) = text[..at].chars().next_back().filter(|&c| numeric(c)) {
        at -= c.len_utf8();
        err.col = err.col.saturating_sub(1);
    }
    let token: String = text[at..].chars().take_while(|&c| numeric(c)).collect();
    let Ok(value) = token.replace('_', "").parse::<f64>() else {
        return;
    };
    if code == "Expected comma" && !token.contains(['.', 'e', 'E']) {
        return;
    }
    // The field name written just before the value (`name: VALUE`).
    let before = text[..at].trim_end();
    if let Some(head) = before.strip_suffix(':') {
        let name: String = head
            .chars()
            .rev()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
            .collect();
        let last = err.field.rsplit('.').next().unwrap_or("");
        if !name.is_empty() && last != name {
            err.field = if err.field.is_empty() {
                name
            } else {
                format!("{}.{name}", err.field)
            };
        }
    }
    err.message = if value < 0.0 {
        format!("expected a non-negative integer, got {token}")
    } else {
        format!("expected an integer, got {token}")
    };
}

/// Refuses `text` with the first error `v` collected (field path and message), located in
/// the text by `locate` ([`locate`] for field names, [`locate_indexed`] for paths with list
/// indices); `Ok` when every check passed.
pub(super) fn first_error(
    v: super::Validator,
    text: &str,
    file: &str,
    locate: fn(&str, &str) -> (usize, usize),
) -> Result<(), super::SceneError> {
    match v.errors.into_iter().next() {
        None => Ok(()),
        Some((field, message)) => {
            let (line, col) = locate(text, &field);
            Err(super::SceneError {
                file: file.to_string(),
                line,
                col,
                field,
                message,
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
    found.map_or((0, 0), |pos| line_col(text, pos))
}

/// 1-based (line, column) of byte `pos` of `text`.
fn line_col(text: &str, pos: usize) -> (usize, usize) {
    let line = text[..pos].matches('\n').count() + 1;
    let col = pos - text[..pos].rfind('\n').map(|i| i + 1).unwrap_or(0) + 1;
    (line, col)
}

/// Line and column of the value at a field path with list indices (`axes[1].values[2]`):
/// fields are looked up in the struct value reached so far, `[k]` takes the k-th item of the
/// list written there. Stops at the deepest component found; (0, 0) when even the first is
/// missing.
pub(super) fn locate_indexed(text: &str, path: &str) -> (usize, usize) {
    let b = text.as_bytes();
    let skip = |mut i: usize| {
        while i < b.len() {
            let k = skip_trivia(b, i);
            if k != i && b[i] != b'"' {
                i = k;
            } else if b[i].is_ascii_whitespace() {
                i += 1;
            } else {
                break;
            }
        }
        i
    };
    let (mut a, mut e) = (0, text.len());
    let mut found = None;
    'path: for comp in path.split('.') {
        let (name, index) = match comp.split_once('[') {
            Some((n, rest)) => (n, rest.trim_end_matches(']').parse::<usize>().ok()),
            None => (comp, None),
        };
        if !name.is_empty() && !name.starts_with(|c: char| c.is_ascii_uppercase()) {
            match struct_fields(text, a, e)
                .into_iter()
                .find(|(n, _)| *n == name)
            {
                Some((_, (s, t))) => (a, e, found) = (s, t, Some(s)),
                None => break,
            }
        }
        if let Some(k) = index {
            let mut i = skip(a);
            if b.get(i) != Some(&b'[') {
                break;
            }
            i = skip(i + 1);
            for _ in 0..k {
                i = skip(value_end(text, i));
                if b.get(i) != Some(&b',') {
                    break 'path;
                }
                i = skip(i + 1);
            }
            if i >= e || b[i] == b']' {
                break;
            }
            (a, e, found) = (i, value_end(text, i), Some(i));
        }
    }
    found.map_or((0, 0), |pos| line_col(text, pos))
}

/// True when byte `at` lies inside a comment or a string of `text`.
fn in_trivia(text: &str, at: usize) -> bool {
    let b = text.as_bytes();
    let mut i = 0;
    while i < b.len() && i <= at {
        let k = skip_trivia(b, i);
        if k != i {
            if at < k {
                return true;
            }
            i = k;
        } else {
            i += 1;
        }
    }
    false
}

/// Byte offset of the first `name:` (as a whole word followed by a colon, outside comments
/// and strings) at or after `from`.
fn find_field(text: &str, from: usize, name: &str) -> Option<usize> {
    let mut search = from;
    while let Some(off) = text[search..].find(name) {
        let s = search + off;
        if in_trivia(text, s) {
            search = s + name.len();
            continue;
        }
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

/// Skips a comment or string starting at `i` (`//` to the end of the line, `/* */`, `"..."`);
/// returns the index after it, or `i` when none starts there.
fn skip_trivia(b: &[u8], i: usize) -> usize {
    match (b[i], b.get(i + 1)) {
        (b'/', Some(b'/')) => b[i..]
            .iter()
            .position(|&c| c == b'\n')
            .map_or(b.len(), |k| i + k),
        (b'/', Some(b'*')) => b[i + 2..]
            .windows(2)
            .position(|w| w == b"*/")
            .map_or(b.len(), |k| i + 2 + k + 2),
        (b'"', _) => {
            let mut k = i + 1;
            while k < b.len() && b[k] != b'"' {
                k += if b[k] == b'\\' { 2 } else { 1 };
            }
            (k + 1).min(b.len())
        }
        _ => i,
    }
}

/// End of the RON value that starts at `start`: the `,` or closing bracket at nesting depth 0
/// (comments and strings skipped), trailing whitespace and comments excluded.
fn value_end(text: &str, start: usize) -> usize {
    let b = text.as_bytes();
    let (mut i, mut depth, mut last) = (start, 0i32, start);
    while i < b.len() {
        let k = skip_trivia(b, i);
        if k != i {
            if b[i] == b'"' {
                last = k;
            }
            i = k;
            continue;
        }
        match b[i] {
            b'(' | b'[' | b'{' => depth += 1,
            b')' | b']' | b'}' if depth == 0 => break,
            b')' | b']' | b'}' => depth -= 1,
            b',' if depth == 0 => break,
            _ => {}
        }
        if !b[i].is_ascii_whitespace() {
            last = i + 1;
        }
        i += 1;
    }
    last
}

/// The fields written directly in the struct value `text[a..b]` (`Name((x: 1, y: 2))`,
/// `(x: 1)`, `Variant(x: 1)`): each name with the byte range of its value. The field level is
/// the nesting depth of the first `name:`; names in comments, strings and nested values are
/// not fields.
fn struct_fields(text: &str, a: usize, b: usize) -> Vec<(&str, (usize, usize))> {
    let bytes = text.as_bytes();
    let (mut i, mut depth, mut level) = (a, 0i32, None);
    let mut out = Vec::new();
    while i < b {
        let k = skip_trivia(bytes, i);
        if k != i {
            i = k;
            continue;
        }
        let c = bytes[i];
        match c {
            b'(' | b'[' | b'{' => depth += 1,
            b')' | b']' | b'}' => depth -= 1,
            _ => {}
        }
        if c.is_ascii_alphabetic() || c == b'_' {
            let s = i;
            while i < b && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                i += 1;
            }
            let mut j = i;
            while j < b && bytes[j].is_ascii_whitespace() {
                j += 1;
            }
            let is_field = j < b && bytes[j] == b':' && bytes.get(j + 1) != Some(&b':');
            if is_field && level.is_none_or(|l| l == depth) {
                level = Some(depth);
                let mut v = j + 1;
                while v < b && bytes[v].is_ascii_whitespace() {
                    v += 1;
                }
                out.push((&text[s..i], (v, value_end(text, v).min(b))));
            }
            continue;
        }
        i += 1;
    }
    out
}

/// Where a dotted path lands in RON text.
enum Spot<'p> {
    /// Its value is written at this byte range.
    Written(usize, usize),
    /// The value at this byte range (a struct) lacks the remaining components.
    Missing(usize, usize, Vec<&'p str>),
}

/// Resolves `path` field by field inside the values written in `text` (enum variant levels,
/// written with a capital, are checked against the written variant and skipped). None when
/// the path indexes a list or names a variant the text does not have.
fn resolve<'p>(text: &str, path: &'p str) -> Option<Spot<'p>> {
    let comps: Vec<&str> = path.split('.').collect();
    let (mut a, mut b) = (0, text.len());
    for (k, comp) in comps.iter().enumerate() {
        if comp.is_empty() || comp.chars().all(|c| c.is_ascii_digit()) || comp.contains('[') {
            return None;
        }
        if comp.starts_with(|c: char| c.is_ascii_uppercase()) {
            if !text[a..b].trim_start().starts_with(comp) {
                return None;
            }
            continue;
        }
        match struct_fields(text, a, b)
            .into_iter()
            .find(|(n, _)| n == comp)
        {
            Some((_, (s, e))) => (a, b) = (s, e),
            None => return Some(Spot::Missing(a, b, comps[k..].to_vec())),
        }
    }
    Some(Spot::Written(a, b))
}

/// Byte offset just inside the opening parenthesis of the struct value `text[a..b]` (after an
/// optional variant or `Some` name and every directly nested `(`), where a field can be
/// inserted; None when the value is not a struct (`None`, a number, ...).
fn struct_insert_point(text: &str, a: usize, b: usize) -> Option<usize> {
    let bytes = text.as_bytes();
    let mut i = a;
    while i < b && bytes[i].is_ascii_whitespace() {
        i += 1;
    }
    while i < b && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
        i += 1;
    }
    let mut opened = false;
    loop {
        while i < b && bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        if i < b && bytes[i] == b'(' {
            opened = true;
            i += 1;
        } else {
            break;
        }
    }
    // A tuple `(1, 2)` is not a struct: the first token must be a field or the closing paren.
    let rest = text[i..b].trim_start();
    let first_is_field = rest.starts_with(')')
        || struct_fields(text, i, b)
            .first()
            .is_some_and(|(n, _)| rest.starts_with(n));
    (opened && first_is_field).then_some(i)
}

/// The error at `field` of the file `path` whose text is `text`, located by
/// [`locate_indexed`] (study and calibration files).
pub(super) fn located(
    path: &std::path::Path,
    text: &str,
    field: &str,
    message: String,
) -> SceneError {
    let (line, col) = locate_indexed(text, field);
    SceneError {
        file: path.display().to_string(),
        line,
        col,
        field: field.to_string(),
        message,
    }
}

/// True for a name usable as one folder name: not empty, not `.` or `..`, without `/`, `\`
/// or control characters.
pub(super) fn plain_name(n: &str) -> bool {
    !(n.trim().is_empty()
        || n == "."
        || n == ".."
        || n.chars().any(|c| c == '/' || c == '\\' || c.is_control()))
}

/// Checks `--set` overrides listed in a file (`PATH=VALUE`, one RON value each), the k-th at
/// field `{prefix}[k]`.
pub(super) fn check_sets(v: &mut Validator, prefix: &str, sets: &[String]) {
    for (k, s) in sets.iter().enumerate() {
        let f = format!("{prefix}[{k}]");
        match s.split_once('=') {
            Some((p, val)) if !p.trim().is_empty() => {
                if let Err(m) = single_value(val) {
                    v.check(&f, false, || m);
                }
            }
            _ => v.check(&f, false, || format!("expected PATH=VALUE, got {s:?}")),
        }
    }
}

/// Checks that an override's value is one RON value: no `,` or `:` outside brackets and
/// strings (`--set 'method.young=16e9, skin: 1.0'` would otherwise set a second field).
/// Returns the message for the `--set` error.
pub(super) fn single_value(value: &str) -> Result<(), String> {
    let b = value.as_bytes();
    let (mut i, mut depth) = (0usize, 0i32);
    while i < b.len() {
        let k = skip_trivia(b, i);
        if k != i {
            i = k;
            continue;
        }
        match b[i] {
            b'(' | b'[' | b'{' => depth += 1,
            b')' | b']' | b'}' => depth -= 1,
            b',' | b':' if depth == 0 => {
                return Err(format!(
                    "the value `{value}` is more than one RON value (a `{}` outside brackets); \
                     give one --set per field",
                    b[i] as char
                ))
            }
            _ => {}
        }
        i += 1;
    }
    Ok(())
}

/// Rewrites the scene text for every `path=value` override that can be placed in it: a value
/// written in the file is replaced (so enum values like `Velocity(0.05)` work), a field the
/// file leaves at its default is inserted into its written parent struct (with any missing
/// intermediate structs, `damage: (softening: Linear(strain_ratio: 3.0))`). Returns the new
/// text and the overrides that could not be placed (list indices, variants the file lacks),
/// which go through the serialised scene.
pub(super) fn apply_sets_text(text: &str, sets: &[String]) -> (String, Vec<String>) {
    let mut out = text.to_string();
    let mut rest = Vec::new();
    for s in sets {
        let Some((path, value)) = s.split_once('=') else {
            rest.push(s.clone());
            continue;
        };
        let value = value.trim();
        match resolve(&out, path.trim()) {
            Some(Spot::Written(a, b)) if b > a => out.replace_range(a..b, value),
            Some(Spot::Missing(a, b, missing))
                if !missing
                    .iter()
                    .any(|c| c.starts_with(|c: char| c.is_ascii_uppercase())) =>
            {
                match struct_insert_point(&out, a, b) {
                    Some(at) => {
                        // `a: (b: (c: value))` for the missing components a, b, c.
                        let mut ins = value.to_string();
                        for (k, c) in missing.iter().enumerate().rev() {
                            ins = format!("{c}: {ins}");
                            if k > 0 {
                                ins = format!("({ins})");
                            }
                        }
                        out.insert_str(at, &format!("{ins}, "));
                    }
                    None => rest.push(s.clone()),
                }
            }
            _ => rest.push(s.clone()),
        }
    }
    (out, rest)
}

/// Applies `path=value` overrides (value in RON syntax) to a parsed scene, then re-validates.
///
/// Paths are dotted field names; enum variant levels may be omitted (`method.young` reaches
/// `method.<Variant>.young`), list items are addressed as `effects.1.lambda`.
pub(super) fn apply_sets<M: MethodSpec, E: EffectEntry>(
    scene: Scene<M, E>,
    sets: &[String],
    file: &str,
) -> Result<Scene<M, E>, SceneError> {
    let err = |field: &str, message: String| {
        SceneError::unlocated(format!("{file} (--set)"), field.to_string(), message)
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
    let scene: Scene<M, E> = serde_json::from_value(json)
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
