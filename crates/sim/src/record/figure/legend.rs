//! Legends (always outside the data area), markers, and the frame of a
//! figure: title strip on top, note (caption) strip at the bottom, legend
//! column on the right or legend rows at the bottom.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::record::figure::style::{Ctx, INK, Stroke, polyline, text_width, to_msg};

/// Marker shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum MarkerShape {
    /// Circle.
    Circle,
    /// Square.
    Square,
    /// Upward triangle.
    Triangle,
    /// Diamond.
    Diamond,
}

/// What a legend entry shows left of its text.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Glyph {
    /// A line sample.
    Line(Stroke),
    /// A marker.
    Marker {
        /// Shape.
        shape: MarkerShape,
        /// Colour.
        colour: RGBColor,
        /// Filled (else hollow).
        filled: bool,
    },
    /// A filled patch with an edge.
    Patch {
        /// Fill colour (drawn at 25 % opacity).
        fill: RGBColor,
        /// Edge colour.
        edge: RGBColor,
    },
    /// No glyph: a section heading in bold ink.
    Heading,
}

/// One legend entry.
#[derive(Debug, Clone, PartialEq)]
pub struct LegendEntry {
    /// Text.
    pub label: String,
    /// Glyph.
    pub glyph: Glyph,
}

impl LegendEntry {
    /// A line sample.
    pub fn line(label: impl Into<String>, stroke: Stroke) -> Self {
        Self {
            label: label.into(),
            glyph: Glyph::Line(stroke),
        }
    }

    /// A marker.
    pub fn marker(
        label: impl Into<String>,
        shape: MarkerShape,
        colour: RGBColor,
        filled: bool,
    ) -> Self {
        Self {
            label: label.into(),
            glyph: Glyph::Marker {
                shape,
                colour,
                filled,
            },
        }
    }

    /// A filled patch.
    pub fn patch(label: impl Into<String>, fill: RGBColor, edge: RGBColor) -> Self {
        Self {
            label: label.into(),
            glyph: Glyph::Patch { fill, edge },
        }
    }

    /// A section heading.
    pub fn heading(label: impl Into<String>) -> Self {
        Self {
            label: label.into(),
            glyph: Glyph::Heading,
        }
    }
}

/// Legend text size (px per em).
pub(crate) const LEGEND_EM: f64 = 18.0;
const SAMPLE_W: i32 = 44;
const ROW_H: i32 = 27;
const PAD: i32 = 14;

/// Width of the legend column for `entries` (0 if empty).
pub(crate) fn column_width(entries: &[LegendEntry]) -> u32 {
    if entries.is_empty() {
        return 0;
    }
    let text = entries
        .iter()
        .map(|e| text_width(&e.label, LEGEND_EM))
        .fold(0.0, f64::max);
    (f64::from(SAMPLE_W + 4 * PAD) + text).ceil() as u32
}

/// Draws a marker centred at pixel `(x, y)` of `area`, radius `r`.
pub(crate) fn draw_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    shape: MarkerShape,
    r: i32,
    colour: RGBColor,
    filled: bool,
) -> Result<(), String> {
    let style = if filled {
        colour.filled()
    } else {
        ShapeStyle::from(&colour).stroke_width(2)
    };
    let (x, y) = at;
    let res = match shape {
        MarkerShape::Circle => area.draw(&Circle::new(at, r, style)),
        MarkerShape::Square => {
            let s = r * 4 / 5;
            if filled {
                area.draw(&Rectangle::new([(x - s, y - s), (x + s, y + s)], style))
            } else {
                area.draw(&PathElement::new(
                    vec![
                        (x - s, y - s),
                        (x + s, y - s),
                        (x + s, y + s),
                        (x - s, y + s),
                        (x - s, y - s),
                    ],
                    style,
                ))
            }
        }
        MarkerShape::Triangle | MarkerShape::Diamond => {
            let pts = if shape == MarkerShape::Triangle {
                vec![(x, y - r), (x + r, y + r * 3 / 4), (x - r, y + r * 3 / 4)]
            } else {
                vec![(x, y - r), (x + r, y), (x, y + r), (x - r, y)]
            };
            if filled {
                area.draw(&Polygon::new(pts, style))
            } else {
                let mut ring = pts.clone();
                ring.push(pts[0]);
                area.draw(&PathElement::new(ring, style))
            }
        }
    };
    res.map_err(to_msg)
}

/// Draws the glyph of `entry` in the box starting at `x`, centred on `y`.
fn draw_glyph<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    glyph: &Glyph,
    x: i32,
    y: i32,
) -> Result<(), String> {
    match glyph {
        Glyph::Line(s) => polyline(area, vec![(x, y), (x + SAMPLE_W, y)], &s.width(s.width + 1)),
        Glyph::Marker {
            shape,
            colour,
            filled,
        } => draw_marker(area, (x + SAMPLE_W / 2, y), *shape, 7, *colour, *filled),
        Glyph::Patch { fill, edge } => area
            .draw(&Rectangle::new(
                [(x + 4, y - 8), (x + SAMPLE_W - 4, y + 8)],
                fill.mix(0.25).filled(),
            ))
            .and_then(|()| {
                area.draw(&Rectangle::new(
                    [(x + 4, y - 8), (x + SAMPLE_W - 4, y + 8)],
                    ShapeStyle::from(edge).stroke_width(2),
                ))
            })
            .map_err(to_msg),
        Glyph::Heading => Ok(()),
    }
}

