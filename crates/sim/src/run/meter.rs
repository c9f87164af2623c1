//! The probes of a run and what is read back from their records: the
//! [`Meter`] measures e^s_y (eq. 17) and the hull distance at every record
//! time and writes the metrics and trajectory rows; [`ProgressProbe`]
//! forwards the simulated time to the progress line.

use super::{PhaseSummary, RunStatus};
use crate::SimError;
use crate::closed_loop::ClosedLoop;
use crate::driver::{Control, DriverOutcome, Probe};
use crate::hull::{HullProjector, PlanarHull};
use crate::metrics::containment_error_output;
use crate::record::{MemoryRecorder, Progress, Recorder};

pub(super) fn nearest_row(ts: &[f64], t: f64) -> Option<usize> {
    ts.iter()
        .enumerate()
        .min_by(|a, b| (a.1 - t).abs().total_cmp(&(b.1 - t).abs()))
        .map(|(k, _)| k)
}

/// (max over columns starting with `prefix` and rows in [t0, t1], rows counted).
pub(super) fn window_max(
    mem: &MemoryRecorder,
    prefix: &str,
    t0: f64,
    t1: f64,
) -> (Option<f64>, usize) {
    let Some(ch) = mem.channel("metrics") else {
        return (None, 0);
    };
    let rows: Vec<usize> = (0..ch.t.len())
        .filter(|&k| ch.t[k] >= t0 - 1e-12 && ch.t[k] <= t1 + 1e-12)
        .collect();
    let mut best: Option<f64> = None;
    for (c, name) in ch.spec.columns.iter().enumerate() {
        if !name.starts_with(prefix) {
            continue;
        }
        for &k in &rows {
            let v = ch.columns[c][k];
            // NaN (a non-finite output) counts as infinitely far.
            let v = if v.is_nan() { f64::INFINITY } else { v };
            best = Some(best.map_or(v, |b: f64| b.max(v)));
        }
    }
    (best, rows.len())
}

/// Measures e^s_y and the hull distance at record times, and writes rows.
pub(super) struct Meter {
    pub(super) memory: MemoryRecorder,
    pub(super) disk: Option<Box<dyn Recorder>>,
    hull: HullProjector,
    /// The hull as a polygon at the current record time (z = 2): one build per row
    /// instead of one Wolfe iteration per follower.
    planar: PlanarHull,
    n: usize,
    m: usize,
    l: usize,
    z: usize,
    y_followers: Vec<f64>,
    y_leaders: Vec<f64>,
    esy: Vec<f64>,
    leaders_sent: Vec<f64>,
    followers_sent: Vec<f64>,
    u: Vec<f64>,
    metrics_row: Vec<f64>,
    traj_row: Vec<f64>,
    trajectory: bool,
    cols: Vec<String>,
    /// The summary's windows (the phases, then the whole run) and their maxima so far,
    /// updated as the rows pass (the same numbers [`window_max`] takes from stored rows).
    windows: Vec<[f64; 2]>,
    maxima: Vec<WindowMax>,
    /// `false`: the in-memory channels get only the last row, at [`Meter::close`].
    rows_in_memory: bool,
    last: Option<(f64, Vec<f64>, Vec<f64>)>,
}

/// Running maxima of one summary window.
#[derive(Debug, Clone, Default)]
pub(super) struct WindowMax {
    pub(super) rows: usize,
    pub(super) max_dist: Option<f64>,
    pub(super) max_esy_norm: Option<f64>,
}

fn fold_max(best: Option<f64>, values: &[f64]) -> Option<f64> {
    values.iter().fold(best, |b, &v| {
        // NaN (a non-finite output) counts as infinitely far, as in `window_max`.
        let v = if v.is_nan() { f64::INFINITY } else { v };
        Some(b.map_or(v, |b: f64| b.max(v)))
    })
}

impl Meter {
    /// A meter for `windows` (the summary's phases, each `[t₀, t₁]`); with
    /// `rows_in_memory` false the in-memory channels keep only the last row.
    pub(super) fn new(
        model: &ClosedLoop,
        z: usize,
        trajectory: bool,
        windows: Vec<[f64; 2]>,
        rows_in_memory: bool,
    ) -> Result<Meter, SimError> {
        let lay = model.layout().clone();
        let (n, m, l) = (lay.n_followers, lay.n_leaders, lay.l);
        let hull = HullProjector::new(z, 2 * m)?;
        let max_m = (0..n).map(|i| model.n_inputs(i)).max().unwrap_or(0);
        let mut meter = Meter {
            memory: MemoryRecorder::new(),
            disk: None,
            hull,
            planar: PlanarHull::new(),
            n,
            m,
            l,
            z,
            y_followers: vec![0.0; n * z],
            y_leaders: vec![0.0; m * z],
            esy: vec![0.0; n * z],
            leaders_sent: vec![0.0; m * l],
            followers_sent: vec![0.0; n * l],
            u: vec![0.0; max_m],
            metrics_row: vec![0.0; 2 * n],
            traj_row: Vec::new(),
            trajectory,
            cols: Vec::new(),
            maxima: vec![WindowMax::default(); windows.len()],
            windows,
            rows_in_memory,
            last: None,
        };
        if trajectory {
            meter.cols = meter.columns_of(model);
            meter.traj_row = vec![0.0; meter.cols.len()];
        }
        Ok(meter)
    }

