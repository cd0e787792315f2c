"""Fuzzing of every input format (issue "Correct on every input"): mutated bundled scenarios,
domain files, plan files and configuration databases. Each ends in exit 0 with a valid plan
(or, for ``validate``, a verdict), or exit 2 with one line naming the file, within
:data:`~tests.fuzz.contract.TIME_LIMIT`; never a traceback. Seeded (derandomized): a few hundred
cases in the default run, thousands in the slow one."""

from __future__ import annotations

import functools
import json
import math
import shutil
import sqlite3
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from mhandling.io.resources import bundled_scenarios
from tests.fuzz.contract import assert_contract, run_cli, strict_json
from tests.fuzz.mutations import HOSTILE, damaged_text, mutated_tree

FEW, MANY = 40, 400  #: cases per format in the default and the slow run
#: small bundled scenarios (planning each takes a fraction of a second)
SCENARIOS = ("two_arms_two_mobiles", "dual_arm_table", "simple_factory", "assembly")


def _settings(examples: int) -> settings:
    return settings(
        max_examples=examples,
        deadline=None,
        derandomize=True,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
        database=None,
        # no explain phase: its tracing slows every case several times
        phases=[Phase.explicit, Phase.generate, Phase.shrink],
    )


@functools.cache
def _made(kind: str, name: str) -> Path:
    """A valid file of ``kind`` (domain, plan or database) made from a bundled scenario."""
    folder = Path(tempfile.mkdtemp(prefix="mhandling-fuzz-"))
    if kind == "domain":
        path = folder / f"{name}.domain.json"
        args = ["graph", name, "--json", str(path)]
    elif kind == "plan":
        path = folder / f"{name}.plan.json"
        args = ["plan", name, "--json", str(path)]
    else:
        path = folder / f"{name}.db"
        args = ["compile", name, "-o", str(path)]
    outcome = run_cli(args)
    assert outcome.code == 0, outcome.err
    return path


@contextmanager
def _folder() -> Iterator[Path]:
    folder = Path(tempfile.mkdtemp(prefix="mhandling-fuzz-"))
    try:
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _plan_and_check(source: Path, folder: Path, *, with_graph: bool) -> None:
    """``plan SOURCE`` keeps the contract; a plan it writes is strict JSON that ``validate``
    accepts; ``graph`` accepts and refuses the same files."""
    out = folder / "out.plan.json"
    planned = run_cli(["plan", str(source), "--json", str(out)])
    assert_contract(planned, source)
    if with_graph:
        graphed = run_cli(["graph", str(source), "--json", str(folder / "out.domain.json")])
        assert_contract(graphed, source)
        assert (graphed.code == 0) == (planned.code == 0), (graphed.err, planned.err)
    if planned.code == 0:
        strict_json(out)
        verdict = run_cli(["validate", str(out), "--domain", str(source)])
        assert verdict.code == 0, verdict.out[-2000:] + verdict.err[-2000:]


def _dump_json(tree: Any) -> str:
    try:
        return json.dumps(tree)  # NaN and Infinity as JavaScript writes them
    except ValueError:  # an integer beyond Python's digit limit
        return json.dumps(tree, default=str)


# ------------------------------------------------------------------------ scenario files


def _scenario_case(data: st.DataObject) -> None:
    name = data.draw(st.sampled_from(SCENARIOS))
    text = bundled_scenarios()[name].read_text()
    if data.draw(st.booleans()):
        tree = data.draw(mutated_tree(yaml.safe_load(text)))
        try:
            text = yaml.safe_dump(tree, sort_keys=False, allow_unicode=False)
        except (yaml.YAMLError, RecursionError):
            return
    else:
        text = data.draw(damaged_text(text))
    with _folder() as folder:
        source = folder / f"{name}.yaml"
        source.write_text(text, errors="surrogatepass")
        _plan_and_check(source, folder, with_graph=True)


@given(st.data())
@_settings(FEW)
def test_mutated_scenarios_keep_the_contract(data: st.DataObject) -> None:
    _scenario_case(data)


