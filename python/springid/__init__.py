"""springid: identify a spring pendulum's parameters from recorded experiments.

The functions mirror the command line (``springid fit``, ``decay``,
``calibrate``, ``investigate``, ``simulate``) and take numpy arrays, pandas
DataFrames or dataset folders. Each result's ``to_dict()`` is the JSON the
command line writes; ``repr()`` is the text it prints. Errors are
exceptions carrying file, line and column where the command line names them.
"""

from ._errors import (
    AnalysisError,
    DataError,
    InputError,
    ModelError,
    Problem,
    SpringidError,
)
from ._native import (
    Calibration,
    Dataset,
    DecayResult,
    FitResult,
    Investigation,
    Parameter,
    Run,
    Simulation,
    __version__,
    calibrate,
    decay,
    fit,
    investigate,
    judge,
    load_dataset,
    model_parameters,
    model_switches,
    simulate,
)

__all__ = [
    "AnalysisError",
    "Calibration",
    "DataError",
    "Dataset",
    "DecayResult",
    "FitResult",
    "InputError",
    "Investigation",
    "ModelError",
    "Parameter",
    "Problem",
    "Run",
    "Simulation",
    "SpringidError",
    "__version__",
    "calibrate",
    "decay",
    "fit",
    "investigate",
    "judge",
    "load_dataset",
    "model_parameters",
    "model_switches",
    "simulate",
]