    pub(super) fn metrics_columns(&self) -> Vec<String> {
        let mut c: Vec<String> = (1..=self.n).map(|i| format!("esy_norm_{i}")).collect();
        c.extend((1..=self.n).map(|i| format!("dist_{i}")));
        c
    }

    /// The trajectory's column names (empty without a trajectory); taken,
    /// not copied: they are needed once, for the channel declaration.
    pub(super) fn trajectory_columns(&mut self) -> Vec<String> {
        std::mem::take(&mut self.cols)
    }

    fn columns_of(&self, model: &ClosedLoop) -> Vec<String> {
        let lay = model.layout();
        let n = self.n;
        let mut c = Vec::new();
        for i in 0..n {
            for k in 0..lay.x_range(i).len() {
                c.push(format!("x_{}_{}", i + 1, k + 1));
            }
        }
        for i in 0..n {
            for k in 0..self.l {
                c.push(format!("zeta_{}_{}", i + 1, k + 1));
            }
        }
        c.extend((1..=n).map(|i| format!("theta_{i}")));
        c.extend((1..=n).map(|i| format!("rho_{i}")));
        for r in 0..self.m {
            for k in 0..self.l {
                c.push(format!("x_{}_{}", n + r + 1, k + 1));
            }
        }
        for i in 0..n {
            for k in 0..self.z {
                c.push(format!("y_{}_{}", i + 1, k + 1));
            }
        }
        for r in 0..self.m {
            for k in 0..self.z {
                c.push(format!("y_{}_{}", n + r + 1, k + 1));
            }
        }
        for i in 0..n {
            for k in 0..self.z {
                c.push(format!("esy_{}_{}", i + 1, k + 1));
            }
        }
        for i in 0..n {
            for k in 0..model.n_inputs(i) {
                c.push(format!("u_{}_{}", i + 1, k + 1));
            }
        }
        for r in 0..self.m {
            for k in 0..self.l {
                c.push(format!("sent_x_{}_{}", n + r + 1, k + 1));
            }
        }
        for i in 0..n {
            for k in 0..self.l {
                c.push(format!("sent_zeta_{}_{}", i + 1, k + 1));
            }
        }
        // The attacks and the compensator's estimate (crate::record::units).
        for (prefix, per) in [("gamma_a", false), ("gamma_ol", true), ("gamma_hat", false)] {
            for i in 0..n {
                let dim = if per { self.l } else { model.n_inputs(i) };
                for k in 0..dim {
                    c.push(format!("{prefix}_{}_{}", i + 1, k + 1));
                }
            }
        }
        c
    }

    /// Computes outputs, e^s_y and distances at (t, y) into the rows.
    fn measure(&mut self, model: &ClosedLoop, t: f64, y: &[f64]) -> Result<(), SimError> {
        let lay = model.layout();
        let (n, m, z) = (self.n, self.m, self.z);
        for i in 0..n {
            model.output(i, y, &mut self.y_followers[i * z..(i + 1) * z]);
        }
        let r_mat = model.exosystem().r();
        for r in 0..m {
            let xr = &y[lay.leader_range(r)];
            for a in 0..z {
                self.y_leaders[r * z + a] = (0..xr.len()).map(|b| r_mat[(a, b)] * xr[b]).sum();
            }
        }
        let graph = model.graph();
        let planar = z == 2 && self.planar.build_symmetric(&self.y_leaders);
        for i in 0..n {
            containment_error_output(
                graph.in_neighbours(i),
                graph.pinning_of(i),
                i,
                &self.y_followers,
                &self.y_leaders,
                z,
                &mut self.esy[i * z..(i + 1) * z],
            )?;
            let e = &self.esy[i * z..(i + 1) * z];
            self.metrics_row[i] = e.iter().map(|v| v * v).sum::<f64>().sqrt();
            let yi = &self.y_followers[i * z..(i + 1) * z];
            self.metrics_row[n + i] = if !yi.iter().all(|v| v.is_finite()) {
                f64::NAN
            } else if let Some(d) = planar
                .then(|| self.planar.distance([yi[0], yi[1]]))
                .flatten()
            {
                d
            } else if self.y_leaders.iter().all(|v| v.is_finite()) {
                self.hull
                    .symmetric_hull_distance(&self.y_leaders, yi)?
                    .distance
            } else {
                f64::NAN
            };
        }
        if self.trajectory {
            model.transmissions(t, y, &mut self.leaders_sent, &mut self.followers_sent)?;
            let mut k = 0;
            let mut push = |row: &mut Vec<f64>, vals: &[f64]| {
                row[k..k + vals.len()].copy_from_slice(vals);
                k += vals.len();
            };
            let row = &mut self.traj_row;
            push(row, &y[..lay.leaders]);
            push(row, &y[lay.leader_block()]);
            push(row, &self.y_followers);
            push(row, &self.y_leaders);
            push(row, &self.esy);
            for i in 0..n {
                let mi = model.n_inputs(i);
                model.control_of(i, t, y, &mut self.u[..mi])?;
                push(row, &self.u[..mi]);
            }
            push(row, &self.leaders_sent);
            push(row, &self.followers_sent);
            // γᵃ (Σ mᵢ columns), γᴼᴸ (N·l) and γ̂ (Σ mᵢ), written in place: one
            // evaluation of follower i's attacks fills both attack blocks.
            let m_total: usize = (0..n).map(|i| model.n_inputs(i)).sum();
            let l = self.l;
            let (mut ka, mut ko) = (k, k + m_total);
            let mut kh = ko + n * l;
            for i in 0..n {
                let mi = model.n_inputs(i);
                let (head, tail) = row.split_at_mut(ko);
                model.attack_values(i, t, &mut head[ka..ka + mi], &mut tail[..l]);
                model.compensation_of(i, t, y, &mut row[kh..kh + mi])?;
                ka += mi;
                ko += l;
                kh += mi;
            }
        }
        Ok(())
    }
}

