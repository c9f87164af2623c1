//! The one figure style: palette, line styles, fonts, axis scales and tick
//! labels shared by every figure.
//!
//! - **Colour = agent.** [`PALETTE`] holds 12 colours, the eight of Okabe
//!   and Ito's colour-blind-safe set without its yellow (too light on white)
//!   plus indigo, wine, olive, green and purple of Paul Tol's "muted" set, and black;
//!   every pair is at least ΔE*₇₆ = 22 apart in CIELAB (asserted in the tests).
//!   Follower i (1-based) is drawn in `colour(i − 1)` in every figure.
//! - **Line style = protocol** (or true/masked): [`PROPOSED`] solid,
//!   [`STANDARD`] dashed.
//! - **Axes:** [`YScale::Log`] has decade ticks labelled `10ⁿ`;
//!   [`YScale::Symlog`] is linear on `|y| ≤ c` and logarithmic beyond, with
//!   ticks at `0, ±c, ±10c, …` and the linear band shaded and labelled in the
//!   plot.
//!
//! References: M. Okabe, K. Ito, "Color Universal Design" (2008); P. Tol,
//! "Colour schemes", SRON/EPS/TN/09-002 (2021); the symmetric-log mapping as
//! in matplotlib's `SymmetricalLogScale` (linear within ±linthresh).

use plotters::prelude::*;
use std::sync::OnceLock;

use crate::record::figure::{FONT_FAMILY, FONT_TTF};

/// The 12-colour palette (see the module documentation); cycled beyond 12.
pub const PALETTE: [RGBColor; 12] = [
    RGBColor(0x00, 0x72, 0xB2), // blue (Okabe–Ito)
    RGBColor(0xD5, 0x5E, 0x00), // vermillion
    RGBColor(0x00, 0x9E, 0x73), // bluish green
    RGBColor(0xCC, 0x79, 0xA7), // reddish purple
    RGBColor(0xE6, 0x9F, 0x00), // orange
    RGBColor(0x56, 0xB4, 0xE9), // sky blue
    RGBColor(0x33, 0x22, 0x88), // indigo (Tol muted)
    RGBColor(0x88, 0x22, 0x55), // wine
    RGBColor(0x99, 0x99, 0x33), // olive
    RGBColor(0x11, 0x77, 0x33), // green
    RGBColor(0xAA, 0x44, 0x99), // purple
    RGBColor(0x00, 0x00, 0x00), // black
];

/// Colour `k` of the palette (cycled).
#[must_use]
pub fn colour(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

/// Dark grey of reference lines, markers and annotations.
pub const INK: RGBColor = RGBColor(60, 60, 60);

/// A solid 2 px line in [`INK`] (legend samples of line styles).
pub const INK_STROKE: Stroke = Stroke {
    colour: INK,
    dash: Dash::Solid,
    width: 2,
    opacity: 1.0,
};

/// Positive edges, positive sides.
pub const POSITIVE: RGBColor = RGBColor(0x11, 0x77, 0x33);

/// Negative edges, negative sides.
pub const NEGATIVE: RGBColor = RGBColor(0xCC, 0x33, 0x11);

/// The leaders' colour (their markers, labels and paths).
pub const LEADER: RGBColor = RGBColor(0xB0, 0x1E, 0x1E);

/// Line dash pattern.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Dash {
    /// Continuous.
    #[default]
    Solid,
    /// 12 px dashes, 7 px gaps.
    Dashed,
    /// 3 px dots, 5 px gaps.
    Dotted,
}

/// The proposed protocol's (and true signals') line style.
pub const PROPOSED: Dash = Dash::Solid;

/// The standard protocol's (and masked signals') line style.
pub const STANDARD: Dash = Dash::Dashed;

/// How a line is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stroke {
    /// Colour.
    pub colour: RGBColor,
    /// Dash pattern.
    pub dash: Dash,
    /// Width in pixels.
    pub width: u32,
    /// Opacity in `[0, 1]`.
    pub opacity: f64,
}

impl Stroke {
    /// A solid, 2 px, opaque line.
    #[must_use]
    pub fn new(colour: RGBColor) -> Self {
        Self {
            colour,
            dash: Dash::Solid,
            width: 2,
            opacity: 1.0,
        }
    }

