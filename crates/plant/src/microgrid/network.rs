//! The resistive DC network: one bus per DG, load resistances to ground and
//! resistive lines.

use nalgebra::DMatrix;

use super::converter::check_param;
use crate::PlantError;

/// A resistive line between buses `from` and `to` (0-based).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    /// One end (0-based bus index).
    pub from: usize,
    /// The other end (0-based bus index).
    pub to: usize,
    /// Resistance (Ω), finite and > 0.
    pub resistance: f64,
}

/// A resistive DC network of n buses: bus i has a load resistance
/// R_load,i to ground (or none) and lines (i, j, R_ij). The current a DG
/// must deliver into its bus is
///
/// i_out,i = v_i/R_load,i + Σ_{lines (i,j)} (v_i − v_j)/R_ij = (G v)_i,
///
/// with the nodal conductance matrix G = diag(1/R_load) + Σ lines
/// (1/R_ij)(e_i − e_j)(e_i − e_j)ᵀ (symmetric positive semi-definite).
/// Parallel lines are allowed (their conductances add).
#[derive(Debug, Clone, PartialEq)]
pub struct DcNetwork {
    load_resistance: Vec<Option<f64>>,
    load_conductance: Vec<f64>,
    lines: Vec<Line>,
    // Adjacency in compressed rows: neighbours of bus i are
    // adj[offsets[i]..offsets[i + 1]] as (bus, conductance).
    offsets: Vec<usize>,
    adj: Vec<(usize, f64)>,
}

impl DcNetwork {
    /// A network with one bus per entry of `load_resistance` (`None`: no
    /// load, i.e. infinite resistance) and the given lines.
    ///
    /// # Errors
    /// - [`PlantError::NoGenerators`] for zero buses;
    /// - [`PlantError::Element`] wrapping [`PlantError::InvalidParameter`]
    ///   for a load or line resistance that is not finite and > 0;
    /// - [`PlantError::LineEndpoint`] for a bus index out of range or a line
    ///   from a bus to itself;
    /// - [`PlantError::DisconnectedNetwork`] if the lines do not connect all
    ///   buses (naming the number of islands and the first bus, 1-based, not
    ///   connected to bus 1).
    ///
    /// # Example
    /// ```
    /// use paboc_plant::microgrid::{DcNetwork, Line};
    ///
    /// // Bus 1 —0.5 Ω— bus 2 —1 Ω— bus 3; loads 10 Ω, none, 5 Ω.
    /// let lines = vec![
    ///     Line { from: 0, to: 1, resistance: 0.5 },
    ///     Line { from: 1, to: 2, resistance: 1.0 },
    /// ];
    /// let net = DcNetwork::new(vec![Some(10.0), None, Some(5.0)], lines.clone())?;
    /// assert_eq!((net.n_buses(), net.lines(), net.load_resistances()[1]), (3, &lines[..], None));
    /// assert_eq!(net.islands(), vec![vec![0, 1, 2]]);
    /// let g = net.conductance_matrix();
    /// assert!((g[(0, 0)] - 2.1).abs() < 1e-15 && g[(0, 1)] == -2.0 && (g[(2, 2)] - 1.2).abs() < 1e-15);
    /// // i_out = G v: at equal voltages the lines carry nothing, only the loads draw.
    /// let mut i_out = [0.0; 3];
    /// net.output_currents(&[1.0, 1.0, 1.0], &mut i_out);
    /// assert!((i_out[0] - 0.1).abs() < 1e-15 && i_out[1].abs() < 1e-15 && (i_out[2] - 0.2).abs() < 1e-15);
    /// // Without the second line bus 3 is an island: rejected.
    /// assert!(DcNetwork::new(vec![Some(10.0), None, Some(5.0)], lines[..1].to_vec()).is_err());
    /// # Ok::<(), paboc_plant::PlantError>(())
    /// ```
    pub fn new(load_resistance: Vec<Option<f64>>, lines: Vec<Line>) -> Result<Self, PlantError> {
        let n = load_resistance.len();
        if n == 0 {
            return Err(PlantError::NoGenerators);
        }
        let mut load_conductance = Vec::with_capacity(n);
        for (i, r) in load_resistance.iter().enumerate() {
            match *r {
                None => load_conductance.push(0.0),
                Some(r) => {
                    check_param("load resistance", r, true).map_err(|e| PlantError::Element {
                        element: "bus",
                        label: i + 1,
                        source: Box::new(e),
                    })?;
                    load_conductance.push(1.0 / r);
                }
            }
        }
        for (k, l) in lines.iter().enumerate() {
            if l.from >= n || l.to >= n || l.from == l.to {
                return Err(PlantError::LineEndpoint {
                    line: k + 1,
                    from: l.from + 1,
                    to: l.to + 1,
                    n_buses: n,
                });
            }
            check_param("line resistance", l.resistance, true).map_err(|e| {
                PlantError::Element {
                    element: "line",
                    label: k + 1,
                    source: Box::new(e),
                }
            })?;
        }
        let mut offsets = vec![0usize; n + 1];
        for l in &lines {
            offsets[l.from + 1] += 1;
            offsets[l.to + 1] += 1;
        }
        for i in 0..n {
            offsets[i + 1] += offsets[i];
        }
        let mut fill = offsets.clone();
        let mut adj = vec![(0usize, 0.0f64); offsets[n]];
        for l in &lines {
            let g = 1.0 / l.resistance;
            adj[fill[l.from]] = (l.to, g);
            fill[l.from] += 1;
            adj[fill[l.to]] = (l.from, g);
            fill[l.to] += 1;
        }
        let net = Self {
            load_resistance,
            load_conductance,
            lines,
            offsets,
            adj,
        };
        let islands = net.islands();
        if islands.len() > 1 {
            return Err(PlantError::DisconnectedNetwork {
                islands: islands.len(),
                unreachable_bus: islands[1][0] + 1,
            });
        }
        Ok(net)
    }

