//! Tests of the figure style and the figure kinds that need no simulation.

use super::*;
use crate::record::figure::style::{Ctx, delta_e, power_label};

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("paboc-fig-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The strings of the SVG's text (kept in `aria-label`s).
fn labels(svg: &str) -> Vec<String> {
    svg.split("aria-label=\"")
        .skip(1)
        .filter_map(|s| s.split('"').next())
        .map(|s| {
            s.replace("&amp;", "&")
                .replace("&lt;", "<")
                .replace("&gt;", ">")
        })
        .collect()
}

#[test]
fn palette_has_twelve_distinguishable_colours() {
    assert!(PALETTE.len() >= 12);
    let mut min = f64::INFINITY;
    for (i, a) in PALETTE.iter().enumerate() {
        for b in &PALETTE[i + 1..] {
            min = min.min(delta_e(*a, *b));
        }
    }
    // CIE76 ΔE ≈ 2.3 is a just-noticeable difference; 20 is clearly
    // distinct for thin lines. Measured minimum: 22.05 (bluish green/green).
    assert!(min >= 20.0, "closest pair ΔE = {min}");
    // The metric itself: black/white are 100 apart, a colour 0 from itself.
    assert!((delta_e(RGBColor(0, 0, 0), RGBColor(255, 255, 255)) - 100.0).abs() < 0.01);
    assert!(delta_e(PALETTE[3], PALETTE[3]) < 1e-12);
    // Cycled beyond 12.
    assert_eq!(colour(12), colour(0));
}

#[test]
fn log_ticks_are_decades_with_superscript_labels() {
    let s = YScale::Log;
    let (bold, light) = s.ticks(-3.2, 3.1).unwrap();
    assert_eq!(bold, vec![-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0]);
    assert!(light.len() >= 6 * 8);
    let names: Vec<String> = bold.iter().map(|v| s.label(*v)).collect();
    assert_eq!(names, ["10⁻³", "10⁻²", "10⁻¹", "1", "10", "10²", "10³"]);
    // Many decades: every other decade, still powers of ten.
    let (bold, _) = s.ticks(-12.0, 2.0).unwrap();
    assert!(bold.len() <= 11 && bold.iter().all(|v| v.fract() == 0.0));
    assert_eq!(power_label(-12.0), "10⁻¹²");
}

#[test]
fn symlog_ticks_are_zero_and_signed_decades() {
    let s = YScale::Symlog { linthresh: 0.01 };
    // Mapping: linear inside ±c, one unit per decade outside.
    assert!((s.forward(0.005) - 0.5).abs() < 1e-12);
    assert!((s.forward(-10.0) + 4.0).abs() < 1e-12);
    for y in [-1e3, -0.3, -1e-3, 0.0, 2e-3, 0.7, 5e2] {
        assert!((s.inverse(s.forward(y)) - y).abs() <= 1e-12 * y.abs().max(1.0));
    }
    let (bold, _) = s.ticks(s.forward(-2e3), s.forward(2e3)).unwrap();
    let names: Vec<String> = bold.iter().map(|v| s.label(*v)).collect();
    assert!(names.contains(&"0".to_owned()));
    assert!(names.contains(&"10⁻²".to_owned()) && names.contains(&"−10³".to_owned()));
    // No label is a rounded in-between value such as 0.09 or 9.9.
    for n in &names {
        let ok = n == "0"
            || n == "1"
            || n == "10"
            || n == "−1"
            || n == "−10"
            || n.trim_start_matches('−').starts_with("10");
        assert!(ok, "label {n} in {names:?}");
    }
}

fn sample_chart<'a>(t: &'a [f64], a: &'a [f64], b: &'a [f64]) -> LineChart<'a> {
    LineChart::new(
        "Distance to the hull (proposed protocol)",
        "t (s)",
        "distance to hull",
    )
    .styled("follower 1", t, a, Stroke::palette(0))
    .styled("follower 2", t, b, Stroke::palette(1).dash(Dash::Dashed))
    .y_scale(YScale::Symlog { linthresh: 0.01 })
    .marker(8.0, "attack onset")
}