impl Probe<ClosedLoop> for Meter {
    fn record(&mut self, model: &ClosedLoop, t: f64, y: &[f64]) -> Result<Control, SimError> {
        self.measure(model, t, y)?;
        // A row with a non-finite e^s_y (an overflow in the measure itself) is
        // not recorded: the run ends before it (NaN distances mark outputs
        // that are not finite and are never produced from a finite state).
        if let Some(k) = self.metrics_row[..self.n]
            .iter()
            .position(|v| !v.is_finite())
        {
            return Ok(Control::Stop(RunStatus::NonFinite {
                message: format!("e^s_y of follower {} is not finite at t = {t}", k + 1),
            }));
        }
        let n = self.n;
        for (w, acc) in self.windows.iter().zip(&mut self.maxima) {
            if t >= w[0] - 1e-12 && t <= w[1] + 1e-12 {
                acc.rows += 1;
                acc.max_dist = fold_max(acc.max_dist, &self.metrics_row[n..]);
                acc.max_esy_norm = fold_max(acc.max_esy_norm, &self.metrics_row[..n]);
            }
        }
        if self.rows_in_memory {
            self.memory.record(0, t, &self.metrics_row)?;
        } else {
            let (lt, lm, ltr) = self.last.get_or_insert_with(Default::default);
            *lt = t;
            lm.clone_from(&self.metrics_row);
            if self.trajectory {
                ltr.clone_from(&self.traj_row);
            }
        }
        if let Some(d) = self.disk.as_mut() {
            d.record(0, t, &self.metrics_row)?;
        }
        if self.trajectory {
            if self.rows_in_memory {
                self.memory.record(1, t, &self.traj_row)?;
            }
            if let Some(d) = self.disk.as_mut() {
                d.record(1, t, &self.traj_row)?;
            }
        }
        Ok(Control::Continue)
    }
}

impl Meter {
    /// After the run: the last row into the in-memory channels when only it is kept, and
    /// the windows' maxima.
    pub(super) fn close(&mut self) -> Result<Vec<WindowMax>, SimError> {
        if let Some((t, m, tr)) = self.last.take() {
            self.memory.record(0, t, &m)?;
            if self.trajectory {
                self.memory.record(1, t, &tr)?;
            }
        }
        Ok(std::mem::take(&mut self.maxima))
    }
}

/// Forwards the simulated time to the progress line.
pub(crate) struct ProgressProbe(pub(crate) Progress, pub(crate) f64);

impl<M> Probe<M> for ProgressProbe {
    fn start(&mut self, _model: &M, t0: f64, _y0: &[f64]) -> Result<(), SimError> {
        self.1 = t0;
        Ok(())
    }
    fn record(&mut self, _model: &M, t: f64, _y: &[f64]) -> Result<Control, SimError> {
        self.0.update(t - self.1);
        Ok(Control::Continue)
    }
    fn finish(&mut self, _model: &M, _outcome: &DriverOutcome) -> Result<(), SimError> {
        self.0.finish();
        Ok(())
    }
}

/// A phase's name from its window and the first attack onset.
pub(super) fn phase_name(t0: f64, t1: f64, onset: Option<f64>) -> String {
    let span = format!("t ∈ [{t0}, {t1}] s");
    match onset {
        Some(o) if t1 <= o => format!("before the attacks, {span}"),
        Some(o) if t0 >= o => format!("under attack, {span}"),
        Some(_) => format!("across the attack onset, {span}"),
        None => span,
    }
}

pub(super) fn phase(name: String, t0: f64, t1: f64, acc: WindowMax) -> PhaseSummary {
    // With no follower there is no column, hence no maximum.
    PhaseSummary {
        name,
        t0,
        t1,
        rows: acc.rows,
        max_dist: acc.max_dist,
        max_esy_norm: acc.max_esy_norm,
    }
}
