"""Result objects: TimeResponse (shaped like python-control's TimeResponseData),
CheckReport and FollowerDesign."""

from __future__ import annotations

import re
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

_INDEXED = re.compile(r"^(?P<name>[a-z_]+?)_(?P<agent>\d+)(?:_(?P<comp>\d+))?$")


class CheckReport(dict):
    """The assumption report of :func:`paboc.check`: a dict with the keys of
    ``paboc check --json`` (``items``, ``bipartition``, ``imbalance_witness``,
    ``unreachable``, ``containment_weights``, ``hull_coefficients``, …) plus

    - ``ok``: every check holds;
    - ``failures``: the items that do not hold (each with ``name``, ``agent``,
      ``detail``: the witness in words).
    """

    @property
    def ok(self) -> bool:
        return bool(self["ok"])

    @property
    def failures(self) -> List[Dict[str, Any]]:
        return [it for it in self["items"] if not it["holds"]]

    def __repr__(self) -> str:
        n = len(self["items"])
        bad = ", ".join(f["name"] for f in self.failures)
        return f"CheckReport(ok={self.ok}, {n} checks" + (f", failed: {bad})" if bad else ")")


class FollowerDesign(dict):
    """One follower's design from :func:`paboc.design`: a dict whose keys are
    also attributes: ``id`` (1-based label), ``Pi``, ``Gamma``, ``P``, ``K``,
    ``H`` (float64 arrays), ``eigenvalues`` (complex128 array of eig(A + BK)),
    ``riccati_residual``, ``regulator_residual``, ``regulator_unique``."""

    def __init__(self, raw: Dict[str, Any]) -> None:
        raw = dict(raw)
        raw["eigenvalues"] = np.array(
            [complex(re_, im) for re_, im in raw["eigenvalues"]], dtype=np.complex128
        )
        super().__init__(raw)

    def __getattr__(self, name: str) -> Any:
        try:
            return self[name]
        except KeyError as e:
            raise AttributeError(name) from e

    def __repr__(self) -> str:
        return f"FollowerDesign(id={self['id']}, K={self['K'].tolist()})"


