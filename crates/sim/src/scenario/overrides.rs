//! `KEY=VALUE` overrides of a scenario file (`paboc … --set KEY=VALUE`, Python `Scenario.set`).
//!
//! A key is a dotted path into the TOML document with 0-based indices into
//! arrays and arrays of tables: `gains.q`, `attack[0].kappa`, `leader[1].x0`,
//! `follower_type.type_a.Q`, `attack[2].kappa[1]`. A value is a TOML value
//! (`2`, `0.1`, `[1, 2]`, `"standard"`); text that is not a TOML value is
//! taken as a string, so `simulation.protocol=standard` needs no quotes.
//!
//! Overrides edit the document's *text* before validation, so the scenario
//! goes through exactly the checks a file goes through, and every line of the
//! file keeps its number in error messages:
//!
//! - a key that exists is type-checked against the file's value (an integer
//!   is accepted where the file has a float; a number given for an array of
//!   numbers is broadcast to every element, so `attack[0].kappa=0.1` sets both
//!   components; tables cannot be replaced); its value is replaced in place;
//! - a key that does not exist is added to its table (which must exist, or be
//!   a plain table path that is then created at the end of the file); the
//!   scenario's schema then decides: an unknown field or a wrong type is the
//!   validator's error, reported against the override.
//!
//! Errors name the key (`field`) and, where the file holds the value, the
//! file's line and column.

use toml::Spanned;
use toml::de::{DeTable, DeValue};

use super::{ScenarioError, line_col};

/// One path segment of an override key.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Seg {
    Key(String),
    Index(usize),
}

/// One `KEY=VALUE` override.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Override {
    /// The key as written, e.g. `attack[0].kappa`.
    pub key: String,
    /// The value as written, e.g. `0.1`.
    pub value: String,
    path: Vec<Seg>,
}

/// A malformed `KEY=VALUE` (no `=`, an empty or malformed key).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("override `{spec}`: {message}")]
pub struct OverrideSyntaxError {
    /// The text as given.
    pub spec: String,
    /// What is wrong.
    pub message: String,
}

impl std::str::FromStr for Override {
    type Err = OverrideSyntaxError;
    fn from_str(spec: &str) -> Result<Override, OverrideSyntaxError> {
        Override::parse(spec)
    }
}

impl Override {
    /// Parses `KEY=VALUE`.
    ///
    /// # Errors
    /// [`OverrideSyntaxError`] when there is no `=` or the key is malformed.
    pub fn parse(spec: &str) -> Result<Override, OverrideSyntaxError> {
        let err = |message: &str| OverrideSyntaxError {
            spec: spec.to_owned(),
            message: message.to_owned(),
        };
        let (key, value) = spec
            .split_once('=')
            .ok_or_else(|| err("expected KEY=VALUE"))?;
        Override::new(key.trim(), value.trim()).map_err(|e| err(&e.message))
    }

