from os import PathLike
from typing import Any, Dict, Iterator, List, Mapping, Optional, Tuple, Union, overload, Literal

import numpy as np
import numpy.typing as npt

__version__: str

class PabocError(Exception): ...

class ScenarioError(PabocError):
    file: str
    line: int
    column: int
    field: str
    message: str

class DesignError(PabocError):
    follower: Optional[int]

class NotStabilizable(DesignError):
    eigenvalue: complex
    rank: int
    needed: int
    measure: float

class NotDetectable(DesignError):
    eigenvalue: complex
    pair: str
    rank: int
    needed: int
    measure: float

class RankConditionError(DesignError):
    eigenvalue: complex
    rank: int
    needed: int
    sigma_min: float

class ShapeError(DesignError):
    name: str
    expected: Tuple[int, int]
    found: Tuple[int, int]

class NotConverged(DesignError):
    method: str
    iterations: int
    residual: float

class GraphError(PabocError): ...
class SimulationError(PabocError): ...

class Scenario:
    @classmethod
    def paper(cls) -> Scenario: ...
    @classmethod
    def microgrid(cls) -> Scenario: ...
    @classmethod
    def from_file(cls, path: Union[str, PathLike[str]], kind: str = ...) -> Scenario: ...
    @classmethod
    def from_toml(cls, text: str, file: str = ..., kind: str = ...) -> Scenario: ...
    def set(self, key: str, value: Any) -> None: ...
    def with_(self, overrides: Optional[Mapping[str, Any]] = ..., **kw: Any) -> Scenario: ...
    def copy(self) -> Scenario: ...
    def to_toml(self) -> str: ...
    def to_dict(self) -> Dict[str, Any]: ...
    @property
    def kind(self) -> Literal["paper", "microgrid"]: ...
    @property
    def name(self) -> str: ...
    @property
    def file(self) -> str: ...
    @property
    def overrides(self) -> List[str]: ...
    @property
    def n_followers(self) -> int: ...
    @property
    def n_leaders(self) -> int: ...

class CheckReport(Dict[str, Any]):
    @property
    def ok(self) -> bool: ...
    @property
    def failures(self) -> List[Dict[str, Any]]: ...

class FollowerDesign(Dict[str, Any]):
    id: int
    Pi: npt.NDArray[np.float64]
    Gamma: npt.NDArray[np.float64]
    P: npt.NDArray[np.float64]
    K: npt.NDArray[np.float64]
    H: npt.NDArray[np.float64]
    eigenvalues: npt.NDArray[np.complex128]
    riccati_residual: float
    regulator_residual: float
    regulator_unique: bool

class TimeResponse:
    summary: Dict[str, Any]
    rust_seconds: Optional[float]
    channels: Dict[str, Tuple[List[str], npt.NDArray[np.float64], npt.NDArray[np.float64]]]
    @property
    def time(self) -> npt.NDArray[np.float64]: ...
    @property
    def outputs(self) -> npt.NDArray[np.float64]: ...
    @property
    def output_labels(self) -> List[str]: ...
    @property
    def leader_outputs(self) -> npt.NDArray[np.float64]: ...
    @property
    def states(self) -> npt.NDArray[np.float64]: ...
    @property
    def state_labels(self) -> List[str]: ...
    @property
    def inputs(self) -> npt.NDArray[np.float64]: ...
    @property
    def input_labels(self) -> List[str]: ...
    def __iter__(self) -> Iterator[npt.NDArray[np.float64]]: ...
    def signal(
        self, name: str, follower: Optional[int] = ..., leader: Optional[int] = ...
    ) -> npt.NDArray[np.float64]: ...
    def to_pandas(self, channel: Optional[str] = ...) -> Any: ...
    def plot(self, kind: str = ..., ax: Any = ..., **kw: Any) -> Any: ...

class SignedDigraph:
    def __init__(
        self,
        n_followers: int,
        n_leaders: int,
        edges: List[Tuple[int, int, float]] = ...,
        pins: List[Tuple[int, int, float]] = ...,
    ) -> None: ...
    @staticmethod
    def from_scenario(scenario: Any) -> SignedDigraph: ...
    @property
    def n_followers(self) -> int: ...
    @property
    def n_leaders(self) -> int: ...
    @property
    def edges(self) -> List[Tuple[int, int, float]]: ...
    @property
    def pins(self) -> List[Tuple[int, int, float]]: ...
    def adjacency(self) -> npt.NDArray[np.float64]: ...
    def structural_balance(self) -> Dict[str, Any]: ...

def check(scenario: Optional[Scenario] = ...) -> CheckReport: ...
def design(scenario: Optional[Scenario] = ...) -> List[FollowerDesign]: ...
def run(
    scenario: Optional[Scenario] = ...,
    protocol: Optional[Literal["proposed", "standard"]] = ...,
    t_end: Optional[float] = ...,
    record_interval: Optional[float] = ...,
    method: Optional[Literal["rosenbrock", "bdf", "dopri5", "rk4"]] = ...,
    rtol: Optional[float] = ...,
    atol: Optional[float] = ...,
    out_dir: Optional[Union[str, PathLike[str]]] = ...,
) -> TimeResponse: ...
def compare(
    scenario: Optional[Scenario] = ...,
    t_end: Optional[float] = ...,
    record_interval: Optional[float] = ...,
    method: Optional[str] = ...,
    rtol: Optional[float] = ...,
    atol: Optional[float] = ...,
    out_dir: Optional[Union[str, PathLike[str]]] = ...,
    figures: bool = ...,
) -> Dict[str, TimeResponse]: ...
def microgrid(
    scenario: Optional[Scenario] = ...,
    controller: Literal["both", "conventional", "proposed"] = ...,
    t_end: Optional[float] = ...,
    record_interval: Optional[float] = ...,
    literal: bool = ...,
) -> Dict[str, TimeResponse]: ...
@overload
def solve_care(A: Any, B: Any, Q: Any, U: Any) -> npt.NDArray[np.float64]: ...
@overload
def solve_care(
    A: Any, B: Any, Q: Any, U: Any, full_output: Literal[True]
) -> Tuple[npt.NDArray[np.float64], Dict[str, Any]]: ...
def solve_regulator(
    A: Any, B: Any, C: Any, S: Any, R: Any, full_output: bool = ...
) -> Any: ...
