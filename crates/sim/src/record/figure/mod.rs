//! Figures as SVG and PNG, drawn with `plotters` in one style, with an
//! embedded font.
//!
//! Every figure function takes an output *stem* and writes `<stem>.svg` and
//! `<stem>.png` (each atomically, see [`crate::record`]). The functions are
//! generic: they take plain data (series of numbers, labelled points, nodes
//! and edges), not simulation types; `crate::figures` turns recorded runs
//! into these.
//!
//! | function | figure |
//! |---|---|
//! | [`line_chart`] | lines against t, one panel, legend at the right |
//! | [`line_panels`] | a grid of line panels with one shared legend |
//! | [`snapshot_chart`], [`snapshot_panel`] | ±y_r, their hull and paths, followers, at instants |
//! | [`topology_chart`] | a signed digraph with leaders and a bipartition |
//! | [`dot_chart`] | one row per case, markers on a log axis |
//!
//! # Style
//!
//! One style for all ([`style`]): colour = agent (a 12-colour palette,
//! [`PALETTE`]), line style = protocol ([`PROPOSED`] solid, [`STANDARD`]
//! dashed), legends outside the data area, logarithmic axes with decade
//! ticks `10ⁿ` and symmetric-log axes with a shaded, labelled linear band.
//!
//! # Fonts
//!
//! All text uses DejaVu Sans (`crates/sim/assets/fonts/DejaVuSans.ttf`,
//! Bitstream Vera licence with DejaVu changes in the public domain; the text
//! is in `assets/fonts/LICENSE-DejaVu.txt`), compiled into the binary with
//! `include_bytes!`; no system font is looked up, so the output is the same
//! on every machine (byte-identical for the same data).
//!
//! - PNG: the font is registered with plotters' `ab_glyph` text renderer
//!   under the family names `sans-serif` and `DejaVu Sans`; the image is
//!   encoded with the `png` crate at its best compression.
//! - SVG: plotters writes `<text>` elements that a viewer would render with
//!   some installed font. Each of them is replaced by a `<path>` with the
//!   glyph outlines of the embedded font (laid out with its advances and
//!   kerning, honouring `text-anchor`, `dy`, `font-size`, `fill`, `opacity`
//!   and `transform`), so the SVG contains no `<text>` and looks the same in
//!   every viewer; the string is kept in the path's `aria-label`.
//!   Both files set text at the same em size, and every layout decision
//!   (legend widths, label placement) is made from the font's own advances.
//!
//! # Non-finite and out-of-range values
//!
//! - [`line_chart`]: a point whose x or (transformed) y is not finite is
//!   skipped and the line is broken there; with [`YScale::Log`] values `<= 0`
//!   are skipped the same way. With [`LineChart::y_clamp`] = `Some((lo, hi))`
//!   values are first clamped into `[lo, hi]`, so a diverging series runs
//!   along the border of the plot instead of flattening the others.
//!   [`YScale::Symlog`] is the alternative that keeps all values visible.
//! - [`snapshot_chart`]: points with a non-finite coordinate are not drawn.
//!   With [`Snapshot::limit`] = `Some(L)` the view is `[-L, L]²` and points
//!   outside are drawn on the border with a hollow triangle.
//! - Empty series, charts without any finite value and snapshots without
//!   points draw empty axes (default range `[0, 1]`), never panic.

mod dots;
mod hull;
mod legend;
mod line;
mod place;
mod snapshot;
pub mod style;
mod text;
mod topology;

#[cfg(test)]
mod tests;

pub use crate::record::figure::dots::{Dot, DotChart, DotRow};
pub use crate::record::figure::hull::convex_hull;
pub use crate::record::figure::legend::{Glyph, LegendEntry, MarkerShape};
pub use crate::record::figure::line::{
    HLine, LINE_CHART_SIZE, LineChart, LinePanels, Series, VLine,
};
pub use crate::record::figure::snapshot::{
    LabelledPoint, SNAPSHOT_SIZE, Snapshot, snapshot_legend,
};
pub use crate::record::figure::style::{
    Dash, INK, INK_STROKE, LEADER, NEGATIVE, PALETTE, POSITIVE, PROPOSED, STANDARD, Stroke, YScale,
    colour, delta_e, text_width,
};
pub use crate::record::figure::topology::{TOPOLOGY_SIZE, Topology, TopologyEdge, TopologyNode};

#[cfg(test)]
pub(crate) use crate::record::figure::text::text_to_paths as text_to_paths_for_tests;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::record::RecordError;
use crate::record::atomic::atomic_write;
use crate::record::figure::style::Ctx;

/// The embedded DejaVu Sans font (TrueType bytes).
pub static FONT_TTF: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// Family name under which the embedded font is registered (also registered
/// as `sans-serif`).
pub const FONT_FAMILY: &str = "DejaVu Sans";

/// The files written by a figure function.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FigureFiles {
    /// `<stem>.svg`.
    pub svg: PathBuf,
    /// `<stem>.png`.
    pub png: PathBuf,
}

/// Draws `spec` into `<stem>.svg` and `<stem>.png`.
///
/// # Errors
/// [`RecordError::Figure`] if drawing fails, [`RecordError::Io`] if a file
/// cannot be written (e.g. the directory does not exist).
pub fn line_chart(out_stem: &Path, spec: &LineChart<'_>) -> Result<FigureFiles, RecordError> {
    render(out_stem, spec.size, &Figure::Line(spec))
}

