//! Line charts: one panel ([`LineChart`]) or a grid of panels with one
//! shared legend ([`LinePanels`]).

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::record::figure::legend::{
    LegendEntry, LegendSide, MarkerShape, draw_marker, fit_em, frame,
};
use crate::record::figure::style::{Ctx, Dash, INK, Stroke, TickAxis, YScale, tick_label, to_msg};

/// Default PNG/SVG size of a [`LineChart`] in pixels.
pub const LINE_CHART_SIZE: (u32, u32) = (1200, 800);

/// One line of a [`LineChart`]: `y[k]` against `x[k]` (extra entries of the
/// longer vector are ignored).
#[derive(Debug, Clone, PartialEq)]
pub struct Series<'a> {
    /// Legend entry (an empty name gives no legend entry).
    pub name: String,
    /// Abscissae.
    pub x: &'a [f64],
    /// Ordinates.
    pub y: &'a [f64],
    /// How it is drawn; `None`: palette colour of its index, solid.
    pub stroke: Option<Stroke>,
    /// A marker at every drawn point (for sparse data).
    pub points: Option<MarkerShape>,
}

impl<'a> Series<'a> {
    /// A series named `name`, auto-styled.
    pub fn new(name: impl Into<String>, x: &'a [f64], y: &'a [f64]) -> Self {
        Self {
            name: name.into(),
            x,
            y,
            stroke: None,
            points: None,
        }
    }
}

/// A dashed vertical marker line with an optional label (e.g. the attack
/// onset).
#[derive(Debug, Clone, PartialEq)]
pub struct VLine {
    /// Abscissa of the line.
    pub x: f64,
    /// Text written next to the top of the line (may be empty).
    pub label: String,
}

impl VLine {
    /// A marker at `x` labelled `label`.
    pub fn new(x: f64, label: impl Into<String>) -> Self {
        Self {
            x,
            label: label.into(),
        }
    }
}

/// A horizontal reference line (e.g. a set-point), drawn under the data,
/// labelled in the legend.
#[derive(Debug, Clone, PartialEq)]
pub struct HLine {
    /// Ordinate (data units).
    pub y: f64,
    /// Legend text (empty: none).
    pub label: String,
    /// Style.
    pub stroke: Stroke,
}

/// A line chart of several series (see [`line_chart`](crate::record::figure::line_chart)).
#[derive(Debug, Clone, PartialEq)]
pub struct LineChart<'a> {
    /// Title above the plot (the panel caption inside [`LinePanels`]).
    pub title: String,
    /// x axis label.
    pub x_label: String,
    /// y axis label.
    pub y_label: String,
    /// The lines, drawn in order.
    pub series: Vec<Series<'a>>,
    /// y axis mapping.
    pub y_scale: YScale,
    /// If set, every y value is clamped into `[lo, hi]` before drawing and
    /// the y range is at most `[lo, hi]`.
    pub y_clamp: Option<(f64, f64)>,
    /// If set, only points with `lo ≤ x ≤ hi` are drawn.
    pub x_window: Option<(f64, f64)>,
    /// Vertical marker lines.
    pub markers: Vec<VLine>,
    /// Horizontal reference lines.
    pub references: Vec<HLine>,
    /// Legend; empty: one entry per named series and labelled reference.
    pub legend: Vec<LegendEntry>,
    /// Caption under the plot (lines separated by `\n`).
    pub note: String,
    /// Image size in pixels (both files).
    pub size: (u32, u32),
}

