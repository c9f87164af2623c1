//! Random large scenarios for scaling studies (issue 7): `paboc generate`.
//!
//! [`generate_scenario`] writes a scenario file with N followers and M = 5
//! leaders on a random structurally balanced sparse signed digraph:
//!
//! - a hidden signature sᵢ ∈ {±1} for every agent (followers and leaders);
//!   every edge j → i has weight sᵢsⱼ·w and every pinning r → i gain sᵢs_r·w,
//!   w ∈ [0.5, 1.5), so the graph is structurally balanced by construction
//!   (Definition 1: the signature is the bipartition);
//! - leader reachability: followers are visited in a random order; the first
//!   M are pinned to leaders 1..M, each later one receives an edge from an
//!   earlier one (a random spanning forest rooted at pinned followers), and
//!   N/20 more pinnings are added at random;
//! - 2N further random edges (no self-loops, no duplicates), so the mean
//!   in-degree is 3;
//! - the paper's three follower types in turn (1, 2, 3, 1, ...), random
//!   x(0) ∈ [−2, 2), the paper's exosystem, gains, masks and horizon, with two
//!   changes: the follower mask's φᶠ is lowered to half the graph's gain
//!   margin when the paper's 0.5 would leave it ([`follower_mask_phi`]: with
//!   few pinned followers 1 + 0.5 exceeds c* and the masked exp(ϑ) observer
//!   blows up in finite time), and the compensator has the boundary-layer
//!   floor β_min = 0.1 (the literal law chatters: a 30-follower run takes
//!   ≈ 10³× longer);
//! - EU-FDI attacks γ = k·e^{κt} from t = 8 s on both layers of every
//!   follower, |k| ∈ [0.8, 4.5), κ ∈ [0.05, 0.45) (the paper's ranges).
//!
//! Deterministic per seed (SplitMix64).
//!
//! References: the paper's case study (Section V) for the types and ranges.

use std::collections::HashSet;
use std::fmt::Write as _;

use crate::SimError;
use crate::scenario::Scenario;

/// The seeded generator of generated scenarios (re-exported from `paboc-numeric`).
pub use paboc_numeric::SplitMix64;

/// Number of leaders of generated scenarios.
pub const GENERATED_LEADERS: usize = 5;

const HEADER: &str = r#"version = 1
[exosystem]
S = [[0.0, -2.0], [1.0, 0.0]]
R = [[1.0, 0.0], [0.0, 1.0]]

[follower_type.type_a]
A = [[-2.0, 1.0], [0.0, -3.0]]
B = [[1.0, 0.0], [0.0, 1.0]]
C = [[0.5, 1.0], [1.0, 0.5]]
Q = [[3.0, 0.0], [0.0, 3.0]]
U = [[1.0, 0.0], [0.0, 1.0]]

[follower_type.type_b]
A = [[-1.0, 0.0], [0.0, -2.0]]
B = [[0.5, 1.0], [1.0, 0.5]]
C = [[1.0, 0.5], [0.5, 1.0]]
Q = [[3.0, 0.0], [0.0, 3.0]]
U = [[1.0, 0.0], [0.0, 1.0]]

[follower_type.type_c]
A = [[-1.0, 0.0, 0.0], [0.0, -2.0, 0.0], [0.0, 0.0, -3.0]]
B = [[1.0, 0.0], [0.0, 1.0], [1.0, 0.0]]
C = [[1.0, 0.0, -1.0], [0.0, 1.0, 1.0]]
Q = [[3.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 3.0]]
U = [[1.0, 0.0], [0.0, 1.0]]

[gains]
q = 1.0
alpha = 1.0
c = 0.1
beta_min = 0.1

[masks.leader]
phi = 0.5
sigma = 0.3
delta = 0.3
offset = [1.0, -1.0]

[masks.follower]
phi = PHI_F
sigma = 0.3
offset = [-1.0, 1.0]

[simulation]
protocol = "proposed"
t_end = 20.0
record_interval = 0.01
blow_up = 1.0e12
phases = [[0.0, 8.0], [5.0, 8.0], [8.0, 10.0], [10.0, 20.0]]

[integrator]
method = "bdf"
rtol = 1.0e-6
atol = 1.0e-9
"#;

/// Every random draw of one generated scenario, in the order the text is
/// written (so the text and the in-memory scenario share one source).
struct Plan {
    n: usize,
    seed: u64,
    edges: Vec<(usize, usize, f64)>,
    pins: Vec<(usize, usize, f64)>,
    leaders_x0: Vec<[f64; 2]>,
    /// x(0) of every follower, concatenated (types in turn: 2, 2, 3 states).
    followers_x0: Vec<f64>,
    /// (k, κ) of the actuator then the observer attack of every follower.
    attacks: Vec<([f64; 2], [f64; 2])>,
}

