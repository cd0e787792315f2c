"""Bad input of every kind gets one clear line naming the file, the entry and the problem, and
exit status 2, never a traceback."""

from __future__ import annotations

import copy
import functools
import json
import os
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import pytest
import yaml

from mhandling.cli.app import main
from tests.conftest import EXAMPLES

BASE: dict[str, Any] = {
    "format": "mhandling-scenario/1",
    "name": "tiny",
    "object_types": {"cube": {"grasps": {"top": ["top"], "bottom": ["bottom"]}}},
    "end_effectors": [
        {
            "name": "left",
            "kind": "table",
            "capacity": 2,
            "reach": [{"min": [0, 0, 0], "max": [1, 1, 1]}],
            "grasps": {"cube": ["bottom"]},
        },
        {
            "name": "arm",
            "kind": "arm",
            "home": "a",
            "reach": [{"min": [0, 0, 0], "max": [3, 1, 1]}],
            "grasps": {"cube": ["top"]},
        },
        {
            "name": "right",
            "kind": "table",
            "capacity": 2,
            "reach": [{"min": [2, 0, 0], "max": [3, 1, 1]}],
            "grasps": {"cube": ["bottom"]},
        },
    ],
    "workspaces": [
        {"name": "a", "region": {"min": [0.2, 0.2, 0.2], "max": [0.8, 0.8, 0.8]}},
        {"name": "b", "region": {"min": [2.2, 0.2, 0.2], "max": [2.8, 0.8, 0.8]}},
    ],
    "objects": [
        {
            "name": "c1",
            "type": "cube",
            "release": 0,
            "initial": {"ee": "left", "grasp": "bottom", "workspace": "a"},
            "goal": {"ee": "right", "grasp": "bottom", "workspace": "b"},
        },
    ],
}