fn draw_entry<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    ctx: &Ctx,
    e: &LegendEntry,
    x: i32,
    y: i32,
) -> Result<(), String> {
    let style = ctx
        .font(LEGEND_EM)
        .color(&INK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    if e.glyph == Glyph::Heading {
        let style = ctx
            .font(LEGEND_EM)
            .color(&BLACK)
            .pos(Pos::new(HPos::Left, VPos::Center));
        return area.draw_text(&e.label, &style, (x, y)).map_err(to_msg);
    }
    draw_glyph(area, &e.glyph, x, y)?;
    area.draw_text(&e.label, &style, (x + SAMPLE_W + PAD, y))
        .map_err(to_msg)
}

/// Draws `entries` top-down in `area` (a column at the right of a figure).
pub(crate) fn draw_column<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    ctx: &Ctx,
    entries: &[LegendEntry],
    top: i32,
) -> Result<(), String> {
    let mut y = top + ROW_H / 2;
    for (k, e) in entries.iter().enumerate() {
        if e.glyph == Glyph::Heading && k > 0 {
            y += ROW_H / 3;
        }
        draw_entry(area, ctx, e, PAD, y)?;
        y += ROW_H;
    }
    Ok(())
}

/// Rows needed to flow `entries` over `width` pixels.
fn flow(entries: &[LegendEntry], width: i32) -> Vec<Vec<(usize, i32)>> {
    let mut rows: Vec<Vec<(usize, i32)>> = vec![Vec::new()];
    let mut x = PAD;
    for (k, e) in entries.iter().enumerate() {
        let w = SAMPLE_W + 2 * PAD + text_width(&e.label, LEGEND_EM).ceil() as i32;
        if x + w > width && x > PAD {
            rows.push(Vec::new());
            x = PAD;
        }
        if let Some(r) = rows.last_mut() {
            r.push((k, x));
        }
        x += w;
    }
    rows
}

/// Height of the legend rows for `entries` flowed over `width` pixels.
pub(crate) fn rows_height(entries: &[LegendEntry], width: u32) -> u32 {
    if entries.is_empty() {
        return 0;
    }
    (flow(entries, width as i32).len() as i32 * ROW_H + PAD) as u32
}

/// Draws `entries` in rows across `area` (a strip below a figure).
pub(crate) fn draw_rows<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    ctx: &Ctx,
    entries: &[LegendEntry],
) -> Result<(), String> {
    let (w, _) = area.dim_in_pixel();
    for (r, row) in flow(entries, w as i32).iter().enumerate() {
        let y = r as i32 * ROW_H + ROW_H / 2 + PAD / 2;
        for &(k, x) in row {
            draw_entry(area, ctx, &entries[k], x, y)?;
        }
    }
    Ok(())
}

/// Where the legend of a figure goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum LegendSide {
    Right,
    Bottom,
}

/// Title size (px per em).
pub(crate) const TITLE_EM: f64 = 28.0;
/// Note (caption) size.
pub(crate) const NOTE_EM: f64 = 16.0;

/// The em size at most `em` at which `text` fits in `width` pixels.
pub(crate) fn fit_em(text: &str, em: f64, width: f64) -> f64 {
    let w1 = text_width(text, 1.0);
    if w1 > 0.0 && w1 * em > width {
        (width / w1).max(8.0)
    } else {
        em
    }
}

/// Draws the frame of a figure (white background, title, note, legend) and
/// returns the area left for the data.
pub(crate) fn frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    ctx: &Ctx,
    title: &str,
    note: &str,
    legend: &[LegendEntry],
    side: LegendSide,
) -> Result<DrawingArea<DB, Shift>, String> {
    root.fill(&WHITE).map_err(to_msg)?;
    let (w, h) = root.dim_in_pixel();
    let title_h: u32 = if title.is_empty() { 8 } else { 54 };
    if !title.is_empty() {
        let style = ctx
            .font(fit_em(title, TITLE_EM, f64::from(w) - 40.0))
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Center));
        root.draw_text(title, &style, (w as i32 / 2, 28))
            .map_err(to_msg)?;
    }
    let lines: Vec<&str> = note.lines().filter(|l| !l.trim().is_empty()).collect();
    let note_h: u32 = if lines.is_empty() {
        0
    } else {
        lines.len() as u32 * 24 + 10
    };
    for (k, line) in lines.iter().enumerate() {
        let style = ctx
            .font(fit_em(line, NOTE_EM, f64::from(w) - 40.0))
            .color(&INK)
            .pos(Pos::new(HPos::Left, VPos::Center));
        let y = h as i32 - note_h as i32 + 12 + k as i32 * 24;
        root.draw_text(line, &style, (20, y)).map_err(to_msg)?;
    }
    let body = root.margin(title_h, note_h, 0, 0);
    match side {
        LegendSide::Right => {
            let lw = column_width(legend);
            if lw == 0 {
                return Ok(body);
            }
            let (bw, _) = body.dim_in_pixel();
            let (data, leg) = body.split_horizontally(bw.saturating_sub(lw));
            draw_column(&leg, ctx, legend, 20)?;
            Ok(data)
        }
        LegendSide::Bottom => {
            let lh = rows_height(legend, w);
            if lh == 0 {
                return Ok(body);
            }
            let (_, bh) = body.dim_in_pixel();
            let (data, leg) = body.split_vertically(bh.saturating_sub(lh));
            draw_rows(&leg, ctx, legend)?;
            Ok(data)
        }
    }
}
