//! Motion snapshots: the leaders' outputs ±y_r at one instant with their
//! paths over the run, the hull Co{±y_r} and the followers' outputs, with
//! non-overlapping labels and a marker legend.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::record::figure::convex_hull;
use crate::record::figure::legend::{LegendEntry, LegendSide, MarkerShape, draw_marker, frame};
use crate::record::figure::place::Placer;
use crate::record::figure::style::{
    Ctx, INK, LEADER, Stroke, colour, polyline, text_width, tick_label, to_msg,
};

/// Default size of a [`Snapshot`] figure in pixels (square).
pub const SNAPSHOT_SIZE: (u32, u32) = (900, 900);

/// A point with a text label.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledPoint {
    /// Text next to the marker (e.g. `"7"` for leader 7).
    pub label: String,
    /// Coordinates.
    pub xy: [f64; 2],
    /// Palette index of its colour (followers; `None`: ink).
    pub colour: Option<usize>,
}

impl LabelledPoint {
    /// A point `xy` labelled `label`.
    pub fn new(label: impl Into<String>, xy: [f64; 2]) -> Self {
        Self {
            label: label.into(),
            xy,
            colour: None,
        }
    }
}

/// A 2-D snapshot at one instant (see [`snapshot_chart`](crate::record::figure::snapshot_chart)).
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Title (e.g. `"t = 7 s"`).
    pub title: String,
    /// x axis label (e.g. `"y₁"`).
    pub x_label: String,
    /// y axis label.
    pub y_label: String,
    /// Leaders' outputs `y_r` (filled circles, labelled; the negatives are
    /// drawn as hollow circles labelled `−<label>`).
    pub leaders: Vec<LabelledPoint>,
    /// Followers' outputs (filled squares in their palette colour, labelled).
    pub followers: Vec<LabelledPoint>,
    /// Leader output paths y_r(t) (each also drawn negated), as light curves.
    pub leader_paths: Vec<Vec<[f64; 2]>>,
    /// If set, the view is `[-L, L]²`; points outside are drawn on the border
    /// with a hollow triangle. Otherwise the view fits every finite point
    /// and path.
    pub limit: Option<f64>,
    /// Image size in pixels of [`snapshot_chart`](crate::record::figure::snapshot_chart)
    /// (ignored by [`snapshot_panel`](crate::record::figure::snapshot_panel)).
    pub size: (u32, u32),
}

impl Snapshot {
    /// An empty snapshot of size [`SNAPSHOT_SIZE`].
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            leaders: Vec::new(),
            followers: Vec::new(),
            leader_paths: Vec::new(),
            limit: None,
            size: SNAPSHOT_SIZE,
        }
    }

    /// Adds a leader output.
    #[must_use]
    pub fn leader(mut self, label: impl Into<String>, xy: [f64; 2]) -> Self {
        self.leaders.push(LabelledPoint::new(label, xy));
        self
    }

    /// Adds a follower output, coloured by its position in the list.
    #[must_use]
    pub fn follower(mut self, label: impl Into<String>, xy: [f64; 2]) -> Self {
        let mut p = LabelledPoint::new(label, xy);
        p.colour = Some(self.followers.len());
        self.followers.push(p);
        self
    }

    /// Adds a leader path.
    #[must_use]
    pub fn leader_path(mut self, path: Vec<[f64; 2]>) -> Self {
        self.leader_paths.push(path);
        self
    }

    /// The corners of the convex hull of `{±y_r}` (counter-clockwise).
    pub fn hull(&self) -> Vec<[f64; 2]> {
        let pts: Vec<[f64; 2]> = self
            .leaders
            .iter()
            .flat_map(|p| [p.xy, [-p.xy[0], -p.xy[1]]])
            .collect();
        convex_hull(&pts)
    }
}

const HULL: RGBColor = RGBColor(0x00, 0x72, 0xB2);

/// The marker legend of snapshots.
#[must_use]
pub fn snapshot_legend(with_paths: bool, with_limit: bool) -> Vec<LegendEntry> {
    let mut v = vec![
        LegendEntry::marker("leader output y_r", MarkerShape::Circle, LEADER, true),
        LegendEntry::marker("its negative −y_r", MarkerShape::Circle, LEADER, false),
        LegendEntry::patch("hull Co{±y_r}", HULL, HULL),
    ];
    if with_paths {
        v.push(LegendEntry::line(
            "±y_r(t) over the run",
            Stroke::new(LEADER).width(1).opacity(0.45),
        ));
    }
    v.push(LegendEntry::marker(
        "follower output y_i (colour = follower)",
        MarkerShape::Square,
        INK,
        true,
    ));
    if with_limit {
        v.push(LegendEntry::marker(
            "off scale (drawn on the border)",
            MarkerShape::Triangle,
            INK,
            false,
        ));
    }
    v
}

