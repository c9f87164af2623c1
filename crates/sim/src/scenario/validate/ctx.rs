//! The scalar, vector and matrix checks every section uses; errors carry
//! the value's span.

use std::ops::Range;

use nalgebra::DMatrix;
use toml::Spanned;

use super::{Ctx, SpanMap};
use crate::scenario::raw::RawMatrix;
use crate::scenario::{ScenarioError, line_col};

impl Ctx<'_> {
    /// The 1-based (line, column) in the file of offset `at` of the text the
    /// spans refer to (the file, the split reader's header document, or one
    /// of its chunks).
    pub(super) fn line_col(&self, at: usize) -> (usize, usize) {
        match self.map {
            SpanMap::File => line_col(self.src, at),
            SpanMap::Header(split) => line_col(self.src, split.header_to_src(at)),
            SpanMap::Chunk { start, line } => {
                // Chunks start at a line start: columns are the file's.
                let (l, c) = line_col(&self.src[start..], at);
                (line + l - 1, c)
            }
        }
    }

    /// (field, line, column) of a span.
    pub(super) fn origin(&self, span: Range<usize>, field: String) -> (String, usize, usize) {
        let (line, column) = self.line_col(span.start);
        (field, line, column)
    }

    pub(in crate::scenario) fn err(
        &self,
        span: Range<usize>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> ScenarioError {
        let (line, column) = self.line_col(span.start);
        ScenarioError {
            file: self.file.to_owned(),
            line,
            column,
            field: field.into(),
            message: message.into(),
        }
    }

    pub(super) fn matrix(
        &self,
        m: &Spanned<RawMatrix>,
        field: &str,
        rows: Option<usize>,
        cols: Option<usize>,
    ) -> Result<DMatrix<f64>, ScenarioError> {
        let span = m.span();
        let data = m.get_ref();
        let nr = data.len();
        if nr == 0 {
            return Err(self.err(span, field, "matrix has no rows"));
        }
        let nc = data[0].len();
        if nc == 0 {
            return Err(self.err(span, field, "matrix has empty rows"));
        }
        if let Some((k, row)) = data.iter().enumerate().find(|(_, r)| r.len() != nc) {
            return Err(self.err(
                span,
                field,
                format!(
                    "row {} has {} entries, row 1 has {nc}: rows must have equal length",
                    k + 1,
                    row.len()
                ),
            ));
        }
        let want_r = rows.map_or_else(|| "any".to_owned(), |r| r.to_string());
        let want_c = cols.map_or_else(|| "any".to_owned(), |c| c.to_string());
        if rows.is_some_and(|r| r != nr) || cols.is_some_and(|c| c != nc) {
            return Err(self.err(
                span,
                field,
                format!("matrix is {nr}×{nc}, expected {want_r}×{want_c}"),
            ));
        }
        if let Some((i, j, v)) = data
            .iter()
            .enumerate()
            .flat_map(|(i, r)| r.iter().enumerate().map(move |(j, v)| (i, j, *v)))
            .find(|(_, _, v)| !v.is_finite())
        {
            return Err(self.err(
                span,
                field,
                format!("entry ({}, {}) is {v}: must be finite", i + 1, j + 1),
            ));
        }
        Ok(DMatrix::from_fn(nr, nc, |i, j| data[i][j]))
    }

    pub(super) fn vector(
        &self,
        v: &Spanned<Vec<f64>>,
        field: &str,
        len: usize,
    ) -> Result<Vec<f64>, ScenarioError> {
        let data = v.get_ref();
        if data.len() != len {
            return Err(self.err(
                v.span(),
                field,
                format!("has {} entries, expected {len}", data.len()),
            ));
        }
        if let Some((k, x)) = data.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(self.err(
                v.span(),
                field,
                format!("entry {} is {x}: must be finite", k + 1),
            ));
        }
        Ok(data.clone())
    }

    pub(in crate::scenario) fn positive(
        &self,
        v: &Spanned<f64>,
        field: &str,
    ) -> Result<f64, ScenarioError> {
        let x = *v.get_ref();
        if !(x.is_finite() && x > 0.0) {
            return Err(self.err(v.span(), field, format!("is {x}: must be finite and > 0")));
        }
        Ok(x)
    }

    pub(in crate::scenario) fn finite(
        &self,
        v: &Spanned<f64>,
        field: &str,
    ) -> Result<f64, ScenarioError> {
        let x = *v.get_ref();
        if !x.is_finite() {
            return Err(self.err(v.span(), field, format!("is {x}: must be finite")));
        }
        Ok(x)
    }
}