const TYPES: [&str; 3] = ["type_a", "type_b", "type_c"];

fn type_dim(i: usize) -> usize {
    if i % 3 == 2 { 3 } else { 2 }
}

impl Plan {
    fn draw(n: usize, seed: u64) -> Plan {
        let n = n.max(1);
        let m = GENERATED_LEADERS;
        let mut rng = SplitMix64::new(seed);
        let sig_f: Vec<f64> = (0..n).map(|_| rng.sign()).collect();
        let sig_l: Vec<f64> = (0..m).map(|_| rng.sign()).collect();
        // Random visiting order (Fisher–Yates).
        let mut order: Vec<usize> = (0..n).collect();
        for k in (1..n).rev() {
            let j = rng.below(k + 1);
            order.swap(k, j);
        }
        let mut edges: HashSet<(usize, usize)> = HashSet::with_capacity(3 * n);
        let mut edge_list: Vec<(usize, usize)> = Vec::with_capacity(3 * n);
        let mut pins: HashSet<(usize, usize)> = HashSet::new();
        let mut pin_list: Vec<(usize, usize)> = Vec::new();
        for (pos, &i) in order.iter().enumerate() {
            if pos < m {
                pins.insert((pos, i));
                pin_list.push((pos, i));
            } else {
                let j = order[rng.below(pos)];
                edges.insert((j, i));
                edge_list.push((j, i));
            }
        }
        for _ in 0..n / 20 {
            let p = (rng.below(m), rng.below(n));
            if pins.insert(p) {
                pin_list.push(p);
            }
        }
        if n > 1 {
            let target = edge_list.len() + 2 * n;
            let mut tries = 0;
            while edge_list.len() < target && tries < 20 * n {
                tries += 1;
                let (j, i) = (rng.below(n), rng.below(n));
                if j != i && edges.insert((j, i)) {
                    edge_list.push((j, i));
                }
            }
        }
        drop((edges, pins, order));
        let leaders_x0: Vec<[f64; 2]> = (0..m)
            .map(|_| {
                let a = rng.range(-1.5, 1.5);
                [a, rng.range(-1.5, 1.5)]
            })
            .collect();
        let mut followers_x0 = Vec::with_capacity(3 * n);
        for i in 0..n {
            for _ in 0..type_dim(i) {
                followers_x0.push(rng.range(-2.0, 2.0));
            }
        }
        let edges: Vec<(usize, usize, f64)> = edge_list
            .iter()
            .map(|&(j, i)| (j, i, sig_f[i] * sig_f[j] * rng.range(0.5, 1.5)))
            .collect();
        drop(edge_list);
        let pins: Vec<(usize, usize, f64)> = pin_list
            .iter()
            .map(|&(r, i)| (r, i, sig_f[i] * sig_l[r] * rng.range(0.5, 1.5)))
            .collect();
        let attacks = (0..2 * n)
            .map(|_| {
                let mut k = [0.0; 2];
                for v in &mut k {
                    let sign = rng.sign();
                    *v = sign * rng.range(0.8, 4.5);
                }
                let mut kappa = [0.0; 2];
                for v in &mut kappa {
                    *v = rng.range(0.05, 0.45);
                }
                (k, kappa)
            })
            .collect();
        Plan {
            n,
            seed,
            edges,
            pins,
            leaders_x0,
            followers_x0,
            attacks,
        }
    }

    fn name(&self) -> String {
        format!("generated-n{}-s{}", self.n, self.seed)
    }

    /// The graph of the plan (valid by construction).
    fn graph(&self) -> Result<paboc_graph::SignedDigraph, SimError> {
        let mut b = paboc_graph::SignedDigraph::builder(self.n, GENERATED_LEADERS);
        for &(j, i, w) in &self.edges {
            b = b.edge(j, i, w);
        }
        for &(r, i, g) in &self.pins {
            b = b.pin(r, i, g);
        }
        Ok(b.build()?)
    }

    /// The header with the follower mask's φᶠ filled in.
    fn header(phi_f: f64) -> String {
        HEADER.replace("phi = PHI_F", &format!("phi = {phi_f:?}"))
    }

    fn description(&self) -> String {
        format!(
            "{} followers, {} leaders, random signed digraph (seed {})",
            self.n, GENERATED_LEADERS, self.seed
        )
    }
}

