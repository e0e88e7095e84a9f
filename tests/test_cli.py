"""The command line as a stranger meets it: every --help works, and every bad invocation is
one line on stderr with exit code 2, never a traceback."""

from __future__ import annotations

import json
import signal

import numpy as np
import pandas as pd
import pytest
from helpers import run_harness

from harness import cli
from harness.road.generator import RoadSpec, generate
from harness.road.profile_io import write_profile

COMMANDS = sorted(cli.build_parser()._subparsers._group_actions[0].choices)


@pytest.fixture
def run_cli(capsys):
    """cli.main in this process; the signal handlers it installs are put back afterwards."""
    saved = {number: signal.getsignal(number) for number in (signal.SIGINT, signal.SIGTERM)}

    def run(*argv: str) -> tuple[int, str, str]:
        try:
            code = cli.main([str(a) for a in argv])
        except SystemExit as exit_:  # argparse's own exits (--help, bad options)
            code = exit_.code
        captured = capsys.readouterr()
        return code, captured.out, captured.err

    yield run
    for number, handler in saved.items():
        signal.signal(number, handler)


def test_the_first_command_a_new_user_types_works():
    done = run_harness("--help", timeout=120)
    assert done.returncode == 0, done.stderr
    assert all(name in done.stdout for name in COMMANDS)


@pytest.mark.parametrize("command", COMMANDS)
def test_every_subcommand_explains_itself(run_cli, command):
    code, out, err = run_cli(command, "--help")
    assert code == 0 and "usage:" in out and not err


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """The inputs of the bad invocations: a good road, damaged roads, a non-FMU, a manifest."""
    folder = tmp_path_factory.mktemp("inputs")
    road = write_profile(generate(RoadSpec(iri=2, seed=1, length_m=60.0)), folder / "road.csv")
    table = pd.read_csv(road)
    for name, row, column, value in (("nan", 500, "left", np.nan), ("huge", 700, "right", 1e300)):
        damaged = table.copy()
        damaged.loc[row, column] = value
        damaged.to_csv(folder / f"{name}.csv", index=False)
    (folder / "some.csv").write_text("a,b\n1,2\n")
    (folder / "traces").mkdir()
    (folder / "traces" / "manifest.json").write_text(json.dumps({"cases": []}))
    (folder / "a_folder").mkdir()
    return folder


