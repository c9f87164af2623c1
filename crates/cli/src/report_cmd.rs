//! `paboc report DIR`: one self-contained HTML file for a run, compare or
//! microgrid output directory.
//!
//! The page holds, with nothing loaded from elsewhere (no scripts, no
//! external style sheets, no `<img src>`): the summary table (one column per
//! run: status, integrator, steps, phases, final values, with units), the
//! `meta` block (paboc version, scenario path and SHA-256, command line),
//! every figure of the directory inline as SVG, the check report of the
//! scenario (`paboc check`, for paper scenarios) and the scenario text.
//!
//! A directory is read as: a run (`summary.json` in it), or a comparison
//! (`summary.json` in its subdirectories, e.g. `standard/` and `proposed/`,
//! and figures at the top). The scenario is the directory's `scenario.toml`
//! (a run writes one), else the first subdirectory's.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result, bail};
use paboc_sim::check::assumption_report;
use paboc_sim::scenario::Scenario;

/// The report file name written into the directory by default.
pub const REPORT_FILE: &str = "report.html";

/// One run's summary and where it came from.
struct RunEntry {
    /// Column heading: the subdirectory (or the directory) name.
    label: String,
    summary: serde_json::Value,
}

/// Escapes text for HTML element content and attribute values.
fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

fn read_json(path: &Path) -> Result<serde_json::Value> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not valid JSON", path.display()))
}

/// The runs of `dir`: itself if it has a summary, else its subdirectories
/// that have one, the baseline first (`standard`, `conventional`), then
/// `proposed`, then any other by name.
fn runs_of(dir: &Path) -> Result<Vec<(PathBuf, RunEntry)>> {
    let top = dir.join("summary.json");
    let name = |p: &Path| {
        p.file_name().map_or_else(
            || p.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        )
    };
    // A compare directory's own summary.json is its manifest (no
    // `integrator` block): its runs are the subdirectories.
    if top.is_file() {
        let summary = read_json(&top)?;
        if summary.get("integrator").is_some() {
            return Ok(vec![(
                dir.to_path_buf(),
                RunEntry {
                    label: name(dir),
                    summary,
                },
            )]);
        }
    }
    let mut subs: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("summary.json").is_file())
        .collect();
    let rank = |p: &PathBuf| match name(p).as_str() {
        "standard" | "conventional" => 0,
        "proposed" => 1,
        _ => 2,
    };
    subs.sort_by(|a, b| rank(a).cmp(&rank(b)).then_with(|| a.cmp(b)));
    let mut out = Vec::new();
    for s in subs {
        let summary = read_json(&s.join("summary.json"))?;
        out.push((
            s.clone(),
            RunEntry {
                label: name(&s),
                summary,
            },
        ));
    }
    if out.is_empty() {
        bail!(
            "{}: no summary.json in it or in its subdirectories (not a run, compare or microgrid directory)",
            dir.display()
        );
    }
    Ok(out)
}

/// A JSON value as table text: numbers in shortest form, arrays joined.
fn cell(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Null => "—".to_owned(),
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Number(n) => n.as_f64().map_or_else(|| n.to_string(), fmt_num),
        serde_json::Value::Array(a) => a.iter().map(cell).collect::<Vec<_>>().join(", "),
        other => other.to_string(),
    }
}

