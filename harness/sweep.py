"""Run many operating points, in parallel, resumably.

Every finished run is written at once to `<dir>/runs/<key>.json` (atomically: a temporary file
renamed into place), keyed by the hash of the FMU's sha256, its parameters and its road. A rerun
skips every key already there, so a killed sweep loses nothing it finished. `results.csv` is
rebuilt from those files. The same `run_one` executes in a local process pool (all cores by
default) or on a Dask distributed cluster given its scheduler address.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path

import pandas as pd
from tqdm import tqdm

from .fmu_runner import file_sha256
from .runs import PROVENANCE_COLUMNS, RESULT_COLUMNS, RunFailure, RunSpec, run_one


class ResultStore:
    """The folder of finished runs."""

    def __init__(self, directory: Path) -> None:
        self.directory = Path(directory)
        self.runs = self.directory / "runs"
        self.runs.mkdir(parents=True, exist_ok=True)

    def has(self, key: str) -> bool:
        return (self.runs / f"{key}.json").is_file()

    def add(self, row: dict) -> None:
        target = self.runs / f"{row['key']}.json"
        with tempfile.NamedTemporaryFile("w", dir=self.runs, suffix=".tmp", delete=False) as f:
            json.dump(row, f, sort_keys=True)
            temporary = Path(f.name)
        os.replace(temporary, target)

    def load(self, keys: Iterable[str] | None = None) -> pd.DataFrame:
        """All stored rows (or those of keys), schema columns first."""
        paths = (
            [self.runs / f"{k}.json" for k in keys]
            if keys is not None
            else sorted(self.runs.glob("*.json"))
        )
        rows = [json.loads(p.read_text()) for p in paths if p.is_file()]
        table = pd.DataFrame(rows)
        if table.empty:
            return pd.DataFrame(columns=RESULT_COLUMNS + PROVENANCE_COLUMNS)
        ordered = [c for c in RESULT_COLUMNS + PROVENANCE_COLUMNS if c in table.columns]
        rest = [c for c in table.columns if c not in ordered]
        table = table[ordered + rest]
        return table.sort_values(
            ["study", "variant", "speed_kmh", "iri", "crossfall_pct", "seed"]
        ).reset_index(drop=True)

    def write_csv(self, keys: Iterable[str] | None = None) -> Path:
        path = self.directory / "results.csv"
        self.load(keys).to_csv(path, index=False)
        return path


def execute(
    fmu_path: Path,
    specs: Sequence[RunSpec],
    store: ResultStore,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
) -> tuple[list[str], list[RunFailure]]:
    """Run every spec not yet in the store. Returns (keys of all specs, failures)."""
    fmu_path = Path(fmu_path).resolve()
    sha = file_sha256(fmu_path)
    keys = [spec.key(sha) for spec in specs]
    todo = [(spec, key) for spec, key in zip(specs, keys) if not store.has(key)]
    failures: list[RunFailure] = []
    bar = tqdm(
        total=len(specs),
        initial=len(specs) - len(todo),
        unit="run",
        disable=not progress,
        file=sys.stderr,
        desc="runs",
        mininterval=0.1 if sys.stderr.isatty() else 30.0,  # in logs: a line per 30 s
    )
    if todo:
        if scheduler:
            results = _on_dask(str(fmu_path), todo, scheduler)
        elif (workers or os.cpu_count() or 1) == 1 or len(todo) == 1:
            results = ((spec, key, _guarded(str(fmu_path), spec)) for spec, key in todo)
        else:
            results = _on_pool(str(fmu_path), todo, workers or os.cpu_count() or 1)
        for spec, key, outcome in results:
            if isinstance(outcome, dict):
                store.add(outcome)
            else:
                failures.append(RunFailure(spec=spec, message=outcome, key=key))
            bar.update()
    bar.close()
    store.write_csv(keys)  # results.csv: the runs of this sweep
    return keys, failures


def _guarded(fmu_path: str, spec: RunSpec) -> dict | str:
    """run_one, with its exception turned into a message (a failed run must not stop a sweep)."""
    try:
        return run_one(fmu_path, spec)
    except Exception as error:  # reported per run; the sweep goes on
        return f"{type(error).__name__}: {error}"


def _on_pool(fmu_path: str, todo, workers: int):
    # spawn: each worker loads the FMU itself, no FMI library state crosses a fork.
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
        futures = {pool.submit(_guarded, fmu_path, spec): (spec, key) for spec, key in todo}
        for future in as_completed(futures):
            spec, key = futures[future]
            yield spec, key, future.result()


def _on_dask(fmu_path: str, todo, scheduler: str):
    try:
        from dask.distributed import Client
        from dask.distributed import as_completed as dask_completed
    except ImportError as error:
        raise RuntimeError(
            "--scheduler needs dask.distributed: pip install '.[cluster]'"
        ) from error
    with Client(scheduler, timeout="30s") as client:
        futures = client.map(_guarded, [fmu_path] * len(todo), [s for s, _ in todo], pure=False)
        index = {f.key: item for f, item in zip(futures, todo)}
        for future in dask_completed(futures):
            spec, key = index[future.key]
            yield spec, key, future.result()