#[test]
fn figures_are_deterministic_and_fonts_agree_between_svg_and_png() {
    let dir = tmp("det");
    let t: Vec<f64> = (0..=400).map(|k| f64::from(k) * 0.05).collect();
    let a: Vec<f64> = t.iter().map(|t| (-t).exp() * (3.0 * t).sin()).collect();
    let b: Vec<f64> = t.iter().map(|t| 0.01 * (0.5 * t).exp()).collect();
    let chart = sample_chart(&t, &a, &b);
    let f1 = line_chart(&dir.join("one"), &chart).unwrap();
    let f2 = line_chart(&dir.join("two"), &chart).unwrap();
    let read = |p: &Path| std::fs::read(p).unwrap();
    assert_eq!(read(&f1.svg), read(&f2.svg), "SVG bytes differ");
    assert_eq!(read(&f1.png), read(&f2.png), "PNG bytes differ");
    let svg = String::from_utf8(read(&f1.svg)).unwrap();
    assert!(!svg.contains("<text"), "text must be glyph outlines");
    let l = labels(&svg);
    for want in [
        "Distance to the hull (proposed protocol)",
        "follower 1",
        "follower 2",
        "attack onset",
        "distance to hull",
        "t (s)",
        "10⁻²",
        "linear for |y| ≤ 10⁻²",
    ] {
        assert!(l.iter().any(|x| x == want), "{want} missing in {l:?}");
    }
    // plotters' SVG backend writes font-size = size / 1.24 and its raster
    // renderer takes size as ascent − descent; Ctx corrects both to the
    // em size, so a 20 px em string is text_width wide in both files.
    assert!((Ctx::png().scale - 1.164).abs() < 0.01);
    assert!((Ctx::svg().scale - 1.24).abs() < 1e-12);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn png_text_is_as_wide_as_measured() {
    // Render one string into a PNG buffer and measure its ink.
    register_font().unwrap();
    let (w, h) = (600u32, 80u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.draw_text(
            "follower in V₁ = {1, 2, 5}",
            &Ctx::png().font(20.0).color(&BLACK),
            (10, 20),
        )
        .unwrap();
        root.present().unwrap();
    }
    let mut right = 0;
    for y in 0..h as usize {
        for x in 0..w as usize {
            if buf[(y * w as usize + x) * 3] < 160 {
                right = right.max(x);
            }
        }
    }
    let measured = text_width("follower in V₁ = {1, 2, 5}", 20.0);
    let ink = right as f64 - 10.0;
    assert!(
        (ink - measured).abs() < 0.04 * measured,
        "ink {ink} vs measured {measured}"
    );
}

fn sample_topology() -> Topology {
    let node = |label: &str, leader: bool, group: Option<usize>| TopologyNode {
        label: label.into(),
        leader,
        group,
    };
    let edge = |from, to, weight| TopologyEdge { from, to, weight };
    Topology {
        title: "Communication topology".into(),
        nodes: vec![
            node("1", false, Some(0)),
            node("2", false, Some(1)),
            node("3", false, Some(0)),
            node("4", false, Some(1)),
            node("5", true, None),
        ],
        edges: vec![
            edge(0, 1, -1.0),
            edge(1, 0, -1.0),
            edge(0, 2, 1.0),
            edge(1, 3, 0.5),
            edge(4, 0, 1.0),
            edge(4, 1, -2.0),
        ],
        group_names: ["follower in V₁".into(), "follower in V₂".into()],
        note: "note".into(),
        size: TOPOLOGY_SIZE,
    }
}

#[test]
fn topology_layout_puts_groups_on_two_sides_and_leaders_outside() {
    let t = sample_topology();
    let pos = topology::layout(&t);
    for (k, n) in t.nodes.iter().enumerate() {
        let r = pos[k].0.hypot(pos[k].1);
        if n.leader {
            assert!(r > 1.5, "leader inside: {r}");
        } else {
            assert!((r - 1.0).abs() < 1e-12);
            // Group 0 on the left half, group 1 on the right.
            assert_eq!(pos[k].0 < 0.0, n.group == Some(0), "{k}: {:?}", pos[k]);
        }
    }
    assert_eq!(pos, topology::layout(&t), "deterministic");
    let dir = tmp("topo");
    let f = topology_chart(&dir.join("topology"), &t).unwrap();
    let svg = std::fs::read_to_string(&f.svg).unwrap();
    let l = labels(&svg);
    for want in [
        "positive (cooperative)",
        "negative (antagonistic)",
        "leader",
        "follower in V₁",
        "follower in V₂",
        "+",
        "−",
        "−2",
        "+0.5",
    ] {
        assert!(l.iter().any(|x| x == want), "{want} missing in {l:?}");
    }
    // Negative links are dashed: plotters writes each dash as a polyline.
    assert!(svg.matches("<polyline").count() > 20);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn dot_chart_marks_missing_and_zero_values() {
    let dir = tmp("dots");
    let dot = |v: Option<f64>, filled| Dot {
        value: v,
        shape: MarkerShape::Circle,
        colour: POSITIVE,
        filled,
    };
    let spec = DotChart {
        title: "Envelope".into(),
        x_label: "max dist".into(),
        rows: vec![
            DotRow {
                label: "inside".into(),
                dots: Vec::new(),
                heading: true,
            },
            DotRow {
                label: "case a".into(),
                dots: vec![dot(Some(0.3), true), dot(Some(0.0), false)],
                heading: false,
            },
            DotRow {
                label: "case b".into(),
                dots: vec![dot(None, false), dot(Some(f64::INFINITY), false)],
                heading: false,
            },
        ],
        threshold: Some((1.0, "threshold 1".into())),
        legend: vec![LegendEntry::heading("verdict")],
        note: String::new(),
        size: (1000, 500),
    };
    let f = dot_chart(&dir.join("dots"), &spec).unwrap();
    let l = labels(&std::fs::read_to_string(&f.svg).unwrap());
    for want in [
        "case a",
        "case b",
        "inside",
        "threshold 1",
        "0",
        "no value",
        "∞",
        "10⁻¹",
    ] {
        assert!(l.iter().any(|x| x == want), "{want} missing in {l:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
