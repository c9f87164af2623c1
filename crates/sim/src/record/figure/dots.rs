//! A dot chart: one row per case, markers on a logarithmic x axis with decade
//! ticks, an optional threshold line, section headings between groups of
//! rows.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::record::figure::legend::{LegendEntry, LegendSide, MarkerShape, draw_marker, frame};
use crate::record::figure::style::{
    Ctx, Dash, INK, Stroke, TickAxis, YScale, polyline, text_width, to_msg,
};

/// One marker of a [`DotRow`].
#[derive(Debug, Clone, PartialEq)]
pub struct Dot {
    /// The value (`None` or `<= 0`: drawn at the left border with its text).
    pub value: Option<f64>,
    /// Shape.
    pub shape: MarkerShape,
    /// Colour.
    pub colour: RGBColor,
    /// Filled (else hollow).
    pub filled: bool,
}

/// One row: a label and its markers; a row without markers and with
/// `heading` set is a section heading.
#[derive(Debug, Clone, PartialEq)]
pub struct DotRow {
    /// Row label (left of the axis).
    pub label: String,
    /// Markers.
    pub dots: Vec<Dot>,
    /// A section heading (bold, no grid line).
    pub heading: bool,
}

/// A dot chart (see [`dot_chart`](crate::record::figure::dot_chart)).
#[derive(Debug, Clone, PartialEq)]
pub struct DotChart {
    /// Title.
    pub title: String,
    /// x axis label.
    pub x_label: String,
    /// Rows, top to bottom.
    pub rows: Vec<DotRow>,
    /// Vertical threshold line at this value, with its label.
    pub threshold: Option<(f64, String)>,
    /// Legend (right).
    pub legend: Vec<LegendEntry>,
    /// Caption.
    pub note: String,
    /// Image size.
    pub size: (u32, u32),
}

const ROW_EM: f64 = 17.0;

pub(crate) fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    ctx: &Ctx,
    spec: &DotChart,
) -> Result<(), String> {
    let body = frame(
        root,
        ctx,
        &spec.title,
        &spec.note,
        &spec.legend,
        LegendSide::Right,
    )?;
    let label_w = spec
        .rows
        .iter()
        .map(|r| text_width(&r.label, ROW_EM))
        .fold(0.0, f64::max)
        .ceil() as u32
        + 24;
    // The x range: the decades around every positive value and the threshold.
    let scale = YScale::Log;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let values = spec
        .rows
        .iter()
        .flat_map(|r| r.dots.iter().filter_map(|d| d.value))
        .chain(spec.threshold.as_ref().map(|t| t.0));
    for v in values.filter(|v| v.is_finite() && *v > 0.0) {
        lo = lo.min(v.log10());
        hi = hi.max(v.log10());
    }
    let (lo, hi) = if lo <= hi {
        (lo.floor() - 0.3, hi.ceil() + 0.3)
    } else {
        (-1.0, 1.0)
    };
    let Some((bold, light)) = scale.ticks(lo, hi) else {
        return Ok(());
    };
    let n = spec.rows.len().max(1) as f64;
    let fmt_x = |v: &f64| scale.label(*v);
    let mut chart = ChartBuilder::on(&body)
        .margin_top(12)
        .margin_right(24)
        .x_label_area_size(62)
        .y_label_area_size(label_w)
        .build_cartesian_2d(
            TickAxis::new(lo, hi, bold, light),
            TickAxis::new(0.0, n, Vec::new(), Vec::new()),
        )
        .map_err(to_msg)?;
    chart
        .configure_mesh()
        .x_desc(spec.x_label.as_str())
        .axis_desc_style(ctx.font(22.0))
        .label_style(ctx.font(18.0))
        .x_label_formatter(&fmt_x)
        .light_line_style(RGBColor(243, 243, 243))
        .bold_line_style(RGBColor(212, 212, 212))
        .draw()
        .map_err(to_msg)?;
    let pa = chart.plotting_area().strip_coord_spec();
    let base = pa.get_base_pixel();
    let px = |x: f64, y: f64| {
        let c = chart.backend_coord(&(x, y));
        (c.0 - base.0, c.1 - base.1)
    };
    let (pw, _) = pa.dim_in_pixel();
    if let Some((t, label)) = &spec.threshold
        && t.is_finite()
        && *t > 0.0
    {
        let (x, _) = px(t.log10(), 0.0);
        let (_, y0) = px(lo, n);
        let (_, y1) = px(lo, 0.0);
        polyline(
            &pa,
            vec![(x, y0), (x, y1)],
            &Stroke::new(INK).dash(Dash::Dashed),
        )?;
        let style = ctx
            .font(16.0)
            .color(&INK)
            .pos(Pos::new(HPos::Left, VPos::Top));
        pa.draw_text(label, &style, (x + 6, y0 + 4))
            .map_err(to_msg)?;
    }
    for (k, row) in spec.rows.iter().enumerate() {
        let yc = n - k as f64 - 0.5;
        let (_, y) = px(lo, yc);
        let style = ctx
            .font(ROW_EM)
            .color(if row.heading { &BLACK } else { &INK })
            .pos(Pos::new(HPos::Right, VPos::Center));
        pa.draw_text(&row.label, &style, (-10, y)).map_err(to_msg)?;
        if row.heading {
            continue;
        }
        polyline(
            &pa,
            vec![(0, y), (pw as i32, y)],
            &Stroke::new(RGBColor(225, 225, 225)).width(1),
        )?;
        let m = row.dots.len().max(1) as i32;
        for (j, d) in row.dots.iter().enumerate() {
            // Markers of one row are spread vertically by a few pixels so
            // that equal values stay visible.
            let dy = (j as i32 * 2 - (m - 1)) * 8;
            match d.value.filter(|v| v.is_finite() && *v > 0.0) {
                Some(v) => {
                    let (x, _) = px(v.log10().clamp(lo, hi), yc);
                    draw_marker(&pa, (x, y + dy), d.shape, 8, d.colour, d.filled)?;
                }
                None => {
                    let text = match d.value {
                        Some(0.0) => "0",
                        Some(v) if v.is_infinite() => "∞",
                        _ => "no value",
                    };
                    draw_marker(&pa, (10, y + dy), d.shape, 8, d.colour, d.filled)?;
                    let style = ctx
                        .font(13.0)
                        .color(&INK)
                        .pos(Pos::new(HPos::Left, VPos::Center));
                    pa.draw_text(text, &style, (22, y + dy)).map_err(to_msg)?;
                }
            }
        }
    }
    Ok(())
}
