"""paboc: privacy-preserving attack-resilient bipartite output containment.

The Rust simulator of the paboc workspace, from Python. The conventions
follow python-control and NumPy: matrices are float64 NumPy arrays, time
responses look like ``control.TimeResponseData``.

Example::

    >>> import paboc
    >>> sc = paboc.Scenario.paper()
    >>> paboc.check(sc).ok
    True
    >>> r = paboc.run(sc.with_(gains__q=2.0), t_end=10.0)
    >>> r.summary["status"]["kind"]
    'completed'
    >>> r.signal("dist", follower=3).shape == r.time.shape
    True

The reference is docs/python.md; the scenario format (and the dotted keys of
``Scenario.set``) is docs/scenario-format.md.
"""

from __future__ import annotations

import os
from typing import Any, Dict, List, Mapping, Optional, Tuple, Union

import numpy as np

from . import _paboc
from ._paboc import (
    DesignError,
    GraphError,
    NotConverged,
    NotDetectable,
    NotStabilizable,
    PabocError,
    RankConditionError,
    ScenarioError,
    ShapeError,
    SignedDigraph,
    SimulationError,
)
from ._response import CheckReport, FollowerDesign, TimeResponse

__version__ = _paboc.__version__

__all__ = [
    "Scenario",
    "check",
    "design",
    "run",
    "compare",
    "microgrid",
    "solve_care",
    "solve_regulator",
    "SignedDigraph",
    "TimeResponse",
    "CheckReport",
    "FollowerDesign",
    "PabocError",
    "ScenarioError",
    "DesignError",
    "NotStabilizable",
    "NotDetectable",
    "RankConditionError",
    "ShapeError",
    "NotConverged",
    "GraphError",
    "SimulationError",
]


def _toml_value(value: Any) -> str:
    """A Python value as TOML text (numbers, bools, strings, nested lists, arrays)."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if v != v:
            return "nan"
        if v in (float("inf"), float("-inf")):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(value, str):
        # A TOML basic string: JSON's escapes are TOML's for these characters.
        import json

        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} as a TOML value")


def _kwarg_key(name: str) -> str:
    """``attack__0__kappa`` -> ``attack[0].kappa``; ``gains__q`` -> ``gains.q``."""
    out = ""
    for part in name.split("__"):
        if part.isdigit():
            out += f"[{part}]"
        else:
            out += ("." if out else "") + part
    return out


def _forward(attr: str, doc: str) -> property:
    """A read-only property forwarding to the native scenario's attribute."""
    return property(lambda self: getattr(self._native, attr), doc=doc)


def _path(p: Any) -> Optional[str]:
    return None if p is None else str(p)


class Scenario:
    """A validated scenario file plus ``KEY=VALUE`` overrides.

    Construct with :meth:`paper`, :meth:`microgrid`, :meth:`from_file` or
    :meth:`from_toml`. Keys are the CLI's ``--set`` keys: dotted paths with
    0-based indices, e.g. ``"gains.q"``, ``"attack[0].kappa"``,
    ``"leader[1].x0"``. Every change is validated like a file, and errors
    are :class:`ScenarioError` with ``file``/``line``/``column``/``field``.

    Example::

        >>> sc = paboc.Scenario.paper()
        >>> sc.set("gains.q", 2.0)                    # in place
        >>> sc2 = sc.with_(attack__0__kappa=0.1)      # a copy; "__" for "." / "[i]"
        >>> sc2.overrides
        ['gains.q=2.0', 'attack[0].kappa=0.1']
    """

    __slots__ = ("_native",)

    def __init__(self, native: "_paboc.Scenario") -> None:
        self._native = native

    @classmethod
    def paper(cls) -> "Scenario":
        """The paper's case study (the embedded ``scenarios/paper.toml``)."""
        return cls(_paboc.Scenario.paper())

    @classmethod
    def microgrid(cls) -> "Scenario":
        """The DC-microgrid case study (the embedded ``scenarios/microgrid.toml``)."""
        return cls(_paboc.Scenario.microgrid())

    @classmethod
    def from_file(cls, path: Union[str, "os.PathLike[str]"], kind: str = "auto") -> "Scenario":
        """Reads and validates a scenario file; ``kind`` is 'auto', 'paper' or 'microgrid'."""
        return cls(_paboc.Scenario.from_file(path, kind))

    @classmethod
    def from_toml(cls, text: str, file: str = "<string>", kind: str = "auto") -> "Scenario":
        """Parses and validates TOML text; ``file`` names it in error messages."""
        return cls(_paboc.Scenario.from_toml(text, file, kind))

    def set(self, key: str, value: Any) -> None:
        """Overrides one value in place (validated; unchanged when it raises)."""
        self._native._set(key, _toml_value(value))

    def with_(self, overrides: Optional[Mapping[str, Any]] = None, **kw: Any) -> "Scenario":
        """A copy with overrides: a mapping of dotted keys and/or keyword
        arguments where ``__`` stands for ``.`` and a numeric part for an
        index (``attack__0__kappa=0.1`` is ``attack[0].kappa``)."""
        pairs: List[Tuple[str, str]] = []
        for k, v in (overrides or {}).items():
            pairs.append((k, _toml_value(v)))
        for k, v in kw.items():
            pairs.append((_kwarg_key(k), _toml_value(v)))
        return Scenario(self._native._with_overrides(pairs))

    def copy(self) -> "Scenario":
        """An independent copy."""
        return Scenario(self._native._with_overrides([]))

    def to_toml(self) -> str:
        """The TOML text that was validated (the file with the overrides applied)."""
        return self._native.to_toml()

    def to_dict(self) -> Dict[str, Any]:
        """The validated (paper-kind) scenario as plain data."""
        return self._native.to_dict()

    kind = _forward("kind", "'paper' or 'microgrid'.")
    name = _forward("name", "The scenario's name.")
    file = _forward("file", "The file it came from (as given), used in error messages.")
    overrides = _forward("overrides", "The overrides applied, as 'KEY=VALUE' strings (in order).")
    n_followers = _forward("n_followers", "N: followers (paper kind) or distributed generators (microgrid).")
    n_leaders = _forward("n_leaders", "M: leaders (0 for a microgrid scenario).")

    def __repr__(self) -> str:
        return repr(self._native)