/// Draws a grid of line panels into `<stem>.svg` and `<stem>.png`.
///
/// # Errors
/// As [`line_chart`].
pub fn line_panels(out_stem: &Path, spec: &LinePanels<'_>) -> Result<FigureFiles, RecordError> {
    render(out_stem, spec.size, &Figure::Panels(spec))
}

/// Draws one snapshot into `<stem>.svg` and `<stem>.png`, with equal scales
/// on both axes and the marker legend below.
///
/// # Errors
/// As [`line_chart`].
pub fn snapshot_chart(out_stem: &Path, spec: &Snapshot) -> Result<FigureFiles, RecordError> {
    render(out_stem, spec.size, &Figure::Snapshot(spec))
}

/// Draws several snapshots side by side (600×700 pixels per panel, each
/// with equal axis scales) under a common `title`, with one marker legend
/// below.
///
/// # Errors
/// As [`line_chart`].
pub fn snapshot_panel(
    out_stem: &Path,
    title: &str,
    panels: &[Snapshot],
) -> Result<FigureFiles, RecordError> {
    let n = panels.len().max(1) as u32;
    render(
        out_stem,
        (600 * n, 700),
        &Figure::SnapshotPanel(title, panels),
    )
}

/// Draws a signed digraph into `<stem>.svg` and `<stem>.png`.
///
/// # Errors
/// As [`line_chart`].
pub fn topology_chart(out_stem: &Path, spec: &Topology) -> Result<FigureFiles, RecordError> {
    render(out_stem, spec.size, &Figure::Topology(spec))
}

/// Draws a dot chart into `<stem>.svg` and `<stem>.png`.
///
/// # Errors
/// As [`line_chart`].
pub fn dot_chart(out_stem: &Path, spec: &DotChart) -> Result<FigureFiles, RecordError> {
    render(out_stem, spec.size, &Figure::Dots(spec))
}

/// What to draw; dispatched for each backend by [`draw_figure`].
enum Figure<'s, 'a> {
    Line(&'s LineChart<'a>),
    Panels(&'s LinePanels<'a>),
    Snapshot(&'s Snapshot),
    SnapshotPanel(&'s str, &'s [Snapshot]),
    Topology(&'s Topology),
    Dots(&'s DotChart),
}

fn draw_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    ctx: &Ctx,
    fig: &Figure<'_, '_>,
) -> Result<(), String> {
    match fig {
        Figure::Line(spec) => line::draw_chart(root, ctx, spec),
        Figure::Panels(spec) => line::draw_panels(root, ctx, spec),
        Figure::Snapshot(spec) => snapshot::draw_single(root, ctx, spec),
        Figure::SnapshotPanel(title, panels) => snapshot::draw_panel(root, ctx, title, panels),
        Figure::Topology(spec) => topology::draw(root, ctx, spec),
        Figure::Dots(spec) => dots::draw(root, ctx, spec),
    }
}

fn render(stem: &Path, size: (u32, u32), fig: &Figure<'_, '_>) -> Result<FigureFiles, RecordError> {
    let svg_path = with_ext(stem, "svg");
    let png_path = with_ext(stem, "png");
    let fig_err = |path: &Path, message: String| RecordError::Figure {
        path: path.to_path_buf(),
        message,
    };
    let size = (size.0.clamp(16, 16384), size.1.clamp(16, 16384));
    register_font().map_err(|m| fig_err(&png_path, m))?;

    // SVG: draw into a string, then replace text by glyph outlines.
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        draw_figure(&root, &Ctx::svg(), fig).map_err(|m| fig_err(&svg_path, m))?;
        root.present()
            .map_err(|e| fig_err(&svg_path, e.to_string()))?;
    }
    let font = ab_glyph::FontRef::try_from_slice(FONT_TTF)
        .map_err(|e| fig_err(&svg_path, e.to_string()))?;
    let svg = text::text_to_paths(&svg, &font);

    // PNG: draw into an RGB buffer, encode it here.
    let mut rgb = vec![255u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        draw_figure(&root, &Ctx::png(), fig)
            .and_then(|()| root.present().map_err(|e| e.to_string()))
            .map_err(|m| fig_err(&png_path, m))?;
    }
    let png = encode_png(&rgb, size).map_err(|m| fig_err(&png_path, m))?;
    atomic_write(&svg_path, svg.as_bytes())?;
    atomic_write(&png_path, &png)?;
    Ok(FigureFiles {
        svg: svg_path,
        png: png_path,
    })
}

/// 8-bit RGB PNG, best compression, adaptive filtering (deterministic).
fn encode_png(rgb: &[u8], size: (u32, u32)) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, size.0, size.1);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Best);
        enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        let mut w = enc.write_header().map_err(|e| e.to_string())?;
        w.write_image_data(rgb).map_err(|e| e.to_string())?;
        w.finish().map_err(|e| e.to_string())?;
    }
    Ok(out)
}

fn with_ext(stem: &Path, ext: &str) -> PathBuf {
    let mut s = stem.as_os_str().to_os_string();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

fn register_font() -> Result<(), String> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        for family in ["sans-serif", FONT_FAMILY] {
            plotters::style::register_font(family, FontStyle::Normal, FONT_TTF)
                .map_err(|_| "the embedded font does not parse".to_string())?;
        }
        Ok(())
    })
    .clone()
}
