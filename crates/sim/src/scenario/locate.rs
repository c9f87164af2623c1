//! The field path at a byte offset of a TOML scenario, for messages of the
//! TOML parser, which give a position but no path (`leader[2].x0`,
//! `gains.q`, `follower[3]`). Arrays of tables are numbered from 1 in the
//! order they appear, as in the validator's messages.

use std::collections::HashMap;

/// The text of `line` before any `#` comment outside a string.
fn strip_comment(line: &str) -> &str {
    let mut quote: Option<char> = None;
    for (i, c) in line.char_indices() {
        match (quote, c) {
            (None, '#') => return &line[..i],
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            _ => {}
        }
    }
    line
}

/// The bare or quoted key at the start of `line` if it is `key = ...`.
fn key_of(line: &str) -> Option<String> {
    let t = line.trim_start();
    let (k, _) = t.split_once('=')?;
    let k = k.trim();
    let ok = !k.is_empty()
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | '"' | '\''));
    ok.then(|| k.replace(['"', '\''], ""))
}

/// The table path and the key of the `key = value` line enclosing byte
/// `offset` of `src` (`None` when the offset is on a table header or
/// outside any assignment).
pub(crate) fn path_at(src: &str, offset: usize) -> (String, Option<String>) {
    let mut counts: HashMap<String, usize> = HashMap::new();
    let mut table = String::new();
    let mut key: Option<String> = None;
    let mut depth: i64 = 0; // bracket depth of a multi-line value
    let mut pos = 0;
    for raw in src.split_inclusive('\n') {
        if pos > offset {
            break;
        }
        let line = strip_comment(raw);
        let t = line.trim();
        if depth <= 0 {
            depth = 0;
            if let Some(name) = t.strip_prefix("[[").and_then(|r| r.split_once("]]")) {
                let name = name.0.trim().replace(['"', '\''], "");
                let n = counts.entry(name.clone()).or_insert(0);
                *n += 1;
                table = format!("{name}[{n}]");
                key = None;
            } else if let Some(name) = t.strip_prefix('[').and_then(|r| r.split_once(']')) {
                table = name.0.trim().replace(['"', '\''], "");
                key = None;
            } else if let Some(k) = key_of(line) {
                key = Some(k);
            } else if !t.is_empty() {
                key = None;
            }
        }
        // Brackets of the value (outside strings), for values over several lines.
        let value = if depth == 0 {
            line.split_once('=').map_or("", |(_, v)| v)
        } else {
            line
        };
        let mut quote: Option<char> = None;
        for c in value.chars() {
            match (quote, c) {
                (None, '"' | '\'') => quote = Some(c),
                (Some(q), c) if c == q => quote = None,
                (None, '[' | '{') => depth += 1,
                (None, ']' | '}') => depth -= 1,
                _ => {}
            }
        }
        pos += raw.len();
    }
    (table, key)
}

/// The dotted field path at `offset` (`leader[2].x0`); `name`, when given
/// (from a "missing field `name`" message), is appended to the table path.
/// Never empty: the top level is `<top level>`.
pub(crate) fn field_at(src: &str, offset: usize, name: Option<&str>) -> String {
    let (table, key) = path_at(src, offset);
    let leaf = name.map(str::to_owned).or(key);
    let path = match (table.is_empty(), leaf) {
        (true, None) => String::new(),
        (true, Some(k)) => k,
        (false, None) => table,
        (false, Some(k)) => format!("{table}.{k}"),
    };
    if path.is_empty() {
        "<top level>".to_owned()
    } else {
        path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_of_keys_tables_and_arrays_of_tables() {
        let src = "version = 1\n[gains]\nq = 1.0 # x\n[[leader]]\nx0 = [1, 2]\n[[leader]]\n\
                   label = 5\nx0 = [\n  1,\n  2,\n]\n[follower_type.a]\nA = 1\n";
        let at = |needle: &str| field_at(src, src.find(needle).unwrap(), None);
        assert_eq!(at("version"), "version");
        assert_eq!(at("1.0"), "gains.q");
        assert_eq!(at("[1, 2]"), "leader[1].x0");
        assert_eq!(at("label"), "leader[2].label");
        assert_eq!(at("  2,"), "leader[2].x0");
        assert_eq!(at("A = 1"), "follower_type.a.A");
        assert_eq!(at("[[leader]]\nlabel"), "leader[2]");
        assert_eq!(field_at(src, 0, None), "version");
        assert_eq!(field_at("", 0, Some("version")), "version");
        assert_eq!(field_at("", 0, None), "<top level>");
        let gains = src.find("[gains]").unwrap() + 1;
        assert_eq!(field_at(src, gains, Some("alpha")), "gains.alpha");
    }
}