impl<'a> LineChart<'a> {
    /// An empty linear chart of size [`LINE_CHART_SIZE`].
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            y_scale: YScale::Linear,
            y_clamp: None,
            x_window: None,
            markers: Vec::new(),
            references: Vec::new(),
            legend: Vec::new(),
            note: String::new(),
            size: LINE_CHART_SIZE,
        }
    }

    /// Adds an auto-styled series.
    #[must_use]
    pub fn series(mut self, name: impl Into<String>, x: &'a [f64], y: &'a [f64]) -> Self {
        self.series.push(Series::new(name, x, y));
        self
    }

    /// Adds a series drawn with `stroke`.
    #[must_use]
    pub fn styled(
        mut self,
        name: impl Into<String>,
        x: &'a [f64],
        y: &'a [f64],
        stroke: Stroke,
    ) -> Self {
        let mut s = Series::new(name, x, y);
        s.stroke = Some(stroke);
        self.series.push(s);
        self
    }

    /// Adds a series drawn with `stroke` and a `shape` marker at each point.
    #[must_use]
    pub fn with_points(
        mut self,
        name: impl Into<String>,
        x: &'a [f64],
        y: &'a [f64],
        stroke: Stroke,
        shape: MarkerShape,
    ) -> Self {
        let mut s = Series::new(name, x, y);
        s.stroke = Some(stroke);
        s.points = Some(shape);
        self.series.push(s);
        self
    }

    /// Sets the y scale.
    #[must_use]
    pub fn y_scale(mut self, scale: YScale) -> Self {
        self.y_scale = scale;
        self
    }

    /// Clamps y values into `[lo, hi]`.
    #[must_use]
    pub fn y_clamp(mut self, lo: f64, hi: f64) -> Self {
        self.y_clamp = Some((lo, hi));
        self
    }

    /// Draws only `lo ≤ x ≤ hi`.
    #[must_use]
    pub fn x_window(mut self, lo: f64, hi: f64) -> Self {
        self.x_window = Some((lo, hi));
        self
    }

    /// Adds a vertical marker.
    #[must_use]
    pub fn marker(mut self, x: f64, label: impl Into<String>) -> Self {
        self.markers.push(VLine::new(x, label));
        self
    }

    /// Adds a horizontal reference line.
    #[must_use]
    pub fn reference(mut self, y: f64, label: impl Into<String>, stroke: Stroke) -> Self {
        self.references.push(HLine {
            y,
            label: label.into(),
            stroke,
        });
        self
    }

    /// Adds a legend entry (once any is given, the legend is exactly these).
    #[must_use]
    pub fn legend(mut self, e: LegendEntry) -> Self {
        self.legend.push(e);
        self
    }

    /// Sets the caption under the plot.
    #[must_use]
    pub fn note(mut self, note: impl Into<String>) -> Self {
        self.note = note.into();
        self
    }

    fn stroke_of(&self, k: usize) -> Stroke {
        self.series[k].stroke.unwrap_or_else(|| Stroke::palette(k))
    }

    /// The legend drawn: [`LineChart::legend`], or one entry per named
    /// series and labelled reference line.
    #[must_use]
    pub fn effective_legend(&self) -> Vec<LegendEntry> {
        let mut v = self.own_legend();
        if let Some((_, _, _)) = self.y_scale.linear_band() {
            v.push(band_entry(self.y_scale));
        }
        v
    }

    fn own_legend(&self) -> Vec<LegendEntry> {
        if !self.legend.is_empty() {
            return self.legend.clone();
        }
        let mut v: Vec<LegendEntry> = (0..self.series.len())
            .filter(|&k| !self.series[k].name.is_empty())
            .map(|k| {
                let (name, stroke) = (self.series[k].name.clone(), self.stroke_of(k));
                match self.series[k].points {
                    Some(shape) => LegendEntry::marker(name, shape, stroke.colour, true),
                    None => LegendEntry::line(name, stroke),
                }
            })
            .collect();
        v.extend(
            self.references
                .iter()
                .filter(|r| !r.label.is_empty())
                .map(|r| LegendEntry::line(r.label.clone(), r.stroke)),
        );
        v
    }
}

const BAND: RGBColor = RGBColor(225, 225, 225);

/// The legend entry of the shaded linear band of a symmetric-log axis.
fn band_entry(scale: YScale) -> LegendEntry {
    LegendEntry::patch(
        format!("linear for |y| ≤ {}", scale.label(1.0)),
        BAND,
        RGBColor(150, 150, 150),
    )
}

/// Several [`LineChart`] panels in a grid under one title, with one legend
/// at the right (the panels' own legends are not drawn; their titles are
/// the panel captions).
#[derive(Debug, Clone, PartialEq)]
pub struct LinePanels<'a> {
    /// Title of the figure.
    pub title: String,
    /// The panels, row by row.
    pub panels: Vec<LineChart<'a>>,
    /// Panels per row (≥ 1).
    pub columns: usize,
    /// The shared legend.
    pub legend: Vec<LegendEntry>,
    /// Caption under the panels.
    pub note: String,
    /// Image size in pixels.
    pub size: (u32, u32),
}

pub(crate) fn draw_chart<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    ctx: &Ctx,
    spec: &LineChart<'_>,
) -> Result<(), String> {
    let legend = spec.effective_legend();
    let body = frame(
        root,
        ctx,
        &spec.title,
        &spec.note,
        &legend,
        LegendSide::Right,
    )?;
    draw_panel(&body, ctx, spec, false)
}