    /// Palette colour `k`, solid.
    #[must_use]
    pub fn palette(k: usize) -> Self {
        Self::new(colour(k))
    }

    /// With dash pattern `dash`.
    #[must_use]
    pub fn dash(mut self, dash: Dash) -> Self {
        self.dash = dash;
        self
    }

    /// With width `w` pixels.
    #[must_use]
    pub fn width(mut self, w: u32) -> Self {
        self.width = w;
        self
    }

    /// With opacity `a`.
    #[must_use]
    pub fn opacity(mut self, a: f64) -> Self {
        self.opacity = a.clamp(0.0, 1.0);
        self
    }

    pub(crate) fn shape(&self) -> ShapeStyle {
        ShapeStyle::from(&self.colour.mix(self.opacity)).stroke_width(self.width)
    }

    /// (dash, gap) in pixels; `None` for solid.
    pub(crate) fn pattern(&self) -> Option<(u32, u32)> {
        match self.dash {
            Dash::Solid => None,
            Dash::Dashed => Some((12, 7)),
            Dash::Dotted => Some((3, 5)),
        }
    }
}

/// A linear f64 axis with given tick positions (bold, labelled ones and
/// light grid lines), for log and symmetric-log axes drawn in mapped units.
#[derive(Debug, Clone)]
pub(crate) struct TickAxis {
    pub(crate) lo: f64,
    pub(crate) hi: f64,
    pub(crate) bold: Vec<f64>,
    pub(crate) light: Vec<f64>,
}

impl TickAxis {
    pub(crate) fn new(lo: f64, hi: f64, bold: Vec<f64>, light: Vec<f64>) -> Self {
        Self {
            lo,
            hi,
            bold,
            light,
        }
    }
}

impl plotters::coord::ranged1d::Ranged for TickAxis {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let span = self.hi - self.lo;
        let f = if span > 0.0 {
            (value - self.lo) / span
        } else {
            0.5
        };
        let px = f64::from(limit.0) + f * f64::from(limit.1 - limit.0);
        px.clamp(-1e7, 1e7).round() as i32
    }

    fn key_points<H: plotters::coord::ranged1d::KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.light.clone()
        } else {
            self.bold.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

/// Draws a polyline given in pixel coordinates of `area` with `stroke`.
pub(crate) fn polyline<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    points: Vec<(i32, i32)>,
    stroke: &Stroke,
) -> Result<(), String> {
    if points.len() < 2 {
        return Ok(());
    }
    let style = stroke.shape();
    match stroke.pattern() {
        None => area.draw(&PathElement::new(points, style)),
        Some((d, g)) => area.draw(&plotters::element::DashedPathElement::new(
            points, d, g, style,
        )),
    }
    .map_err(to_msg)
}

pub(crate) fn to_msg(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// Fonts for one backend. plotters' SVG backend writes `font-size` = size /
/// 1.24 (converted to glyph outlines at that em size); its raster text
/// renderer takes the size as ascent − descent. `scale` makes both render
/// at the same em size, so every layout decision (made with
/// [`text_width`]) is the same in both files.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ctx {
    pub(crate) scale: f64,
}

impl Ctx {
    pub(crate) fn svg() -> Self {
        Self { scale: 1.24 }
    }

    pub(crate) fn png() -> Self {
        Self {
            scale: metrics().height_per_em,
        }
    }

    /// The embedded font at `em` pixels per em.
    pub(crate) fn font(&self, em: f64) -> TextStyle<'static> {
        TextStyle::from((FONT_FAMILY, em * self.scale).into_font())
    }
}

struct Metrics {
    height_per_em: f64,
    advance: Box<dyn Fn(char, Option<char>) -> f64 + Send + Sync>,
}

fn metrics() -> &'static Metrics {
    use ab_glyph::Font as _;
    static M: OnceLock<Metrics> = OnceLock::new();
    M.get_or_init(|| match ab_glyph::FontRef::try_from_slice(FONT_TTF) {
        Ok(f) => {
            let upem = f64::from(f.units_per_em().unwrap_or(2048.0));
            let h = f64::from(f.ascent_unscaled() - f.descent_unscaled()) / upem;
            Metrics {
                height_per_em: if h.is_finite() && h > 0.5 { h } else { 1.0 },
                advance: Box::new(move |c, prev| {
                    let id = f.glyph_id(c);
                    let kern = prev.map_or(0.0, |p| f.kern_unscaled(f.glyph_id(p), id));
                    f64::from(f.h_advance_unscaled(id) + kern) / upem
                }),
            }
        }
        Err(_) => Metrics {
            height_per_em: 1.0,
            advance: Box::new(|_, _| 0.6),
        },
    })
}

