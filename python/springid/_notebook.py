"""Notebook helpers behind ``FitResult.to_dataframe()`` and ``FitResult.plot()``.

pandas and matplotlib are optional: ``pip install "./python[plot]"`` installs
both. Everything here reads the result's own arrays; nothing is refitted.
"""

from __future__ import annotations

from typing import Any, Optional


def _require(module: str, extra: str = "plot") -> Any:
    try:
        return __import__(module)
    except ImportError as e:  # pragma: no cover - exercised without the extra only
        raise ImportError(
            f"{module} is needed for this; install it with pip install {module} "
            f'(or pip install "./python[{extra}]" from the springid repository)'
        ) from e


def _channels(result: Any, run: str) -> list:
    """The channels fitted on ``run``, in the order the fit weighted them."""
    return list(result.to_dict()["noise_per_run"][run].keys())


def _sigma(result: Any, run: str, channel: str) -> float:
    return float(result.to_dict()["noise_per_run"][run][channel])


def to_dataframe(result: Any, what: str = "parameters") -> Any:
    """Parameters (one row each) or residuals (one row per sample and channel)."""
    pd = _require("pandas")
    if what == "parameters":
        rows = []
        doc = result.to_dict()
        for name in doc["parameter_order"]:
            p = doc["parameters"][name]
            ci = p.get("ci95") or [None, None]
            rows.append(
                {
                    "parameter": name,
                    "value": p["value"],
                    "std_err": p.get("std_err"),
                    "ci95_lo": ci[0],
                    "ci95_hi": ci[1],
                    "unit": p["unit"],
                    "free": p.get("free", True),
                }
            )
        return pd.DataFrame(rows).set_index("parameter")
    if what == "residuals":
        frames = []
        for run in result.runs:
            t = result.time(run)
            for channel in _channels(result, run):
                measured = result.measured(channel, run)
                predicted = result.predicted(channel, run)
                residual = measured - predicted
                frames.append(
                    pd.DataFrame(
                        {
                            "run": run,
                            "time_s": t,
                            "channel": channel,
                            "measured": measured,
                            "predicted": predicted,
                            "residual": residual,
                            "residual_sigma": residual / _sigma(result, run, channel),
                        }
                    )
                )
        return pd.concat(frames, ignore_index=True)
    raise ValueError(f"to_dataframe({what!r}): expected 'parameters' or 'residuals'")


def plot(result: Any, run: Optional[str] = None) -> Any:
    """Measured and predicted (top) and the residual in noise sigmas (bottom),
    one column per fitted channel of ``run``; the verdict is the title."""
    _require("matplotlib")
    import matplotlib.pyplot as plt

    runs = result.runs
    if run is None:
        if len(runs) != 1:
            raise ValueError(f"the fit has {len(runs)} runs: name one ({', '.join(runs)})")
        run = runs[0]
    channels = _channels(result, run)
    t = result.time(run)
    fig, axes = plt.subplots(2, len(channels), sharex=True, squeeze=False, figsize=(5 * len(channels), 5))
    for j, channel in enumerate(channels):
        measured = result.measured(channel, run)
        predicted = result.predicted(channel, run)
        top, bottom = axes[0][j], axes[1][j]
        top.plot(t, measured, ".", ms=1.5, color="black", label="measured")
        top.plot(t, predicted, lw=0.8, color="#D55E00", label="predicted")
        top.set_ylabel(channel)
        top.legend(loc="upper right", fontsize="small")
        z = (measured - predicted) / _sigma(result, run, channel)
        bottom.plot(t, z, lw=0.4, color="#0072B2")
        bottom.axhline(0.0, color="grey", lw=0.5)
        bottom.set_ylim(-6, 6)
        bottom.set_ylabel(f"{channel} residual / sigma")
        bottom.set_xlabel("time [s]")
    adequate = result.adequate
    word = {True: "adequate", False: "not adequate", None: "adequacy not judged"}[adequate]
    fig.suptitle(f"{result.model} on {run}: {word}", fontsize="medium")
    fig.tight_layout()
    return fig
