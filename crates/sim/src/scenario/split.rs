//! The split reader of large scenario files: one pass of the TOML lexer
//! (lazy, token by token: a `[[follower]]` inside a string or a multi-line
//! string is one string token, never a header) finds the top-level
//! `[[follower]]` and `[[attack]]` blocks and the `edges = [...]` array of
//! `[graph]`. Everything else, the *header document*, is parsed as one TOML
//! document; the blocks and the array elements are parsed in chunks of
//! consecutive entries of at most [`CHUNK_BYTES`] of text each. Peak memory
//! then no longer holds a parse tree of the whole file, only of the header
//! document and one chunk.
//!
//! The header document is the file with the blocks cut out (each cut runs
//! from the start of a block header's line to the start of the next header's
//! line, so the pieces join at line starts) and the `edges` array replaced by
//! `[]`; [`Split::header_to_src`] maps its offsets back to the file.
//!
//! The split is only a faster route to the same [`Scenario`]: the caller
//! falls back to the whole-document parse when the split is not applicable
//! ([`split`] returns `None`) and whenever the split route reports any error,
//! so every error message (and which error a file with several gets) is the
//! whole-document parse's.
//!
//! [`Scenario`]: super::Scenario

use std::ops::Range;

use toml_parser::Source;
use toml_parser::lexer::TokenKind;

/// Largest text of one chunk of blocks or array elements (a single larger
/// block is one chunk).
pub(super) const CHUNK_BYTES: usize = 64 << 10;

/// Consecutive entries of one kind, parsed together.
#[derive(Debug, Clone)]
pub(super) struct Chunk {
    /// Byte range in the file.
    pub(super) range: Range<usize>,
    /// 1-based line of `range.start` (a line start).
    pub(super) line: usize,
}

/// A scenario file cut into its header document and chunks.
#[derive(Debug)]
pub(super) struct Split {
    /// The header document's text.
    pub(super) header: String,
    /// (offset in `header`, offset in the file) where each piece of the
    /// header document starts, in order.
    pieces: Vec<(usize, usize)>,
    /// Chunks of `[[follower]]` blocks, in file order.
    pub(super) followers: Vec<Chunk>,
    /// Number of `[[follower]]` blocks.
    pub(super) n_followers: usize,
    /// Chunks of `[[attack]]` blocks, in file order.
    pub(super) attacks: Vec<Chunk>,
    /// Chunks of the `[graph]` `edges` array's elements (the text between
    /// the brackets, cut after separating commas), in order.
    pub(super) edges: Vec<Chunk>,
}

impl Split {
    /// The file offset of offset `at` of the header document.
    pub(super) fn header_to_src(&self, at: usize) -> usize {
        let k = self.pieces.partition_point(|(h, _)| *h <= at);
        match k.checked_sub(1).map(|k| self.pieces[k]) {
            Some((h, s)) => s + (at - h),
            None => at,
        }
    }
}

/// What a top-level region of the file is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Region {
    /// Part of the header document.
    Header,
    /// A `[[follower]]` block.
    Follower,
    /// An `[[attack]]` block.
    Attack,
}

