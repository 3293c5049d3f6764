"""Type stubs of the compiled module springid._native (see python/src/)."""

import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

FloatArray = npt.NDArray[np.float64]
ArrayLike = Union[npt.ArrayLike, Sequence[float]]
PathLike = Union[str, "os.PathLike[str]"]
RigLike = Union["Dataset", PathLike, Mapping[str, float]]
RunLike = Union[Mapping[str, Any], Tuple[ArrayLike, Optional[ArrayLike], Optional[ArrayLike]]]
DataLike = Union["Dataset", PathLike, RunLike, Sequence[RunLike], Mapping[str, RunLike]]
Names = Union[str, Sequence[str]]

class Dataset:
    """A dataset folder, loaded and validated."""

    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def root(self) -> str: ...
    @property
    def rig(self) -> Dict[str, float]:
        """[rig] and [nominal] values present in rig.toml, by rig.toml key."""
    @property
    def runs(self) -> List[Run]: ...
    @property
    def run_names(self) -> List[str]: ...
    def run(self, name: str) -> Run: ...
    @property
    def pull_test(self) -> Optional[Dict[str, Any]]:
        """{"force_N": array, "extension_m": array, "direction": list of "load"/"unload"/None}."""
    @property
    def warnings(self) -> List[str]: ...
    def to_dict(self) -> Dict[str, Any]:
        """The summary `springid check --json` prints."""

class Run:
    """A recorded run in SI units (arrays are copies)."""

    @property
    def name(self) -> str: ...
    @property
    def time_s(self) -> FloatArray: ...
    @property
    def stretch_m(self) -> Optional[FloatArray]: ...
    @property
    def angle_rad(self) -> Optional[FloatArray]: ...
    @property
    def kind(self) -> Optional[str]: ...
    @property
    def role(self) -> Optional[str]: ...
    @property
    def description(self) -> Optional[str]: ...
    @property
    def initial(self) -> Dict[str, float]: ...
    def to_dict(self) -> Dict[str, FloatArray]:
        """Columns time_s, stretch_m, angle_rad (those recorded)."""
    def __len__(self) -> int: ...

class Parameter:
    """One estimated or held value."""

    @property
    def name(self) -> str: ...
    @property
    def value(self) -> float: ...
    @property
    def std_err(self) -> Optional[float]: ...
    @property
    def ci95(self) -> Optional[Tuple[float, float]]: ...
    @property
    def unit(self) -> str: ...
    @property
    def free(self) -> bool: ...
    def __float__(self) -> float: ...

class FitResult:
    """A dynamic fit (the document `springid fit --json` prints)."""

    @property
    def model(self) -> str: ...
    @property
    def dataset(self) -> str: ...
    @property
    def runs(self) -> List[str]: ...
    @property
    def params(self) -> Dict[str, Parameter]: ...
    def __getitem__(self, name: str) -> Parameter: ...
    @property
    def converged(self) -> bool: ...
    @property
    def termination(self) -> str: ...
    @property
    def chi_square(self) -> float: ...
    @property
    def reduced_chi_square(self) -> float: ...
    @property
    def aic(self) -> float: ...
    @property
    def bic(self) -> float: ...
    @property
    def n_samples(self) -> int: ...
    @property
    def noise(self) -> Dict[str, float]: ...
    @property
    def warnings(self) -> List[str]: ...
    @property
    def correlation(self) -> npt.NDArray[np.float64]: ...
    @property
    def correlation_order(self) -> List[str]: ...
    @property
    def initial_states(self) -> Dict[str, Dict[str, Any]]: ...
    def time(self, run: Optional[str] = None) -> FloatArray: ...
    def predicted(self, channel: str, run: Optional[str] = None) -> FloatArray: ...
    def measured(self, channel: str, run: Optional[str] = None) -> FloatArray: ...
    def residuals(self, channel: str, run: Optional[str] = None) -> FloatArray:
        """Measured minus predicted values of "stretch_m" or "angle_rad"."""
    def to_dict(self) -> Dict[str, Any]: ...
    def to_json(self) -> str: ...
    @property
    def adequate(self) -> Optional[bool]:
        """Whether the model explains the runs it was fitted to (None: not judged)."""
    @property
    def verdict(self) -> str:
        """The fit's verdict on its runs in a sentence."""
    @property
    def adequacy(self) -> Optional[Dict[str, Any]]:
        """The verdict in full: per run and channel, the rules, the reasons."""
    def fit_report(self) -> str:
        """The fit report as text (as lmfit's), ending with the verdict."""
    def _repr_html_(self) -> str: ...
    def to_dataframe(self, what: str = "parameters") -> Any:
        """A pandas DataFrame of the parameters or of the residuals (needs pandas)."""
    def plot(self, run: Optional[str] = None) -> Any:
        """Measured vs predicted and residuals per channel (needs matplotlib); the figure."""

