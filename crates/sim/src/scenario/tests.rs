use super::*;

fn paper_with(replace: &str, with: &str) -> String {
    assert!(
        PAPER_TOML.contains(replace),
        "test edits a line that exists: {replace}"
    );
    PAPER_TOML.replacen(replace, with, 1)
}

fn err_of(src: &str) -> ScenarioError {
    match Scenario::from_toml_str(src, "test.toml") {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    }
}

#[test]
fn paper_scenario_parses_with_the_values_of_paper_md() {
    let s = Scenario::paper();
    assert_eq!(s.n_followers(), 6);
    assert_eq!(s.n_leaders(), 3);
    assert_eq!(s.leader_dim(), 2);
    assert_eq!(s.output_dim(), 2);
    assert_eq!(s.leaders[1].id, 8);
    assert_eq!(s.leaders[1].x0.as_slice(), &[0.0, 1.2]);
    assert_eq!(s.followers[4].a.nrows(), 3);
    assert_eq!(s.followers[4].b.ncols(), 2);
    assert_eq!(s.followers[2].b[(0, 1)], 1.0);
    assert_eq!(s.graph.follower_edges().len(), 7);
    assert_eq!(s.graph.pinning_edges().len(), 5);
    // 6 -> 1 with weight -1: follower 1 (index 0) receives from 6 (index 5).
    assert_eq!(s.graph.in_neighbours(0), &[(5, -1.0)]);
    // Leader 9 (index 2) pins follower 2 (index 1) with +1.
    assert_eq!(s.graph.pinning_of(1), &[(2, 1.0)]);
    assert_eq!(s.attacks.len(), 12);
    assert_eq!(s.simulation.t_end, 20.0);
    assert_eq!(s.simulation.record_interval, 0.01);
    assert_eq!(s.figures.mask_leader, 0);
    assert_eq!(s.figures.mask_follower, 1);
    let lm = s.leader_mask.as_ref().expect("leader mask");
    assert_eq!((lm.phi, lm.sigma, lm.delta), (0.5, 0.3, Some(0.3)));
    assert_eq!(lm.offset, vec![1.0, -1.0]);
    match &s.attacks[1].signal {
        AttackParams::Exponential {
            k,
            kappa,
            from_onset,
            onset,
            end,
        } => {
            assert_eq!(k, &vec![-3.2, 2.1]);
            assert_eq!(kappa, &vec![0.23, 0.45]);
            assert!(!from_onset);
            assert_eq!((*onset, *end), (8.0, None));
        }
        other => panic!("expected exponential, got {other:?}"),
    }
    assert_eq!(s.attacks[1].layer, AttackLayer::Observer);
}

#[test]
fn unknown_key_is_rejected_with_line_and_field() {
    let src = paper_with("alpha = 1.0 ", "alpha = 1.0\nalhpa = 2.0 ");
    let e = err_of(&src);
    assert_eq!(e.file, "test.toml");
    // The field path of the unknown key (integrity work: paths, not bare names).
    assert_eq!(e.field, "gains.alhpa");
    let line = src
        .lines()
        .position(|l| l.starts_with("alhpa"))
        .expect("line")
        + 1;
    assert_eq!(e.line, line, "{e}");
    assert!(
        e.to_string().starts_with(&format!("test.toml:{line}:")),
        "{e}"
    );
}

#[test]
fn wrong_shape_names_the_matrix_and_expected_size() {
    let src = paper_with("B = [[0.5, 1.0], [1.0, 0.5]]", "B = [[0.5, 1.0]]");
    let e = err_of(&src);
    assert_eq!(e.field, "follower_type.type_b.B");
    assert!(
        e.message.contains("1×2") && e.message.contains("expected 2×any"),
        "{e}"
    );
    let line = src
        .lines()
        .position(|l| l.starts_with("B = [[0.5, 1.0]]"))
        .expect("line")
        + 1;
    assert_eq!(e.line, line);
}