def _native(scenario: Optional[Scenario]) -> "_paboc.Scenario":
    if scenario is None:
        return _paboc.Scenario.paper()
    if isinstance(scenario, Scenario):
        return scenario._native
    raise TypeError(f"expected a paboc.Scenario, got {type(scenario).__name__}")


def check(scenario: Optional[Scenario] = None) -> CheckReport:
    """The paper's assumptions on a scenario (``paboc check``).

    Structural balance (Definition 1) with the bipartition or the witness
    cycle, reachability, the corrected Lemmas 2 and 4, Assumptions 2, 4, 5.

    Example::

        >>> rep = paboc.check(paboc.Scenario.paper())
        >>> rep.ok
        True
        >>> rep["bipartition"]          # follower labels, as in `paboc check --json`
        [[1, 2, 5], [3, 4, 6]]
        >>> rep.failures
        []
    """
    return CheckReport(_paboc.check(_native(scenario)))


def design(scenario: Optional[Scenario] = None) -> List[FollowerDesign]:
    """Per-follower regulator design (``paboc design``): Π, Γ (eq. (7)), the
    CARE solution P, K = −U⁻¹BᵀP, H = Γ − KΠ, eig(A + BK) and residuals.

    Raises :class:`NotStabilizable`, :class:`NotDetectable`,
    :class:`RankConditionError`, … (``.follower`` is the 1-based label).

    Example::

        >>> d = paboc.design(paboc.Scenario.paper())
        >>> d[0].K.shape, d[0].K.dtype
        ((2, 2), dtype('float64'))
    """
    return [FollowerDesign(x) for x in _paboc.design(_native(scenario))]


def run(
    scenario: Optional[Scenario] = None,
    protocol: Optional[str] = None,
    t_end: Optional[float] = None,
    record_interval: Optional[float] = None,
    method: Optional[str] = None,
    rtol: Optional[float] = None,
    atol: Optional[float] = None,
    out_dir: Optional[str] = None,
) -> TimeResponse:
    """Simulates one protocol (``paboc run``) and returns a :class:`TimeResponse`.

    Parameters
    ----------
    scenario : Scenario, optional
        Default: :meth:`Scenario.paper`.
    protocol : {'proposed', 'standard'}, optional
        Default: the scenario's ``simulation.protocol``.
    t_end, record_interval : float, optional
        Default: the scenario's ``simulation`` values.
    method : {'rosenbrock', 'bdf', 'dopri5', 'rk4'}, optional
        Default: the scenario's ``integrator.method``.
    rtol, atol : float, optional
        Integrator tolerances (default: the scenario's).
    out_dir : path, optional
        Also write the CLI's files (metrics.csv, trajectory.csv, run.mcap,
        summary.json) there.

    The GIL is released during the run; Ctrl-C stops it at the next step and
    raises ``KeyboardInterrupt``.

    Example::

        >>> r = paboc.run(paboc.Scenario.paper(), protocol="standard", t_end=5.0)
        >>> float(r.time[-1])
        5.0
        >>> r.to_pandas("metrics").columns[:3].tolist()
        ['t', 'esy_norm_1', 'esy_norm_2']
    """
    raw = _paboc.run(
        _native(scenario), protocol, t_end, record_interval, method, rtol, atol, _path(out_dir)
    )
    return TimeResponse(raw)


