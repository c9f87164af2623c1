//! The communication topology: a signed digraph of followers and leaders.
//!
//! Layout (deterministic): followers on a circle, the first group of the
//! bipartition on the left half and the second on the right (each in label
//! order), or all around the circle when there is no bipartition; each
//! leader outside the circle at the circular mean angle of the followers it
//! pins (leaders closer than 0.5 rad are pushed apart). Edges are quadratic
//! curves bending to the right of their direction, so that `i → j` and
//! `j → i` do not overlap; positive edges solid green, negative dashed red,
//! each with an arrowhead and its sign (or weight) at its middle.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::record::figure::legend::{LegendEntry, LegendSide, MarkerShape, frame};
use crate::record::figure::style::{
    Ctx, Dash, INK, LEADER, NEGATIVE, POSITIVE, Stroke, colour, polyline, text_width, tick_label,
    to_msg,
};

/// Default size of a [`Topology`] figure.
pub const TOPOLOGY_SIZE: (u32, u32) = (1150, 800);

/// A node of a [`Topology`].
#[derive(Debug, Clone, PartialEq)]
pub struct TopologyNode {
    /// Label (e.g. `"7"`).
    pub label: String,
    /// A leader (else a follower).
    pub leader: bool,
    /// Bipartition group of a follower: `Some(0)` or `Some(1)`; `None` for
    /// leaders and when there is no bipartition.
    pub group: Option<usize>,
}

/// A directed signed edge of a [`Topology`].
#[derive(Debug, Clone, PartialEq)]
pub struct TopologyEdge {
    /// Sender (index into the nodes).
    pub from: usize,
    /// Receiver.
    pub to: usize,
    /// Signed weight (a_ij or the pinning gain g_ir).
    pub weight: f64,
}

/// A signed digraph to draw (see [`topology_chart`](crate::record::figure::topology_chart)).
#[derive(Debug, Clone, PartialEq)]
pub struct Topology {
    /// Title.
    pub title: String,
    /// Nodes.
    pub nodes: Vec<TopologyNode>,
    /// Edges (follower links and pinning links alike).
    pub edges: Vec<TopologyEdge>,
    /// Legend names of the two groups (e.g. `"follower in V₁"`).
    pub group_names: [String; 2],
    /// Caption.
    pub note: String,
    /// Image size.
    pub size: (u32, u32),
}

fn group_fill(g: Option<usize>) -> RGBColor {
    match g {
        Some(0) => colour(5),
        Some(_) => colour(4),
        None => RGBColor(200, 200, 200),
    }
}

/// Node positions in units of the circle's radius, centred on 0.
pub(crate) fn layout(t: &Topology) -> Vec<(f64, f64)> {
    use std::f64::consts::{FRAC_PI_2, PI, TAU};
    let mut pos = vec![(0.0, 0.0); t.nodes.len()];
    let followers: Vec<usize> = (0..t.nodes.len()).filter(|&k| !t.nodes[k].leader).collect();
    let any_group = followers.iter().any(|&k| t.nodes[k].group.is_some());
    let mut angle = vec![0.0; t.nodes.len()];
    if any_group {
        let left: Vec<usize> = followers
            .iter()
            .copied()
            .filter(|&k| t.nodes[k].group == Some(0))
            .collect();
        let right: Vec<usize> = followers
            .iter()
            .copied()
            .filter(|&k| t.nodes[k].group != Some(0))
            .collect();
        for (side, start) in [(&left, FRAC_PI_2), (&right, 3.0 * FRAC_PI_2)] {
            let n = side.len().max(1) as f64;
            for (j, &k) in side.iter().enumerate() {
                angle[k] = start + PI * (j as f64 + 0.5) / n;
            }
        }
    } else {
        let n = followers.len().max(1) as f64;
        for (j, &k) in followers.iter().enumerate() {
            angle[k] = FRAC_PI_2 + TAU * j as f64 / n;
        }
    }
    for &k in &followers {
        pos[k] = (angle[k].cos(), angle[k].sin());
    }
    // Leaders at the circular mean of their pinned followers' angles.
    let mut leaders: Vec<(usize, f64)> = Vec::new();
    for k in (0..t.nodes.len()).filter(|&k| t.nodes[k].leader) {
        let (mut sx, mut sy) = (0.0, 0.0);
        let mut first = None;
        for e in t
            .edges
            .iter()
            .filter(|e| e.from == k && !t.nodes[e.to].leader)
        {
            sx += angle[e.to].cos();
            sy += angle[e.to].sin();
            first.get_or_insert(angle[e.to]);
        }
        let a = if sx.hypot(sy) > 1e-6 {
            sy.atan2(sx)
        } else {
            first.unwrap_or(PI)
        };
        leaders.push((k, a.rem_euclid(TAU)));
    }
    leaders.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    let min_sep = 0.5_f64.min(TAU / leaders.len().max(1) as f64);
    for _ in 0..20 {
        for j in 1..leaders.len() {
            if leaders[j].1 - leaders[j - 1].1 < min_sep {
                leaders[j].1 = leaders[j - 1].1 + min_sep;
            }
        }
    }
    for (k, a) in leaders {
        pos[k] = (1.75 * a.cos(), 1.75 * a.sin());
    }
    pos
}