/// The follower mask's φᶠ for a graph: the paper's 0.5, or half the gain
/// margin c* − 1 when that is smaller, so that 1 + φᶠ < c* and the masked
/// exp(ϑ) observer stays stable from t = 0 (docs/masks.md, "Follower mask and
/// observer stability"). c* from [`paboc_graph::SignedDigraph::gain_margin`]
/// (lower end of the bracket, relative width 1e-6).
#[must_use]
pub fn follower_mask_phi(graph: &paboc_graph::SignedDigraph) -> f64 {
    let m = graph.gain_margin(1e-6, 20_000);
    if m.lower.is_finite() {
        (0.5 * (m.lower - 1.0)).clamp(1e-6, 0.5)
    } else {
        0.5
    }
}

/// The text of a generated scenario with `n` followers (n ≥ 1), seeded.
#[must_use]
pub fn generate_scenario(n: usize, seed: u64) -> String {
    let p = Plan::draw(n, seed);
    let (n, m) = (p.n, GENERATED_LEADERS);
    let mut s = String::with_capacity(400 * n + 4096);
    let _ = writeln!(
        s,
        "# Generated by `paboc generate --followers {n} --seed {seed}`: random structurally\n\
         # balanced signed digraph, mean in-degree 3, M = {m} leaders, EU-FDI on every follower."
    );
    let _ = writeln!(s, "name = \"{}\"", p.name());
    let _ = writeln!(s, "description = \"{}\"", p.description());
    // The plan's graph is valid by construction (see the module docs).
    let phi_f = p.graph().map_or(0.5, |g| follower_mask_phi(&g));
    s.push_str(&Plan::header(phi_f));
    for (r, x0) in p.leaders_x0.iter().enumerate() {
        let _ = writeln!(
            s,
            "\n[[leader]]\nid = {}\nx0 = [{:?}, {:?}]",
            n + r + 1,
            x0[0],
            x0[1]
        );
    }
    let mut off = 0;
    for i in 0..n {
        let dim = type_dim(i);
        let x0: Vec<String> = p.followers_x0[off..off + dim]
            .iter()
            .map(|v| format!("{v:?}"))
            .collect();
        off += dim;
        let _ = writeln!(
            s,
            "\n[[follower]]\nid = {}\ntype = \"{}\"\nx0 = [{}]",
            i + 1,
            TYPES[i % 3],
            x0.join(", ")
        );
    }
    s.push_str("\n[graph]\nedges = [\n");
    for &(j, i, w) in &p.edges {
        let _ = writeln!(
            s,
            "  {{ from = {}, to = {}, weight = {w:?} }},",
            j + 1,
            i + 1
        );
    }
    s.push_str("]\npinning = [\n");
    for &(r, i, g) in &p.pins {
        let _ = writeln!(
            s,
            "  {{ leader = {}, follower = {}, gain = {g:?} }},",
            n + r + 1,
            i + 1
        );
    }
    s.push_str("]\n");
    for (c, (k, kappa)) in p.attacks.iter().enumerate() {
        let layer = if c % 2 == 0 { "actuator" } else { "observer" };
        let _ = writeln!(
            s,
            "\n[[attack]]\nfollower = {}\nlayer = \"{layer}\"\nkind = \"exponential\"\n\
             onset = 8.0\nk = [{:?}, {:?}]\nkappa = [{:?}, {:?}]",
            c / 2 + 1,
            k[0],
            k[1],
            kappa[0],
            kappa[1]
        );
    }
    s
}

