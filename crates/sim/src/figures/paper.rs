//! The paper's case-study figures: communication topology, containment
//! errors per coordinate, distances to the hull, motion snapshots, masked
//! against unmasked transmissions, and the two protocols compared.

use std::path::{Path, PathBuf};

use paboc_graph::StructuralBalance;

use crate::SimError;
use crate::figures::attack::attack_compensation_figure;
use crate::figures::{agent_style_legend, protocol_dash, subscript};
use crate::record::ChannelData;
use crate::record::figure::{
    Dash, LineChart, PROPOSED, STANDARD, Snapshot, Stroke, Topology, TopologyEdge, TopologyNode,
    YScale, line_chart, snapshot_panel, topology_chart,
};
use crate::run::RunResult;
use crate::scenario::{Protocol, Scenario};

/// At most this many points of a leader path are drawn (evenly strided).
const PATH_POINTS: usize = 600;

fn channel<'a>(run: &'a RunResult, name: &str) -> Option<&'a ChannelData> {
    run.memory.channel(name)
}

fn onset_of(scenario: &Scenario) -> Option<f64> {
    scenario
        .attacks
        .iter()
        .map(|a| a.signal.window().0)
        .min_by(f64::total_cmp)
}

fn followers(n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("follower {i}")).collect()
}

/// Writes the communication topology of `scenario` (`topology.{svg,png}`
/// in `dir`): the signed digraph, its leaders and pinning links, the
/// bipartition of a structurally balanced graph as the followers' fill.
/// Returns the stem.
///
/// # Errors
/// A figure that cannot be written.
pub fn topology_figure(scenario: &Scenario, dir: &Path) -> Result<PathBuf, SimError> {
    let g = &scenario.graph;
    let (n, m) = (g.n_followers(), g.n_leaders());
    let balance = g.structural_balance();
    let groups: Option<Vec<usize>> = match &balance {
        StructuralBalance::Balanced(b) => {
            Some(b.signs().iter().map(|&s| usize::from(s < 0.0)).collect())
        }
        StructuralBalance::Unbalanced(_) => None,
    };
    let mut nodes: Vec<TopologyNode> = (0..n)
        .map(|i| TopologyNode {
            label: g.follower_label(i).to_string(),
            leader: false,
            group: groups.as_ref().map(|v| v[i]),
        })
        .collect();
    nodes.extend((0..m).map(|r| TopologyNode {
        label: g.leader_label(r).to_string(),
        leader: true,
        group: None,
    }));
    let mut edges: Vec<TopologyEdge> = g
        .follower_edges()
        .iter()
        .map(|e| TopologyEdge {
            from: e.from,
            to: e.to,
            weight: e.weight,
        })
        .collect();
    edges.extend(g.pinning_edges().iter().map(|p| TopologyEdge {
        from: n + p.leader,
        to: p.follower,
        weight: p.gain,
    }));
    let side = |v: &[usize]| {
        v.iter()
            .map(usize::to_string)
            .collect::<Vec<_>>()
            .join(", ")
    };
    let (names, note) = match &balance {
        StructuralBalance::Balanced(b) => (
            [
                format!("follower in V{} = {{{}}}", subscript(1), side(&b.positive_side())),
                format!("follower in V{} = {{{}}}", subscript(2), side(&b.negative_side())),
            ],
            "Structurally balanced: links inside V₁ or inside V₂ are positive, links between them negative.\n\
             Arrows point from sender to receiver; a leader's links are its pinning links (sign of g_ir)."
                .to_owned(),
        ),
        StructuralBalance::Unbalanced(w) => (
            [String::new(), String::new()],
            format!("Not structurally balanced: {w}."),
        ),
    };
    let spec = Topology {
        title: format!(
            "Communication topology: signed digraph of {n} followers and {m} leaders (scenario {})",
            scenario.name
        ),
        nodes,
        edges,
        group_names: names,
        note,
        size: crate::record::figure::TOPOLOGY_SIZE,
    };
    let stem = dir.join("topology");
    topology_chart(&stem, &spec)?;
    Ok(stem)
}