#[test]
fn ragged_matrix_and_non_finite_entries_are_rejected() {
    let e = err_of(&paper_with(
        "S = [[0.0, -2.0], [1.0, 0.0]]",
        "S = [[0.0, -2.0], [1.0]]",
    ));
    assert_eq!(e.field, "exosystem.S");
    assert!(e.message.contains("row 2 has 1 entries"), "{e}");
    let e = err_of(&paper_with(
        "S = [[0.0, -2.0], [1.0, 0.0]]",
        "S = [[0.0, -2.0], [nan, 0.0]]",
    ));
    assert!(e.message.contains("entry (2, 1) is NaN"), "{e}");
}

#[test]
fn graph_errors_name_the_edge() {
    let e = err_of(&paper_with(
        "{ from = 3, to = 4, weight = 1.0 }",
        "{ from = 3, to = 4, weight = 0.0 }",
    ));
    assert_eq!(e.field, "graph.edges[3].weight");
    let e = err_of(&paper_with(
        "{ from = 3, to = 4, weight = 1.0 }",
        "{ from = 4, to = 4, weight = 1.0 }",
    ));
    assert!(e.message.contains("self-loop on follower 4"), "{e}");
    let e = err_of(&paper_with(
        "{ from = 3, to = 4, weight = 1.0 }",
        "{ from = 1, to = 2, weight = 1.0 }",
    ));
    assert!(
        e.message
            .contains("duplicate edge 1 -> 2 (also graph.edges[1])"),
        "{e}"
    );
    let e = err_of(&paper_with(
        "{ leader = 8, follower = 3, gain = -1.0 }",
        "{ leader = 10, follower = 3, gain = -1.0 }",
    ));
    assert_eq!(e.field, "graph.pinning[3].leader");
}

#[test]
fn ids_must_follow_the_papers_labels() {
    let e = err_of(&paper_with("id = 8\n", "id = 3\n"));
    assert!(e.message.contains("leader ids must be 7..9"), "{e}");
    let e = err_of(&paper_with("id = 2\n", "id = 1\n"));
    assert!(e.message.contains("follower 1 given twice"), "{e}");
}

#[test]
fn invalid_numbers_are_rejected() {
    let e = err_of(&paper_with(
        "record_interval = 0.01",
        "record_interval = 0.0",
    ));
    assert_eq!(e.field, "simulation.record_interval");
    let e = err_of(&paper_with("t_end = 20.0", "t_end = -1.0"));
    assert_eq!(e.field, "simulation.t_end");
    let e = err_of(&paper_with("offset = [1.0, -1.0]", "offset = [1.0, 0.0]"));
    assert_eq!(e.field, "masks.leader.offset");
    let e = err_of(&paper_with("q = 1.0 ", "q = -1.0 "));
    assert_eq!(e.field, "gains.q");
    let e = err_of(&paper_with("version = 1", "version = 2"));
    assert_eq!((e.field.as_str(), e.line), ("version", 5));
}

#[test]
fn attack_errors_name_the_parameter() {
    let e = err_of(&paper_with("k = [2.3, -1.7]", "k = [2.3]"));
    assert_eq!(e.field, "attack[1].k");
    assert!(e.message.contains("expected 2"), "{e}");
    let e = err_of(&paper_with(
        "k = [2.3, -1.7]",
        "k = [2.3, -1.7]\nslope = [1.0, 1.0]",
    ));
    assert_eq!(e.field, "attack[1].slope");
    let e = err_of(&paper_with(
        "kind = \"exponential\"",
        "kind = \"exponentail\"",
    ));
    assert_eq!(e.field, "attack[1].kind");
    let e = err_of(&paper_with("layer = \"actuator\"", "layer = \"plant\""));
    assert_eq!(e.field, "attack[1].layer");
}

#[test]
fn toml_syntax_error_has_a_position() {
    let e = err_of("version = 1\n[exosystem\n");
    assert_eq!(e.line, 2, "{e}");
}

#[test]
fn line_col_counts_characters() {
    assert_eq!(line_col("ab\ncd", 0), (1, 1));
    assert_eq!(line_col("ab\ncd", 4), (2, 2));
    assert_eq!(line_col("é\nx", 3), (2, 1));
    assert_eq!(line_col("é", 1), (1, 1));
}