    /// Number of buses.
    /// See the example on [`DcNetwork::new`].
    pub fn n_buses(&self) -> usize {
        self.load_conductance.len()
    }
    /// Load resistances (`None`: no load).
    /// See the example on [`DcNetwork::new`].
    pub fn load_resistances(&self) -> &[Option<f64>] {
        &self.load_resistance
    }
    /// The lines, as given.
    /// See the example on [`DcNetwork::new`].
    pub fn lines(&self) -> &[Line] {
        &self.lines
    }

    /// The connected components (0-based buses, each sorted, ordered by
    /// their smallest bus). A valid network has exactly one.
    /// See the example on [`DcNetwork::new`].
    pub fn islands(&self) -> Vec<Vec<usize>> {
        let n = self.n_buses();
        let mut seen = vec![false; n];
        let mut out = Vec::new();
        for s in 0..n {
            if seen[s] {
                continue;
            }
            seen[s] = true;
            let mut comp = vec![s];
            let mut k = 0;
            while k < comp.len() {
                let b = comp[k];
                for &(j, _) in &self.adj[self.offsets[b]..self.offsets[b + 1]] {
                    if !seen[j] {
                        seen[j] = true;
                        comp.push(j);
                    }
                }
                k += 1;
            }
            comp.sort_unstable();
            out.push(comp);
        }
        out
    }

    /// The nodal conductance matrix G (n × n, S).
    /// See the example on [`DcNetwork::new`].
    pub fn conductance_matrix(&self) -> DMatrix<f64> {
        let n = self.n_buses();
        let mut g = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(
            &self.load_conductance,
        ));
        for l in &self.lines {
            let c = 1.0 / l.resistance;
            g[(l.from, l.from)] += c;
            g[(l.to, l.to)] += c;
            g[(l.from, l.to)] -= c;
            g[(l.to, l.from)] -= c;
        }
        debug_assert_eq!(g.nrows(), n);
        g
    }

    /// i_out,bus = (G v)_bus, the current drawn from bus `bus` by its load
    /// and lines, for bus voltages read as `v(j)`. Allocation-free.
    #[inline]
    pub(crate) fn bus_current(&self, bus: usize, v: impl Fn(usize) -> f64) -> f64 {
        let vi = v(bus);
        let mut i = self.load_conductance[bus] * vi;
        for &(j, g) in &self.adj[self.offsets[bus]..self.offsets[bus + 1]] {
            i += g * (vi - v(j));
        }
        i
    }

    /// Writes i_out = G v into `i_out` (lengths n). Allocation-free.
    /// See the example on [`DcNetwork::new`].
    pub fn output_currents(&self, v: &[f64], i_out: &mut [f64]) {
        debug_assert!(v.len() == self.n_buses() && i_out.len() == self.n_buses());
        for (bus, out) in i_out.iter_mut().enumerate() {
            *out = self.bus_current(bus, |j| v[j]);
        }
    }

    /// Neighbours of `bus` with their line conductances (S).
    pub(crate) fn neighbours(&self, bus: usize) -> &[(usize, f64)] {
        &self.adj[self.offsets[bus]..self.offsets[bus + 1]]
    }

    /// Load conductance of `bus` (S; 0 without load).
    pub(crate) fn load_conductance(&self, bus: usize) -> f64 {
        self.load_conductance[bus]
    }
}
