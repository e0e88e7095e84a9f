"""Every FMU of build.py ships its reference result, documentation/<Name>_ref.csv (the case of
harness/toolchain/reference_case.py, computed in fmpy at build time), and the FMU reproduces it
in fmpy and in each host `harness ssp-check` uses: libcosim (libcosimpy, the input step through
an override manipulator), ecos in-process (ecospy) and the ecos command-line tool (a C++
process: under `env -i` for the native FMUs, with libpython preloaded for the pythonfmu ones,
the step from a scenario file). fmpy's simulate_ssp, ssp-check's third host, is fmpy's FMU2Slave
again: the fmpy check covers it.

The FMUs are the session's (conftest: vehicle_fmus, native_fmus), never built again here.
"""

from __future__ import annotations

import dataclasses
import io
import math
import subprocess
import warnings
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
import pandas as pd
import pytest
from conftest import ROOT, build

from harness.toolchain import reference_case, ssp_check
from harness.toolchain.ssp import SystemPackage

PYTHON_FMUS = tuple(build.fmu_sources())
NATIVE_FMUS = (*build.NATIVE_FMUS, build.ROAD_FMU)
FMUS = (*PYTHON_FMUS, *NATIVE_FMUS)
#: What each host gives against the reference, largest difference per output relative to the
#: output's largest magnitude (reference_case.differences). Measured: fmpy, libcosim and ecos
#: in-process give every vehicle's reference to the bit (10 ms is exact in nanoseconds, and the
#: vehicles' outputs do not depend on the host's clock here). RoadProfile plays the road at
#: x0 + speed * t from the host's t: libcosim's (nanoseconds over 1e9) is off fmpy's k * 0.01
#: by an ulp (2e-14 measured), ecos adds its step up (2.99999999999998 s after 300 steps;
#: 7e-13 measured).
EXACT = 0.0
TOLERANCE = {"libcosim": 1e-12, "ecos": 1e-11}
#: The ecos command-line tool writes its CSV with 6 decimals (forces to 1 uN, angles to 1 urad,
#: road heights to 1 um): half of the last one, beside the in-process tolerance.
ECOS_CSV_DIGITS = 5e-7


@pytest.fixture
def fmu(request) -> Path:
    """The session's build of the FMU named by the test's parameter."""
    name = request.node.callspec.params["name"]
    fixture = "vehicle_fmus" if name in PYTHON_FMUS else "native_fmus"
    return request.getfixturevalue(fixture)[name]


def shipped(fmu: Path, name: str) -> bytes:
    with zipfile.ZipFile(fmu) as archive:
        return archive.read(reference_case.entry(name))


def case(fmu: Path) -> reference_case.Case:
    from fmpy import read_model_description

    return reference_case.case_of(read_model_description(str(fmu), validate=False))


def assert_within(reference, values, tolerance, first_row=0, atol=0.0):
    """Every output of values (rows first_row ... of the reference) within tolerance of the
    reference relative to the output's size, plus atol absolute."""
    expected = reference.values[first_row : first_row + len(values)]
    assert values.shape == expected.shape
    scale = np.max(np.abs(reference.values), axis=0)
    allowed = tolerance * scale + atol
    bad = np.abs(values - expected) > allowed
    if bad.any():
        worst = reference_case.differences(reference, values, first_row)
        raise AssertionError(f"beyond {tolerance:g} relative (+ {atol:g}): {worst}")


def test_the_case_is_3_s_at_10_ms_with_a_10_mm_step_on_the_left_at_half_a_second():
    assert reference_case.STEP_NS * reference_case.STEPS == 3_000_000_000
    assert reference_case.STEP_TIME_S == 0.5 and reference_case.STEP_HEIGHT_M == 0.01
    assert reference_case.CROSSFALL == 0.02
    times = reference_case.times()
    assert len(times) == 301 and times[0] == 0.0 and times[-1] == 3.0
    assert [repr(float(t)) for t in times[:4]] == ["0.0", "0.01", "0.02", "0.03"]


