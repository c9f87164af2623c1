//! Property test over TOML-ish input: random mutations of the paper scenario
//! (lines deleted, duplicated, numbers replaced by NaN/inf/huge/negative/strings,
//! truncation) never panic the parser, the assumption report or the design,
//! and every rejection is a `ScenarioError` with a non-empty field or message
//! and a line number within the file.

use paboc_sim::check::assumption_report;
use paboc_sim::design::design_all;
use paboc_sim::scenario::{PAPER_TOML, Scenario};
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence, RngSeed};

fn config(cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(0x5CE0_FA22),
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/proptest-regressions/scenario_fuzz.txt"
        )))),
        ..Config::default()
    }
}

const REPLACEMENTS: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "-1.0",
    "0.0",
    "1e-320",
    "\"x\"",
    "[]",
    "[[1.0]]",
    "-0.0",
    "99999999999999999999",
];

#[derive(Debug, Clone)]
enum Mutation {
    DeleteLine(usize),
    DuplicateLine(usize),
    ReplaceNumber(usize, usize),
    Truncate(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::DeleteLine),
        any::<usize>().prop_map(Mutation::DuplicateLine),
        (any::<usize>(), 0..REPLACEMENTS.len()).prop_map(|(a, b)| Mutation::ReplaceNumber(a, b)),
        any::<usize>().prop_map(Mutation::Truncate),
    ]
}

/// Byte ranges of the numbers (digits with sign, dot, exponent) in `src`.
fn numbers(src: &str) -> Vec<(usize, usize)> {
    let b = src.as_bytes();
    let mut out = Vec::new();
    let mut k = 0;
    while k < b.len() {
        if b[k].is_ascii_digit()
            && (k == 0 || !b[k - 1].is_ascii_alphanumeric() && b[k - 1] != b'_')
        {
            let start = if k > 0 && b[k - 1] == b'-' { k - 1 } else { k };
            let mut e = k;
            while e < b.len() && (b[e].is_ascii_digit() || b".eE+-".contains(&b[e])) {
                e += 1;
            }
            out.push((start, e));
            k = e;
        } else {
            k += 1;
        }
    }
    out
}

fn apply(src: &str, m: &Mutation) -> String {
    let lines: Vec<&str> = src.lines().collect();
    if lines.is_empty() {
        return src.to_owned();
    }
    match *m {
        Mutation::DeleteLine(i) => {
            let i = i % lines.len();
            let mut v = lines.clone();
            v.remove(i);
            v.join("\n")
        }
        Mutation::DuplicateLine(i) => {
            let i = i % lines.len();
            let mut v = lines.clone();
            v.insert(i, lines[i]);
            v.join("\n")
        }
        Mutation::ReplaceNumber(i, r) => {
            let nums = numbers(src);
            if nums.is_empty() {
                return src.to_owned();
            }
            let (a, b) = nums[i % nums.len()];
            format!("{}{}{}", &src[..a], REPLACEMENTS[r], &src[b..])
        }
        Mutation::Truncate(i) => {
            let mut cut = i % src.len();
            while !src.is_char_boundary(cut) {
                cut -= 1;
            }
            src[..cut].to_owned()
        }
    }
}

proptest! {
    #![proptest_config(config(96))]

    #[test]
    fn mutated_scenarios_never_panic_and_errors_are_located(
        muts in proptest::collection::vec(mutation(), 1..4)
    ) {
        let mut src = PAPER_TOML.to_owned();
        for m in &muts {
            if src.is_empty() {
                break;
            }
            src = apply(&src, m);
        }
        let n_lines = src.lines().count().max(1);
        match Scenario::from_toml_str(&src, "mutated.toml") {
            Ok(s) => {
                // The split reader accepts only what the whole-document parse
                // accepts, and gives the same scenario (its errors are that
                // parse's by construction).
                let whole = Scenario::from_toml_str_whole(&src, "mutated.toml");
                prop_assert!(whole.as_ref() == Ok(&s), "split and whole parses differ: {whole:?}");
                let _ = assumption_report(&s);
                let _ = design_all(&s);
            }
            Err(e) => {
                prop_assert!(!e.field.is_empty() || !e.message.is_empty(), "{e:?}");
                prop_assert_eq!(&e.file, "mutated.toml");
                // Line 0 means "whole file" (e.g. a missing table); otherwise in range.
                prop_assert!(e.line <= n_lines + 1, "line {} of {}: {e}", e.line, n_lines);
            }
        }
    }
}

#[test]
fn number_finder_sees_the_paper_numbers() {
    let nums = numbers("a = [1.0, -2.5e3]\nb_2 = 3");
    assert_eq!(nums, vec![(5, 8), (10, 16), (24, 25)]);
}