pub(crate) fn legend(t: &Topology) -> Vec<LegendEntry> {
    let mut v = vec![
        LegendEntry::heading("links"),
        LegendEntry::line("positive (cooperative)", Stroke::new(POSITIVE).width(2)),
        LegendEntry::line(
            "negative (antagonistic)",
            Stroke::new(NEGATIVE).width(2).dash(Dash::Dashed),
        ),
        LegendEntry::heading("agents"),
        LegendEntry::patch("leader", LEADER, LEADER),
    ];
    let groups: Vec<Option<usize>> = t
        .nodes
        .iter()
        .filter(|n| !n.leader)
        .map(|n| n.group)
        .collect();
    for g in [Some(0), Some(1)] {
        if groups.contains(&g) {
            let name = &t.group_names[g.unwrap_or(0)];
            v.push(LegendEntry::patch(name.clone(), group_fill(g), INK));
        }
    }
    if groups.contains(&None) {
        v.push(LegendEntry::marker(
            "follower",
            MarkerShape::Circle,
            group_fill(None),
            true,
        ));
    }
    v
}

pub(crate) fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    ctx: &Ctx,
    t: &Topology,
) -> Result<(), String> {
    let body = frame(root, ctx, &t.title, &t.note, &legend(t), LegendSide::Right)?;
    let (w, h) = body.dim_in_pixel();
    let (w, h) = (f64::from(w), f64::from(h));
    let radius = 0.26 * w.min(h);
    let node_r = 24.0;
    let (cx, cy) = (w / 2.0, h / 2.0);
    let pos: Vec<(f64, f64)> = layout(t)
        .into_iter()
        .map(|(x, y)| (cx + radius * x, cy - radius * y))
        .collect();
    for e in &t.edges {
        let (Some(&a), Some(&b)) = (pos.get(e.from), pos.get(e.to)) else {
            continue;
        };
        draw_edge(&body, ctx, a, b, node_r, e.weight)?;
    }
    for (k, n) in t.nodes.iter().enumerate() {
        let (x, y) = (pos[k].0.round() as i32, pos[k].1.round() as i32);
        let r = node_r as i32;
        if n.leader {
            let c = LEADER;
            body.draw(&Rectangle::new(
                [(x - r, y - r), (x + r, y + r)],
                WHITE.filled(),
            ))
            .and_then(|()| {
                body.draw(&Rectangle::new(
                    [(x - r, y - r), (x + r, y + r)],
                    c.mix(0.25).filled(),
                ))
            })
            .and_then(|()| {
                body.draw(&Rectangle::new(
                    [(x - r, y - r), (x + r, y + r)],
                    ShapeStyle::from(&c).stroke_width(2),
                ))
            })
            .map_err(to_msg)?;
        } else {
            let c = group_fill(n.group);
            body.draw(&Circle::new((x, y), r, WHITE.filled()))
                .and_then(|()| body.draw(&Circle::new((x, y), r, c.mix(0.25).filled())))
                .and_then(|()| {
                    body.draw(&Circle::new(
                        (x, y),
                        r,
                        ShapeStyle::from(&INK).stroke_width(2),
                    ))
                })
                .map_err(to_msg)?;
        }
        let style = ctx
            .font(21.0)
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Center));
        body.draw_text(&n.label, &style, (x, y)).map_err(to_msg)?;
    }
    Ok(())
}

