"""Stored reference traces, in the manner of the FMI cross-check, with a checksummed manifest.

reference_data/traces/<case>_in.csv   time, road_left, road_right (front axle, held per sample)
reference_data/traces/<case>_ref.csv  time and the reference outputs
reference_data/traces/<case>_ref.opt  StartTime, StopTime, StepSize, RelTol
reference_data/traces/manifest.json   per case: generator (tool, model hash), parameters, road
                                      (seed); sha256 per file
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import platform
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..atomic_file import write_atomically

ROOT = Path(__file__).resolve().parents[2]
TRACES = ROOT / "reference_data" / "traces"
MODEL_FILE = Path(__file__).resolve().parent / "multibody.py"
#: The files of a case, <name><suffix>: inputs, reference outputs, their options.
CASE_FILE_SUFFIXES = ("_in.csv", "_ref.csv", "_ref.opt")
#: Keys of each manifest case that validation reads.
CASE_KEYS = ("name", "parameters", "lead_in_m", "section_m", "tables", "published")


class TraceError(ValueError):
    """Reference data that cannot be trusted or read; the message says which file and why."""


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@dataclass
class StoredCase:
    name: str
    parameters: dict
    inputs: pd.DataFrame
    reference: pd.DataFrame
    meta: dict


def case_files(
    name: str, time_in, left, right, ref_time, outputs: dict, step_s: float
) -> dict[str, bytes]:
    """The three files of one case, file name -> contents."""
    inputs = pd.DataFrame({"time": time_in, "road_left": left, "road_right": right})
    reference = pd.DataFrame({"time": ref_time, **outputs})
    options = (
        f"StartTime, 0.0\nStopTime, {float(ref_time[-1]):.9g}\nStepSize, {step_s:.9g}\n"
        "RelTol, 1e-6\n"
    )
    contents = (
        inputs.to_csv(index=False, float_format="%.7g").encode("ascii"),
        reference.to_csv(index=False, float_format="%.7g").encode("ascii"),
        options.encode("ascii"),
    )
    return {f"{name}{suffix}": data for suffix, data in zip(CASE_FILE_SUFFIXES, contents)}


def recorded(directory: Path) -> tuple[dict[str, dict], dict[str, str]]:
    """The cases (name -> entry) and file checksums the manifest holds; none if it is unreadable."""
    try:
        manifest = json.loads((directory / "manifest.json").read_text(encoding="utf-8"))
        return {case["name"]: case for case in manifest["cases"]}, dict(manifest["files"])
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return {}, {}


@contextlib.contextmanager
def _manifest_lock(directory: Path) -> Iterator[None]:
    """Exclusive use of the folder's manifest, so that two make-reference processes merge.

    The lock is on the folder itself (flock on its descriptor), so it leaves no file behind.
    """
    import fcntl  # POSIX; only make-reference writes traces

    descriptor = os.open(directory, os.O_RDONLY)
    try:
        fcntl.flock(descriptor, fcntl.LOCK_EX)
        yield
    finally:
        os.close(descriptor)


def store_case(directory: Path, entry: dict, files: dict[str, bytes], order: list[str]) -> Path:
    """Put one case's files and its manifest entry in place, under the folder's lock.

    Each file is replaced atomically and the manifest last, so a kill leaves every other case
    sound; at worst this case's files no longer match the manifest, which `load_case` refuses
    and make-reference computes again. Cases are listed in `order` (others after, by name).
    """
    directory.mkdir(parents=True, exist_ok=True)
    with _manifest_lock(directory):
        cases, hashes = recorded(directory)
        for file_name, payload in files.items():
            write_atomically(directory / file_name, payload)
        cases[entry["name"]] = entry
        hashes.update({n: hashlib.sha256(payload).hexdigest() for n, payload in files.items()})
        rank = {name: index for index, name in enumerate(order)}
        names = sorted(cases, key=lambda n: (rank.get(n, len(rank)), n))
        manifest = {"cases": [cases[n] for n in names], "files": dict(sorted(hashes.items()))}
        path = directory / "manifest.json"
        write_atomically(path, json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    return path


def generator_record(tool: str, version: str, solver: str, model_file: Path = MODEL_FILE) -> dict:
    """What made a case: tool, solver, Python and the multibody model's sha256."""
    return {
        "tool": tool,
        "version": version,
        "solver": solver,
        "python": platform.python_version(),
        "model_file": model_file.name,
        "model_sha256": sha256(model_file),
    }


def load_manifest(directory: Path = TRACES) -> dict:
    """The manifest, checked for the keys and types the validation reads."""
    path = directory / "manifest.json"
    if not path.is_file():
        raise TraceError(f"{path} is missing: run 'python -m harness make-reference'")
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise TraceError(f"{path} is not valid JSON: {error}") from error
    problems = []
    if not isinstance(manifest, dict):
        problems.append("it is not a JSON object")
    else:
        if not isinstance(manifest.get("files"), dict):
            problems.append("it has no 'files' object (file name -> sha256)")
        cases = manifest.get("cases")
        if not isinstance(cases, list) or not cases:
            problems.append("it has no 'cases' list")
        else:
            for index, case in enumerate(cases):
                missing = [k for k in CASE_KEYS if not isinstance(case, dict) or k not in case]
                if missing:
                    problems.append(f"case {index} lacks {', '.join(missing)}")
    if problems:
        raise TraceError(
            f"{path}: {'; '.join(problems)}; regenerate it with 'python -m harness make-reference'"
        )
    return manifest


def file_problem(path: Path, hashes: dict[str, str]) -> str | None:
    """Why a case file cannot be trusted (missing, or not the sha256 the manifest holds)."""
    if not path.is_file():
        return f"{path} is missing"
    if hashes.get(path.name) != sha256(path):
        return (
            f"{path} does not match its sha256 in manifest.json: the reference trace has"
            " been changed or damaged; regenerate it with 'python -m harness make-reference'"
        )
    return None


def load_case(name: str, directory: Path = TRACES, manifest: dict | None = None) -> StoredCase:
    """Read one case after checking every file's sha256 against the manifest."""
    manifest = manifest or load_manifest(directory)
    meta = next((c for c in manifest["cases"] if c["name"] == name), None)
    if meta is None:
        raise TraceError(f"no case {name!r} in {directory / 'manifest.json'}")
    frames = {}
    for suffix in CASE_FILE_SUFFIXES:
        path = directory / f"{name}{suffix}"
        if problem := file_problem(path, manifest["files"]):
            raise TraceError(problem)
        if suffix.endswith(".csv"):
            frames[suffix] = pd.read_csv(path)
    return StoredCase(
        name=name,
        parameters=meta["parameters"],
        inputs=frames["_in.csv"],
        reference=frames["_ref.csv"],
        meta=meta,
    )


def held_inputs(case: StoredCase) -> tuple[np.ndarray, np.ndarray, float]:
    """(left, right, step) of the stored input: one sample per communication step."""
    time = case.inputs.time.to_numpy()
    steps = np.diff(time)
    step = float(np.median(steps))
    if np.max(np.abs(steps - step)) > 1e-6 * step:
        raise TraceError(f"{case.name}_in.csv is not uniformly sampled in time")
    return case.inputs.road_left.to_numpy(), case.inputs.road_right.to_numpy(), step