/// Writes the figures of one run into `dir`; returns the files' stems.
///
/// # Errors
/// A figure that cannot be written.
pub fn run_figures(
    scenario: &Scenario,
    run: &RunResult,
    dir: &Path,
) -> Result<Vec<PathBuf>, SimError> {
    let mut out = vec![topology_figure(scenario, dir)?];
    let protocol = run.summary.protocol.unwrap_or(Protocol::Proposed);
    let p = run.summary.protocol_name();
    let dash = protocol_dash(protocol);
    let n = scenario.n_followers();
    let z = scenario.output_dim();
    let onset = onset_of(scenario);
    let legend = agent_style_legend(&followers(n), &[]);
    let Some(traj) = channel(run, "trajectory") else {
        return Ok(out);
    };
    let t = traj.t.as_slice();
    // Containment errors per coordinate.
    for k in 1..=z {
        let mut chart = LineChart::new(
            format!("Output containment error, coordinate {k} ({p} protocol)"),
            "t (s)",
            format!("[eˢ_y,i]{}", subscript(k)),
        )
        .y_scale(YScale::Symlog { linthresh: 0.01 });
        chart.legend = legend.clone();
        for i in 1..=n {
            if let Some(col) = traj.column(&format!("esy_{i}_{k}")) {
                chart = chart.styled("", t, col, Stroke::palette(i - 1).dash(dash));
            }
        }
        if let Some(o) = onset {
            chart = chart.marker(o, "attack onset");
        }
        let stem = dir.join(format!("containment_error_{k}"));
        line_chart(&stem, &chart)?;
        out.push(stem);
    }
    // Distance to the hull.
    if let Some(m) = channel(run, "metrics") {
        let mut chart = LineChart::new(
            format!("Distance of each follower's output to the hull Co{{±y_r}} ({p} protocol)"),
            "t (s)",
            "distance to hull",
        )
        .y_scale(YScale::Symlog { linthresh: 0.01 });
        chart.legend = legend.clone();
        for i in 1..=n {
            if let Some(col) = m.column(&format!("dist_{i}")) {
                chart = chart.styled("", &m.t, col, Stroke::palette(i - 1).dash(dash));
            }
        }
        if let Some(o) = onset {
            chart = chart.marker(o, "attack onset");
        }
        let stem = dir.join("distance");
        line_chart(&stem, &chart)?;
        out.push(stem);
    }
    // Snapshots.
    if z == 2 {
        let times = match protocol {
            Protocol::Standard => &scenario.figures.snapshots_standard,
            Protocol::Proposed => &scenario.figures.snapshots_proposed,
        };
        let paths = leader_paths(scenario, traj);
        let panels: Vec<Snapshot> = times
            .iter()
            .filter_map(|&ts| snapshot(scenario, traj, ts, &paths))
            .collect();
        if !panels.is_empty() {
            let stem = dir.join("snapshots");
            snapshot_panel(
                &stem,
                &format!(
                    "Motion snapshots: leaders' ±outputs, their hull and the followers ({p} protocol)"
                ),
                &panels,
            )?;
            out.push(stem);
        }
    }
    if protocol == Protocol::Proposed {
        out.extend(mask_figures(scenario, traj, dir)?);
    }
    let title = match protocol {
        Protocol::Proposed => {
            "Attacks and the compensator's estimate per attacked follower (proposed protocol)"
        }
        Protocol::Standard => {
            "Attacks per attacked follower (standard protocol: no compensator, γ̂ = 0)"
        }
    };
    out.extend(attack_compensation_figure(
        dir,
        "attack_compensation",
        title,
        traj,
        n,
        "follower",
        onset,
    )?);
    Ok(out)
}

/// Masked against unmasked transmissions: x_r and h_r (leader), ζ_j and
/// the sent h_j (follower), one colour per component, true solid and masked
/// dashed.
fn mask_figures(
    scenario: &Scenario,
    traj: &ChannelData,
    dir: &Path,
) -> Result<Vec<PathBuf>, SimError> {
    let mut out = Vec::new();
    let t = traj.t.as_slice();
    let n = scenario.n_followers();
    let l = scenario.leader_dim();
    let lab = n + scenario.figures.mask_leader + 1;
    let j = scenario.figures.mask_follower + 1;
    for (what, true_prefix, sent_prefix, sym, link) in [
        (
            "leader",
            format!("x_{lab}_"),
            format!("sent_x_{lab}_"),
            format!("x{}", subscript(lab)),
            format!("leader {lab} on its pinning links"),
        ),
        (
            "follower",
            format!("zeta_{j}_"),
            format!("sent_zeta_{j}_"),
            format!("ζ{}", subscript(j)),
            format!("follower {j} to its neighbours"),
        ),
    ] {
        let mut chart = LineChart::new(
            format!(
                "Privacy mask: true {sym} against the masked value sent by {link} (proposed protocol)"
            ),
            "t (s)",
            format!("{sym} and masked {sym}"),
        );
        for k in 1..=l {
            if let (Some(a), Some(b)) = (
                traj.column(&format!("{true_prefix}{k}")),
                traj.column(&format!("{sent_prefix}{k}")),
            ) {
                let s = Stroke::palette(k - 1);
                chart = chart
                    .styled(format!("{sym},{k} true"), t, a, s.dash(PROPOSED))
                    .styled(format!("{sym},{k} masked (sent)"), t, b, s.dash(STANDARD));
            }
        }
        let stem = dir.join(format!("mask_{what}"));
        line_chart(&stem, &chart)?;
        out.push(stem);
    }
    Ok(out)
}