pub(crate) fn draw_single<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    ctx: &Ctx,
    spec: &Snapshot,
) -> Result<(), String> {
    let legend = snapshot_legend(!spec.leader_paths.is_empty(), spec.limit.is_some());
    let body = frame(root, ctx, &spec.title, "", &legend, LegendSide::Bottom)?;
    draw_snapshot(&body, ctx, spec, false)
}

pub(crate) fn draw_panel<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    ctx: &Ctx,
    title: &str,
    panels: &[Snapshot],
) -> Result<(), String> {
    let legend = snapshot_legend(
        panels.iter().any(|p| !p.leader_paths.is_empty()),
        panels.iter().any(|p| p.limit.is_some()),
    );
    let body = frame(root, ctx, title, "", &legend, LegendSide::Bottom)?;
    let n = panels.len().max(1);
    for (area, spec) in body.split_evenly((1, n)).iter().zip(panels.iter()) {
        draw_snapshot(area, ctx, spec, true)?;
    }
    Ok(())
}

/// Draws one snapshot into `area`, with its title as a caption if
/// `caption`.
fn draw_snapshot<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    ctx: &Ctx,
    spec: &Snapshot,
    caption: bool,
) -> Result<(), String> {
    const MARGIN: u32 = 16;
    const X_AREA: u32 = 62;
    const Y_AREA: u32 = 84;
    let finite = |p: &[f64; 2]| p[0].is_finite() && p[1].is_finite();
    let neg = |p: [f64; 2]| [-p[0], -p[1]];
    let hull = spec.hull();
    let limit = spec.limit.filter(|l| l.is_finite() && *l > 0.0);

    let body = if caption && !spec.title.is_empty() {
        let (w, _) = area.dim_in_pixel();
        let style = ctx
            .font(22.0)
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Center));
        area.draw_text(&spec.title, &style, (w as i32 / 2, 16))
            .map_err(to_msg)?;
        area.margin(32, 0, 0, 0)
    } else {
        area.clone()
    };
    let (w, h) = body.dim_in_pixel();
    let pw = f64::from(w.saturating_sub(2 * MARGIN + Y_AREA).max(1));
    let ph = f64::from(h.saturating_sub(2 * MARGIN + X_AREA).max(1));

    // Data box: the limit square, or every finite point and path; then widen
    // one axis so that both have the same scale (pixels per unit).
    let (cx, cy, mut hx, mut hy) = if let Some(l) = limit {
        (0.0, 0.0, l, l)
    } else {
        let pts = spec
            .leaders
            .iter()
            .flat_map(|p| [p.xy, neg(p.xy)])
            .chain(spec.followers.iter().map(|p| p.xy))
            .chain(
                spec.leader_paths
                    .iter()
                    .flatten()
                    .flat_map(|&p| [p, neg(p)]),
            )
            .filter(finite);
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for p in pts {
            x0 = x0.min(p[0]);
            x1 = x1.max(p[0]);
            y0 = y0.min(p[1]);
            y1 = y1.max(p[1]);
        }
        if x0 > x1 {
            (0.0, 0.0, 1.0, 1.0)
        } else {
            let r = 0.5 * (x1 - x0).max(y1 - y0);
            let r = if r > 0.0 {
                r * 1.12
            } else {
                1.0_f64.max(x0.abs()) * 0.1
            };
            (0.5 * (x0 + x1), 0.5 * (y0 + y1), r, r)
        }
    };
    if hx / hy < pw / ph {
        hx = hy * pw / ph;
    } else {
        hy = hx * ph / pw;
    }
    let (x0, x1, y0, y1) = (cx - hx, cx + hx, cy - hy, cy + hy);
    let inside = |p: &[f64; 2]| (x0..=x1).contains(&p[0]) && (y0..=y1).contains(&p[1]);
    let clip = |p: [f64; 2]| [p[0].clamp(x0, x1), p[1].clamp(y0, y1)];

    let mut chart = ChartBuilder::on(&body)
        .margin(MARGIN)
        .x_label_area_size(X_AREA)
        .y_label_area_size(Y_AREA)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(to_msg)?;
    let fmt = |v: &f64| tick_label(*v);
    chart
        .configure_mesh()
        .x_desc(spec.x_label.as_str())
        .y_desc(spec.y_label.as_str())
        .axis_desc_style(ctx.font(22.0))
        .label_style(ctx.font(17.0))
        .x_label_formatter(&fmt)
        .y_label_formatter(&fmt)
        .light_line_style(RGBColor(245, 245, 245))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(to_msg)?;

    // Everything below is drawn in pixels of the plotting area.
    let pa = chart.plotting_area().strip_coord_spec();
    let base = pa.get_base_pixel();
    let (pw, ph) = pa.dim_in_pixel();
    let px = |p: [f64; 2]| {
        let c = chart.backend_coord(&(p[0], p[1]));
        (c.0 - base.0, c.1 - base.1)
    };
    let pxf = |p: [f64; 2]| {
        let c = px(p);
        (f64::from(c.0), f64::from(c.1))
    };

    for path in &spec.leader_paths {
        for sign in [1.0, -1.0] {
            let pts: Vec<(i32, i32)> = path
                .iter()
                .filter(|p| finite(p))
                .map(|&p| px(clip([sign * p[0], sign * p[1]])))
                .collect();
            polyline(&pa, pts, &Stroke::new(LEADER).width(1).opacity(0.3))?;
        }
    }
    let hull_px: Vec<(i32, i32)> = hull.iter().copied().map(clip).map(px).collect();
    if hull_px.len() >= 3 {
        pa.draw(&Polygon::new(hull_px.clone(), HULL.mix(0.15).filled()))
            .map_err(to_msg)?;
    }
    if hull_px.len() >= 2 {
        let mut ring = hull_px.clone();
        if hull_px.len() >= 3 {
            ring.push(hull_px[0]);
        }
        polyline(&pa, ring, &Stroke::new(HULL))?;
    }

    // Markers first (they are obstacles for every label).
    struct Item {
        at: (f64, f64),
        label: String,
        colour: RGBColor,
        r: f64,
        leader: bool,
    }
    let mut placer = Placer::new(f64::from(pw), f64::from(ph));
    let mut labels: Vec<Item> = Vec::new();
    let hull_extent = {
        let xs = hull_px.iter().map(|p| p.0);
        let ys = hull_px.iter().map(|p| p.1);
        let span = |v: Vec<i32>| {
            v.iter().max().copied().unwrap_or(0) - v.iter().min().copied().unwrap_or(0)
        };
        span(xs.collect()).max(span(ys.collect()))
    };
    let crowded = hull_px.len() >= 2 && hull_extent < 70;
    for p in spec.leaders.iter().filter(|p| finite(&p.xy)) {
        for (xy, filled, label) in [
            (p.xy, true, p.label.clone()),
            (neg(p.xy), false, format!("−{}", p.label)),
        ] {
            let on = inside(&xy);
            let at = pxf(clip(xy));
            let shape = if on {
                MarkerShape::Circle
            } else {
                MarkerShape::Triangle
            };
            draw_marker(&pa, px(clip(xy)), shape, 7, LEADER, filled)?;
            placer.block(at, 7.0);
            if !crowded || !on {
                let label = if on {
                    label
                } else {
                    format!("{label} (off scale)")
                };
                labels.push(Item {
                    at,
                    label,
                    colour: LEADER,
                    r: 7.0,
                    leader: false,
                });
            }
        }
    }
    if crowded {
        let n = hull.len().max(1) as f64;
        let c = [
            hull.iter().map(|p| p[0]).sum::<f64>() / n,
            hull.iter().map(|p| p[1]).sum::<f64>() / n,
        ];
        labels.insert(
            0,
            Item {
                at: pxf(clip(c)),
                label: "±y_r and their hull".into(),
                colour: LEADER,
                r: f64::from(hull_extent) / 2.0 + 4.0,
                leader: true,
            },
        );
    }
    for p in spec.followers.iter().filter(|p| finite(&p.xy)) {
        let on = inside(&p.xy);
        let col = p.colour.map_or(INK, colour);
        let at = pxf(clip(p.xy));
        if on {
            draw_marker(&pa, px(p.xy), MarkerShape::Square, 8, col, true)?;
        } else {
            draw_marker(&pa, px(clip(p.xy)), MarkerShape::Triangle, 9, col, false)?;
        }
        placer.block(at, 7.0);
        labels.push(Item {
            at,
            label: if on {
                p.label.clone()
            } else {
                format!("{} (off scale)", p.label)
            },
            colour: col,
            r: 7.0,
            leader: false,
        });
    }
    const LABEL_EM: f64 = 18.0;
    for it in &labels {
        let w = text_width(&it.label, LABEL_EM) + 4.0;
        let h = LABEL_EM + 2.0;
        let q = placer.place(it.at, w, h, it.r);
        if q.leader || it.leader {
            // From the marker's edge to the label box's nearest edge.
            let (dx, dy) = (q.centre.0 - it.at.0, q.centre.1 - it.at.1);
            let d = dx.hypot(dy).max(1e-9);
            let start = (it.at.0 + dx / d * it.r, it.at.1 + dy / d * it.r);
            let tx = (w / 2.0) / dx.abs().max(1e-9);
            let ty = (h / 2.0) / dy.abs().max(1e-9);
            let s = tx.min(ty).min(1.0);
            let end = (q.centre.0 - dx * s, q.centre.1 - dy * s);
            polyline(
                &pa,
                vec![
                    (start.0 as i32, start.1 as i32),
                    (end.0 as i32, end.1 as i32),
                ],
                &Stroke::new(it.colour).width(1).opacity(0.7),
            )?;
        }
        let style = ctx
            .font(LABEL_EM)
            .color(&it.colour)
            .pos(Pos::new(HPos::Center, VPos::Center));
        pa.draw_text(
            &it.label,
            &style,
            (q.centre.0.round() as i32, q.centre.1.round() as i32),
        )
        .map_err(to_msg)?;
    }
    Ok(())
}
