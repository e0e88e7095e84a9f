"""Run many operating points, in parallel, resumably, and never store a wrong run.

Every finished run is written at once to `<dir>/runs/<key>.json` (atomically), keyed by the hash
of everything that made its numbers: the FMU's sha256, the harness code that computes them
(`code_version`), the parameters, the road and the row's labels. Each file carries the sha256
of its row, so a truncated, damaged or hand-edited file is recognised: it is named in a
warning, moved to `runs/damaged/`, and the run is computed again. A rerun skips every key
whose file is sound, so a killed sweep loses nothing it finished; an interrupted run is never
stored (`interrupts`). `results.csv` holds exactly this sweep's runs and is replaced whole.

The same `run_one` executes in a local process pool (all cores by default) or on a Dask
distributed cluster given its scheduler address.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import sys
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import pandas as pd
from tqdm import tqdm

from ..atomic_file import write_atomically
from ..vehicles.fmu_runner import FmuRunError, FmuRunner
from . import interrupts
from .run import (
    ABSOLUTE_COLUMNS,
    COMMON_COLUMNS,
    PROVENANCE_COLUMNS,
    RESULT_COLUMNS,
    RunFailure,
    RunSpec,
    run_one,
)
from .worker_pool import worker_pool

#: Marks a run file of this layout: {"format", "key", "row", "sha256" of the row}.
RUN_FORMAT = "road-damage run 2"
#: Column order of results.csv: the schema, then absolute aggregates and provenance.
SCHEMA = RESULT_COLUMNS + ABSOLUTE_COLUMNS + PROVENANCE_COLUMNS
#: Seconds to wait for a Dask scheduler before giving up.
SCHEDULER_TIMEOUT_S = 10


class SchedulerUnreachableError(ConnectionError):
    """No Dask scheduler answered at the given address."""


def _warn(message: str) -> None:
    print(f"warning: {message}", file=sys.stderr)


def _row_digest(row: dict) -> str:
    return hashlib.sha256(
        json.dumps(row, sort_keys=True, separators=(",", ":")).encode()
    ).hexdigest()


class ResultStore:
    """The folder of finished runs (a subclass names other items, their format and fields)."""

    FORMAT = RUN_FORMAT
    FIELDS: tuple[str, ...] = tuple(COMMON_COLUMNS)
    ITEM = "run"

    def __init__(self, directory: Path, warn: Callable[[str], None] = _warn) -> None:
        self.directory = Path(directory)
        self.runs = self.directory / "runs"  # created with the first run stored
        self._warn = warn

    def _path(self, key: str) -> Path:
        return self.runs / f"{key}.json"

    def get(self, key: str) -> dict | None:
        """The stored row of key, or None; a damaged file is moved aside (and warned of)."""
        path = self._path(key)
        if not path.is_file():
            return None
        try:
            return self._verified(path, key)
        except ValueError as problem:
            self._quarantine(path, str(problem))
            return None

    def has(self, key: str) -> bool:
        return self.get(key) is not None

    def add(self, row: dict) -> None:
        envelope = {
            "format": self.FORMAT,
            "key": row["key"],
            "row": row,
            "sha256": _row_digest(row),
        }
        write_atomically(self._path(row["key"]), json.dumps(envelope, sort_keys=True))

    def _verified(self, path: Path, key: str) -> dict:
        """The row in path, or ValueError saying what is wrong with the file."""
        data = path.read_bytes()
        if not data.strip():
            raise ValueError("it is empty")
        try:
            envelope = json.loads(data.decode("utf-8"))
        except UnicodeDecodeError as error:
            raise ValueError(f"it is not text ({error.reason} at byte {error.start})") from None
        except json.JSONDecodeError as error:
            raise ValueError(f"it is not valid JSON ({error.msg} at line {error.lineno})") from None
        if not isinstance(envelope, dict) or envelope.get("format") != self.FORMAT:
            raise ValueError(
                f"it is not a {self.ITEM} file of this harness (format {self.FORMAT!r})"
            )
        row = envelope.get("row")
        if not isinstance(row, dict) or envelope.get("key") != key or row.get("key") != key:
            raise ValueError("its key does not match its name")
        missing = [c for c in self.FIELDS if c not in row]
        if missing:
            raise ValueError(
                f"it lacks {', '.join(missing[:5])}{' ...' if len(missing) > 5 else ''}"
            )
        if envelope.get("sha256") != _row_digest(row):
            raise ValueError("its content does not match its checksum (edited or damaged)")
        return row

    def _quarantine(self, path: Path, problem: str) -> None:
        damaged = self.runs / "damaged"
        damaged.mkdir(exist_ok=True)
        stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S%fZ")
        target = damaged / f"{path.name}.{stamp}"
        with contextlib.suppress(FileNotFoundError):  # a second process moved it first
            path.rename(target)
            self._warn(f"{path}: {problem}; moved to {target}, the {self.ITEM} is computed again")

    def load(self, keys: Iterable[str] | None = None) -> pd.DataFrame:
        """The sound stored rows (all, or those of keys), schema columns first."""
        if keys is None:
            keys = [p.stem for p in sorted(self.runs.glob("*.json"))]
        rows = [row for row in (self.get(key) for key in keys) if row is not None]
        table = pd.DataFrame(rows)
        if table.empty:
            return pd.DataFrame(columns=SCHEMA)
        ordered = [c for c in SCHEMA if c in table.columns]
        rest = [c for c in table.columns if c not in ordered]
        table = table[ordered + rest]
        return table.sort_values(
            ["study", "variant", "speed_kmh", "iri", "crossfall_pct", "seed"]
        ).reset_index(drop=True)

    def write_csv(self, keys: Iterable[str] | None = None) -> Path:
        """results.csv of the runs of keys, replaced whole (a concurrent sweep's never mixes in)."""
        return write_atomically(self.directory / "results.csv", self.load(keys).to_csv(index=False))


@dataclass
class Tally:
    """The runs of a command that executes several sweeps (one per model, as compare does): Ctrl-C
    reports how many of the whole command's are stored, not of the sweep it stopped."""

    total: int
    stored: int = 0  # by the sweeps finished so far


def combined(frames: Sequence[pd.DataFrame]) -> pd.DataFrame:
    """The rows of several sweeps (one per model) in one table. Vehicles of other axle counts
    have other per-wheel columns, and pandas leaves such a concat in a block per column and warns
    (PerformanceWarning) at the next column added to it: the table is consolidated (copy)."""
    return pd.concat(frames, ignore_index=True).copy()


def execute(
    fmu_path: Path,
    specs: Sequence[RunSpec],
    store: ResultStore,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    results_csv: bool = True,
    vehicle_file: Path | None = None,
    tally: Tally | None = None,
) -> tuple[list[str], list[RunFailure]]:
    """Run every spec not yet in the store. Returns (keys of all specs, failures).

    vehicle_file maps a foreign FMU onto the contract (FmuRunner). results_csv=False leaves
    the folder's results.csv to the caller (compare writes its own). tally: the command's count,
    where this is one of its sweeps.

    Raises interrupts.BatchInterrupted on Ctrl-C (or SIGTERM), after the workers have stopped.
    """
    fmu_path = Path(fmu_path).resolve()
    vehicle_path = str(Path(vehicle_file).resolve()) if vehicle_file is not None else None
    identity = FmuRunner(fmu_path, vehicle_path).identity
    vehicle = (vehicle_path, identity)  # each run is computed by these files, or fails
    keys = [spec.key(identity) for spec in specs]
    todo = [(spec, key) for spec, key in zip(specs, keys) if not store.has(key)]
    stored = len(specs) - len(todo)
    failures: list[RunFailure] = []
    client = _dask_client(scheduler) if scheduler and todo else None  # fails before any output
    bar = tqdm(
        total=len(specs),
        initial=stored,
        unit="run",
        disable=not progress,
        file=sys.stderr,
        desc="runs",
        mininterval=0.1 if sys.stderr.isatty() else 30.0,  # in logs: a line per 30 s
    )
    try:
        if todo:
            if client is not None:
                results = _on_dask(client, str(fmu_path), vehicle, todo)
            elif (workers or os.cpu_count() or 1) == 1 or len(todo) == 1:
                results = _in_process(str(fmu_path), vehicle, todo)
            else:
                results = _on_pool(str(fmu_path), vehicle, todo, workers or os.cpu_count() or 1)
            with contextlib.closing(results):
                for spec, key, outcome in results:
                    if isinstance(outcome, dict):
                        store.add(outcome)
                        stored += 1
                    else:
                        failures.append(RunFailure(spec=spec, message=outcome, key=key))
                    bar.update()
    except KeyboardInterrupt:
        tally = tally or Tally(len(specs))
        raise interrupts.BatchInterrupted(tally.stored + stored, tally.total) from None
    finally:
        bar.close()
    if tally is not None:
        tally.stored += stored
    if results_csv:
        store.write_csv(keys)  # results.csv: the runs of this sweep
    return keys, failures


def _guarded(fmu_path: str, spec: RunSpec, vehicle: tuple[str | None, str]) -> dict | str:
    """run_one, with its exception turned into a message (a failed run must not stop a sweep).

    An interruption (a BaseException) is not a failure of the run: it passes through.
    """
    try:
        return run_one(fmu_path, spec, *vehicle)
    except Exception as error:  # reported per run; the sweep goes on
        return " ".join(f"{type(error).__name__}: {error}".split())


def _in_process(fmu_path: str, vehicle, todo):
    for spec, key in todo:
        yield spec, key, _guarded(fmu_path, spec, vehicle)


def _on_pool(fmu_path: str, vehicle, todo, workers: int):
    with worker_pool(workers) as pool:
        futures = {
            pool.submit(_guarded, fmu_path, spec, vehicle): (spec, key) for spec, key in todo
        }
        for future in as_completed(futures):
            spec, key = futures[future]
            try:
                outcome = future.result()
            except BrokenProcessPool as error:
                raise FmuRunError(
                    "a worker process died (the FMU crashed it, or it was killed); the runs"
                    " finished are stored, rerun to retry the rest"
                ) from error
            yield spec, key, outcome


def _dask_client(scheduler: str):
    try:
        with interrupts.loading():
            from dask.distributed import Client
    except ImportError as error:
        raise RuntimeError(
            "--scheduler needs dask.distributed: pip install '.[cluster]'"
        ) from error
    try:
        return Client(scheduler, timeout=f"{SCHEDULER_TIMEOUT_S}s")
    except (OSError, TimeoutError, ValueError) as error:
        raise SchedulerUnreachableError(
            f"no Dask scheduler answered at {scheduler} within {SCHEDULER_TIMEOUT_S} s"
            f" ({' '.join(str(error).split())})"
        ) from None


def _on_dask(client, fmu_path: str, vehicle, todo):
    from dask.distributed import as_completed as dask_completed

    with client:
        n = len(todo)
        futures = client.map(
            _guarded, [fmu_path] * n, [s for s, _ in todo], [vehicle] * n, pure=False
        )
        index = {f.key: item for f, item in zip(futures, todo)}
        try:
            for future in dask_completed(futures):
                spec, key = index[future.key]
                yield spec, key, future.result()
        finally:
            client.cancel(futures)