class DecayResult:
    """A free-decay analysis (the document `springid decay --json` prints)."""

    @property
    def run(self) -> str: ...
    @property
    def channel(self) -> str: ...
    @property
    def channel_choice(self) -> str: ...
    @property
    def warnings(self) -> List[str]: ...
    @property
    def refinement_skipped(self) -> Optional[str]: ...
    @property
    def refinement_fit(self) -> Optional[FitResult]: ...
    @property
    def prediction(self) -> Optional[FloatArray]: ...
    @property
    def time_s(self) -> FloatArray: ...
    def to_dict(self) -> Dict[str, Any]: ...

class Calibration:
    """A pull-test calibration (the document `springid calibrate --json` prints)."""

    @property
    def k(self) -> Parameter: ...
    @property
    def Ft(self) -> Parameter: ...
    @property
    def ft_at_bound(self) -> bool: ...
    @property
    def confidence(self) -> float: ...
    @property
    def fit(self) -> Dict[str, Any]: ...
    def to_dict(self) -> Dict[str, Any]: ...

class Investigation:
    """The whole loop (the document fits/<dataset>/investigation.json holds)."""

    @property
    def dataset(self) -> str: ...
    @property
    def conclusion(self) -> str: ...
    @property
    def chosen(self) -> Optional[str]: ...
    @property
    def estimation_runs(self) -> List[str]: ...
    @property
    def validation_runs(self) -> List[str]: ...
    @property
    def notes(self) -> List[str]: ...
    @property
    def fits(self) -> Dict[str, FitResult]: ...
    @property
    def adequate(self) -> Dict[str, bool]: ...
    def write(self, fits_dir: PathLike = "fits", reports_dir: PathLike = "reports", *, force: bool = False) -> List[str]:
        """Write the files `springid investigate` writes, all or none; returns the paths."""
    def to_dict(self) -> Dict[str, Any]: ...

class Simulation:
    """A simulated trajectory at the requested times."""

    @property
    def model(self) -> str: ...
    @property
    def time_s(self) -> FloatArray: ...
    @property
    def stretch_m(self) -> FloatArray: ...
    @property
    def angle_rad(self) -> FloatArray: ...
    @property
    def stretch_rate_m_s(self) -> FloatArray: ...
    @property
    def angle_rate_rad_s(self) -> FloatArray: ...
    @property
    def states(self) -> npt.NDArray[np.float64]:
        """Shape (n, 4): r, theta, r', theta'."""
    @property
    def steps(self) -> int: ...
    @property
    def rhs_evals(self) -> int: ...
    def to_dict(self) -> Dict[str, FloatArray]: ...
    def __len__(self) -> int: ...

def load_dataset(path: PathLike) -> Dataset: ...
def simulate(
    rig: RigLike,
    model: str = "truth",
    params: Optional[Mapping[str, float]] = None,
    initial: Optional[Mapping[str, float]] = None,
    t: Optional[ArrayLike] = None,
    *,
    rtol: float = 1e-9,
) -> Simulation: ...
def fit(
    data: DataLike,
    model: str = "truth",
    *,
    rig: Optional[RigLike] = None,
    runs: Optional[Names] = None,
    free: Optional[Names] = None,
    fix: Optional[Mapping[str, float]] = None,
    start: Optional[Mapping[str, float]] = None,
    priors: Optional[Mapping[str, Tuple[float, float]]] = None,
    noise: Optional[Mapping[str, float]] = None,
    robust: Union[None, bool, str, Tuple[str, float]] = None,
    offsets: bool = False,
    latency: Optional[Names] = None,
    bootstrap: int = 0,
    seed: int = 1,
    continuation: bool = True,
    initial: Optional[Mapping[str, float]] = None,
) -> FitResult: ...
def decay(
    t: Union[ArrayLike, Dataset, PathLike],
    y: Optional[ArrayLike] = None,
    *,
    channel: Optional[str] = None,
    run: Optional[str] = None,
    rig: Optional[RigLike] = None,
    kind: Optional[str] = None,
    refine: bool = True,
) -> DecayResult: ...
def calibrate(
    force: Union[ArrayLike, Dataset, PathLike],
    extension: Optional[ArrayLike] = None,
    *,
    direction: Optional[Sequence[str]] = None,
    robust: bool = False,
    deming: Optional[float] = None,
    mass_kg: Optional[float] = None,
    gravity_m_s2: Optional[float] = None,
    spring_mass_kg: Optional[float] = None,
) -> Calibration: ...
def investigate(
    dataset: Union[Dataset, PathLike],
    *,
    validate: Optional[Names] = None,
    thresholds: Optional[PathLike] = None,
) -> Investigation: ...
def judge(
    dataset: Union[PathLike, Dataset],
    model: str,
    *,
    start: Optional[Dict[str, float]] = None,
    held: Optional[Dict[str, float]] = None,
    stretch_latency: bool = False,
    validate: Optional[Sequence[str]] = None,
) -> Dict[str, Any]:
    """Whether `model` is adequate on `dataset`, judged as `investigate` judges a step."""
def model_switches() -> List[str]: ...
def model_parameters(model: str) -> List[Tuple[str, str, bool]]:
    """(name, unit, is a rig constant) in the model's order."""