def run(
    args: list[str], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> tuple[int, str, str]:
    monkeypatch.setattr(sys, "argv", ["mhandling", *args])
    with pytest.raises(SystemExit) as exc:
        main()
    out, err = capsys.readouterr()
    return int(exc.value.code or 0), out, err


def write_yaml(tmp_path: Path, data: Any, name: str = "bad.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def expect_error(
    args: list[str],
    fragments: list[str],
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> str:
    code, out, err = run(args, capsys, monkeypatch)
    assert code == 2, (out, err)
    assert "Traceback" not in err and "Traceback" not in out
    lines = [line for line in err.strip().splitlines() if line]
    assert len(lines) == 1, err
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    return lines[0]


def test_the_base_scenario_is_good(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    code, out, _ = run(["plan", str(write_yaml(tmp_path, BASE))], capsys, monkeypatch)
    assert code == 0 and "planned 1, skipped 0" in out


def mutate(fn: Any) -> dict[str, Any]:
    data = copy.deepcopy(BASE)
    fn(data)
    return data


SCENARIO_CASES = {
    "unknown end-effector": (
        lambda d: d["objects"][0]["initial"].update(ee="lefty"),
        ["objects[0] (c1).initial.ee", "unknown end-effector 'lefty'"],
    ),
    "unknown grasp": (
        lambda d: d["objects"][0]["goal"].update(grasp="top"),
        ["objects[0] (c1).goal.grasp", "right has no grasp 'top' for cube"],
    ),
    "unknown grasp of an end-effector": (
        lambda d: d["end_effectors"][1]["grasps"].update(cube=["pinch"]),
        ["end_effectors[1] (arm).grasps.cube", "unknown grasp 'pinch'"],
    ),
    "unknown workspace": (
        lambda d: d["objects"][0]["goal"].update(workspace="z"),
        ["objects[0] (c1).goal.workspace", "unknown workspace 'z'"],
    ),
    "unknown home": (
        lambda d: d["end_effectors"][1].update(home="nowhere"),
        ["end_effectors[1] (arm).home", "unknown workspace 'nowhere'"],
    ),
    "duplicate end-effector": (
        lambda d: d["end_effectors"].append(copy.deepcopy(d["end_effectors"][0])),
        ["end_effectors[3] (left)", "duplicate end-effector name 'left'"],
    ),
    "duplicate object": (
        lambda d: d["objects"].append(copy.deepcopy(d["objects"][0])),
        ["objects[1] (c1)", "duplicate object name 'c1'"],
    ),
    "duplicate workspace": (
        lambda d: d["workspaces"].append(copy.deepcopy(d["workspaces"][0])),
        ["workspaces[2] (a)", "duplicate workspace name 'a'"],
    ),
    "negative duration": (
        lambda d: d["end_effectors"][1].update(handling_time=-1),
        ["end_effectors[1] (arm).handling_time", "must not be negative"],
    ),
    "negative release": (
        lambda d: d["objects"][0].update(release=-2),
        ["objects[0] (c1).release", "must not be negative"],
    ),
    "non-numeric duration": (
        lambda d: d["end_effectors"][1].update(move_overhead="soon"),
        ["end_effectors[1] (arm).move_overhead", "expected a number, got 'soon'"],
    ),
    "zero speed": (
        lambda d: d["end_effectors"][1].update(speed=0),
        ["end_effectors[1] (arm).speed", "must be positive"],
    ),
    "capacity below one": (
        lambda d: d["end_effectors"][0].update(capacity=0),
        ["end_effectors[0] (left).capacity", "must be at least 1"],
    ),
    "missing section": (lambda d: d.pop("objects"), ["top level", "missing 'objects'"]),
    "unknown key": (
        lambda d: d["end_effectors"][1].update(speeed=1),
        ["end_effectors[1] (arm)", "unknown key 'speeed'"],
    ),
    "state out of reach": (
        lambda d: d["objects"][0]["goal"].update(workspace="a"),
        ["objects[0] (c1).goal.workspace", "right does not reach workspace a"],
    ),
    "position in no workspace": (
        lambda d: (
            (d["objects"][0]["initial"].pop("workspace") and None)
            or d["objects"][0]["initial"].update(position=[5, 5, 5])
        ),
        ["objects[0] (c1).initial.position", "lies in no workspace that left reaches"],
    ),
    "unknown format tag": (
        lambda d: d.update(format="mhandling-scenario/9"),
        ["format", "unknown format tag"],
    ),
    "unknown kind": (
        lambda d: d["end_effectors"][0].update(kind="teleporter"),
        ["end_effectors[0] (left).kind", "unknown kind 'teleporter'"],
    ),
}


@pytest.mark.parametrize("case", sorted(SCENARIO_CASES))
def test_bad_scenario(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    fn, fragments = SCENARIO_CASES[case]
    path = write_yaml(tmp_path, mutate(fn))
    expect_error(["plan", str(path)], [f"error: {path}: ", *fragments], capsys, monkeypatch)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("", "empty file"),
        ("   \n", "empty file"),
        ("name: tiny\nobjects: [\n  {name: c1", "malformed YAML"),
        ("name: [unclosed\n", "malformed YAML"),
        ("- just\n- a list\n", "expected a mapping"),
    ],
)
def test_empty_truncated_or_malformed_yaml(
    text: str,
    fragment: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text(text)
    expect_error(["plan", str(path)], [str(path), fragment], capsys, monkeypatch)


def truncated_yaml(tmp_path: Path) -> Path:
    full = yaml.safe_dump(BASE, sort_keys=False)
    path = tmp_path / "cut.yaml"
    path.write_text(full[: len(full) // 2])
    return path


def test_truncated_scenario_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    path = truncated_yaml(tmp_path)
    expect_error(["plan", str(path)], [str(path)], capsys, monkeypatch)


# ----------------------------------------------------------------- domain JSON


def domain_json() -> dict[str, Any]:
    return json.loads((EXAMPLES / "domain.json").read_text())


DOMAIN_CASES = {
    "unknown end-effector": (
        lambda d: d["objects"][0]["arcs"][0]["from"].update(ee="arm9"),
        ["objects[0] (object1) arcs[0]", "unknown end-effector 'arm9'"],
    ),
    "unknown workspace": (
        lambda d: d["objects"][1]["arcs"][3]["to"].update(workspace="w9"),
        ["objects[1] (object2) arcs[3]", "unknown workspace 'w9'"],
    ),
    "duplicate end-effector": (
        lambda d: d["end_effectors"].append(copy.deepcopy(d["end_effectors"][2])),
        ["end_effectors[6] (arm0)", "duplicate end-effector name 'arm0'"],
    ),
    "negative duration": (
        lambda d: d["objects"][2]["arcs"][5].update(duration=-0.5),
        ["objects[2] (object3).arcs[5].duration", "non-negative"],
    ),
    "non-numeric duration": (
        lambda d: d["objects"][0]["arcs"][1].update(duration="1.5"),
        ["objects[0] (object1).arcs[1].duration", "must be a number"],
    ),
    "capacity below one": (
        lambda d: d["end_effectors"][0].update(capacity=0),
        ["end_effectors[0] (table_in)", "capacity must be at least 1"],
    ),
    "missing section": (lambda d: d.pop("workspaces"), ["top level", "missing 'workspaces'"]),
    "initial state not in graph": (
        lambda d: d["objects"][0]["initial"].update(grasp="g7"),
        ["objects[0] (object1) initial", "is not a node of the object's graph"],
    ),
    "goal state not in graph": (
        lambda d: d["objects"][1]["goal"].update(ee="bench2", workspace="w0"),
        ["objects[1] (object2) goal", "is not a node of the object's graph"],
    ),
    "unknown format tag": (
        lambda d: d.update(format="mhandling-domain/0"),
        ["format", "unknown format tag"],
    ),
    "arc that breaks g_i = g_j iff w_i != w_j": (
        lambda d: d["objects"][0]["arcs"][0]["to"].update(grasp="g1"),
        ["objects[0] (object1) arcs[0]", "must keep its end-effector and grasp"],
    ),
}


@pytest.mark.parametrize("case", sorted(DOMAIN_CASES))
def test_bad_domain_json(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    fn, fragments = DOMAIN_CASES[case]
    data = domain_json()
    fn(data)
    path = tmp_path / "domain.json"
    path.write_text(json.dumps(data))
    expect_error(["plan", str(path)], [f"error: {path}: ", *fragments], capsys, monkeypatch)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("", "empty file"),
        ('{"format": "mhandling-domain/1", "scen', "malformed JSON"),
        ("[1, 2", "malformed JSON"),
        ("[]", "expected an object"),
    ],
)
def test_empty_truncated_or_malformed_json(
    text: str,
    fragment: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    path = tmp_path / "domain.json"
    path.write_text(text)
    expect_error(["plan", str(path)], [str(path), fragment], capsys, monkeypatch)


def test_database_that_is_not_one_of_ours(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    junk = tmp_path / "junk.db"
    junk.write_bytes(b"\x00\x01not a database at all" * 10)
    expect_error(["plan", str(junk)], [str(junk), "not an SQLite database"], capsys, monkeypatch)
    other = tmp_path / "other.db"
    con = sqlite3.connect(other)
    con.execute("CREATE TABLE customers (id INTEGER)")
    con.commit()
    con.close()
    expect_error(
        ["plan", str(other)],
        [str(other), "not an mhandling configuration database"],
        capsys,
        monkeypatch,
    )
    tagged = tmp_path / "tagged.db"
    con = sqlite3.connect(tagged)
    con.execute("CREATE TABLE meta (key TEXT, value TEXT)")
    con.execute("INSERT INTO meta VALUES ('format', 'someone-else/3')")
    con.commit()
    con.close()
    expect_error(
        ["plan", str(tagged)],
        [str(tagged), "meta.format", "unknown format 'someone-else/3'"],
        capsys,
        monkeypatch,
    )


def test_unknown_input_and_bad_options(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    expect_error(
        ["plan", "no_such_factory"],
        ["no_such_factory", "not a bundled scenario", "two_arms_two_mobiles"],
        capsys,
        monkeypatch,
    )
    expect_error(
        ["plan", "two_arms_two_mobiles", "--planner", "magic"],
        ["--planner", "sipp, paper"],
        capsys,
        monkeypatch,
    )
    expect_error(
        ["plan", "two_arms_two_mobiles", "--json", str(tmp_path / "missing" / "p.json")],
        ["cannot write"],
        capsys,
        monkeypatch,
    )


def test_bad_plan_file_for_validate(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    plan = json.loads((EXAMPLES / "plan-valid.json").read_text())
    plan["format"] = "mhandling-plan/7"
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(plan))
    domain = str(EXAMPLES / "domain.json")
    expect_error(
        ["validate", str(path), "--domain", domain],
        [str(path), "format", "unknown format tag"],
        capsys,
        monkeypatch,
    )
    plan["format"] = "mhandling-plan/1"
    del plan["objects"][0]["steps"][2]["end"]
    path.write_text(json.dumps(plan))
    expect_error(
        ["validate", str(path), "--domain", domain],
        ["objects[0] (object1).steps[2]", "missing 'end'"],
        capsys,
        monkeypatch,
    )


def test_validate_exit_status(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    domain = str(EXAMPLES / "domain.json")
    code, out, _ = run(
        ["validate", str(EXAMPLES / "plan-valid.json"), "--domain", domain], capsys, monkeypatch
    )
    assert code == 0 and out.startswith("valid: 3 planned")
    code, out, _ = run(
        ["validate", str(EXAMPLES / "plan-invalid.json"), "--domain", domain], capsys, monkeypatch
    )
    assert code == 1 and "invalid: 5 violation(s)" in out


# ----------------------------------------------------------------- one validated reader
#
# The findings of issue 13: each class of input that gave a traceback, a hang, a silent
# acceptance or a broken message gets exit 2 and one line on stderr naming the file and the
# entry, no traceback. Where the finding was a hang, the command line runs in a subprocess
# with a timeout, as a user runs it.

ROOT = Path(__file__).resolve().parents[1]
BIG = "1" + "0" * 400  # beyond the range of a float
DIGITS = "9" * 5000  # beyond Python's 4,300 digits of int()


def cli(args: list[str], timeout: float = 120.0) -> tuple[int, str, str, float]:
    """``mhandling ARGS`` in a subprocess: exit status, stdout, stderr and seconds taken."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    code = "from mhandling.cli.app import main; main()"
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", code, *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout,
        check=False,
    )
    return proc.returncode, proc.stdout, proc.stderr, time.perf_counter() - t0


def one_line(code: int, out: str, err: str, path: Path | str, entry: str, fragment: str) -> str:
    """Assert exit 2 and one line ``error: PATH: ENTRY...FRAGMENT`` on stderr; return it."""
    assert code == 2, (out, err)
    assert "Traceback" not in err and "Traceback" not in out, err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"error: {path}: {entry}"), lines[0]
    assert fragment in lines[0], lines[0]
    assert len(lines[0]) < 400, lines[0]
    return lines[0]


#: how many times the command line's own start-up (``mhandling plan`` of a tiny scenario,
#: measured in the same run) refusing or reading a large input may take: the defects these
#: tests guard against took 8 to 25 times as long (16 s to 50 s against about 2 s)
SLOWER = 6.0


@functools.cache
def startup_seconds() -> float:
    """Seconds of ``mhandling plan`` on a tiny scenario in a subprocess, measured now (the
    baseline of :func:`in_time`; the machine's load slows both alike)."""
    with tempfile.TemporaryDirectory() as folder:
        path = write(Path(folder), "tiny.yaml", base_yaml())
        code, _, err, seconds = cli(["plan", str(path)])
    assert code == 0, err
    return seconds


def in_time(
    args: list[str], path: Path | str, entry: str, fragment: str, timeout: float = 120.0
) -> float:
    """``one_line`` of ``mhandling ARGS`` run in a subprocess; the seconds it took, as a
    multiple of :func:`startup_seconds`."""
    code, out, err, seconds = cli(args, timeout)
    one_line(code, out, err, path, entry, fragment)
    return seconds / startup_seconds()


@pytest.fixture
def refused(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> Any:
    """``refused(args, path, entry, fragment)``: ``one_line`` of ``mhandling ARGS``, run in
    this process."""

    def check(args: list[str], path: Path | str, entry: str, fragment: str) -> str:
        return one_line(*run(args, capsys, monkeypatch), path, entry, fragment)

    return check


def base_yaml() -> str:
    return yaml.safe_dump(BASE, sort_keys=False)


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def plan_json() -> dict[str, Any]:
    plan = json.loads((EXAMPLES / "plan-valid.json").read_text())
    plan["commands"] = [{"index": 1, "start": 0.0, "actions": []}]
    return plan


def validate_args(path: Path) -> list[str]:
    return ["validate", str(path), "--domain", str(EXAMPLES / "domain.json")]


@pytest.mark.parametrize(
    ("number", "fragment"),
    [(BIG, "an integer of 401 digits"), (DIGITS, "an integer of 5000 digits")],
)
def test_huge_integers_in_every_reader(
    refused: Any, number: str, fragment: str, tmp_path: Path
) -> None:
    path = write(tmp_path, "s.yaml", base_yaml().replace("release: 0", f"release: {number}"))
    refused(["plan", str(path)], path, "objects[0].release", fragment)
    text = json.dumps(domain_json()).replace('"release": 1.08', f'"release": {number}', 1)
    path = write(tmp_path, "d.json", text)
    refused(["plan", str(path)], path, "objects[0].release", fragment)
    plan = plan_json()
    plan["objects"][0]["steps"][0]["start"] = "@"
    path = write(tmp_path, "p.json", json.dumps(plan).replace('"@"', number))
    refused(validate_args(path), path, "objects[0].steps[0].start", fragment)


def test_non_finite_numbers(refused: Any, tmp_path: Path) -> None:
    path = write(tmp_path, "s.yaml", base_yaml().replace("release: 0", "release: .inf"))
    refused(["plan", str(path)], path, "objects[0].release", "expected a finite number")
    text = json.dumps(domain_json()).replace('"release": 1.08', '"release": 1e400', 1)
    path = write(tmp_path, "d.json", text)
    refused(["plan", str(path)], path, "objects[0].release", "expected a finite number")
    text = json.dumps(domain_json()).replace('"release": 1.08', '"release": NaN', 1)
    path = write(tmp_path, "d.json", text)
    refused(["plan", str(path)], path, "objects[0].release", "NaN is not a number")


@pytest.mark.parametrize("depth", [100, 1000])
def test_deep_nesting(refused: Any, depth: int, tmp_path: Path) -> None:
    nest = "[" * depth + "]" * depth
    path = write(tmp_path, "s.yaml", base_yaml() + f"layout: {nest}\n")
    entry = "layout[0]" if depth == 100 else "line "
    fragment = "nested deeper than 32" if depth == 100 else "maximum nesting depth"
    refused(["plan", str(path)], path, entry, fragment)
    path = write(tmp_path, "d.json", '{"a": ' + nest + "}")
    entry = "a[0]" if depth == 100 else "line 1 column 38"
    refused(["plan", str(path)], path, entry, "nested deeper than 32 levels")


def test_capacity_beyond_range(refused: Any, tmp_path: Path) -> None:
    path = write_yaml(tmp_path, mutate(lambda d: d["end_effectors"][0].update(capacity=2**63)))
    refused(["plan", str(path)], path, "end_effectors[0].capacity", "beyond the limit")
    path = write_yaml(tmp_path, mutate(lambda d: d["end_effectors"][0].update(capacity=10**7)))
    refused(["plan", str(path)], path, "end_effectors[0] (left).capacity", "at most 1000000")
    data = domain_json()
    data["end_effectors"][0]["capacity"] = 2**40
    path = write(tmp_path, "d.json", json.dumps(data))
    refused(["plan", str(path)], path, "end_effectors[0] (table_in)", "capacity must be at most")


@pytest.mark.parametrize(
    ("fn", "entry", "fragment"),
    [
        (
            lambda d: d["object_types"]["cube"].update(model=["a"]),
            "object_types.cube.model",
            "expected a name, got ['a']",
        ),
        (
            lambda d: d["end_effectors"][1].update(model={"a": 1}),
            "end_effectors[1] (arm).model",
            "expected a name, got {'a': 1}",
        ),
        (
            lambda d: d["workspaces"][0].update(reached_by=[["left"]]),
            "workspaces[0] (a).reached_by",
            "expected an end-effector name, got ['left']",
        ),
        (
            lambda d: d["end_effectors"][1].update(routes=[[["a"], "b"]]),
            "end_effectors[1] (arm).routes[0]",
            "expected a workspace name, got ['a']",
        ),
        (
            lambda d: d.update(workspaces={"derive": True, "min_cover": "two"}),
            "workspaces.min_cover",
            "expected an integer, got 'two'",
        ),
        (
            lambda d: d.update(workspaces={"derive": True, "min_cover": -7}),
            "workspaces.min_cover",
            "must be at least 1, got -7",
        ),
        (
            lambda d: d.update(exchanges={"allow": [["left.bottom", "arm.nope"]]}),
            "exchanges.allow[0]",
            "arm has no grasp 'nope'",
        ),
        (
            lambda d: d.update(description=["not", "text"]),
            "description",
            "expected text",
        ),
    ],
)
def test_wrong_types_and_references(
    refused: Any, fn: Any, entry: str, fragment: str, tmp_path: Path
) -> None:
    path = write_yaml(tmp_path, mutate(fn))
    refused(["plan", str(path)], path, entry, fragment)
    refused(["graph", str(path), "--json", str(tmp_path / "g.json")], path, entry, fragment)


def test_names_are_bounded_printable_text(
    refused: Any,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    path = write_yaml(tmp_path, mutate(lambda d: d["objects"][0].update(name="c\nx")))
    line = refused(["plan", str(path)], path, "objects[0].name", "'c\\nx'")
    assert "must be printable" in line
    path = write_yaml(tmp_path, mutate(lambda d: d["objects"][0]["goal"].update(ee="ri\x1bght")))
    refused(["plan", str(path)], path, "objects[0] (c1).goal.ee", "'ri\\x1bght'")
    data = domain_json()
    data["objects"][0]["name"] = "o\ud800"
    path = write(tmp_path, "d.json", json.dumps(data))
    refused(["plan", str(path)], path, "objects[0].name", "lone surrogate character: 'o\\ud800'")
    # 40,000 characters took `graph` 16 s (its summary line went through a quadratic
    # highlighter): refused at once, and the longest allowed name is fast
    path = write_yaml(tmp_path, mutate(lambda d: d.update(name="x" * 40_000)))
    slower = in_time(
        ["graph", str(path), "--json", str(tmp_path / "g.json")], path, "name", "limit of 200"
    )
    assert slower < SLOWER
    path = write_yaml(tmp_path, mutate(lambda d: d.update(name="[/x]" + "x" * 196)))
    code, out, err, seconds = cli(["graph", str(path), "--json", str(tmp_path / "g.json")])
    assert code == 0 and seconds < SLOWER * startup_seconds(), err
    code, out, err = run(["plan", str(path)], capsys, monkeypatch)  # a name is not markup
    assert code == 0 and "[/x]xxx" in out, err


@pytest.mark.parametrize(
    ("change", "entry", "fragment"),
    [
        ({"index": "1"}, "commands[0].index", "expected an integer, got '1'"),
        ({"index": None}, "commands[0].index", "expected an integer, got None"),
        ({"index": "NaN"}, "commands[0].index", "NaN is not a number"),
        ({"index": 1.5}, "commands[0].index", "expected an integer, got 1.5"),
    ],
)
def test_bad_plan_commands(
    refused: Any, change: dict[str, Any], entry: str, fragment: str, tmp_path: Path
) -> None:
    plan = plan_json()
    plan["commands"][0].update(change)
    text = json.dumps(plan).replace('"NaN"', "NaN")
    path = write(tmp_path, "p.json", text)
    refused(validate_args(path), path, entry, fragment)


def test_plan_commands_must_be_a_list(refused: Any, tmp_path: Path) -> None:
    plan = plan_json()
    plan["commands"] = 7
    path = write(tmp_path, "p.json", json.dumps(plan))
    refused(validate_args(path), path, "commands", "expected a list, got int")


@pytest.mark.parametrize(
    ("sql", "entry", "fragment"),
    [
        ("DELETE FROM meta WHERE key = 'scenario'", "meta", "no 'scenario' row"),
        (
            "UPDATE end_effectors SET capacity = 'two' WHERE idx = 0",
            "end_effectors row 1.capacity",
            "expected an integer, got 'two'",
        ),
        (
            "UPDATE objects SET name = NULL WHERE idx = 0",
            "objects row 1.name",
            "expected a name, got None",
        ),
        (
            "UPDATE travel SET duration = 1e300 WHERE rowid = 1",
            "travel row 1.duration",
            "must be at most 1e+09",
        ),
        # rows naming nothing used to be dropped silently (found by tests/fuzz)
        (
            "UPDATE travel SET ee = 'ghost' WHERE rowid = 1",
            "travel row 1.ee",
            "unknown end-effector 'ghost'",
        ),
        (
            "UPDATE displacements SET ee = 'ghost' WHERE rowid = 1",
            "displacements row 1.ee",
            "unknown end-effector 'ghost'",
        ),
        (
            "UPDATE grasps SET object_type = 'sphere' WHERE rowid = 1",
            "grasps row 1.object_type",
            "unknown object type 'sphere'",
        ),
    ],
)
def test_bad_database_rows(
    refused: Any, sql: str, entry: str, fragment: str, tmp_path: Path
) -> None:
    from mhandling.io.database import compile_scenario
    from mhandling.io.scenario import load_scenario

    path = tmp_path / "f.db"
    compile_scenario(load_scenario(write_yaml(tmp_path, BASE)), path)
    con = sqlite3.connect(path)
    con.execute(sql)
    con.commit()
    con.close()
    refused(["plan", str(path)], path, entry, fragment)


# ----------------------------------------------------------------- YAML: loader and limits


def test_yaml_is_read_with_the_c_loader() -> None:
    from mhandling.io.checks import _Loader

    if yaml.__with_libyaml__:
        assert issubclass(_Loader, yaml.CSafeLoader)


def test_repeated_keys_are_refused(refused: Any, tmp_path: Path) -> None:
    # a second `objects:` replaced the first: 0 objects planned and exit 0
    path = write(tmp_path, "s.yaml", base_yaml() + "objects: []\n")
    refused(["plan", str(path)], path, "line 89 column 1", "duplicate key 'objects' (first at")
    twice = base_yaml().replace(
        "object_types:\n  cube:", "object_types:\n  cube:\n    grasps: {top: [top]}\n  cube:"
    )
    path = write(tmp_path, "s.yaml", twice)
    refused(["plan", str(path)], path, "line 6 column 3", "duplicate key 'cube' (first at line 4)")
    # 1 and '1' were merged into one type '1'
    keys = base_yaml().replace(
        "object_types:\n", "object_types:\n  1: {grasps: {g: [f]}}\n  '1': {grasps: {g: [f]}}\n"
    )
    path = write(tmp_path, "s.yaml", keys)
    refused(["plan", str(path)], path, "object_types", "expected a name as key, got 1")


def test_yaml_aliases_are_limited(tmp_path: Path) -> None:
    # nine levels of nine aliases: 48 s, then a traceback; in a name, a 72 MB error line
    levels = "".join(
        f"x{i}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 9)}]\n" for i in range(8)
    )
    bomb = "a0: &a [x, x, x, x, x, x, x, x, x]\n" + levels
    path = write(tmp_path, "s.yaml", bomb + base_yaml().replace("name: tiny", "name: *i"))
    slower = in_time(["plan", str(path)], path, "x5[", "values in the document")
    assert slower < SLOWER
    many = "".join(f"k{i}: *a\n" for i in range(101))
    path = write(tmp_path, "s.yaml", "a0: &a [1]\n" + many + base_yaml())
    in_time(["plan", str(path)], path, "line 1 column 5", "more than 100 uses of aliases")
    few = base_yaml().replace("name: tiny", "name: &n tiny\ndescription: *n")
    code, _, err, _ = cli(["plan", str(write(tmp_path, "s.yaml", few))])
    assert code == 0, err


def test_file_size_is_limited_and_large_files_are_fast(tmp_path: Path) -> None:
    # a 10 MB scenario took 50 s in the pure-Python loader: the limit is 2 MiB, checked before
    # reading, and a file just below it is read in a few seconds
    big = write(tmp_path, "big.yaml", base_yaml() + "#" * (10 * 2**20) + "\n")
    slower = in_time(["plan", str(big)], big, "file of", "larger than the limit of 2 MiB")
    assert slower < SLOWER
    data = mutate(lambda d: d["end_effectors"][0].update(capacity=100_000))
    one = json.dumps(data.pop("objects")[0])  # flow style, which YAML reads too
    text = yaml.safe_dump(data, sort_keys=False) + "objects:\n"
    n = 11_500
    text += "".join(f"- {one.replace('c1', f'c{k}')}\n" for k in range(n - 1))
    text += f"- {one.replace('c1', 'last').replace('cube', 'ball')}\n"
    path = write(tmp_path, "large.yaml", text)
    assert 1.5 * 2**20 < path.stat().st_size < 2 * 2**20
    slower = in_time(
        ["plan", str(path)], path, f"objects[{n - 1}] (last).type", "unknown object type 'ball'"
    )
    assert slower < SLOWER


# ----------------------------------------------------------------- graph and plan agree


def test_over_capacity_at_t0_is_refused_by_graph_and_plan(refused: Any, tmp_path: Path) -> None:
    def three(d: dict[str, Any]) -> None:
        d["end_effectors"][0]["capacity"] = 1
        for k in (2, 3):
            d["objects"].append({**copy.deepcopy(d["objects"][0]), "name": f"c{k}"})

    path = write_yaml(tmp_path, mutate(three))
    fragment = "end-effector left holds 3 objects at t=0 (c1, c2, c3) but its capacity is 1"
    for args in (["plan", str(path)], ["graph", str(path), "--json", str(tmp_path / "g.json")]):
        refused(args, path, "objects[1] (c2) initial", fragment)
    assert not (tmp_path / "g.json").exists()


# ----------------------------------------------------------------- messages


def test_messages_are_one_short_escaped_line() -> None:
    from mhandling.errors import PlanningError, ScenarioError, excerpt

    assert excerpt("x" * 1000) == "'" + "x" * 38 + "…"
    assert excerpt("a\nb\x00") == "'a\\nb\\x00'"
    assert excerpt(10**5000).startswith("an integer of about 500")
    bomb: list[Any] = ["x"] * 9
    for _ in range(9):
        bomb = [bomb] * 9
    t0 = time.perf_counter()
    assert len(excerpt(bomb)) <= 40 and time.perf_counter() - t0 < 1
    msg = str(ScenarioError("a\nb.yaml", "objects[0] (c\n1)", "bad\rvalue"))
    assert msg == "a\\nb.yaml: objects[0] (c\\n1): bad\\rvalue"
    assert "\n" not in str(PlanningError("two\nlines"))