/// Width in pixels of `text` set in the embedded font at `em` pixels per em.
#[must_use]
pub fn text_width(text: &str, em: f64) -> f64 {
    let m = metrics();
    let mut w = 0.0;
    let mut prev = None;
    for c in text.chars() {
        w += (m.advance)(c, prev);
        prev = Some(c);
    }
    w * em
}

/// The y axis mapping of a line chart.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub enum YScale {
    /// Linear axis.
    #[default]
    Linear,
    /// Base-10 logarithmic axis with decade ticks `10ⁿ`; values `<= 0` are
    /// not drawn.
    Log,
    /// Symmetric log: `y ↦ y/c` for `|y| ≤ c`, `sign(y)·(1 + log10(|y|/c))`
    /// beyond (`c = linthresh`): linear near zero, logarithmic beyond, for
    /// series of both signs or with exact zeros spanning many decades.
    /// Ticks at `0, ±c, ±10c, …`; the linear band `|y| ≤ c` is shaded and
    /// labelled in the plot. `linthresh` must be finite and positive
    /// (otherwise `1` is used).
    Symlog {
        /// Half-width of the linear region around zero.
        linthresh: f64,
    },
}

fn sane_linthresh(c: f64) -> f64 {
    if c.is_finite() && c > 0.0 { c } else { 1.0 }
}

impl YScale {
    /// The mapped value of `y` (NaN where it cannot be drawn).
    pub(crate) fn forward(self, y: f64) -> f64 {
        match self {
            Self::Linear => y,
            Self::Log => {
                if y > 0.0 {
                    y.log10()
                } else {
                    f64::NAN
                }
            }
            Self::Symlog { linthresh } => {
                let c = sane_linthresh(linthresh);
                let a = y.abs();
                if a <= c {
                    y / c
                } else {
                    y.signum() * (1.0 + (a / c).log10())
                }
            }
        }
    }

    /// The data value at mapped value `v`.
    pub(crate) fn inverse(self, v: f64) -> f64 {
        match self {
            Self::Linear => v,
            Self::Log => 10f64.powf(v),
            Self::Symlog { linthresh } => {
                let c = sane_linthresh(linthresh);
                if v.abs() <= 1.0 {
                    v * c
                } else {
                    v.signum() * c * 10f64.powf(v.abs() - 1.0)
                }
            }
        }
    }

    /// Bold (labelled) and light tick positions in mapped units within
    /// `[v0, v1]`; `None` for the linear scale (plotters' own ticks).
    pub(crate) fn ticks(self, v0: f64, v1: f64) -> Option<(Vec<f64>, Vec<f64>)> {
        let in_range = |v: &f64| *v >= v0 - 1e-9 && *v <= v1 + 1e-9;
        match self {
            Self::Linear => None,
            Self::Log => {
                let (a, b) = (v0.floor() as i64, v1.ceil() as i64);
                let decades = (b - a).max(1);
                let step = ((decades as f64 / 10.0).ceil() as i64).max(1);
                let bold: Vec<f64> = (a..=b)
                    .filter(|e| e.rem_euclid(step) == 0)
                    .map(|e| e as f64)
                    .filter(in_range)
                    .collect();
                let light: Vec<f64> = if step == 1 {
                    (a..=b)
                        .flat_map(|e| (2..10).map(move |m| e as f64 + f64::from(m).log10()))
                        .filter(in_range)
                        .collect()
                } else {
                    (a..=b).map(|e| e as f64).filter(in_range).collect()
                };
                Some((bold, light))
            }
            Self::Symlog { .. } => {
                let hi = v0.abs().max(v1.abs()).ceil() as i64;
                let decades = (hi - 1).max(1);
                let step = ((decades as f64 / 6.0).ceil() as i64).max(1);
                let mut bold = vec![0.0];
                let mut light = Vec::new();
                for k in 1..=hi.max(1) {
                    let on = (k - 1) % step == 0;
                    for s in [1.0, -1.0] {
                        let v = s * k as f64;
                        if on {
                            bold.push(v);
                        } else {
                            light.push(v);
                        }
                        if step == 1 {
                            for m in 2..10 {
                                light.push(s * (k as f64 + f64::from(m).log10()));
                            }
                        }
                    }
                }
                for s in [0.5, -0.5] {
                    light.push(s);
                }
                bold.retain(in_range);
                light.retain(in_range);
                bold.sort_by(f64::total_cmp);
                light.sort_by(f64::total_cmp);
                Some((bold, light))
            }
        }
    }