BAD = [
    # (arguments, what the one line must say); {f} is the folder of `files`
    ([], "required"),
    (["bogus"], "invalid choice"),
    (["drive", "--road", "{f}/road.csv", "--set", "bogus=1"], "no parameter named bogus"),
    (["drive", "--road", "{f}/road.csv", "--set", "h_s"], "expected NAME=VALUE"),
    (["drive", "--road", "{f}/road.csv", "--set", "h_s=abc"], "'abc' is not a number"),
    (["drive", "--road", "{f}/road.csv", "--set", "h_s=1", "--set", "h_s=2"], "given twice"),
    (["drive", "--road", "{f}/road.csv", "--crossfall", "20"], "--crossfall 20 % is beyond"),
    (["drive", "--road", "{f}/road.csv", "--crossfall", "nan"], "--crossfall nan % is beyond"),
    # just beyond the limit: as many digits as show it is beyond (`:g` said "15 % is beyond")
    (["drive", "--road", "{f}/road.csv", "--crossfall", "15.0000001"], "15.0000001 % is beyond"),
    (["drive", "--road", "{f}/road.csv", "--crossfall", "-15.00001"], "-15.00001 % is beyond"),
    (["drive", "--road", "{f}/road.csv", "--set", "h_s=5", "--set", "k_f=1e3"], "roll-unstable"),
    (["drive", "--road", "{f}/road.csv", "--set", "eccentricity=0.9"], "cannot stand"),
    (["drive", "--road", "{f}/road.csv", "--set", "eccentricity=300"], "cannot stand"),
    (["drive", "--road", "{f}/road.csv", "--set", "speed=10"], "use --speed"),
    (["drive", "--road", "{f}/road.csv", "--set", "crossfall=0.02"], "use --crossfall"),
    (["drive", "--road", "{f}/road.csv", "--fmu", "{f}/some.csv"], "not a zip archive"),
    (["drive", "--road", "{f}/road.csv", "--fmu", "{f}/none.fmu"], "no FMU at"),
    (["drive", "--road", "{f}/road.csv", "--speed", "-5"], "--speed must be > 0"),
    (["drive", "--road", "{f}/road.csv", "--speed", "nan"], "--speed must be > 0"),
    (["drive", "--road", "{f}/road.csv", "--speed", "1e9"], "at most 250 km/h, got 1e+09"),
    (["drive", "--road", "{f}/road.csv", "--out", "{f}/a_folder"], "is a folder"),
    (["drive", "--road", "{f}/missing.csv"], "no such file"),
    (["drive", "--road", "{f}/nan.csv"], "missing value in column 'left' at data row 501"),
    (["drive", "--road", "{f}/huge.csv"], "right height 1e+300 m at data row 701"),
    (["drive", "--road", "{f}/some.csv"], "needs columns x,left,right"),
    (["sweep", "--out", "{f}/road.csv"], "exists and is not a folder"),
    (["sweep", "--out", "{f}/s", "--seeds", "1.5"], "'1.5' is not a whole number"),
    (["sweep", "--out", "{f}/s", "--seeds", "-1"], "'-1' is not a whole number"),
    (["sweep", "--out", "{f}/s", "--speeds", ""], "--speeds: the list is empty"),
    (["sweep", "--out", "{f}/s", "--speeds", "80,,90"], "empty item"),
    (["sweep", "--out", "{f}/s", "--speeds", "fast"], "'fast' is not a number"),
    (["sweep", "--out", "{f}/s", "--speeds", "0"], "a speed must be > 0"),
    (["sweep", "--out", "{f}/s", "--speeds", "80,900"], "at most 250 km/h, got 900"),
    (["sweep", "--out", "{f}/s", "--iris", "2,2"], "a value is repeated"),
    (["sweep", "--out", "{f}/s", "--crossfalls", "0", "--set", "crossfall=0.05"], "--crossfalls"),
    (["sweep", "--out", "{f}/s", "--set", "speed=20"], "use --speeds"),
    (["sweep", "--out", "{f}/s", "--iris", "1,2", "--set", "bogus=1"], "no parameter named"),
    (["sweep", "--out", "{f}/s", "--crossfalls", "20"], "crossfall 20 % is beyond the +-15 %"),
    (["sweep", "--out", "{f}/new/s", "--set", "h_s=9"], "roll-unstable"),
    (["drive", "--road", "{f}/road.csv", "--set", "h_s=9", "--out", "{f}/new/r.csv"], "unstable"),
    (["sweep", "--out", "{f}/s", "--workers", "0"], "--workers: must be >= 1"),
    (["sweep", "--out", "{f}/s", "--length", "-5"], "length_m must be > 0"),
    (["sweep", "--out", "{f}/s", "--length", "0.005"], "does not divide"),
    (["reproduce", "--out", "{f}/road.csv"], "exists and is not a folder"),
    (["reproduce", "--out", "{f}/r", "--seed", "-1"], "--seed: must be >= 0"),
    (["reproduce", "--out", "{f}/r", "--fmu", "{f}/none.fmu"], "no FMU at"),
    (["road-report", "--out", "{f}/road.csv"], "exists and is not a folder"),
    (["profile", "--iri", "2", "--seed", "-1", "--out", "{f}/p.csv"], "--seed: must be >= 0"),
    (["profile", "--iri", "-2", "--out", "{f}/p.csv"], "IRI must be within 0.001..100 m/km"),
    # issue 25: 1e300 overflowed the calibration (internal error), 1e-300 wrote a NaN road
    (["profile", "--iri", "1e300", "--out", "{f}/p.csv"], "IRI must be within"),
    (["profile", "--iri", "1e-300", "--out", "{f}/p.csv"], "IRI must be within"),
    (["sweep", "--out", "{f}/s", "--iris", "1e300"], "IRI must be within 0.001..100 m/km"),
    (["sweep", "--out", "{f}/s", "--iris", "1e-300"], "IRI must be within 0.001..100 m/km"),
    (["compare", "--out", "{f}/c", "--quick", "--iris", "500"], "IRI must be within"),
    (["profile", "--iri", "2", "--spacing", "0.3", "--out", "{f}/p.csv"], "spacing must be"),
    (["profile", "--iri", "2", "--out", "{f}/p.json"], ".json is the sidecar"),
    (["profile", "--iri", "2", "--out", "{f}/a_folder"], "is a folder"),
    (["profile", "--iri", "2", "--length", "1e7", "--out", "{f}/p.csv"], "a road of 1e+09 samples"),
    (["ssp", "--iri", "2", "--length", "100", "--speed", "1e9", "--out", "{f}/x.ssp"], "250 km/h"),
    (["ssp", "--iri", "2", "--length", "100", "--out", "/proc/x.ssp"], "cannot write /proc/x.ssp"),
    (["validate", "--traces", "{f}/traces", "--out", "{f}/v"], "no 'files' object"),
    (["validate", "--traces", "{f}/none", "--out", "{f}/v"], "manifest.json is missing"),
    (["demo", "--fmu", "{f}/none.fmu"], "no FMU at"),
    (["seed-spread", "--workers", "0"], "--workers: must be >= 1"),
    (["make-reference", "--cases", "bogus"], "no case named bogus"),
    (["compare", "--fmu", "{f}/none.fmu", "--out", "{f}/c"], "needs two models or more"),
    (["compare", "--fmu", "{f}/none.fmu", "--fmu", "{f}/no.fmu", "--out", "{f}/c"], "no FMU at"),
    (
        ["compare", "--fmu", "{f}/some.csv", "--fmu", "{f}/some.csv", "--out", "{f}/c"],
        "not a zip archive",
    ),
]


@pytest.mark.parametrize("argv, message", BAD, ids=[" ".join(a) or "(none)" for a, _ in BAD])
def test_a_bad_invocation_is_one_line_and_exit_2(run_cli, files, argv, message):
    before = sorted(files.rglob("*"))
    code, out, err = run_cli(*(a.format(f=files) for a in argv))
    assert code == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), err
    assert message in lines[0], lines[0]
    assert "Traceback" not in err
    assert sorted(files.rglob("*")) == before  # a refused command leaves nothing (an empty runs/)


@pytest.mark.slow
def test_a_scheduler_that_does_not_answer_is_one_line_within_seconds(run_cli, files):
    code, _, err = run_cli(
        "sweep", "--out", files / "d", "--no-progress", "--scheduler", "tcp://127.0.0.1:9"
    )
    assert code == 2 and err.count("\n") == 1
    assert "no Dask scheduler answered at tcp://127.0.0.1:9 within 10 s" in err