    /// An override from a key and a value's TOML text.
    ///
    /// # Errors
    /// [`OverrideSyntaxError`] when the key is malformed or the value empty.
    pub fn new(key: &str, value: &str) -> Result<Override, OverrideSyntaxError> {
        let err = |message: String| OverrideSyntaxError {
            spec: format!("{key}={value}"),
            message,
        };
        if value.is_empty() {
            return Err(err("empty value".into()));
        }
        let mut path = Vec::new();
        for part in key.split('.') {
            let (name, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
            let ok = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-';
            if name.is_empty() || !name.chars().all(ok) {
                return Err(err(format!(
                    "bad key segment `{part}` (expected NAME or NAME[INDEX])"
                )));
            }
            path.push(Seg::Key(name.to_owned()));
            while !rest.is_empty() {
                let close = rest.find(']').filter(|_| rest.starts_with('['));
                let idx = close.and_then(|c| rest[1..c].parse::<usize>().ok().map(|i| (i, c)));
                let Some((i, c)) = idx else {
                    return Err(err(format!("bad index in `{part}` (expected [0], [1], …)")));
                };
                path.push(Seg::Index(i));
                rest = &rest[c + 1..];
            }
        }
        Ok(Override {
            key: key.to_owned(),
            value: value.to_owned(),
            path,
        })
    }

    /// The value as TOML text: the value itself when it parses as TOML, else a quoted string.
    fn toml_text(&self) -> String {
        if DeValue::parse(&self.value).is_ok() {
            self.value.clone()
        } else {
            toml::Value::String(self.value.clone()).to_string()
        }
    }
}

/// Where the edited text differs from the file: lines added by overrides.
#[derive(Debug, Clone, Default)]
struct LineMap {
    /// 1-based lines of the edited text that are not in the file, with the override's index.
    inserted: Vec<(usize, usize)>,
    /// 1-based lines of the edited text holding an override's replaced value.
    replaced: Vec<(usize, usize)>,
}

impl LineMap {
    fn insert_line(&mut self, line: usize, which: usize) {
        for entry in self.inserted.iter_mut().chain(self.replaced.iter_mut()) {
            if entry.0 >= line {
                entry.0 += 1;
            }
        }
        self.inserted.push((line, which));
    }
}

/// A scenario text with overrides applied.
#[derive(Debug, Clone)]
pub struct Applied {
    /// The edited TOML text.
    pub text: String,
    file: String,
    overrides: Vec<Override>,
    map: LineMap,
}

impl Applied {
    /// Maps an error found in the edited text back to the file: lines shift
    /// back over inserted lines; an error on an override's line names the override.
    #[must_use]
    pub fn remap(&self, mut e: ScenarioError) -> ScenarioError {
        if e.line == 0 {
            return e;
        }
        let line = e.line;
        let on = |list: &[(usize, usize)]| list.iter().find(|(l, _)| *l == line).map(|p| p.1);
        if let Some(which) = on(&self.map.inserted) {
            let o = &self.overrides[which];
            e.message = format!("{} (from --set {}={})", e.message, o.key, o.value);
            if e.field.is_empty() {
                e.field.clone_from(&o.key);
            }
            e.file.clone_from(&self.file);
            e.line = 0;
            e.column = 0;
            return e;
        }
        if let Some(which) = on(&self.map.replaced) {
            let o = &self.overrides[which];
            e.message = format!("{} (from --set {}={})", e.message, o.key, o.value);
        }
        e.line -= self
            .map
            .inserted
            .iter()
            .filter(|(l, _)| *l < e.line)
            .count();
        e
    }
}

/// What a path leads to in a parsed document.
enum Found {
    /// An existing value with its span.
    Value(std::ops::Range<usize>, ValueKind),
    /// A missing key whose parent table exists: insert after this byte offset
    /// (end of the header line), or `None` for the document root.
    MissingInTable(Option<usize>),
    /// A missing key whose parent is a plain table path that does not exist.
    MissingTable,
}

/// The type of a TOML value, for the type check.
#[derive(Debug, Clone, PartialEq)]
enum ValueKind {
    Str,
    Int,
    Float,
    Bool,
    Datetime,
    /// First element's kind (`None` for an empty array).
    Array(Option<Box<ValueKind>>),
    Table,
}

impl ValueKind {
    fn of(v: &DeValue<'_>) -> ValueKind {
        match v {
            DeValue::String(_) => ValueKind::Str,
            DeValue::Integer(_) => ValueKind::Int,
            DeValue::Float(_) => ValueKind::Float,
            DeValue::Boolean(_) => ValueKind::Bool,
            DeValue::Datetime(_) => ValueKind::Datetime,
            DeValue::Array(a) => ValueKind::Array(
                a.iter()
                    .next()
                    .map(|x| Box::new(ValueKind::of(x.get_ref()))),
            ),
            DeValue::Table(_) => ValueKind::Table,
        }
    }

    fn name(&self) -> String {
        match self {
            ValueKind::Str => "a string".into(),
            ValueKind::Int => "an integer".into(),
            ValueKind::Float => "a number".into(),
            ValueKind::Bool => "a boolean (true/false)".into(),
            ValueKind::Datetime => "a date-time".into(),
            ValueKind::Array(None) => "an array".into(),
            ValueKind::Array(Some(k)) => format!("an array of {}", k.plural()),
            ValueKind::Table => "a table".into(),
        }
    }

    fn plural(&self) -> String {
        match self {
            ValueKind::Str => "strings".into(),
            ValueKind::Int => "integers".into(),
            ValueKind::Float => "numbers".into(),
            ValueKind::Bool => "booleans".into(),
            ValueKind::Datetime => "date-times".into(),
            ValueKind::Array(None) => "arrays".into(),
            ValueKind::Array(Some(k)) => format!("arrays of {}", k.plural()),
            ValueKind::Table => "tables".into(),
        }
    }

