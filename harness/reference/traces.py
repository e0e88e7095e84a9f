"""Stored reference traces, in the manner of the FMI cross-check, with a checksummed manifest.

reference_data/traces/<case>_in.csv   time, road_left, road_right (front axle, held per sample)
reference_data/traces/<case>_ref.csv  time and the reference outputs
reference_data/traces/<case>_ref.opt  StartTime, StopTime, StepSize, RelTol
reference_data/traces/manifest.json   generator, model hash, parameters, seeds, sha256 per file
"""

from __future__ import annotations

import hashlib
import json
import platform
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..atomic_file import write_atomically

ROOT = Path(__file__).resolve().parents[2]
TRACES = ROOT / "reference_data" / "traces"
MODEL_FILE = Path(__file__).resolve().parent / "multibody.py"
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


def write_case(
    directory: Path, name: str, time_in, left, right, ref_time, outputs: dict, step_s: float
) -> list[Path]:
    directory.mkdir(parents=True, exist_ok=True)
    inputs = pd.DataFrame({"time": time_in, "road_left": left, "road_right": right})
    reference = pd.DataFrame({"time": ref_time, **outputs})
    paths = [
        directory / f"{name}_in.csv",
        directory / f"{name}_ref.csv",
        directory / f"{name}_ref.opt",
    ]
    inputs.to_csv(paths[0], index=False, float_format="%.7g")
    reference.to_csv(paths[1], index=False, float_format="%.7g")
    paths[2].write_text(
        f"StartTime, 0.0\nStopTime, {float(ref_time[-1]):.9g}\nStepSize, {step_s:.9g}\n"
        "RelTol, 1e-6\n",
        encoding="ascii",
    )
    return paths


def write_manifest(directory: Path, cases: list[dict], generator: dict) -> Path:
    files = {
        p.name: sha256(p) for p in sorted(directory.glob("*_*.*")) if p.suffix in (".csv", ".opt")
    }
    manifest = {
        "generator": {
            **generator,
            "python": platform.python_version(),
            "model_file": MODEL_FILE.name,
            "model_sha256": sha256(MODEL_FILE),
        },
        "cases": cases,
        "files": files,
    }
    path = directory / "manifest.json"
    write_atomically(path, json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    return path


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


def load_case(name: str, directory: Path = TRACES, manifest: dict | None = None) -> StoredCase:
    """Read one case after checking every file's sha256 against the manifest."""
    manifest = manifest or load_manifest(directory)
    meta = next((c for c in manifest["cases"] if c["name"] == name), None)
    if meta is None:
        raise TraceError(f"no case {name!r} in {directory / 'manifest.json'}")
    frames = {}
    for suffix in ("_in.csv", "_ref.csv", "_ref.opt"):
        path = directory / f"{name}{suffix}"
        expected = manifest["files"].get(path.name)
        if not path.is_file():
            raise TraceError(f"{path} is missing")
        if expected is None or sha256(path) != expected:
            raise TraceError(
                f"{path} does not match its sha256 in manifest.json: the reference trace has"
                " been changed or damaged; regenerate it with 'python -m harness make-reference'"
            )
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