/// Cuts `src` into its header document and chunks; `None` when there is
/// nothing to cut (no blocks and no `edges` array) or the file has a form the
/// split does not handle (a second `edges` key in `[graph]`, a root-level
/// `follower` or `attack` key, a header without its `]`), which then goes
/// through the whole-document parse.
pub(super) fn split(src: &str) -> Option<Split> {
    // Top-level headers: (start of their line, region they open).
    let mut cuts: Vec<(usize, Region)> = Vec::new();
    // The `edges` array: offset of `[`, offset after `]`, cut points after commas.
    let mut edges: Option<(usize, Option<usize>)> = None;
    let mut edge_cuts: Vec<usize> = Vec::new();

    let mut tokens = Source::new(src).lex().peekable();
    let mut depth: usize = 0; // bracket depth inside a value
    let mut line_start = 0usize; // offset of the current line's start
    let mut content = false; // a non-blank token on this line (at depth 0)
    let mut after_eq = false; // the `=` of a key-value was seen (at depth 0)
    let mut in_graph = false; // the current table is exactly `[graph]`
    let mut key = String::new(); // the key text of the current key-value line
    // Inside the streamed `edges` array: depth of its `[`, last cut offset.
    let mut in_edges: Option<usize> = None;
    let mut last_edge_cut = 0usize;

    while let Some(tok) = tokens.next() {
        let span = tok.span();
        let text = &src[span.start()..span.end()];
        match tok.kind() {
            TokenKind::Eof => break,
            TokenKind::Newline => {
                if depth == 0 {
                    content = false;
                    after_eq = false;
                    key.clear();
                }
                line_start = span.end();
            }
            TokenKind::Whitespace | TokenKind::Comment => {}
            TokenKind::LeftSquareBracket if depth == 0 && !content => {
                // A table header at the start of a line.
                content = true;
                let array = matches!(
                    tokens.peek().map(toml_parser::lexer::Token::kind),
                    Some(TokenKind::LeftSquareBracket)
                );
                if array {
                    tokens.next();
                }
                let mut name = String::new();
                loop {
                    let t = tokens.next()?;
                    match t.kind() {
                        TokenKind::RightSquareBracket => break,
                        // A header without its `]`: the whole-document parse reports it.
                        TokenKind::Newline | TokenKind::Eof => return None,
                        _ => name.push_str(&src[t.span().start()..t.span().end()]),
                    }
                }
                let name = name.trim();
                let region = match (array, name) {
                    (true, "follower") => Region::Follower,
                    (true, "attack") => Region::Attack,
                    _ => Region::Header,
                };
                in_graph = !array && name == "graph";
                cuts.push((line_start, region));
            }
            TokenKind::LeftSquareBracket | TokenKind::LeftCurlyBracket => {
                content = true;
                let array = tok.kind() == TokenKind::LeftSquareBracket;
                if depth == 0 && after_eq && array && in_graph && key.trim() == "edges" {
                    if edges.is_some() {
                        return None;
                    }
                    edges = Some((span.start(), None));
                    in_edges = Some(depth + 1);
                    last_edge_cut = span.end();
                }
                depth += 1;
            }
            TokenKind::RightSquareBracket | TokenKind::RightCurlyBracket => {
                content = true;
                if in_edges == Some(depth) {
                    in_edges = None;
                    if let Some(e) = edges.as_mut() {
                        e.1 = Some(span.end());
                    }
                }
                depth = depth.saturating_sub(1);
            }
            TokenKind::Comma => {
                content = true;
                if in_edges == Some(depth) && span.end() - last_edge_cut >= CHUNK_BYTES {
                    edge_cuts.push(span.end());
                    last_edge_cut = span.end();
                }
            }
            TokenKind::Equals => {
                content = true;
                if depth == 0 && !after_eq {
                    after_eq = true;
                    // A root-level `follower` or `attack` key (`attack = []`,
                    // `follower.x = 1`) next to the blocks: the
                    // whole-document parse decides.
                    let first = key.split('.').next().unwrap_or("");
                    let first = first.trim().trim_matches(['"', '\'']);
                    if cuts.is_empty() && matches!(first, "follower" | "attack") {
                        return None;
                    }
                }
            }
            _ => {
                content = true;
                if depth == 0 && !after_eq {
                    key.push_str(text);
                }
            }
        }
    }
    let edges = match edges {
        // An unclosed array: the whole-document parse reports it.
        Some((_, None)) => return None,
        Some((open, Some(close))) => Some((open, close)),
        None => None,
    };
    if edges.is_none() && !cuts.iter().any(|(_, r)| *r != Region::Header) {
        return None;
    }
    Some(assemble(src, &cuts, edges, &edge_cuts))
}