fn fmt_num(x: f64) -> String {
    if x == x.trunc() && x.abs() < 1e15 {
        format!("{x}")
    } else if x.abs() >= 1e-3 && x.abs() < 1e5 {
        format!("{x:.6}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_owned()
    } else {
        format!("{x:.4e}")
    }
}

/// Flattens a summary into (key, value) rows, leaving out `meta` and
/// `units` (shown apart). Arrays of objects with a `name` are keyed by it;
/// `{"followers"/"dgs": [...], "values": [...]}` objects become one row per
/// agent.
fn flatten(prefix: &str, v: &serde_json::Value, out: &mut Vec<(String, String)>) {
    let key = |k: &str| {
        if prefix.is_empty() {
            k.to_owned()
        } else {
            format!("{prefix}.{k}")
        }
    };
    match v {
        serde_json::Value::Object(m) => {
            let agents = m
                .iter()
                .find(|(k, _)| *k == "followers" || *k == "dgs")
                .and_then(|(k, a)| a.as_array().map(|a| (k, a)));
            if let (Some((word, labels)), Some(values)) =
                (agents, m.get("values").and_then(|v| v.as_array()))
            {
                let word = if word == "dgs" { "DG" } else { "follower" };
                for (l, x) in labels.iter().zip(values) {
                    out.push((format!("{prefix} ({word} {})", cell(l)), cell(x)));
                }
                return;
            }
            for (k, x) in m {
                if prefix.is_empty() && (k == "meta" || k == "units") {
                    continue;
                }
                flatten(&key(k), x, out);
            }
        }
        serde_json::Value::Array(a)
            if a.iter().all(serde_json::Value::is_object) && !a.is_empty() =>
        {
            for (i, x) in a.iter().enumerate() {
                let name = x
                    .get("name")
                    .and_then(|n| n.as_str())
                    .map_or_else(|| format!("{prefix}[{i}]"), |n| format!("{prefix}: {n}"));
                if let serde_json::Value::Object(m) = x {
                    for (k, y) in m {
                        if k != "name" {
                            flatten(&format!("{name}.{k}"), y, out);
                        }
                    }
                }
            }
        }
        other => out.push((prefix.to_owned(), cell(other))),
    }
}

/// The unit of a flattened key from the summary's `units.quantities`.
fn unit_of(units: &serde_json::Value, key: &str) -> Option<String> {
    let q = units.get("quantities")?.as_object()?;
    // "phases: whole run.max_dist" → "phases.max_dist"; "final_dist (follower 1)" → "final_dist.values".
    let base = key.split(" (").next().unwrap_or(key);
    let generic = match base.split_once(": ") {
        Some((head, rest)) => match rest.rsplit_once('.') {
            Some((_, field)) => format!("{head}.{field}"),
            None => head.to_owned(),
        },
        None => base.to_owned(),
    };
    for k in [
        generic.clone(),
        format!("{generic}.values"),
        base.to_owned(),
    ] {
        if let Some(u) = q.get(&k).and_then(|u| u.as_str()) {
            return Some(u.to_owned());
        }
    }
    None
}

fn summary_table(runs: &[(PathBuf, RunEntry)]) -> String {
    let mut keys: Vec<String> = Vec::new();
    let mut cols: Vec<std::collections::HashMap<String, String>> = Vec::new();
    for (_, r) in runs {
        let mut rows = Vec::new();
        flatten("", &r.summary, &mut rows);
        for (k, _) in &rows {
            if !keys.contains(k) {
                keys.push(k.clone());
            }
        }
        cols.push(rows.into_iter().collect());
    }
    let units = runs
        .first()
        .and_then(|(_, r)| r.summary.get("units").cloned())
        .unwrap_or_default();
    let mut h = String::from("<table id=\"summary\">\n<thead><tr><th>quantity</th><th>unit</th>");
    for (_, r) in runs {
        let _ = write!(h, "<th>{}</th>", esc(&r.label));
    }
    h.push_str("</tr></thead>\n<tbody>\n");
    for k in &keys {
        let u = unit_of(&units, k).unwrap_or_default();
        let _ = write!(h, "<tr><td>{}</td><td>{}</td>", esc(k), esc(&u));
        for c in &cols {
            let _ = write!(h, "<td>{}</td>", esc(c.get(k).map_or("", String::as_str)));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody>\n</table>\n");
    h
}

fn meta_table(runs: &[(PathBuf, RunEntry)]) -> String {
    let mut h = String::from("<table id=\"meta\">\n<tbody>\n");
    let Some(meta) = runs.iter().find_map(|(_, r)| r.summary.get("meta")) else {
        return "<p>No <code>meta</code> block in the summaries (written by an older paboc).</p>\n"
            .to_owned();
    };
    let mut rows = Vec::new();
    flatten("", meta, &mut rows);
    for (k, v) in rows {
        let _ = writeln!(
            h,
            "<tr><th>{}</th><td><code>{}</code></td></tr>",
            esc(&k),
            esc(&v)
        );
    }
    h.push_str("</tbody>\n</table>\n");
    h
}

/// The SVG files directly in `dir`, sorted.
fn svgs_in(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "svg"))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// An SVG file as an inline element: the XML declaration and doctype
/// dropped, sized to the page width.
fn inline_svg(path: &Path) -> Result<String> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let Some(start) = text.find("<svg") else {
        bail!("{}: no <svg> element", path.display());
    };
    Ok(text[start..].to_owned())
}

fn figures_section(dir: &Path, runs: &[(PathBuf, RunEntry)]) -> Result<String> {
    let mut dirs = vec![(String::new(), dir.to_path_buf())];
    for (p, r) in runs {
        if p != dir {
            dirs.push((r.label.clone(), p.clone()));
        }
    }
    let mut h = String::new();
    let mut count = 0;
    for (label, d) in dirs {
        let files = svgs_in(&d);
        if files.is_empty() {
            continue;
        }
        if !label.is_empty() {
            let _ = writeln!(h, "<h3>{}</h3>", esc(&label));
        }
        for f in files {
            let stem = f
                .file_stem()
                .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
            let _ = writeln!(
                h,
                "<figure id=\"fig-{0}{1}\">\n{2}\n<figcaption>{3}{4}.svg</figcaption>\n</figure>",
                esc(&label),
                esc(&stem),
                inline_svg(&f)?,
                if label.is_empty() {
                    String::new()
                } else {
                    format!("{}/", esc(&label))
                },
                esc(&stem)
            );
            count += 1;
        }
    }
    if count == 0 {
        h.push_str(
            "<p>No figures in this directory (run without <code>--no-figures</code>).</p>\n",
        );
    }
    Ok(h)
}

/// The scenario text: `dir/scenario.toml`, else the first run's.
fn scenario_text(dir: &Path, runs: &[(PathBuf, RunEntry)]) -> Option<(PathBuf, String)> {
    std::iter::once(dir.to_path_buf())
        .chain(runs.iter().map(|(p, _)| p.clone()))
        .map(|d| d.join("scenario.toml"))
        .find(|p| p.is_file())
        .and_then(|p| std::fs::read_to_string(&p).ok().map(|t| (p, t)))
}

fn check_section(text: Option<&(PathBuf, String)>) -> String {
    let Some((path, src)) = text else {
        return "<p>No scenario.toml in the directory: no check report.</p>\n".to_owned();
    };
    if src
        .lines()
        .any(|l| l.trim_start().starts_with("kind") && l.contains("\"microgrid\""))
    {
        return "<p>Microgrid scenario: <code>paboc check</code> applies to the paper's closed loop only.</p>\n"
            .to_owned();
    }
    let s = match Scenario::from_toml_str(src, &path.display().to_string()) {
        Ok(s) => s,
        Err(e) => {
            return format!(
                "<p class=\"fail\">The scenario does not parse: {}</p>\n",
                esc(&e.to_string())
            );
        }
    };
    let report = assumption_report(&s);
    let mut h = format!(
        "<p id=\"check-verdict\" class=\"{}\">{}</p>\n<table id=\"check\">\n<thead><tr><th>check</th><th>agent</th><th>holds</th><th>detail</th></tr></thead>\n<tbody>\n",
        if report.holds() { "ok" } else { "fail" },
        if report.holds() {
            "Every assumption holds."
        } else {
            "Some assumption fails (see below)."
        }
    );
    for c in &report.items {
        let _ = writeln!(
            h,
            "<tr class=\"{}\"><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            if c.holds { "ok" } else { "fail" },
            esc(&c.name),
            c.agent.map_or_else(String::new, |a| a.to_string()),
            if c.holds { "yes" } else { "no" },
            esc(&c.detail)
        );
    }
    h.push_str("</tbody>\n</table>\n");
    h
}

const STYLE: &str = "body{font-family:'DejaVu Sans',sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}\
table{border-collapse:collapse;margin:1em 0;font-size:0.9em}\
td,th{border:1px solid #bbb;padding:0.25em 0.5em;text-align:left;vertical-align:top}\
thead th{background:#eee}\
figure{margin:1.5em 0}figure svg{max-width:100%;height:auto}\
figcaption{font-size:0.85em;color:#555}\
pre{background:#f6f6f6;padding:1em;overflow-x:auto;font-size:0.85em}\
.fail{color:#b00}.ok{color:#060}";

/// Builds the report page of `dir`.
///
/// # Errors
/// `dir` holds no summary, a summary or figure that cannot be read.
pub fn report_html(dir: &Path) -> Result<String> {
    let runs = runs_of(dir)?;
    let scenario = scenario_text(dir, &runs);
    let title = format!("paboc report: {}", dir.display());
    let mut h = String::new();
    let _ = writeln!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>",
        esc(&title)
    );
    let _ = writeln!(h, "<h1>{}</h1>", esc(&title));
    h.push_str("<h2 id=\"summary-heading\">Summary</h2>\n");
    h.push_str(&summary_table(&runs));
    h.push_str("<h2>Provenance</h2>\n");
    h.push_str(&meta_table(&runs));
    h.push_str("<h2>Figures</h2>\n");
    h.push_str(&figures_section(dir, &runs)?);
    h.push_str("<h2>Check report</h2>\n");
    h.push_str(&check_section(scenario.as_ref()));
    h.push_str("<h2>Scenario</h2>\n");
    match &scenario {
        Some((p, t)) => {
            let _ = writeln!(
                h,
                "<p><code>{}</code></p>\n<pre id=\"scenario\">{}</pre>",
                esc(&p.display().to_string()),
                esc(t)
            );
        }
        None => h.push_str("<p>No scenario.toml in the directory.</p>\n"),
    }
    h.push_str("</body>\n</html>\n");
    Ok(h)
}