pub(crate) fn draw_panels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    ctx: &Ctx,
    spec: &LinePanels<'_>,
) -> Result<(), String> {
    let mut legend = spec.legend.clone();
    if let Some(p) = spec
        .panels
        .iter()
        .find(|p| p.y_scale.linear_band().is_some())
    {
        legend.push(band_entry(p.y_scale));
    }
    let body = frame(
        root,
        ctx,
        &spec.title,
        &spec.note,
        &legend,
        LegendSide::Right,
    )?;
    let cols = spec.columns.max(1);
    let rows = spec.panels.len().div_ceil(cols).max(1);
    for (area, panel) in body.split_evenly((rows, cols)).iter().zip(&spec.panels) {
        draw_panel(area, ctx, panel, true)?;
    }
    Ok(())
}

type Segments = Vec<Vec<(f64, f64)>>;

/// Draws the data area of `spec` into `area` (with the panel caption if
/// `caption`).
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    ctx: &Ctx,
    spec: &LineChart<'_>,
    caption: bool,
) -> Result<(), String> {
    let scale = spec.y_scale;
    let clamp = spec
        .y_clamp
        .filter(|(lo, hi)| lo.is_finite() && hi.is_finite() && lo < hi);
    let window = spec.x_window.filter(|(lo, hi)| lo <= hi);
    let map_y = |y: f64| {
        let y = match clamp {
            Some((lo, hi)) if !y.is_nan() => y.clamp(lo, hi),
            _ => y,
        };
        scale.forward(y)
    };
    let keep_x = |x: f64| x.is_finite() && window.is_none_or(|(lo, hi)| (lo..=hi).contains(&x));
    // Segments of consecutive drawable points, per series.
    let segments: Vec<Segments> = spec
        .series
        .iter()
        .map(|s| {
            let mut segs = Vec::new();
            let mut cur = Vec::new();
            for (&x, &y) in s.x.iter().zip(s.y) {
                let v = map_y(y);
                if keep_x(x) && v.is_finite() {
                    cur.push((x, v));
                } else if !cur.is_empty() {
                    segs.push(std::mem::take(&mut cur));
                }
            }
            if !cur.is_empty() {
                segs.push(cur);
            }
            segs
        })
        .collect();
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in segments.iter().flatten().flatten() {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    for r in &spec.references {
        let v = map_y(r.y);
        if v.is_finite() {
            y0 = y0.min(v);
            y1 = y1.max(v);
        }
    }
    for m in spec.markers.iter().filter(|m| keep_x(m.x)) {
        x0 = x0.min(m.x);
        x1 = x1.max(m.x);
    }
    if let Some((lo, hi)) = window
        && lo.is_finite()
        && hi.is_finite()
        && lo < hi
    {
        (x0, x1) = (lo, hi);
    }
    let (x0, x1) = if x0 < x1 { (x0, x1) } else { padded(x0, x1) };
    let (y0, y1) = padded(y0, y1);

    let body = if caption && !spec.title.is_empty() {
        let (w, _) = area.dim_in_pixel();
        let style = ctx
            .font(fit_em(&spec.title, 21.0, f64::from(w) - 20.0))
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Center));
        area.draw_text(&spec.title, &style, (w as i32 / 2, 18))
            .map_err(to_msg)?;
        area.margin(34, 0, 0, 0)
    } else {
        area.clone()
    };
    let fmt_y = |v: &f64| scale.label(*v);
    let fmt_x = |v: &f64| tick_label(*v);
    let bounds = (x0, x1, y0, y1);
    match scale.ticks(y0, y1) {
        Some((bold, light)) => {
            let mut chart = ChartBuilder::on(&body)
                .margin_top(10)
                .margin_right(24)
                .margin_left(8)
                .x_label_area_size(62)
                .y_label_area_size(96)
                .build_cartesian_2d(x0..x1, TickAxis::new(y0, y1, bold, light))
                .map_err(to_msg)?;
            chart
                .configure_mesh()
                .x_desc(spec.x_label.as_str())
                .y_desc(spec.y_label.as_str())
                .axis_desc_style(ctx.font(22.0))
                .label_style(ctx.font(18.0))
                .x_label_formatter(&fmt_x)
                .y_label_formatter(&fmt_y)
                .light_line_style(RGBColor(243, 243, 243))
                .bold_line_style(RGBColor(212, 212, 212))
                .draw()
                .map_err(to_msg)?;
            draw_contents(&mut chart, ctx, spec, &segments, bounds)
        }
        None => {
            let mut chart = ChartBuilder::on(&body)
                .margin_top(10)
                .margin_right(24)
                .margin_left(8)
                .x_label_area_size(62)
                .y_label_area_size(96)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(to_msg)?;
            chart
                .configure_mesh()
                .x_desc(spec.x_label.as_str())
                .y_desc(spec.y_label.as_str())
                .axis_desc_style(ctx.font(22.0))
                .label_style(ctx.font(18.0))
                .x_label_formatter(&fmt_x)
                .y_label_formatter(&fmt_x)
                .light_line_style(RGBColor(243, 243, 243))
                .bold_line_style(RGBColor(212, 212, 212))
                .draw()
                .map_err(to_msg)?;
            draw_contents(&mut chart, ctx, spec, &segments, bounds)
        }
    }
}