    /// Whether a `new` value may replace `self`; `Some(broadcast)` when it may.
    fn accepts(&self, new: &ValueKind) -> Option<bool> {
        match (self, new) {
            (ValueKind::Float, ValueKind::Int | ValueKind::Float) => Some(false),
            (ValueKind::Array(_), ValueKind::Array(None))
            | (ValueKind::Array(None), ValueKind::Array(_)) => Some(false),
            (ValueKind::Array(Some(a)), ValueKind::Array(Some(b))) => {
                a.accepts(b).filter(|bc| !bc).map(|_| false)
            }
            (ValueKind::Array(Some(a)), ValueKind::Int | ValueKind::Float)
                if matches!(**a, ValueKind::Float | ValueKind::Int) =>
            {
                a.accepts(new).map(|_| true)
            }
            (ValueKind::Table, _) => None,
            (a, b) if a == b => Some(false),
            _ => None,
        }
    }
}

fn find(root: &Spanned<DeTable<'_>>, src: &str, path: &[Seg]) -> Result<Found, String> {
    let mut table: &DeTable<'_> = root.get_ref();
    let mut table_span: Option<std::ops::Range<usize>> = None;
    let mut i = 0;
    while i < path.len() {
        let Seg::Key(name) = &path[i] else {
            return Err("an index must follow a name".into());
        };
        let Some(mut v) = table.get(name.as_str()) else {
            if i + 1 == path.len() {
                return Ok(Found::MissingInTable(header_end(src, table_span)?));
            }
            if path[i..].iter().all(|s| matches!(s, Seg::Key(_))) && table_span.is_none() {
                return Ok(Found::MissingTable);
            }
            return Err(format!("no `{name}` here, so its keys cannot be set"));
        };
        i += 1;
        while let Some(Seg::Index(k)) = path.get(i) {
            let DeValue::Array(a) = v.get_ref() else {
                return Err(format!("`{name}` is not an array"));
            };
            let n = a.len();
            v = a.get(*k).ok_or_else(|| {
                format!(
                    "index {k} out of range: `{name}` has {n} entries (indices 0..{})",
                    n.saturating_sub(1)
                )
            })?;
            i += 1;
        }
        if i == path.len() {
            return Ok(Found::Value(v.span(), ValueKind::of(v.get_ref())));
        }
        let DeValue::Table(t) = v.get_ref() else {
            return Err(format!(
                "`{name}` is {}, not a table",
                ValueKind::of(v.get_ref()).name()
            ));
        };
        table = t;
        table_span = Some(v.span());
    }
    Err("empty key".into())
}

/// End of the header line (`[a.b]` or `[[a]]`) of a table whose span is `span`
/// (a table's span is its header); `None` for the document root. Inline
/// tables and tables implied by a dotted header have no line to add to.
fn header_end(src: &str, span: Option<std::ops::Range<usize>>) -> Result<Option<usize>, String> {
    let Some(span) = span else {
        return Ok(None);
    };
    if !src.get(span.start..).is_some_and(|s| s.starts_with('[')) {
        return Err(
            "its table has no header of its own (inline or implied by a dotted header); edit the file to add a key to it"
                .into(),
        );
    }
    Ok(Some(
        src[span.start..]
            .find('\n')
            .map_or(src.len(), |p| span.start + p),
    ))
}

/// Applies overrides in order to `src` (named `file` in errors).
///
/// # Errors
/// A [`ScenarioError`] naming the key: the document does not parse, the key
/// runs through a non-table or past an array's end, or the value's type does
/// not match the file's value (then at the value's line and column).
pub fn apply(src: &str, file: &str, overrides: &[Override]) -> Result<Applied, ScenarioError> {
    let mut text = src.to_owned();
    let mut map = LineMap::default();
    for (which, o) in overrides.iter().enumerate() {
        let err = |line: usize, column: usize, message: String| ScenarioError {
            file: file.to_owned(),
            line,
            column,
            field: o.key.clone(),
            message: format!("--set {}={}: {message}", o.key, o.value),
        };
        let new_kind = ValueKind::of(
            DeValue::parse(&o.toml_text())
                .map_err(|e| err(0, 0, format!("not a TOML value: {}", e.message())))?
                .get_ref(),
        );
        let found = {
            let root = DeTable::parse(&text).map_err(|e| {
                let (line, column) = e.span().map_or((0, 0), |s| line_col(&text, s.start));
                err(
                    line,
                    column,
                    format!("the file does not parse: {}", e.message().trim()),
                )
            })?;
            find(&root, &text, &o.path).map_err(|m| err(0, 0, m))?
        };
        match found {
            Found::Value(span, old) => {
                let (line, column) = line_col(&text, span.start);
                let file_line = line - map.inserted.iter().filter(|(l, _)| *l < line).count();
                let broadcast = old.accepts(&new_kind).ok_or_else(|| {
                    let message = if old == ValueKind::Table {
                        format!("`{}` is a table: set its keys ({}.KEY=VALUE)", o.key, o.key)
                    } else {
                        format!(
                            "expected {} like the file's value, got {}",
                            old.name(),
                            new_kind.name()
                        )
                    };
                    err(file_line, column, message)
                })?;
                let mut value = o.toml_text();
                if broadcast {
                    let n = match DeValue::parse(&text[span.clone()]).map(Spanned::into_inner) {
                        Ok(DeValue::Array(a)) => a.len(),
                        _ => 1,
                    };
                    value = format!("[{}]", vec![value; n].join(", "));
                }
                let lost = text[span.clone()].matches('\n').count();
                value.push_str(&"\n".repeat(lost));
                text.replace_range(span, &value);
                map.replaced.push((line, which));
            }
            Found::MissingInTable(at) => {
                let Some(Seg::Key(name)) = o.path.last() else {
                    return Err(err(0, 0, "a missing array element cannot be added".into()));
                };
                let line_text = format!("{name} = {}\n", o.toml_text());
                let (pos, line) = match at {
                    None => {
                        // Before the first table header (or at the end when there is none).
                        let pos = first_header(&text).unwrap_or(text.len());
                        (pos, line_col(&text, pos).0)
                    }
                    Some(end) => (end + 1, line_col(&text, end).0 + 1),
                };
                if pos > text.len() {
                    text.push('\n');
                }
                text.insert_str(pos.min(text.len()), &line_text);
                map.insert_line(line, which);
            }
            Found::MissingTable => {
                let (tables, last) = o.path.split_at(o.path.len() - 1);
                let names: Vec<&str> = tables
                    .iter()
                    .filter_map(|s| {
                        if let Seg::Key(k) = s {
                            Some(k.as_str())
                        } else {
                            None
                        }
                    })
                    .collect();
                let Seg::Key(name) = &last[0] else {
                    return Err(err(0, 0, "a missing array element cannot be added".into()));
                };
                if !text.ends_with('\n') {
                    text.push('\n');
                }
                let first = text.matches('\n').count() + 1;
                text.push_str(&format!(
                    "[{}]\n{name} = {}\n",
                    names.join("."),
                    o.toml_text()
                ));
                map.insert_line(first, which);
                map.insert_line(first + 1, which);
            }
        }
    }
    Ok(Applied {
        text,
        file: file.to_owned(),
        overrides: overrides.to_vec(),
        map,
    })
}

/// Byte offset of the first line that starts a table header, if any.
fn first_header(text: &str) -> Option<usize> {
    let mut pos = 0;
    for line in text.split_inclusive('\n') {
        if line.trim_start().starts_with('[') {
            return Some(pos);
        }
        pos += line.len();
    }
    None
}

/// Applies `overrides` to `src` and parses the result with `parse` (a
/// scenario kind's `from_toml_str`), mapping its errors back to the file.
///
/// # Errors
/// The override's or the validator's [`ScenarioError`].
pub fn parse_with<T>(
    src: &str,
    file: &str,
    overrides: &[Override],
    parse: impl FnOnce(&str, &str) -> Result<T, ScenarioError>,
) -> Result<T, ScenarioError> {
    if overrides.is_empty() {
        return parse(src, file);
    }
    let applied = apply(src, file, overrides)?;
    parse(&applied.text, file).map_err(|e| applied.remap(e))
}

/// Reads a scenario file, applies `overrides` and parses it with `parse`.
///
/// # Errors
/// As [`parse_with`]; an unreadable file has line 0.
pub fn from_file_with<T>(
    path: &std::path::Path,
    overrides: &[Override],
    parse: impl FnOnce(&str, &str) -> Result<T, ScenarioError>,
) -> Result<T, ScenarioError> {
    let (src, file) = super::read_scenario_file(path)?;
    parse_with(&src, &file, overrides, parse)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{PAPER_NAME, PAPER_TOML, Scenario};

    fn ov(s: &str) -> Override {
        Override::parse(s).unwrap()
    }

    fn paper_with(specs: &[&str]) -> Result<Scenario, ScenarioError> {
        let o: Vec<Override> = specs.iter().map(|s| ov(s)).collect();
        parse_with(PAPER_TOML, PAPER_NAME, &o, Scenario::from_toml_str)
    }

    #[test]
    fn key_syntax() {
        assert_eq!(
            ov("attack[0].kappa[1]=2").path,
            vec![
                Seg::Key("attack".into()),
                Seg::Index(0),
                Seg::Key("kappa".into()),
                Seg::Index(1)
            ]
        );
        for bad in ["gains.q", "=1", "gains..q=1", "a[x]=1", "a[1=1", "gains.q="] {
            assert!(Override::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn existing_values_change_and_keep_line_numbers() {
        let base = Scenario::paper();
        let s = paper_with(&["gains.q=2", "attack[0].kappa=0.1", "leader[1].x0=[1,2]"]).unwrap();
        assert!(s.followers.iter().all(|f| f.q_gain == 2.0));
        assert_ne!(base.followers[0].q_gain, 2.0);
        let crate::scenario::AttackParams::Exponential { kappa, .. } = &s.attacks[0].signal else {
            panic!("the paper's first attack is exponential");
        };
        assert_eq!(kappa, &[0.1, 0.1]);
        assert_eq!(s.leaders[1].x0.as_slice(), &[1.0, 2.0]);
        let applied = apply(PAPER_TOML, PAPER_NAME, &[ov("gains.q=2")]).unwrap();
        assert_eq!(applied.text.lines().count(), PAPER_TOML.lines().count());
    }

    #[test]
    fn wrong_type_names_key_and_line() {
        let e = paper_with(&["gains.q=\"big\""]).unwrap_err();
        assert_eq!(e.field, "gains.q");
        assert_eq!(e.line, 99, "{e}");
        assert!(e.message.contains("expected a number"), "{e}");
        let e = paper_with(&["attack[0].kappa=[[1]]"]).unwrap_err();
        assert_eq!(e.field, "attack[0].kappa");
        let e = paper_with(&["attack[99].kappa=1"]).unwrap_err();
        assert!(e.message.contains("out of range"), "{e}");
        let e = paper_with(&["gains=1"]).unwrap_err();
        assert!(e.message.contains("table"), "{e}");
    }

    #[test]
    fn absent_keys_go_through_the_schema() {
        // A known but absent key is added to its table.
        let s = paper_with(&["integrator.max_step=0.25"]).unwrap();
        assert_eq!(s.integrator.max_step, Some(0.25));
        // A missing plain table is created at the end of the file.
        let no_gains: String = PAPER_TOML
            .lines()
            .filter(|l| {
                !["[gains]", "q = ", "alpha = ", "c = ", "beta_min = "]
                    .iter()
                    .any(|p| l.starts_with(p))
            })
            .map(|l| format!("{l}\n"))
            .collect();
        let o = [ov("gains.q=3")];
        let s = parse_with(&no_gains, "x.toml", &o, Scenario::from_toml_str).unwrap();
        assert!(s.followers.iter().all(|f| f.q_gain == 3.0));
        // An unknown key is the validator's error, attributed to the override.
        let e = paper_with(&["gains.qq=1"]).unwrap_err();
        assert!(e.message.contains("--set gains.qq=1"), "{e}");
        assert_eq!(e.line, 0, "{e}");
        // Errors after an inserted line keep the file's line numbers.
        let s = paper_with(&["follower[0].q_gain=1.5"]).unwrap();
        assert_eq!(s.followers[0].q_gain, 1.5);
        assert_eq!(s.followers[1].q_gain, 1.0);
        let o = [
            ov("follower[0].q_gain=1.5"),
            ov("attack[0].kappa=[\"x\", \"y\"]"),
        ];
        let e = parse_with(PAPER_TOML, PAPER_NAME, &o, Scenario::from_toml_str).unwrap_err();
        assert_eq!(e.field, "attack[0].kappa", "{e}");
        assert_eq!(e.line, 122, "{e}");
        // A validator error on a replaced value, after an inserted line: the file's line.
        let o = [ov("follower[0].q_gain=1.5"), ov("gains.alpha=-1")];
        let e = parse_with(PAPER_TOML, PAPER_NAME, &o, Scenario::from_toml_str).unwrap_err();
        assert_eq!(e.line, 100, "{e}");
        assert!(e.message.contains("(from --set gains.alpha=-1)"), "{e}");
    }

    #[test]
    fn strings_need_no_quotes() {
        let s = paper_with(&["simulation.protocol=standard"]).unwrap();
        assert_eq!(s.simulation.protocol, crate::scenario::Protocol::Standard);
        assert!(paper_with(&["simulation.protocol=nonsense"]).is_err());
    }
}