    /// Tick label at mapped value `v`.
    pub(crate) fn label(self, v: f64) -> String {
        match self {
            Self::Linear => tick_label(v),
            Self::Log => power_label(v),
            Self::Symlog { .. } => {
                if v.abs() < 1e-9 {
                    return "0".into();
                }
                let y = self.inverse(v);
                let e = y.abs().log10();
                if (e - e.round()).abs() < 1e-9 {
                    let s = power_label(e.round());
                    if y < 0.0 { format!("−{s}") } else { s }
                } else {
                    tick_label(y).replace('-', "−")
                }
            }
        }
    }

    /// The linear band `[−c, c]` in mapped units (symlog only).
    pub(crate) fn linear_band(self) -> Option<(f64, f64, f64)> {
        match self {
            Self::Symlog { linthresh } => Some((-1.0, 1.0, sane_linthresh(linthresh))),
            _ => None,
        }
    }
}

/// `10ⁿ` for integer `e` (real superscripts), otherwise the value.
#[must_use]
pub fn power_label(e: f64) -> String {
    if (e - e.round()).abs() < 1e-9 && e.abs() < 400.0 {
        let n = e.round() as i64;
        if n == 0 {
            return "1".into();
        }
        if n == 1 {
            return "10".into();
        }
        let mut s = String::from("10");
        s.push_str(&superscript(n));
        s
    } else {
        tick_label(10f64.powf(e))
    }
}

/// The integer `n` in superscript digits (`−3` → `⁻³`).
#[must_use]
pub fn superscript(n: i64) -> String {
    const SUP: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::new();
    if n < 0 {
        s.push('⁻');
    }
    for c in n.unsigned_abs().to_string().chars() {
        s.push(SUP[c.to_digit(10).unwrap_or(0) as usize]);
    }
    s
}

/// A compact label for `v`: up to four decimals, or `1.5e-4` style outside
/// `[10⁻³, 10⁵)`.
#[must_use]
pub fn tick_label(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return if v.is_finite() {
            "0".into()
        } else {
            format!("{v}")
        };
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.2e}");
        if let Some((m, e)) = s.split_once('e') {
            let m = m.trim_end_matches('0').trim_end_matches('.');
            return format!("{m}e{e}");
        }
        return s;
    }
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

/// CIE 1976 colour difference ΔE*ab of two sRGB colours (D65 white).
///
/// References: CIE 15:2004 Colorimetry; IEC 61966-2-1 (sRGB).
#[must_use]
pub fn delta_e(a: RGBColor, b: RGBColor) -> f64 {
    let (la, lb) = (lab(a), lab(b));
    ((la[0] - lb[0]).powi(2) + (la[1] - lb[1]).powi(2) + (la[2] - lb[2]).powi(2)).sqrt()
}

fn lab(c: RGBColor) -> [f64; 3] {
    let lin = |u: u8| {
        let v = f64::from(u) / 255.0;
        if v <= 0.04045 {
            v / 12.92
        } else {
            ((v + 0.055) / 1.055).powf(2.4)
        }
    };
    let (r, g, b) = (lin(c.0), lin(c.1), lin(c.2));
    let x = (0.4124 * r + 0.3576 * g + 0.1805 * b) / 0.950_47;
    let y = 0.2126 * r + 0.7152 * g + 0.0722 * b;
    let z = (0.0193 * r + 0.1192 * g + 0.9505 * b) / 1.088_83;
    let f = |t: f64| {
        if t > 216.0 / 24389.0 {
            t.cbrt()
        } else {
            (24389.0 / 27.0 * t + 16.0) / 116.0
        }
    };
    let (fx, fy, fz) = (f(x), f(y), f(z));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}