fn draw_edge<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    ctx: &Ctx,
    a: (f64, f64),
    b: (f64, f64),
    node_r: f64,
    weight: f64,
) -> Result<(), String> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = dx.hypot(dy);
    if len < 2.0 * node_r {
        return Ok(());
    }
    // Control point: the midpoint pushed to the right of the direction
    // (screen coordinates: (dy, −dx) / len is to the right when y grows down).
    let bend = 0.12 * len;
    let ctrl = (
        0.5 * (a.0 + b.0) - dy / len * bend,
        0.5 * (a.1 + b.1) + dx / len * bend,
    );
    let at = |t: f64| {
        let u = 1.0 - t;
        (
            u * u * a.0 + 2.0 * u * t * ctrl.0 + t * t * b.0,
            u * u * a.1 + 2.0 * u * t * ctrl.1 + t * t * b.1,
        )
    };
    let outside = |p: (f64, f64), c: (f64, f64)| (p.0 - c.0).hypot(p.1 - c.1) > node_r + 3.0;
    let steps = 64;
    let pts: Vec<(f64, f64)> = (0..=steps)
        .map(|k| at(f64::from(k) / f64::from(steps)))
        .filter(|&p| outside(p, a) && outside(p, b))
        .collect();
    if pts.len() < 2 {
        return Ok(());
    }
    let (colour, dash) = if weight >= 0.0 {
        (POSITIVE, Dash::Solid)
    } else {
        (NEGATIVE, Dash::Dashed)
    };
    let tip = pts[pts.len() - 1];
    let prev = pts[pts.len() - 3.min(pts.len())];
    let (ux, uy) = {
        let (ex, ey) = (tip.0 - prev.0, tip.1 - prev.1);
        let d = ex.hypot(ey).max(1e-9);
        (ex / d, ey / d)
    };
    // The shaft stops at the arrowhead's base.
    let head = 16.0;
    let shaft: Vec<(i32, i32)> = pts
        .iter()
        .filter(|p| (p.0 - tip.0).hypot(p.1 - tip.1) > head * 0.8)
        .map(|p| (p.0.round() as i32, p.1.round() as i32))
        .collect();
    polyline(area, shaft, &Stroke::new(colour).width(2).dash(dash))?;
    let base = (tip.0 - ux * head, tip.1 - uy * head);
    let wing = 6.5;
    let tri = vec![
        (tip.0.round() as i32, tip.1.round() as i32),
        (
            (base.0 - uy * wing).round() as i32,
            (base.1 + ux * wing).round() as i32,
        ),
        (
            (base.0 + uy * wing).round() as i32,
            (base.1 - ux * wing).round() as i32,
        ),
    ];
    area.draw(&Polygon::new(tri, colour.filled()))
        .map_err(to_msg)?;
    // Sign (or weight) at the middle of the curve, on a white box.
    let text = if (weight.abs() - 1.0).abs() < 1e-12 {
        if weight > 0.0 { "+" } else { "−" }.to_owned()
    } else {
        let s = tick_label(weight.abs());
        format!("{}{s}", if weight > 0.0 { "+" } else { "−" })
    };
    let mid = at(0.5);
    let em = 22.0;
    let tw = text_width(&text, em) / 2.0 + 4.0;
    let (mx, my) = (mid.0.round() as i32, mid.1.round() as i32);
    area.draw(&Rectangle::new(
        [
            (mx - tw as i32, my - (em * 0.55) as i32),
            (mx + tw as i32, my + (em * 0.55) as i32),
        ],
        WHITE.filled(),
    ))
    .map_err(to_msg)?;
    let style = ctx
        .font(em)
        .color(&colour)
        .pos(Pos::new(HPos::Center, VPos::Center));
    area.draw_text(&text, &style, (mx, my)).map_err(to_msg)
}
