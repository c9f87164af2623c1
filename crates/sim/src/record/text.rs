//! Number-to-text conversion shared by the CSV and MCAP recorders.
//!
//! Every `f64` is converted with [`zmij`] (Schubfach/xjb, shortest correctly
//! rounded decimal), about 4–6× faster than `core::fmt`'s Grisu/Dragon path,
//! and its output is re-laid out into the format documented in the
//! [module docs](crate::record): `zmij` writes integers in fixed notation with
//! a trailing `.0` (`1.0`, `-0.0`) and positive exponents with a `+`
//! (`1e+16`); both are removed (`1`, `-0`, `1e16`). Its switch between fixed
//! and exponent notation is the same as ours (fixed for magnitudes in
//! `[1e-5, 1e16)` and zero).
//!
//! The digits are the shortest that parse back to the same `f64`, as with
//! `core::fmt`; where two shortest candidates are equally close to the exact
//! binary value (a decimal tie, e.g. `1067824573149455.25`), `zmij` picks the
//! even last digit (`…455.2`) and `core::fmt` the upper one (`…455.3`). Both
//! parse back to the recorded value bit-exactly; the files are equal in value
//! to those of `core::fmt`, byte-identical except in such ties (about 0.1 % of
//! random bit patterns, mostly integers above 2⁴⁹ with a fractional part).

/// Appends `v` to `out` in the recording format: shortest round-trip
/// decimal, fixed notation for `0` and magnitudes in `[1e-5, 1e16)`,
/// exponent notation (`1.5e-7`, `2e20`) otherwise; `NaN`, `inf`, `-inf` for
/// non-finite values. Allocation-free apart from growing `out`.
#[inline]
pub(crate) fn push_f64(out: &mut String, v: f64) {
    let mut buf = zmij::Buffer::new();
    let s = buf.format(v);
    let b = s.as_bytes();
    let n = b.len();
    // `x.0`: an integer in fixed notation (never produced in exponent form).
    if n >= 2 && b[n - 1] == b'0' && b[n - 2] == b'.' {
        out.push_str(&s[..n - 2]);
        return;
    }
    // `e+` within the last five bytes (`e+308` is the longest exponent).
    let tail = n.saturating_sub(5);
    if let Some(p) = b[tail..].iter().position(|&c| c == b'+') {
        let p = tail + p;
        out.push_str(&s[..p]);
        out.push_str(&s[p + 1..]);
        return;
    }
    out.push_str(s);
}

/// One row `(t, values...)` formatted once, as a CSV line, with the byte
/// range of every field so that other text encodings (the MCAP recorder's
/// JSON) reuse the digits instead of converting the numbers again.
#[derive(Debug, Clone, Default)]
pub(crate) struct FormattedRow {
    /// `t,v1,...,vn\n`.
    line: String,
    /// End (exclusive) of field `k` in `line`; field `k` starts after the
    /// comma that ends field `k - 1` (field 0 at byte 0).
    ends: Vec<usize>,
}

impl FormattedRow {
    /// Formats `t` and `values` (replacing the previous row).
    pub(crate) fn format(&mut self, t: f64, values: &[f64]) {
        self.line.clear();
        self.ends.clear();
        push_f64(&mut self.line, t);
        self.ends.push(self.line.len());
        for &v in values {
            self.line.push(',');
            push_f64(&mut self.line, v);
            self.ends.push(self.line.len());
        }
        self.line.push('\n');
    }

    /// The CSV line, `\n` included.
    pub(crate) fn csv_line(&self) -> &str {
        &self.line
    }

    /// The text of field `k` (0 is `t`, `k ≥ 1` is value `k - 1`).
    #[inline]
    pub(crate) fn field(&self, k: usize) -> &str {
        let start = if k == 0 { 0 } else { self.ends[k - 1] + 1 };
        &self.line[start..self.ends[k]]
    }

    /// Number of fields (`1 + values.len()`).
    pub(crate) fn len(&self) -> usize {
        self.ends.len()
    }
}