@pytest.mark.parametrize("name", FMUS)
def test_it_ships_its_reference_result_with_every_output_in_repr_numbers(name, fmu):
    data = shipped(fmu, name)
    header, first, *_ = data.decode().splitlines()
    outputs = case(fmu).outputs
    assert header == ",".join(f'"{n}"' for n in ("time", *outputs))
    assert first.split(",")[0] == "0.0"
    result = reference_case.read_csv(data)
    assert result.outputs == outputs and result.values.shape == (301, len(outputs))
    assert np.array_equal(result.time_s, reference_case.times())
    assert np.isfinite(result.values).all()
    assert reference_case.to_csv(result) == data  # repr: read back and written again, the same
    if case(fmu).steps_input:  # the step reaches the tyres: the case is not a flat road
        force = result.values[:, 0]
        assert force[reference_case.STEP_AT] == force[0] != force[reference_case.STEP_AT + 1]


@pytest.mark.parametrize("native", list(build.NATIVE_FMUS))
def test_a_native_build_s_reference_is_its_python_twin_s(native, native_fmus, vehicle_fmus):
    """Each reference is the build's own run; the twins are built from one model, so theirs
    agree as the models do (within 1e-9 of each output's size): a change of either face or
    equations that the other does not follow shows here."""
    twin = build.NATIVE_FMUS[native]
    ours = reference_case.read_csv(shipped(native_fmus[native], native))
    python = reference_case.read_csv(shipped(vehicle_fmus[twin], twin))
    assert ours.outputs == python.outputs
    assert_within(python, ours.values, 1e-9)


FMI3_BUILDS = sorted((ROOT / "build" / "fmi3").glob("*.fmu"))


@pytest.mark.parametrize("fmi3", FMI3_BUILDS, ids=[p.stem for p in FMI3_BUILDS])
def test_an_fmi3_build_ships_the_reference_of_its_fmi2_build(fmi3):
    """The same C behind another face: the same numbers (build/fmi3 as make test builds it)."""
    fmi2 = fmi3.parent.parent / fmi3.name
    ours = reference_case.read_csv(shipped(fmi3, fmi3.stem))
    assert (
        ours.values.tobytes() == reference_case.read_csv(shipped(fmi2, fmi3.stem)).values.tobytes()
    )
    assert np.array_equal(reference_case.simulate(fmi3).values, ours.values)


@pytest.mark.parametrize("name", FMUS)
def test_fmpy_reproduces_it_exactly(name, fmu):
    reference = reference_case.read_csv(shipped(fmu, name))
    again = reference_case.simulate(fmu)
    assert np.array_equal(again.values, reference.values), reference_case.differences(
        reference, again.values
    )
    assert np.allclose(again.time_s, reference.time_s, rtol=0, atol=1e-12)


def run_libcosim(fmu: Path, case: reference_case.Case) -> np.ndarray:
    """Rows 1 ... 300: libcosim's observer has values only after a step (the initial ones are
    not to be had without one)."""
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_step_size(step_size=reference_case.STEP_NS)
    model = execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmu), instance_name="model"))
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(model)}
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    override = CosimManipulator.create_override()
    execution.add_manipulator(override)
    for name, value in case.start_values.items():
        execution.real_initial_value(model, refs[name], value)
    outputs = [refs[name] for name in case.outputs]
    rows = []
    for k in range(reference_case.STEPS):
        if case.steps_input and k == reference_case.STEP_AT:
            value = case.input_values(k)[reference_case.STEP_INPUT]
            override.slave_real_values(model, [refs[reference_case.STEP_INPUT]], [value])
        assert execution.step()
        rows.append(observer.last_real_values(model, outputs))
    assert execution.status().current_time == reference_case.STEPS * reference_case.STEP_NS
    return np.array(rows, dtype=float)


@pytest.mark.parametrize("name", FMUS)
def test_libcosim_reproduces_it(name, fmu):
    reference = reference_case.read_csv(shipped(fmu, name))
    values = run_libcosim(fmu, case(fmu))
    tolerance = TOLERANCE["libcosim"] if name == build.ROAD_FMU else EXACT
    assert_within(reference, values, tolerance, first_row=1)