/// The leaders' output paths (y_{r,1}, y_{r,2}) over the whole run.
fn leader_paths(scenario: &Scenario, traj: &ChannelData) -> Vec<Vec<[f64; 2]>> {
    let n = scenario.n_followers();
    let stride = traj.t.len().div_ceil(PATH_POINTS).max(1);
    (0..scenario.n_leaders())
        .filter_map(|r| {
            let lab = n + r + 1;
            let a = traj.column(&format!("y_{lab}_1"))?;
            let b = traj.column(&format!("y_{lab}_2"))?;
            let mut v: Vec<[f64; 2]> = a
                .iter()
                .zip(b)
                .step_by(stride)
                .map(|(&x, &y)| [x, y])
                .collect();
            if let (Some(&x), Some(&y)) = (a.last(), b.last()) {
                v.push([x, y]);
            }
            Some(v)
        })
        .collect()
}

fn snapshot(
    scenario: &Scenario,
    traj: &ChannelData,
    ts: f64,
    paths: &[Vec<[f64; 2]>],
) -> Option<Snapshot> {
    let k = traj
        .t
        .iter()
        .enumerate()
        .min_by(|a, b| (a.1 - ts).abs().total_cmp(&(b.1 - ts).abs()))?
        .0;
    if (traj.t[k] - ts).abs() > 0.5 {
        return None;
    }
    let n = scenario.n_followers();
    let m = scenario.n_leaders();
    let time = format!("{:.2}", traj.t[k]);
    let time = time.trim_end_matches('0').trim_end_matches('.');
    let mut s = Snapshot::new(format!("t = {time} s"), "y₁", "y₂");
    for r in 0..m {
        let lab = n + r + 1;
        let x = traj.column(&format!("y_{lab}_1"))?[k];
        let y = traj.column(&format!("y_{lab}_2"))?[k];
        s = s.leader(lab.to_string(), [x, y]);
    }
    for i in 1..=n {
        let x = traj.column(&format!("y_{i}_1"))?[k];
        let y = traj.column(&format!("y_{i}_2"))?[k];
        // Non-finite points are skipped when drawing; every follower keeps
        // its colour.
        s = s.follower(i.to_string(), [x, y]);
    }
    s.leader_paths = paths.to_vec();
    Some(s)
}

/// The comparison figures of the two protocols (all 2N series in one chart,
/// colour = follower, solid proposed, dashed standard): distance to the
/// hull, the containment error norm and each containment-error coordinate;
/// and the topology.
///
/// # Errors
/// A figure that cannot be written.
pub fn comparison_figures(
    scenario: &Scenario,
    standard: &RunResult,
    proposed: &RunResult,
    dir: &Path,
) -> Result<Vec<PathBuf>, SimError> {
    let mut out = vec![topology_figure(scenario, dir)?];
    let n = scenario.n_followers();
    let onset = onset_of(scenario);
    let legend = agent_style_legend(
        &followers(n),
        &[("proposed", PROPOSED), ("standard", STANDARD)],
    );
    let runs: [(&RunResult, Dash); 2] = [(standard, STANDARD), (proposed, PROPOSED)];
    let chart_of = |title: String, y_label: &str| {
        let mut c =
            LineChart::new(title, "t (s)", y_label).y_scale(YScale::Symlog { linthresh: 0.01 });
        c.legend = legend.clone();
        if let Some(o) = onset {
            c = c.marker(o, "attack onset");
        }
        c
    };
    let (Some(_), Some(_)) = (channel(standard, "metrics"), channel(proposed, "metrics")) else {
        return Ok(out);
    };
    for (col, title, y_label, stem) in [
        (
            "dist_",
            "Distance to the hull Co{±y_r}, proposed against standard protocol",
            "distance to hull",
            "compare_distance",
        ),
        (
            "esy_norm_",
            "Containment error ‖eˢ_y,i‖, proposed against standard protocol",
            "‖eˢ_y,i‖",
            "compare_containment_error",
        ),
    ] {
        let mut chart = chart_of(title.to_owned(), y_label);
        for (run, dash) in runs {
            let Some(m) = channel(run, "metrics") else {
                continue;
            };
            for i in 1..=n {
                if let Some(c) = m.column(&format!("{col}{i}")) {
                    chart = chart.styled("", &m.t, c, Stroke::palette(i - 1).dash(dash));
                }
            }
        }
        let p = dir.join(stem);
        line_chart(&p, &chart)?;
        out.push(p);
    }
    if let (Some(_), Some(_)) = (
        channel(standard, "trajectory"),
        channel(proposed, "trajectory"),
    ) {
        for k in 1..=scenario.output_dim() {
            let mut chart = chart_of(
                format!("Containment error, coordinate {k}, proposed against standard protocol"),
                &format!("[eˢ_y,i]{}", subscript(k)),
            );
            for (run, dash) in runs {
                let Some(tr) = channel(run, "trajectory") else {
                    continue;
                };
                for i in 1..=n {
                    if let Some(c) = tr.column(&format!("esy_{i}_{k}")) {
                        chart = chart.styled("", &tr.t, c, Stroke::palette(i - 1).dash(dash));
                    }
                }
            }
            let p = dir.join(format!("compare_containment_error_{k}"));
            line_chart(&p, &chart)?;
            out.push(p);
        }
    }
    Ok(out)
}