fn draw_contents<DB: DrawingBackend, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    ctx: &Ctx,
    spec: &LineChart<'_>,
    segments: &[Segments],
    bounds: (f64, f64, f64, f64),
) -> Result<(), String>
where
    X: plotters::coord::ranged1d::Ranged<ValueType = f64>,
    Y: plotters::coord::ranged1d::Ranged<ValueType = f64>,
{
    let (x0, x1, y0, y1) = bounds;
    let scale = spec.y_scale;
    // The linear band of a symmetric-log axis, shaded (named in the legend).
    if let Some((lo, hi, _)) = scale.linear_band() {
        let (b0, b1) = (lo.max(y0), hi.min(y1));
        if b0 < b1 {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x0, b0), (x1, b1)],
                    BAND.mix(0.45).filled(),
                )))
                .map_err(to_msg)?;
        }
    }
    let window = spec.x_window.filter(|(lo, hi)| lo <= hi);
    let keep_x = |x: f64| x.is_finite() && window.is_none_or(|(lo, hi)| (lo..=hi).contains(&x));
    for m in spec.markers.iter().filter(|m| keep_x(m.x)) {
        draw_xy(
            chart,
            &[(m.x, y0), (m.x, y1)],
            &Stroke::new(INK).dash(Dash::Dashed),
        )?;
        if !m.label.is_empty() {
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((m.x, y1))
                        + Text::new(
                            m.label.clone(),
                            (6, 4),
                            ctx.font(17.0)
                                .color(&INK)
                                .pos(Pos::new(HPos::Left, VPos::Top)),
                        ),
                ))
                .map_err(to_msg)?;
        }
    }
    for (k, segs) in segments.iter().enumerate() {
        let stroke = spec.stroke_of(k);
        for seg in segs {
            draw_xy(chart, seg, &stroke)?;
        }
        if let Some(shape) = spec.series[k].points {
            let pa = chart.plotting_area().strip_coord_spec();
            let base = pa.get_base_pixel();
            for &(x, y) in segs.iter().flatten() {
                let c = chart.backend_coord(&(x, y));
                draw_marker(
                    &pa,
                    (c.0 - base.0, c.1 - base.1),
                    shape,
                    7,
                    stroke.colour,
                    true,
                )?;
            }
        }
    }
    // Reference lines on top, so that data lying on them does not hide them.
    for r in &spec.references {
        let v = scale.forward(r.y);
        if v.is_finite() {
            draw_xy(chart, &[(x0, v), (x1, v)], &r.stroke)?;
        }
    }
    Ok(())
}

fn draw_xy<DB: DrawingBackend, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    pts: &[(f64, f64)],
    stroke: &Stroke,
) -> Result<(), String>
where
    X: plotters::coord::ranged1d::Ranged<ValueType = f64>,
    Y: plotters::coord::ranged1d::Ranged<ValueType = f64>,
{
    let style = stroke.shape();
    match stroke.pattern() {
        None => chart
            .draw_series(LineSeries::new(pts.iter().copied(), style))
            .map(|_| ()),
        Some((d, g)) => chart
            .draw_series(DashedLineSeries::new(pts.iter().copied(), d, g, style))
            .map(|_| ()),
    }
    .map_err(to_msg)
}

/// `[lo, hi]` padded by 5 % (or by 1 around a single value); `[0, 1]` when
/// there is no finite value.
pub(crate) fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) || lo > hi {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span <= f64::EPSILON * lo.abs().max(hi.abs()).max(1e-300) {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        return (lo - d, hi + d);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}