def run_ecos(fmu: Path, case: reference_case.Case) -> np.ndarray:
    """Rows 0 ... 300, in-process: the step through set_real at t = 0.5 s."""
    pytest.importorskip("ecospy")
    from ecospy.EcosSimulation import EcosSimulation
    from ecospy.EcosSimulationStructure import EcosSimulationStructure

    structure = EcosSimulationStructure()
    structure.add_model("model", str(fmu))
    if case.start_values:
        structure.add_parameter_set(
            "reference", {f"model::{n}": v for n, v in case.start_values.items()}
        )
    simulation = EcosSimulation(structure=structure, step_size=reference_case.STEP_S)
    try:
        simulation.init(parameter_set="reference" if case.start_values else None)
        read = [f"model::{name}" for name in case.outputs]
        rows = [[simulation.get_real(n) for n in read]]
        for k in range(reference_case.STEPS):
            if case.steps_input and k == reference_case.STEP_AT:
                value = case.input_values(k)[reference_case.STEP_INPUT]
                simulation.set_real(f"model::{reference_case.STEP_INPUT}", value)
            simulation.step()
            rows.append([simulation.get_real(n) for n in read])
        assert simulation.get_time() == pytest.approx(reference_case.STOP_TIME_S, abs=1e-9)
        simulation.terminate()
    finally:
        simulation.free()
    return np.array(rows, dtype=float)


@pytest.mark.parametrize("name", FMUS)
def test_ecos_in_process_reproduces_it(name, fmu, tmp_path, monkeypatch):
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # where ecos unpacks the FMU
    reference = reference_case.read_csv(shipped(fmu, name))
    values = run_ecos(fmu, case(fmu))
    tolerance = TOLERANCE["ecos"] if name == build.ROAD_FMU else EXACT
    assert_within(reference, values, tolerance)


#: The simple models' variant parameters (load source, half car) in hosts other than fmpy:
#: each set-up the reference case with those start values too.
VARIANT_SETUPS = [
    ("QuarterCarNative", {"static_loads": 1.0}),
    ("QuarterCarNative", {"static_loads": 4.0, "Fz_given_fl": 33e3, "Fz_given_rr": 36e3}),
    ("PitchPlaneNative", {"static_loads": 2.0, "half_car": 1.0}),
]


@pytest.mark.parametrize("name, start", VARIANT_SETUPS, ids=[str(v) for v in VARIANT_SETUPS])
def test_libcosim_and_ecos_take_the_load_source_and_half_car_as_fmpy_does(
    name, start, native_fmus, tmp_path, monkeypatch
):
    """The same outputs, bit for bit, in three hosts; and not those of the defaults (the
    parameters reached the model)."""
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # where ecos unpacks the FMU
    fmu = native_fmus[name]
    default = case(fmu)
    varied = dataclasses.replace(default, start_values={**default.start_values, **start})
    ours = reference_case.simulate(fmu, varied)
    assert not np.array_equal(ours.values, reference_case.simulate(fmu, default).values)
    assert_within(ours, run_libcosim(fmu, varied), EXACT, first_row=1)
    assert_within(ours, run_ecos(fmu, varied), EXACT)


#: A package of the FMU alone for the ecos command line: its parameters from an .ssv.
SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="reference"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription">
  <ssd:System name="system">
    <ssd:Elements>
      <ssd:Component name="model" source={source} type="application/x-fmu-sharedlibrary">{bind}
      </ssd:Component>
    </ssd:Elements>
  </ssd:System>
</ssd:SystemStructureDescription>
"""
BINDING = """
        <ssd:ParameterBindings><ssd:ParameterBinding source="resources/parameters.ssv"/>
        </ssd:ParameterBindings>"""
SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet version="1.0" name="reference"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
  <ssv:Parameters>{parameters}</ssv:Parameters>
</ssv:ParameterSet>
"""
#: ecos applies an action in the step whose start is within its eps of t (its time is a sum
#: of steps: 0.5000000000000002 s at step 50).
SCENARIO = """<?xml version="1.0" encoding="UTF-8"?>
<ecos:Scenario xmlns:ecos="http://github.com/Ecos-platform/libecos/resources/schema/ScenarioConfig">
  <ecos:action t="{t!r}">
    <ecos:variable id="model::{name}"><ecos:real value="{value!r}"/></ecos:variable>
  </ecos:action>
</ecos:Scenario>
"""


