"""Python overhead against the CLI for the same fit.

Times, alternating, (a) the CLI `springid fit <dataset> --model M --runs R
--json` as a process (load, fit, write the JSON file, print it), (b) the
same fit from Python on the dataset path, serialised the same way
(`springid.fit(path, ...).to_json()`), and (c) the fit of the same run
handed over as a pandas DataFrame. Prints the medians [s] and the ratios
to the CLI as JSON. Run from the repository root after `pip install
./python` and `cargo build --release`:

    python python/bench/overhead.py [--repeats 7] [--model design] [--run free-1]
"""

import argparse
import json
import pathlib
import statistics
import subprocess
import tempfile
import time

import springid


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", default="datasets/craig-2017")
    ap.add_argument("--model", default="design")
    ap.add_argument("--run", default="free-1")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--cli", default="target/release/springid")
    a = ap.parse_args()

    import pandas as pd

    ds = springid.load_dataset(a.dataset)
    run = ds.run(a.run)
    frame = pd.DataFrame(run.to_dict())
    rig = ds.rig
    initial = run.initial

    with tempfile.TemporaryDirectory() as tmp:
        cli_cmd = [a.cli, "fit", a.dataset, "--model", a.model, "--runs", a.run, "--json", "--force", "--fits-dir", tmp]

        def cli():
            subprocess.run(cli_cmd, check=True, stdout=subprocess.DEVNULL)

        def py_path():
            springid.fit(a.dataset, model=a.model, runs=[a.run]).to_json()

        def py_frame():
            springid.fit(frame, model=a.model, rig=rig, initial=initial).to_json()

        cases = {"cli": cli, "python_dataset_path": py_path, "python_dataframe": py_frame}
        times = {name: [] for name in cases}
        for name, f in cases.items():  # warm-up (page cache, first import)
            f()
        for _ in range(a.repeats):
            for name, f in cases.items():
                t0 = time.perf_counter()
                f()
                times[name].append(time.perf_counter() - t0)

    med = {name: statistics.median(v) for name, v in times.items()}
    out = {
        "what": f"fit --model {a.model} --runs {a.run} on {a.dataset}",
        "repeats": a.repeats,
        "median_s": med,
        "min_s": {name: min(v) for name, v in times.items()},
        "overhead_vs_cli": {name: med[name] / med["cli"] - 1.0 for name in med if name != "cli"},
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
