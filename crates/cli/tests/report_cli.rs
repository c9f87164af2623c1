//! `paboc report DIR`: one self-contained HTML page per output directory,
//! checked structurally and, where Debian's `chromium` is installed (CI
//! installs it, see .ci/run), rendered headless: a non-empty PNG screenshot,
//! the summary table in the rendered DOM, no uncaught script error.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::paboc;

fn tmp(name: &str) -> PathBuf {
    common::tmp("paboc-report-test", name)
}

fn ok(c: &mut Command) -> String {
    let o = c.output().expect("runs");
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn svg_count(dir: &Path) -> usize {
    std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(Result::ok)
                .filter(|e| e.path().extension().is_some_and(|x| x == "svg"))
                .count()
        })
        .unwrap_or(0)
}

/// The structure of a compare directory's page: every SVG of the directory
/// and its two runs inline, the summary table with both runs, units and
/// named phases, the provenance, the check report and the escaped scenario;
/// nothing loaded from elsewhere.
fn check_structure(dir: &Path, html: &str) {
    let figures =
        svg_count(dir) + svg_count(&dir.join("standard")) + svg_count(&dir.join("proposed"));
    assert!(figures >= 10, "{figures} figures");
    assert_eq!(html.matches("<figure").count(), figures);
    assert_eq!(html.matches("<svg").count(), figures);
    assert!(html.contains("<table id=\"summary\">"));
    assert!(
        html.contains("<th>standard</th><th>proposed</th>"),
        "run columns"
    );
    assert!(html.contains("phases: whole run.max_dist"));
    assert!(html.contains("<td>status.kind</td><td></td><td>completed</td><td>completed</td>"));
    assert!(html.contains("<table id=\"meta\">") && html.contains("scenario_sha256"));
    assert!(html.contains("id=\"check-verdict\" class=\"ok\""));
    assert!(html.contains("<pre id=\"scenario\">"));
    // The scenario text, escaped (it holds quotes and "<"-free TOML).
    assert!(html.contains("name = &quot;paper&quot;"));
    for external in [
        "<script",
        "<img",
        "<link",
        "src=\"http",
        "href=\"http",
        "@import",
    ] {
        assert!(!html.contains(external), "{external}");
    }
}

#[test]
fn report_of_a_compare_directory_is_self_contained_and_renders() {
    let d = tmp("compare");
    let out = d.join("compare");
    ok(paboc().args(["compare", "--t-end", "9", "--out"]).arg(&out));
    let stdout = ok(paboc().arg("report").arg(&out));
    assert!(stdout.contains("report.html"), "{stdout}");
    let page = out.join("report.html");
    let html = std::fs::read_to_string(&page).expect("report.html");
    check_structure(&out, &html);

    // Bad input: not a directory, or no summary in it: exit 2, no panic.
    let o = paboc()
        .arg("report")
        .arg(d.join("missing"))
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a directory"));
    let empty = d.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = paboc().arg("report").arg(&empty).output().expect("runs");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no summary.json"));

    render_in_chromium(&page, &d);
    let _ = std::fs::remove_dir_all(&d);
}

/// A microgrid directory (one controller) gets a page too, without a check
/// report (that applies to the paper's loop).
#[test]
fn report_of_a_microgrid_directory() {
    let d = tmp("mg");
    ok(paboc()
        .args(["microgrid", "--controller", "proposed", "--out"])
        .arg(&d));
    ok(paboc()
        .arg("report")
        .arg(&d)
        .arg("--out")
        .arg(d.join("page.html")));
    let html = std::fs::read_to_string(d.join("page.html")).expect("page");
    assert_eq!(html.matches("<svg").count(), svg_count(&d));
    assert!(html.contains("microgrid_attack_compensation.svg"));
    assert!(html.contains("final_bus_voltages (DG 4)"));
    assert!(html.contains("<td>final_sharing_error</td><td>1</td>"));
    assert!(html.contains("Microgrid scenario"));
    let _ = std::fs::remove_dir_all(&d);
}

fn chromium() -> Option<PathBuf> {
    ["chromium", "chromium-browser"].iter().find_map(|name| {
        let o = Command::new("sh")
            .args(["-c", &format!("command -v {name}")])
            .output()
            .ok()?;
        let p = String::from_utf8_lossy(&o.stdout).trim().to_owned();
        (o.status.success() && !p.is_empty()).then(|| PathBuf::from(p))
    })
}

fn headless(bin: &Path, profile: &Path) -> Command {
    let mut c = Command::new(bin);
    c.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--no-first-run",
        "--hide-scrollbars",
        "--window-size=1280,4000",
    ])
    .arg(format!("--user-data-dir={}", profile.display()));
    c
}

fn render_in_chromium(page: &Path, scratch: &Path) {
    let Some(bin) = chromium() else {
        eprintln!(
            "SKIPPED: chromium not installed (CI installs it: .ci/run); structure checked only"
        );
        return;
    };
    // Control: the console check sees a script error when there is one.
    let bad = scratch.join("bad.html");
    std::fs::write(
        &bad,
        "<html><body><script>throw new Error('boom')</script></body></html>",
    )
    .expect("write");
    let o = headless(&bin, &scratch.join("profile-0"))
        .arg(format!(
            "--screenshot={}",
            scratch.join("bad.png").display()
        ))
        .args(["--enable-logging=stderr", "--v=0"])
        .arg(format!("file://{}", bad.display()))
        .output()
        .expect("chromium runs");
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("Uncaught Error: boom"),
        "the console check cannot see errors: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let url = format!("file://{}", page.display());
    let shot = scratch.join("shot.png");
    let o = headless(&bin, &scratch.join("profile-1"))
        .arg(format!("--screenshot={}", shot.display()))
        .args(["--enable-logging=stderr", "--v=0"])
        .arg(&url)
        .output()
        .expect("chromium runs");
    let log = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "chromium --screenshot failed: {log}");
    assert!(!log.contains("Uncaught"), "console error: {log}");
    let png = std::fs::read(&shot).expect("screenshot written");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert!(png.len() > 10_000, "screenshot of {} bytes", png.len());
    let o = headless(&bin, &scratch.join("profile-2"))
        .arg("--dump-dom")
        .arg(&url)
        .output()
        .expect("chromium runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let dom = String::from_utf8_lossy(&o.stdout);
    assert!(dom.contains("<table id=\"summary\">"), "{:.400}", dom);
    assert!(dom.contains("phases: whole run.max_dist"));
    assert!(dom.matches("<svg").count() >= 10);
}