def compare(
    scenario: Optional[Scenario] = None,
    t_end: Optional[float] = None,
    record_interval: Optional[float] = None,
    method: Optional[str] = None,
    rtol: Optional[float] = None,
    atol: Optional[float] = None,
    out_dir: Optional[str] = None,
    figures: bool = False,
) -> Dict[str, TimeResponse]:
    """Both protocols on the same designs (``paboc compare``):
    ``{"standard": TimeResponse, "proposed": TimeResponse}``. With ``out_dir``
    the CLI's files (and, with ``figures=True``, its figures) are written."""
    raw = _paboc.compare(
        _native(scenario), t_end, record_interval, method, rtol, atol, _path(out_dir), figures
    )
    return {k: TimeResponse(v) for k, v in raw.items()}


def microgrid(
    scenario: Optional[Scenario] = None,
    controller: str = "both",
    t_end: Optional[float] = None,
    record_interval: Optional[float] = None,
    literal: bool = False,
) -> Dict[str, TimeResponse]:
    """The DC-microgrid case study (``paboc microgrid``):
    ``{"conventional": TimeResponse, "proposed": TimeResponse}`` (or one of them).

    Channels (the CLI's CSV files): ``trajectory`` (v_i, i_i, vbar_i),
    ``metrics`` (avg_error, dev_i, sharing_error), ``secondary`` (theta_i,
    rho_hat_i, w_i, gamma_hat_i, gamma_a_i, gamma_ol_i).
    Ctrl-C is honoured between the two controllers' runs only."""
    sc = _native(scenario) if scenario is not None else _paboc.Scenario.microgrid()
    raw = _paboc.microgrid(sc, controller, t_end, record_interval, literal)
    return {k: TimeResponse(v) for k, v in raw.items()}


def _as_matrix(name: str, m: Any) -> np.ndarray:
    a = np.asarray(m, dtype=np.float64)
    if a.ndim == 0:
        a = a.reshape(1, 1)
    elif a.ndim == 1:
        a = a.reshape(-1, 1) if name in ("B",) else a.reshape(1, -1)
    if a.ndim != 2:
        raise ShapeError(f"matrix {name} must be 2-D, got shape {a.shape}")
    return np.ascontiguousarray(a)


def solve_care(A: Any, B: Any, Q: Any, U: Any, full_output: bool = False):
    """Stabilizing solution P of AᵀP + PA + Q − PBU⁻¹BᵀP = 0.

    The same equation and argument order as ``scipy.linalg.solve_continuous_are(A, B, Q, U)``.
    Solved by the matrix sign function with Newton–Kleinman refinement; the
    relative residual is at most 1e-8 or :class:`NotConverged` is raised.
    With ``full_output=True`` returns ``(P, info)`` where ``info`` has
    ``residual``, ``sign_iterations``, ``newton_iterations``.

    Raises :class:`NotStabilizable` (``.eigenvalue``), :class:`NotDetectable`,
    :class:`ShapeError`, :class:`DesignError`.

    Example::

        >>> P = paboc.solve_care([[0, 1], [0, 0]], [[0], [1]], np.eye(2), [[1]])
        >>> np.allclose(P, [[3**0.5, 1], [1, 3**0.5]])
        True
    """
    out = _paboc.solve_care(*(_as_matrix(k, m) for k, m in zip("ABQU", (A, B, Q, U))))
    P = out.pop("P")
    return (P, out) if full_output else P


def solve_regulator(A: Any, B: Any, C: Any, S: Any, R: Any, full_output: bool = False):
    """(Π, Γ) of the regulator equations AΠ + BΓ = ΠS, CΠ = R (the paper's eq. (7)).

    The minimum-norm solution when it is not unique (``info["unique"]``).
    With ``full_output=True`` returns ``(Pi, Gamma, info)``.

    Raises :class:`RankConditionError` (Assumption 5, ``.eigenvalue``),
    :class:`ShapeError`.
    """
    out = _paboc.solve_regulator(*(_as_matrix(k, m) for k, m in zip("ABCSR", (A, B, C, S, R))))
    Pi, Gamma = out.pop("Pi"), out.pop("Gamma")
    return (Pi, Gamma, out) if full_output else (Pi, Gamma)