@pytest.mark.slow
@given(st.data())
@_settings(MANY)
def test_many_mutated_scenarios_keep_the_contract(data: st.DataObject) -> None:
    _scenario_case(data)


# ---------------------------------------------------------------------------- domain files


def _domain_case(data: st.DataObject) -> None:
    name = data.draw(st.sampled_from(SCENARIOS))
    tree = json.loads(_made("domain", name).read_text())
    with _folder() as folder:
        source = folder / "domain.json"
        if data.draw(st.integers(0, 4)):
            source.write_text(_dump_json(data.draw(mutated_tree(tree))), errors="surrogatepass")
        else:
            source.write_text(data.draw(damaged_text(json.dumps(tree, indent=1))))
        _plan_and_check(source, folder, with_graph=False)


@given(st.data())
@_settings(FEW)
def test_mutated_domains_keep_the_contract(data: st.DataObject) -> None:
    _domain_case(data)


@pytest.mark.slow
@given(st.data())
@_settings(MANY)
def test_many_mutated_domains_keep_the_contract(data: st.DataObject) -> None:
    _domain_case(data)


# ------------------------------------------------------------------------------ plan files


def _plan_case(data: st.DataObject) -> None:
    name = data.draw(st.sampled_from(SCENARIOS))
    tree = json.loads(_made("plan", name).read_text())
    with _folder() as folder:
        source = folder / "plan.json"
        if data.draw(st.integers(0, 4)):
            source.write_text(_dump_json(data.draw(mutated_tree(tree))), errors="surrogatepass")
        else:
            source.write_text(data.draw(damaged_text(json.dumps(tree, indent=1))))
        verdict = run_cli(["validate", str(source), "--domain", name])
        assert_contract(verdict, source, ok=(0, 1))  # 1: a plan that breaks a rule


@given(st.data())
@_settings(FEW)
def test_mutated_plans_keep_the_contract(data: st.DataObject) -> None:
    _plan_case(data)


@pytest.mark.slow
@given(st.data())
@_settings(MANY)
def test_many_mutated_plans_keep_the_contract(data: st.DataObject) -> None:
    _plan_case(data)


# ------------------------------------------------------------------------------- databases

_SQL_VALUES = [v for v in HOSTILE if isinstance(v, int | float | str) or v is None]
_SQL_VALUES = [
    v
    for v in _SQL_VALUES
    if not (isinstance(v, int) and abs(v) >= 2**63) and not (isinstance(v, str) and "\ud800" in v)
]


def _database_case(data: st.DataObject) -> None:
    name = data.draw(st.sampled_from(SCENARIOS))
    with _folder() as folder:
        source = folder / "factory.db"
        shutil.copy(_made("database", name), source)
        with sqlite3.connect(source) as db:
            tables = [r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type='table'")]
            table = data.draw(st.sampled_from(tables))
            op = data.draw(st.sampled_from(["set", "set", "set", "empty", "drop"]))
            if op == "set":
                columns = [r[1] for r in db.execute(f"PRAGMA table_info({table})")]
                rows = [r[0] for r in db.execute(f"SELECT rowid FROM {table}")]
                if rows:
                    column = data.draw(st.sampled_from(columns))
                    value = data.draw(st.sampled_from(_SQL_VALUES))
                    if isinstance(value, float) and math.isnan(value):
                        value = None
                    row = data.draw(st.sampled_from(rows))
                    update = f"UPDATE {table} SET {column} = ? WHERE rowid = ?"
                    try:
                        db.execute(update, (value, row))
                    except sqlite3.IntegrityError:  # SQLite itself refused this change
                        return
            elif op == "empty":
                db.execute(f"DELETE FROM {table}")
            else:
                db.execute(f"DROP TABLE {table}")
        db.close()
        _plan_and_check(source, folder, with_graph=True)


@given(st.data())
@_settings(FEW)
def test_mutated_databases_keep_the_contract(data: st.DataObject) -> None:
    _database_case(data)


@pytest.mark.slow
@given(st.data())
@_settings(MANY)
def test_many_mutated_databases_keep_the_contract(data: st.DataObject) -> None:
    _database_case(data)