class TimeResponse:
    """A simulation result, shaped like ``control.TimeResponseData``.

    Attributes
    ----------
    time : ndarray (T,)
        Record times (s).
    outputs : ndarray (N*z, T)
        Follower outputs y_i (rows labelled by :attr:`output_labels`, e.g. ``y_3_1``).
    states : ndarray (n_total, T)
        Follower plant states x_i (rows labelled by :attr:`state_labels`).
    inputs : ndarray (sum m_i, T)
        Control inputs u_i (:attr:`input_labels`).
    summary : dict
        The content of the CLI's ``summary.json`` (status, phases with window
        maxima, integrator statistics, final distances, …).
    channels : dict
        Every recorded channel: ``{name: (columns, t, data[T, len(columns)])}``;
        the names and columns are those of the CLI's CSV files
        (``metrics.csv``, ``trajectory.csv``, and for the microgrid also
        ``secondary.csv``).

    ``t, y = response`` unpacks time and outputs like python-control.
    """

    def __init__(self, raw: Dict[str, Any]) -> None:
        self.summary: Dict[str, Any] = raw["summary"]
        #: Wall time (s) of the design and the run inside Rust (``run`` only).
        self.rust_seconds: Optional[float] = raw.get("rust_seconds")
        self.channels: Dict[str, Tuple[List[str], np.ndarray, np.ndarray]] = dict(
            raw["channels"]
        )
        self._primary = "trajectory" if "trajectory" in self.channels else next(iter(self.channels))

    # --- python-control style -------------------------------------------------

    @property
    def time(self) -> np.ndarray:
        return self.channels[self._primary][1]

    def _n_followers(self) -> int:
        """N: the followers (paper kind) or distributed generators (microgrid)."""
        fd = self.summary.get("final_dist")
        if isinstance(fd, dict):
            return len(fd["followers"])
        return len(self.summary.get("final_bus_voltages", []))

    def _select(self, pred) -> Tuple[List[str], np.ndarray]:
        cols, _, data = self.channels[self._primary]
        idx = [k for k, c in enumerate(cols) if pred(c)]
        return [cols[k] for k in idx], data[:, idx].T.copy()

    def _agent_prefix(self, prefix: str, leaders: bool = False):
        n = self._n_followers()

        def pred(c: str) -> bool:
            m = _INDEXED.match(c)
            if not m or m.group("name") != prefix or m.group("comp") is None:
                return False
            i = int(m.group("agent"))
            return (i > n) if leaders else (i <= n)

        return self._select(pred)

    @property
    def output_labels(self) -> List[str]:
        return self._agent_prefix("y")[0]

    @property
    def outputs(self) -> np.ndarray:
        return self._agent_prefix("y")[1]

    @property
    def leader_outputs(self) -> np.ndarray:
        """Leader outputs y_r (rows ``y_{N+r}_k``), shape (M*z, T)."""
        return self._agent_prefix("y", leaders=True)[1]

    @property
    def state_labels(self) -> List[str]:
        return self._agent_prefix("x")[0]

    @property
    def states(self) -> np.ndarray:
        return self._agent_prefix("x")[1]

    @property
    def input_labels(self) -> List[str]:
        return self._agent_prefix("u")[0]

    @property
    def inputs(self) -> np.ndarray:
        return self._agent_prefix("u")[1]

    def __iter__(self):
        return iter((self.time, self.outputs))

    # --- named signals --------------------------------------------------------

    def signal(
        self, name: str, follower: Optional[int] = None, leader: Optional[int] = None
    ) -> np.ndarray:
        """One named signal: shape (T,) for a scalar, (k, T) for a vector.

        ``name`` is a column name or its prefix: ``"dist"`` / ``"esy_norm"``
        (metrics), ``"x"``, ``"zeta"``, ``"theta"``, ``"rho"``, ``"y"``,
        ``"esy"``, ``"u"``, ``"sent_x"``, ``"sent_zeta"`` (trajectory), or a
        microgrid column prefix (``"v"``, ``"i"``, ``"vbar"``, ``"dev"``,
        ``"avg_error"``, ``"sharing_error"``, ``"theta"``, ``"rho_hat"``, …).
        ``follower`` is the 1-based label i; ``leader`` the 1-based leader
        number r (label N + r). Without either, every agent's rows are stacked.

        Example::

            >>> r.signal("dist", follower=3)          # distance of y_3 to the hull, (T,)
            >>> r.signal("y", leader=1)               # (z, T)
        """
        if follower is not None and leader is not None:
            raise ValueError("give follower or leader, not both")
        agent = follower if follower is not None else None
        if leader is not None:
            agent = self._n_followers() + int(leader)
        for cols, _, data in self._channels_ordered():
            if agent is None and name in cols:
                return data[:, cols.index(name)].copy()
            if agent is not None:
                exact = f"{name}_{agent}"
                if exact in cols:
                    return data[:, cols.index(exact)].copy()
            idx = []
            for k, c in enumerate(cols):
                m = _INDEXED.match(c)
                if m and m.group("name") == name and (
                    agent is None or int(m.group("agent")) == agent
                ):
                    idx.append(k)
            if idx:
                return data[:, idx].T.copy()
        raise KeyError(
            f"no signal {name!r}"
            + (f" for agent {agent}" if agent is not None else "")
            + f"; channels: {', '.join(self.channels)}"
        )

    def _channels_ordered(self):
        """metrics first, then trajectory, then the others in recording order."""
        order = sorted(self.channels, key=lambda n: {"metrics": 0, "trajectory": 1}.get(n, 2))
        return (self.channels[n] for n in order)

    # --- pandas / plots -------------------------------------------------------

    def to_pandas(self, channel: Optional[str] = None):
        """A wide DataFrame: column ``t`` then the CSV file's columns.

        ``channel`` is a channel name (``"metrics"``, ``"trajectory"``, …);
        by default every channel recorded at the same times is joined on ``t``
        (metrics columns first). ``df.to_csv(index=False)`` has the CLI's header.
        """
        import pandas as pd

        if channel is not None:
            cols, t, data = self.channels[channel]
            df = pd.DataFrame(data, columns=cols)
            df.insert(0, "t", t)
            return df
        frames = []
        t0 = None
        for cols, t, data in self._channels_ordered():
            if t0 is None:
                t0 = t
            elif len(t) != len(t0) or not np.array_equal(t, t0):
                continue
            frames.append(pd.DataFrame(data, columns=cols))
        df = pd.concat(frames, axis=1)
        df.insert(0, "t", t0)
        return df

    def plot(self, kind: str = "dist", ax=None, **kw):
        """Plots one figure kind with matplotlib (an optional dependency).

        ``kind``: ``"dist"`` (distance of y_i to the signed hull, log scale),
        ``"esy"`` (‖e^s_{y,i}‖, log scale), ``"outputs"`` (y_i and the
        leaders' ±y_r), or for the microgrid ``"voltages"`` / ``"currents"``.
        Returns the Axes.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=kw.pop("figsize", (7, 4)))
        t = self.time
        n = self._n_followers()
        proto = self.summary.get("protocol") or self.summary.get("controller", "")
        if kind in ("dist", "esy"):
            prefix = "dist" if kind == "dist" else "esy_norm"
            for i in range(1, n + 1):
                ax.semilogy(t, np.maximum(self.signal(prefix, follower=i), 1e-16), label=f"{i}", **kw)
            ax.set_ylabel("distance to hull" if kind == "dist" else r"$\|e^s_{y,i}\|$")
        elif kind == "outputs":
            for lab, y in zip(self.output_labels, self.outputs):
                ax.plot(t, y, label=lab, **kw)
            for y in self.leader_outputs:
                ax.plot(t, y, "k--", lw=0.8)
                ax.plot(t, -y, "k:", lw=0.8)
            ax.set_ylabel("$y$")
        elif kind in ("voltages", "currents"):
            name = "v" if kind == "voltages" else "i"
            for i in range(1, n + 1):
                ax.plot(t, self.signal(name, follower=i), label=f"DG {i}", **kw)
            ax.set_ylabel("V (V)" if kind == "voltages" else "I (A)")
        else:
            raise ValueError(f"unknown plot kind {kind!r}")
        ax.set_xlabel("t (s)")
        ax.set_title(f"{kind} ({proto})")
        ax.legend(title="follower", fontsize="small", loc="center left", bbox_to_anchor=(1.0, 0.5))
        return ax

    def __repr__(self) -> str:
        s = self.summary
        return (
            f"TimeResponse({s.get('protocol') or s.get('controller')}, status={s.get('status')!r}, "
            f"{len(self.time)} samples, t=[{self.time[0]:g}, {self.time[-1]:g}])"
        )