def run_ecos_command_line(fmu: Path, case: reference_case.Case, folder: Path) -> np.ndarray:
    """Rows 0 ... 300 from the CSV the ecos command-line tool writes."""
    pytest.importorskip("ecospy")
    entry = f"resources/{fmu.name}"
    package = folder / "reference.ssp"
    parameters = "".join(
        f'<ssv:Parameter name="{n}"><ssv:Real value="{v!r}"/></ssv:Parameter>'
        for n, v in case.start_values.items()
    )
    with zipfile.ZipFile(package, "w") as archive:
        bind = BINDING if case.start_values else ""
        archive.writestr("SystemStructure.ssd", SSD.format(source=quoteattr(entry), bind=bind))
        if case.start_values:
            archive.writestr("resources/parameters.ssv", SSV.format(parameters=parameters))
        archive.write(fmu, entry)
    command = [str(ssp_check.ecos_binary(folder)), "simulate", "--path", str(package)]
    command += ["--stepSize", repr(reference_case.STEP_S), "--stopTime"]
    command += [repr(reference_case.STOP_TIME_S), "--noParallel", "--logLevel", "warn"]
    if case.start_values:
        command += ["--parameterSet", "reference"]
    if case.steps_input:
        scenario = folder / "scenario.xml"
        value = case.input_values(reference_case.STEP_AT)[reference_case.STEP_INPUT]
        scenario.write_text(
            SCENARIO.format(
                t=reference_case.STEP_TIME_S, name=reference_case.STEP_INPUT, value=value
            )
        )
        command += ["--scenarioConfig", str(scenario)]
    # a clean environment (env -i); for a pythonfmu FMU, libpython preloaded, as ssp-check does
    described = SystemPackage(
        package, reference_case.STEP_S, reference_case.STOP_TIME_S, math.nan, 0.0, entry, b""
    )
    environment = {**ssp_check.ecos_environment(described), "TMPDIR": str(folder)}
    done = subprocess.run(
        command, cwd=folder, env=environment, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, (done.stdout + done.stderr)[-2000:]
    with warnings.catch_warnings():  # the rows end in ", ", and String values have commas
        warnings.simplefilter("ignore", pd.errors.ParserWarning)  # (after the Real columns)
        table = pd.read_csv(folder / "reference.csv", skipinitialspace=True, index_col=False)
    table.columns = [c.split("[")[0] for c in table.columns]
    assert table["iterations"].tolist() == list(range(reference_case.STEPS + 1))
    if case.steps_input:
        assert table[f"model::{reference_case.STEP_INPUT}"].iloc[reference_case.STEP_AT] == 0.0
        assert table[f"model::{reference_case.STEP_INPUT}"].iloc[reference_case.STEP_AT + 1] > 0
    return table[[f"model::{name}" for name in case.outputs]].to_numpy(float)


@pytest.mark.parametrize("name", FMUS)
def test_the_ecos_command_line_reproduces_it_to_the_digits_it_prints(name, fmu, tmp_path):
    reference = reference_case.read_csv(shipped(fmu, name))
    values = run_ecos_command_line(fmu, case(fmu), tmp_path)
    # the ecos in-process tolerance, and the decimals printed (read back: 1e-12 relative)
    tolerance = TOLERANCE["ecos"] if name == build.ROAD_FMU else 1e-12
    assert_within(reference, values, tolerance, atol=ECOS_CSV_DIGITS)


def test_a_road_fmu_with_another_road_ships_no_reference_of_the_default_road(road_fmu):
    from harness.road.generator import RoadSpec, generate
    from harness.toolchain.road_fmu import road_fmu_bytes

    other = road_fmu_bytes(road_fmu, generate(RoadSpec(iri=4.0, seed=3, length_m=100.0)))
    with zipfile.ZipFile(io.BytesIO(other)) as archive:
        assert not [n for n in archive.namelist() if n.startswith("documentation/")]
    assert shipped(road_fmu, build.ROAD_FMU)  # the base has it