/// The scenario [`generate_scenario`]`(n, seed)` describes, built in memory:
/// equal (`==`) to `Scenario::from_toml_str(&generate_scenario(n, seed), file)`
/// (tested), without the text (≈ 630 bytes per follower) and its parse
/// (`paboc check` of the text peaks at 3.7 KiB per follower at N = 10⁵ with
/// the split reader, 19.3 KiB with the whole-document parse it replaced).
/// The fixed part (exosystem, types,
/// gains, masks, settings) is parsed from a three-follower document of the
/// same header; followers, graph and attacks are filled in directly. The
/// construction is valid by design (see the module docs), so the validator's
/// per-entry checks are not repeated; the graph goes through its builder.
///
/// # Errors
/// [`SimError::Scenario`] or [`SimError::Graph`] only if the fixed part or the
/// graph were rejected (a bug: the text path would reject them too).
pub fn generated_scenario(n: usize, seed: u64, file: &str) -> Result<Scenario, SimError> {
    use crate::scenario::{AttackEntry, AttackLayer, AttackParams, LeaderSpec};
    use nalgebra::DVector;
    let p = Plan::draw(n, seed);
    let (n, m) = (p.n, GENERATED_LEADERS);
    // Template: the same header, one follower of each type, leaders 4..8.
    let mut t = String::from("version = 1\n");
    let graph = p.graph()?;
    let phi_f = follower_mask_phi(&graph);
    t.push_str(Plan::header(phi_f).trim_start_matches("version = 1\n"));
    for r in 0..m {
        let _ = writeln!(t, "\n[[leader]]\nid = {}\nx0 = [0.0, 0.0]", 3 + r + 1);
    }
    for (i, ty) in TYPES.iter().enumerate() {
        let x0 = vec!["0.0"; type_dim(i)].join(", ");
        let _ = writeln!(
            t,
            "\n[[follower]]\nid = {}\ntype = \"{ty}\"\nx0 = [{x0}]",
            i + 1
        );
    }
    t.push_str(
        "\n[graph]\nedges = []\npinning = [\n  { leader = 4, follower = 1, gain = 1.0 },\n  \
         { leader = 4, follower = 2, gain = 1.0 },\n  { leader = 4, follower = 3, gain = 1.0 },\n]\n",
    );
    let mut sc = Scenario::from_toml_str(&t, file)?;
    drop(t);
    sc.name = p.name();
    sc.description = p.description();
    sc.leaders = p
        .leaders_x0
        .iter()
        .enumerate()
        .map(|(r, x0)| LeaderSpec {
            id: n + r + 1,
            x0: DVector::from_column_slice(x0),
        })
        .collect();
    let templates = std::mem::take(&mut sc.followers);
    let mut followers = Vec::with_capacity(n);
    let mut off = 0;
    for i in 0..n {
        let dim = type_dim(i);
        let mut f = templates[i % 3].clone();
        f.id = i + 1;
        f.x0 = DVector::from_column_slice(&p.followers_x0[off..off + dim]);
        off += dim;
        followers.push(f);
    }
    sc.followers = followers;
    sc.graph = graph;
    sc.attacks = p
        .attacks
        .iter()
        .enumerate()
        .map(|(c, (k, kappa))| AttackEntry {
            follower: c / 2,
            layer: if c % 2 == 0 {
                AttackLayer::Actuator
            } else {
                AttackLayer::Observer
            },
            kind: "exponential".to_owned(),
            signal: AttackParams::Exponential {
                k: k.to_vec(),
                kappa: kappa.to_vec(),
                from_onset: false,
                onset: 8.0,
                end: None,
            },
        })
        .collect();
    Ok(sc)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The in-memory build equals the parse of the generated text in every
    /// field of content. Not compared: the source text (the build records a
    /// canonical form, the parse the file) and where each follower's
    /// matrices were written (`origins`: the parse knows the file's lines,
    /// the build has no file).
    #[test]
    fn in_memory_scenario_equals_parsed_text() {
        for (n, seed) in [(1, 1), (4, 9), (60, 3)] {
            let text = generate_scenario(n, seed);
            let mut parsed = Scenario::from_toml_str(&text, "gen.toml").unwrap();
            let mut built = generated_scenario(n, seed, "gen.toml").unwrap();
            // The source text is not part of the scenario's content: the
            // in-memory build records a canonical form, the parse the file.
            parsed.source = "".into();
            built.source = "".into();
            for (b, p) in built.followers.iter_mut().zip(&mut parsed.followers) {
                assert!(
                    p.origins.iter().all(|(_, line, _)| *line > 0),
                    "parsed lines"
                );
                b.origins = Default::default();
                p.origins = Default::default();
            }
            assert_eq!(built, parsed, "n = {n}, seed = {seed}");
        }
    }

    #[test]
    fn generated_scenario_parses_is_balanced_and_deterministic() {
        let text = generate_scenario(60, 3);
        assert_eq!(text, generate_scenario(60, 3));
        assert_ne!(text, generate_scenario(60, 4));
        let s = Scenario::from_toml_str(&text, "gen.toml").unwrap();
        assert_eq!(s.n_followers(), 60);
        assert_eq!(s.n_leaders(), GENERATED_LEADERS);
        assert_eq!(s.attacks.len(), 120);
        let report = crate::check::assumption_report(&s);
        let balance = report
            .items
            .iter()
            .find(|it| it.name.to_lowercase().contains("balance"))
            .expect("a structural balance item");
        assert!(balance.holds, "{}", balance.detail);
    }
}