/// Builds the header document and the chunks from the cut points.
fn assemble(
    src: &str,
    cuts: &[(usize, Region)],
    edges: Option<(usize, usize)>,
    edge_cuts: &[usize],
) -> Split {
    // Regions: (start, end, kind), the text before the first header being header.
    let mut regions: Vec<(usize, usize, Region)> = Vec::new();
    let mut prev = (0usize, Region::Header);
    for &(at, r) in cuts {
        regions.push((prev.0, at, prev.1));
        prev = (at, r);
    }
    regions.push((prev.0, src.len(), prev.1));

    let mut out = Split {
        header: String::new(),
        pieces: Vec::new(),
        followers: Vec::new(),
        n_followers: 0,
        attacks: Vec::new(),
        edges: Vec::new(),
    };
    // Line numbers of chunk starts, counted incrementally.
    let mut line = 1usize;
    let mut line_at = 0usize;
    let mut line_of = |at: usize| {
        line += src.as_bytes()[line_at..at]
            .iter()
            .filter(|b| **b == b'\n')
            .count();
        line_at = at;
        line
    };
    let push_header = |out: &mut Split, r: Range<usize>| {
        if !r.is_empty() {
            out.pieces.push((out.header.len(), r.start));
            out.header.push_str(&src[r]);
        }
    };
    for &(start, end, kind) in &regions {
        match kind {
            Region::Header => match edges {
                Some((open, close)) if start <= open && close <= end => {
                    push_header(&mut out, start..open);
                    out.pieces.push((out.header.len(), open));
                    out.header.push_str("[]");
                    push_header(&mut out, close..end);
                    let mut from = open + 1;
                    for &c in edge_cuts.iter().chain(std::iter::once(&(close - 1))) {
                        if c > from {
                            out.edges.push(Chunk {
                                range: from..c,
                                line: line_of(from),
                            });
                        }
                        from = c;
                    }
                }
                _ => push_header(&mut out, start..end),
            },
            Region::Follower | Region::Attack => {
                let list = if kind == Region::Follower {
                    out.n_followers += 1;
                    &mut out.followers
                } else {
                    &mut out.attacks
                };
                match list.last_mut() {
                    Some(c) if c.range.end == start && end - c.range.start <= CHUNK_BYTES => {
                        c.range.end = end;
                    }
                    _ => list.push(Chunk {
                        range: start..end,
                        line: line_of(start),
                    }),
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headers_inside_strings_are_not_cuts() {
        let src = "version = 1\nname = \"\"\"\n[[follower]]\nid = 9\n\"\"\"\n[graph]\n\
                   edges = [\n  { from = 1, to = 2, weight = 1.0 }, # [[attack]]\n]\n\
                   [[follower]]\nid = 1\n[[attack]]\nfollower = 1\n";
        let s = split(src).expect("split");
        assert_eq!(s.n_followers, 1);
        assert_eq!(s.followers.len(), 1);
        assert_eq!(&src[s.followers[0].range.clone()], "[[follower]]\nid = 1\n");
        assert_eq!(s.followers[0].line, 10);
        assert_eq!(s.attacks.len(), 1);
        assert_eq!(
            &src[s.attacks[0].range.clone()],
            "[[attack]]\nfollower = 1\n"
        );
        assert!(s.header.contains("[[follower]]\nid = 9"), "{}", s.header);
        assert!(s.header.contains("edges = []\n"), "{}", s.header);
        assert_eq!(s.edges.len(), 1);
        assert!(src[s.edges[0].range.clone()].contains("from = 1"));
        // Offsets of the header document map back to the file.
        let g = s.header.find("[graph]").unwrap();
        assert_eq!(s.header_to_src(g), src.find("[graph]").unwrap());
    }

    #[test]
    fn chunks_are_bounded_and_cover_every_block() {
        let mut src = String::from("version = 1\n[graph]\nedges = [\n");
        for k in 0..5000 {
            src.push_str(&format!("  {{ from = {k}, to = 2, weight = 1.0 }},\n"));
        }
        src.push_str("]\n");
        for k in 0..5000 {
            src.push_str(&format!("\n[[follower]]\nid = {k}\nx0 = [1.0, 2.0]\n"));
        }
        let s = split(&src).expect("split");
        assert_eq!(s.n_followers, 5000);
        assert!(s.followers.len() > 1);
        for w in s.followers.windows(2) {
            assert_eq!(w[0].range.end, w[1].range.start);
        }
        for c in s.followers.iter().chain(&s.edges) {
            assert!(c.range.len() <= CHUNK_BYTES + 64, "{}", c.range.len());
            assert_eq!(c.line, src[..c.range.start].matches('\n').count() + 1);
        }
        let elements: usize = s
            .edges
            .iter()
            .map(|c| src[c.range.clone()].matches("from").count())
            .sum();
        assert_eq!(elements, 5000);
    }
}
