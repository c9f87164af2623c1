//! Every figure kind is written by its command: the files exist, are valid
//! PNG (signature, IHDR size) and SVG (no `<text>`, glyph outlines labelled
//! with their strings), are of non-trivial size, and carry the expected
//! titles and legend entries.

use std::path::{Path, PathBuf};

mod common;
use common::paboc;

fn tmp(name: &str) -> PathBuf {
    common::tmp("paboc-fig-test", name)
}

fn run_ok(args: &[&str], out: &Path) {
    let o = paboc()
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .expect("runs");
    assert_eq!(
        o.status.code(),
        Some(0),
        "paboc {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Width and height of a PNG file, after checking its signature and size.
fn png(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{}", path.display());
    assert_eq!(&b[12..16], b"IHDR");
    let be = |k: usize| u32::from_be_bytes([b[k], b[k + 1], b[k + 2], b[k + 3]]);
    assert!(
        (20_000..250_000).contains(&b.len()),
        "{}: {} bytes",
        path.display(),
        b.len()
    );
    (be(16), be(20))
}

/// The text strings of an SVG written by the figure module.
fn svg_labels(path: &Path) -> Vec<String> {
    let s = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"));
    assert!(
        !s.contains("<text"),
        "{}: text left as <text>",
        path.display()
    );
    assert!(s.len() > 20_000, "{}: {} bytes", path.display(), s.len());
    s.split("aria-label=\"")
        .skip(1)
        .filter_map(|x| x.split('"').next())
        .map(|x| {
            x.replace("&lt;", "<")
                .replace("&gt;", ">")
                .replace("&quot;", "\"")
                .replace("&apos;", "'")
                .replace("&amp;", "&")
        })
        .collect()
}

/// Checks `<stem>.png` and `<stem>.svg`; every `want` is a text of the SVG
/// (or, with a trailing `*`, the start of one); no text has `^{` markup.
fn figure(stem: &Path, want: &[&str]) {
    let mut p = stem.as_os_str().to_owned();
    p.push(".png");
    png(Path::new(&p));
    let mut s = stem.as_os_str().to_owned();
    s.push(".svg");
    let labels = svg_labels(Path::new(&s));
    for w in want {
        let found = match w.strip_suffix('*') {
            Some(prefix) => labels.iter().any(|l| l.starts_with(prefix)),
            None => labels.iter().any(|l| l == w),
        };
        assert!(found, "{}: no text {w:?} in {labels:?}", stem.display());
    }
    for l in &labels {
        assert!(
            !l.contains("^{") && !l.contains("e^s"),
            "{}: markup in {l:?}",
            stem.display()
        );
    }
}

const FOLLOWERS: [&str; 6] = [
    "follower 1",
    "follower 2",
    "follower 3",
    "follower 4",
    "follower 5",
    "follower 6",
];

#[test]
fn compare_writes_the_case_study_figures() {
    let d = tmp("compare");
    run_ok(&["compare"], &d);
    let both: Vec<&str> = FOLLOWERS
        .iter()
        .copied()
        .chain([
            "proposed",
            "standard",
            "attack onset",
            "linear for |y| ≤ 10⁻²",
        ])
        .collect();
    figure(
        &d.join("compare_distance"),
        &[
            &both[..],
            &["distance to hull", "t (s)", "Distance to the hull*"],
        ]
        .concat(),
    );
    figure(
        &d.join("compare_containment_error"),
        &[&both[..], &["‖eˢ_y,i‖"]].concat(),
    );
    for k in ["1", "2"] {
        figure(
            &d.join(format!("compare_containment_error_{k}")),
            &[
                &both[..],
                &[&format!("Containment error, coordinate {k}*") as &str],
            ]
            .concat(),
        );
    }
    figure(
        &d.join("topology"),
        &[
            "positive (cooperative)",
            "negative (antagonistic)",
            "leader",
            "follower in V₁ = {1, 2, 5}",
            "follower in V₂ = {3, 4, 6}",
            "7",
            "9",
            "Communication topology*",
        ],
    );
    for p in ["standard", "proposed"] {
        let dir = d.join(p);
        figure(
            &dir.join("snapshots"),
            &[
                "leader output y_r",
                "its negative −y_r",
                "hull Co{±y_r}",
                "±y_r(t) over the run",
                "t = 0 s",
                "Motion snapshots*",
            ],
        );
        figure(
            &dir.join("containment_error_1"),
            &[
                &FOLLOWERS[..],
                &[&format!("Output containment error, coordinate 1 ({p} protocol)") as &str],
            ]
            .concat(),
        );
        figure(&dir.join("distance"), &FOLLOWERS);
        figure(&dir.join("topology"), &["leader"]);
    }
    let dir = d.join("proposed");
    figure(
        &dir.join("mask_leader"),
        &["x₇,1 true", "x₇,1 masked (sent)", "Privacy mask*"],
    );
    figure(
        &dir.join("mask_follower"),
        &["ζ₂,1 true", "ζ₂,2 masked (sent)"],
    );
    assert!(!d.join("standard/mask_leader.png").exists());
    // Attacks and compensation: one panel per attacked follower (all six).
    let legend = [
        "γᵃ: attack on the actuator",
        "γ̂: compensator's estimate",
        "γᴼᴸ: attack on the observer layer",
        "component 1",
        "component 2",
    ];
    figure(
        &dir.join("attack_compensation"),
        &[
            &FOLLOWERS[..],
            &legend[..],
            &["Attacks and the compensator's estimate*", "attack onset"],
        ]
        .concat(),
    );
    figure(
        &d.join("standard").join("attack_compensation"),
        &[
            &FOLLOWERS[..],
            &["Attacks per attacked follower (standard protocol*"],
        ]
        .concat(),
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn run_writes_topology_and_snapshots_labelled_without_overlap_markup() {
    let d = tmp("run");
    run_ok(&["run", "--protocol", "standard"], &d);
    figure(&d.join("topology"), &["leader"]);
    // At 13 s the followers are far away and the six leader points form a
    // blob: one label names it instead of six overlapping ones.
    figure(&d.join("snapshots"), &["±y_r and their hull", "t = 13 s"]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn microgrid_writes_the_four_panels_and_per_controller_figures() {
    let d = tmp("microgrid");
    run_ok(&["microgrid"], &d);
    figure(
        &d.join("microgrid"),
        &[
            "(a) conventional control: bus voltages",
            "(b) conventional control: inductor currents",
            "(c) proposed control: bus voltages",
            "(d) proposed control: inductor currents",
            "DG 1",
            "DG 4",
            "conventional",
            "proposed",
            "V_ref = 48 V",
            "bus voltage V_i (V)",
            "inductor current I_i (A)",
        ],
    );
    for c in ["conventional", "proposed"] {
        figure(
            &d.join(c).join("microgrid_voltages"),
            &[
                &format!("Bus voltages, {c} secondary control") as &str,
                "V_ref = 48 V",
            ],
        );
        figure(&d.join(c).join("microgrid_currents"), &["DG 2"]);
    }
    assert!(!d.join("microgrid_voltages.png").exists());
    figure(
        &d.join("microgrid_attack_compensation"),
        &[
            "DG 1",
            "DG 4",
            "γᵃ: attack on the actuator",
            "γ̂: compensator's estimate",
            "DC microgrid: the attacks on each DG and the compensator's estimate γ̂*",
        ],
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn eavesdrop_writes_both_estimators_against_the_window() {
    let d = tmp("eavesdrop");
    run_ok(&["eavesdrop"], &d);
    figure(
        &d.join("eavesdrop_error"),
        &[
            "leaders' x_r(0): simple exp(−ST)·h_r(T)",
            "leaders' x_r(0): least-squares fit",
            "followers' ζ_j(T): sent value h_j(T)",
            "observation window T (s)",
            "Windows T < 0.25 s are not drawn*",
        ],
    );
    let _ = std::fs::remove_dir_all(&d);
}