#[test]
fn integrator_method_names_parse_and_unknown_ones_list_bdf() {
    // The paper scenario names BDF, its default since issue 17.
    let s = Scenario::from_toml_str(PAPER_TOML, "test.toml").unwrap();
    assert_eq!(s.integrator.method, IntegratorMethod::Bdf);
    assert_eq!(crate::run::method_of(&s), crate::integrate::Method::Bdf);
    let src = paper_with("method = \"bdf\"", "method = \"rosenbrock\"");
    let s = Scenario::from_toml_str(&src, "test.toml").unwrap();
    assert_eq!(s.integrator.method, IntegratorMethod::Rosenbrock);
    // No method at all: BDF as well.
    let s = Scenario::from_toml_str(&paper_with("method = \"bdf\"\n", ""), "test.toml").unwrap();
    assert_eq!(s.integrator.method, IntegratorMethod::Bdf);
    let e = err_of(&paper_with("method = \"bdf\"", "method = \"bdf2\""));
    let msg = e.to_string();
    assert!(
        msg.contains("integrator.method") && msg.contains("`bdf`"),
        "{msg}"
    );
}

/// A generated scenario of `n` followers (types, graph, two attacks each).
fn generated(n: usize) -> String {
    crate::generate::generate_scenario(n, 7)
}

/// Byte offset of the `nth` (1-based) occurrence of `needle` in `src`.
fn nth_offset(src: &str, needle: &str, nth: usize) -> usize {
    src.match_indices(needle)
        .nth(nth - 1)
        .expect("occurrence")
        .0
}

/// The split route reads the file itself (no fallback) and gives the
/// whole-document parse's scenario.
fn assert_split_equals_whole(src: &str) {
    let split = split::split(src).expect("the file is split");
    let by_split = validate::Ctx::new(src, "t.toml")
        .scenario_split(&split)
        .expect("the split route accepts the file");
    let whole = Scenario::from_toml_str_whole(src, "t.toml").expect("valid");
    assert!(by_split == whole, "split and whole-document parses differ");
    assert_eq!(&*by_split.source, src);
}

#[test]
fn split_reader_gives_the_whole_document_scenario() {
    assert_split_equals_whole(PAPER_TOML);
    assert_split_equals_whole(&generated(1));
    assert_split_equals_whole(&generated(40));
    // Larger than one chunk of blocks and of edges.
    let big = generated(2000);
    let split = split::split(&big).expect("split");
    assert!(split.followers.len() > 1 && split.attacks.len() > 1 && split.edges.len() > 1);
    assert_split_equals_whole(&big);
    // Followers with their own matrices: origins in the follower blocks.
    let own = PAPER_TOML.replacen(
        "type = \"type_a\"",
        "A = [[-2.0, 1.0], [0.0, -3.0]]\ntype = \"type_a\"",
        2,
    );
    assert_ne!(own, PAPER_TOML);
    assert_split_equals_whole(&own);
}

#[test]
fn headers_inside_strings_and_comments_are_read_as_text() {
    let base = generated(5);
    let line = base
        .lines()
        .find(|l| l.starts_with("description = "))
        .expect("a description line");
    for quote in ["\"\"\"", "'''"] {
        let text = format!(
            "{quote}\n[[follower]]\nid = 99\n[[attack]]\nfollower = 1\n[graph]\nedges = [\n{quote}"
        );
        let src = base
            .replacen(line, &format!("description = {text}"), 1)
            .replacen("\n[[leader]]", "\n# [[follower]] [[attack]]\n[[leader]]", 1);
        let s = Scenario::from_toml_str(&src, "t.toml").unwrap();
        assert_eq!(s.n_followers(), 5);
        assert_eq!(s.attacks.len(), 10);
        assert!(
            s.description
                .starts_with("[[follower]]\nid = 99\n[[attack]]\nfollower = 1\n[graph]"),
            "{}",
            s.description
        );
        assert_split_equals_whole(&src);
    }
}