/// `paboc report DIR [--out FILE]`: writes the page (default
/// `DIR/report.html`) and returns its path.
///
/// # Errors
/// As [`report_html`], and a file that cannot be written.
pub fn report_cmd(dir: &Path, out: Option<&Path>) -> Result<PathBuf> {
    if !dir.is_dir() {
        bail!("{}: not a directory", dir.display());
    }
    let html = report_html(dir)?;
    let path = out.map_or_else(|| dir.join(REPORT_FILE), Path::to_path_buf);
    paboc_sim::record::atomic_write(&path, html.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escaping_and_flattening() {
        assert_eq!(esc("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
        let v = serde_json::json!({
            "status": {"kind": "completed"},
            "phases": [{"name": "whole run", "t0": 0.0, "max_dist": 0.25}],
            "final_dist": {"followers": [1, 2], "values": [0.5, null]},
            "meta": {"seed": null},
        });
        let mut rows = Vec::new();
        flatten("", &v, &mut rows);
        let keys: Vec<&str> = rows.iter().map(|(k, _)| k.as_str()).collect();
        assert!(keys.contains(&"status.kind"));
        assert!(keys.contains(&"phases: whole run.max_dist"));
        assert!(keys.contains(&"final_dist (follower 2)"));
        assert!(!keys.iter().any(|k| k.starts_with("meta")));
        let units = serde_json::json!({"quantities": {"phases.max_dist": "1", "final_dist.values": "1", "t_end": "s"}});
        assert_eq!(
            unit_of(&units, "phases: whole run.max_dist").as_deref(),
            Some("1")
        );
        assert_eq!(
            unit_of(&units, "final_dist (follower 2)").as_deref(),
            Some("1")
        );
        assert_eq!(unit_of(&units, "t_end").as_deref(), Some("s"));
    }
}
