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