#[test]
fn errors_inside_blocks_point_at_the_file_position() {
    let src = generated(6);
    // A wrong x0 length in the 3rd follower (a validation error).
    let at = nth_offset(&src, "\n[[follower]]", 3);
    let x0 = at + src[at..].find("x0 = [").unwrap() + "x0 = ".len();
    let end = x0 + src[x0..].find(']').unwrap() + 1;
    let bad = format!("{}[1.0]{}", &src[..x0], &src[end..]);
    let e = err_of(&bad);
    assert_eq!(e.field, "follower[3].x0", "{e}");
    assert_eq!((e.line, e.column), line_col(&bad, x0), "{e}");
    // An unknown key in the 3rd follower (a TOML deserialisation error).
    let id = at + src[at..].find("id = ").unwrap();
    let bad = format!("{}bogus = 1\n{}", &src[..id], &src[id..]);
    let e = err_of(&bad);
    assert_eq!(e.field, "follower[3].bogus", "{e}");
    assert_eq!(e.line, line_col(&bad, id).0, "{e}");
    assert!(e.message.contains("unknown field"), "{e}");
    // A duplicate key in the 3rd follower.
    let bad = format!("{}id = 3\n{}", &src[..id], &src[id..]);
    let e = err_of(&bad);
    assert!(e.message.contains("duplicate key"), "{e}");
    assert_eq!(e.line, line_col(&bad, id).0 + 1, "{e}");
    // A misspelt kind in the last attack.
    let last = src.rfind("kind = \"exponential\"").unwrap() + "kind = ".len();
    let bad = format!("{}\"exponentail\"{}", &src[..last], &src[last + 13..]);
    let e = err_of(&bad);
    assert_eq!(e.field, "attack[12].kind", "{e}");
    assert_eq!((e.line, e.column), line_col(&bad, last), "{e}");
    // A syntax error in the last attack.
    let bad = format!("{}{}", &src[..last], &src[last + 1..]);
    let e = err_of(&bad);
    assert_eq!(e.line, line_col(&bad, last).0, "{e}");
    // An edge error names the edge as written in the array.
    let w = nth_offset(&src, "weight = ", 5) + "weight = ".len();
    let wend = w + src[w..].find(' ').unwrap();
    let bad = format!("{}0.0{}", &src[..w], &src[wend..]);
    let e = err_of(&bad);
    assert_eq!(e.field, "graph.edges[5].weight", "{e}");
    assert_eq!(e.line, line_col(&bad, w).0, "{e}");
    // Each is the whole-document parse's error.
    assert_eq!(
        Some(e),
        Scenario::from_toml_str_whole(&bad, "test.toml").err()
    );
}

#[test]
fn follower_tables_outside_the_blocks_are_not_split_apart() {
    let src = generated(3);
    // A sub-table of the last follower and a root-level `attack` key are the
    // whole-document parse's business (errors here, as before).
    let bad = format!("{src}\n[follower.extra]\nx = 1\n");
    assert_eq!(
        Some(err_of(&bad)),
        Scenario::from_toml_str_whole(&bad, "test.toml").err()
    );
    let bad = format!("attack = []\n{src}");
    assert!(split::split(&bad).is_none());
    assert_eq!(
        Some(err_of(&bad)),
        Scenario::from_toml_str_whole(&bad, "test.toml").err()
    );
    // An inline table for `edges` is the whole-document parse's type error.
    let start = src.find("edges = [").unwrap() + "edges = ".len();
    let end = start + src[start..].find("\n]\n").unwrap() + 2;
    let bad = format!("{}{{}}{}", &src[..start], &src[end..]);
    assert_eq!(
        Some(err_of(&bad)),
        Scenario::from_toml_str_whole(&bad, "test.toml").err()
    );
    // Quoted headers are the same arrays of tables.
    let quoted = src.replace("[[follower]]", "[[\"follower\"]]");
    let s = Scenario::from_toml_str(&quoted, "t.toml").unwrap();
    assert_eq!(s.n_followers(), 3);
}
