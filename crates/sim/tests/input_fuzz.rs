//! Random-input driver of the CLI's scenario path: the bytes of the paper
//! scenario, corrupted at random (seeded SplitMix64: bytes replaced,
//! inserted or deleted, invalid UTF-8, truncation, duplicated lines), go
//! through what `paboc check FILE` does after reading the file:
//! [`decode_scenario_bytes`] and [`Scenario::from_toml_str`]. Nothing may
//! panic, and every rejection names a line inside the file (or line 0 for
//! file-level errors) and a non-empty field path, except the UTF-8 error,
//! which names the byte offset instead.
//!
//! `PABOC_FUZZ_ITERS` sets the number of inputs (default 3 000;
//! docs/hardening.md records the run with 10⁶).

use paboc_numeric::SplitMix64;
use paboc_sim::scenario::{PAPER_TOML, Scenario, decode_scenario_bytes};

const ALPHABET: &[u8] = b"0123456789.-+eE[]{}=,\"'#\n _abcxyz\xff\xc3\x00";

#[test]
fn random_corruptions_are_rejected_with_a_location_or_accepted() {
    let iters: u64 = std::env::var("PABOC_FUZZ_ITERS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3_000);
    let mut rng = SplitMix64::new(0x5eed_f022);
    let lines: Vec<&str> = PAPER_TOML.split_inclusive('\n').collect();
    let (mut ok, mut bad) = (0u64, 0u64);
    let start = std::time::Instant::now();
    for _ in 0..iters {
        let mut b = PAPER_TOML.as_bytes().to_vec();
        for _ in 0..1 + rng.next_u64() % 4 {
            if b.is_empty() {
                break;
            }
            let at = (rng.next_u64() as usize) % b.len();
            let ch = ALPHABET[(rng.next_u64() as usize) % ALPHABET.len()];
            match rng.next_u64() % 6 {
                0 => b.truncate(at),
                1 => b[at] = ch,
                2 => b.insert(at, ch),
                3 => {
                    b.remove(at);
                }
                4 => {
                    let l = lines[(rng.next_u64() as usize) % lines.len()];
                    b.splice(at..at, l.bytes()).for_each(drop);
                }
                _ => b.splice(at..at, b"\xff\xfe".iter().copied()).for_each(drop),
            }
        }
        let n_lines = b.iter().filter(|&&c| c == b'\n').count() + 1;
        let r = decode_scenario_bytes(b, "fuzz.toml")
            .and_then(|src| Scenario::from_toml_str(&src, "fuzz.toml"));
        match r {
            Ok(_) => ok += 1,
            Err(e) => {
                bad += 1;
                assert!(e.line <= n_lines, "{e}");
                assert!(!e.message.is_empty(), "{e:?}");
                if e.message.starts_with("invalid UTF-8") {
                    assert!(e.message.contains("byte offset"), "{e}");
                } else {
                    assert!(!e.field.is_empty(), "empty field: {e}");
                }
            }
        }
    }
    eprintln!(
        "scenario input driver: {iters} inputs ({ok} accepted, {bad} rejected) in {:.1} s",
        start.elapsed().as_secs_f64()
    );
    assert!(bad > 0);
}
