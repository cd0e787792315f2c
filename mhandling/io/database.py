"""The configuration database: a scenario compiled into SQLite (``GetInformationFromDB``).

:func:`compile_scenario` writes one, :func:`open_database` refuses a file that is not ours, and
:func:`load_domain_db` (:func:`domain_from_db`) reads the
:class:`~mhandling.planning.domain.Domain` from its tables only. Durations in seconds, lengths
in metres. See docs/scenarios.md#the-configuration-database.
"""

from __future__ import annotations

import json
import os
import sqlite3
from collections import defaultdict
from collections.abc import Iterator
from dataclasses import dataclass
from itertools import permutations
from pathlib import Path
from typing import Any

from mhandling.errors import DatabaseError, excerpt, one_line
from mhandling.io.checks import MAX_CAPACITY, MAX_COORD, MAX_DB_BYTES, Reader
from mhandling.io.scenario import Scenario
from mhandling.planning.domain import Arc, Domain, EndEffector, ObjectSpec, State, Workspace

DB_FORMAT = "mhandling-db/1"

SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE end_effectors (
  idx INTEGER NOT NULL, name TEXT PRIMARY KEY, kind TEXT NOT NULL, movable INTEGER NOT NULL,
  active INTEGER NOT NULL, capacity INTEGER NOT NULL CHECK (capacity >= 1), home TEXT,
  speed REAL, empty_speed REAL, move_overhead REAL, handling_time REAL, model TEXT,
  base_x REAL, base_y REAL, base_z REAL, base_yaw REAL);
CREATE TABLE reach_cuboids (ee TEXT NOT NULL REFERENCES end_effectors(name),
  xmin REAL, ymin REAL, zmin REAL, xmax REAL, ymax REAL, zmax REAL);
CREATE TABLE workspaces (idx INTEGER NOT NULL, name TEXT PRIMARY KEY,
  xmin REAL, ymin REAL, zmin REAL, xmax REAL, ymax REAL, zmax REAL,
  cx REAL, cy REAL, cz REAL, derived INTEGER NOT NULL);
CREATE TABLE adjacency (a TEXT NOT NULL REFERENCES workspaces(name),
  b TEXT NOT NULL REFERENCES workspaces(name));
CREATE TABLE reachability (ee TEXT NOT NULL REFERENCES end_effectors(name),
  workspace TEXT NOT NULL REFERENCES workspaces(name), PRIMARY KEY (ee, workspace));
CREATE TABLE object_types (name TEXT PRIMARY KEY, model TEXT);
CREATE TABLE grasps (object_type TEXT NOT NULL REFERENCES object_types(name),
  ee TEXT NOT NULL REFERENCES end_effectors(name), grasp TEXT NOT NULL, faces TEXT NOT NULL,
  PRIMARY KEY (object_type, ee, grasp));
CREATE TABLE grasp_transitions (object_type TEXT NOT NULL, workspace TEXT NOT NULL,
  from_ee TEXT NOT NULL, from_grasp TEXT NOT NULL, to_ee TEXT NOT NULL, to_grasp TEXT NOT NULL,
  duration REAL NOT NULL CHECK (duration >= 0));
CREATE TABLE displacements (ee TEXT NOT NULL, from_ws TEXT NOT NULL, to_ws TEXT NOT NULL,
  duration REAL NOT NULL CHECK (duration >= 0));
CREATE TABLE travel (ee TEXT NOT NULL, from_ws TEXT NOT NULL, to_ws TEXT NOT NULL,
  duration REAL NOT NULL CHECK (duration >= 0));
CREATE TABLE objects (idx INTEGER NOT NULL, name TEXT PRIMARY KEY, type TEXT NOT NULL,
  release REAL NOT NULL, init_ee TEXT, init_grasp TEXT, init_ws TEXT, init_pos TEXT,
  goal_ee TEXT, goal_grasp TEXT, goal_ws TEXT, goal_pos TEXT);
"""


def compile_scenario(scenario: Scenario, path: str | Path) -> Path:
    """Write ``scenario`` as a configuration database at ``path`` (replacing it)."""
    path = Path(path)
    if path.exists():
        path.unlink()
    con = sqlite3.connect(path)
    try:
        con.executescript(SCHEMA)
        fill(con, scenario)
        con.commit()
    finally:
        con.close()
    return path


def to_memory(scenario: Scenario) -> sqlite3.Connection:
    """The configuration database of ``scenario`` in memory."""
    con = sqlite3.connect(":memory:")
    con.executescript(SCHEMA)
    fill(con, scenario)
    return con


def fill(con: sqlite3.Connection, sc: Scenario) -> None:
    """Insert every fact of ``sc`` into an empty database of our schema."""
    meta = {
        "format": DB_FORMAT,
        "scenario": sc.name,
        "description": sc.description,
        "source": sc.source,
    }
    con.executemany("INSERT INTO meta VALUES (?, ?)", meta.items())
    for i, e in enumerate(sc.end_effectors):
        base = e.base or (None, None, None, None)
        con.execute(
            "INSERT INTO end_effectors VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
            (
                i,
                e.name,
                e.kind,
                int(e.movable),
                int(e.active),
                e.capacity,
                e.home,
                e.speed,
                e.empty_speed,
                e.move_overhead,
                e.handling_time,
                e.model,
                *base,
            ),
        )
        for b in e.reach:
            con.execute("INSERT INTO reach_cuboids VALUES (?,?,?,?,?,?,?)", (e.name, *b.lo, *b.hi))
    for i, w in enumerate(sc.workspaces):
        con.execute(
            "INSERT INTO workspaces VALUES (?,?,?,?,?,?,?,?,?,?,?,?)",
            (i, w.name, *w.box.lo, *w.box.hi, *w.box.centre, int(w.derived)),
        )
        for ee_name in sorted(w.reached_by):
            con.execute("INSERT INTO reachability VALUES (?, ?)", (ee_name, w.name))
    for wa, wb in permutations(sc.workspaces, 2):
        if wa.box.grown(1e-6).intersection(wb.box) is not None:
            con.execute("INSERT INTO adjacency VALUES (?, ?)", (wa.name, wb.name))
    for t in sc.object_types.values():
        con.execute("INSERT INTO object_types VALUES (?, ?)", (t.name, t.model))
    for spec in sc.end_effectors:
        for tname, gs in spec.grasps.items():
            for g in gs:
                faces = ",".join(sorted(sc.object_types[tname].grasps[g]))
                con.execute("INSERT INTO grasps VALUES (?,?,?,?)", (tname, spec.name, g, faces))
    # movable end-effectors: loaded displacements and empty travel between reached workspaces
    for spec in sc.end_effectors:
        if not spec.movable:
            continue
        reached = [w.name for w in sc.workspaces if spec.name in w.reached_by]
        routes = spec.routes
        pairs = list(routes) if routes is not None else list(permutations(reached, 2))
        for src, dst in pairs:
            con.execute(
                "INSERT INTO displacements VALUES (?,?,?,?)",
                (spec.name, src, dst, sc.move_time(spec, src, dst)),
            )
        for src, dst in permutations(reached, 2):
            if routes is None or (src, dst) in routes or (dst, src) in routes:
                con.execute(
                    "INSERT INTO travel VALUES (?,?,?,?)",
                    (spec.name, src, dst, sc.move_time(spec, src, dst, loaded=False)),
                )
    # grasp transitions in every workspace reached by both end-effectors
    for tname in sc.object_types:
        holders = [(e, g) for e in sc.end_effectors for g in e.grasps.get(tname, ())]
        for w in sc.workspaces:
            here = [(e, g) for e, g in holders if e.name in w.reached_by]
            for (ei, ga), (ej, gb) in permutations(here, 2):
                if sc.exchangeable(tname, ei.name, ga, ej.name, gb):
                    con.execute(
                        "INSERT INTO grasp_transitions VALUES (?,?,?,?,?,?,?)",
                        (
                            tname,
                            w.name,
                            ei.name,
                            ga,
                            ej.name,
                            gb,
                            sc.handling_time(ei.name, ej.name),
                        ),
                    )
    for i, o in enumerate(sc.objects):
        con.execute(
            "INSERT INTO objects VALUES (?,?,?,?,?,?,?,?,?,?,?,?)",
            (
                i,
                o.name,
                o.type,
                o.release,
                o.initial.ee,
                o.initial.grasp,
                o.initial.workspace,
                _pos(o.initial.position),
                o.goal.ee,
                o.goal.grasp,
                o.goal.workspace,
                _pos(o.goal.position),
            ),
        )


def _pos(p: tuple[float, float, float] | None) -> str | None:
    return None if p is None else json.dumps(list(p))


def open_database(path: str | Path) -> sqlite3.Connection:
    """Open a configuration database; raise :class:`DatabaseError` if it is not one of ours."""
    source = str(path)
    p = Path(path)
    try:
        size = p.stat().st_size
        with p.open("rb") as fh:
            header = fh.read(16)
    except OSError as exc:
        raise DatabaseError(source, "", f"cannot read file ({exc.strerror})") from None
    if header != b"SQLite format 3\x00":
        raise DatabaseError(source, "", "not an SQLite database")
    if size > MAX_DB_BYTES:
        raise DatabaseError(
            source,
            "",
            f"database of {size} bytes, larger than the limit of {MAX_DB_BYTES // 2**20} MiB",
        )
    con = sqlite3.connect(f"file:{p}?mode=ro", uri=True)
    try:
        row = con.execute("SELECT value FROM meta WHERE key = 'format'").fetchone()
    except sqlite3.DatabaseError:
        con.close()
        raise DatabaseError(source, "meta", "not an mhandling configuration database") from None
    if row is None or row[0] != DB_FORMAT:
        con.close()
        found = row[0] if row else None
        raise DatabaseError(
            source, "meta.format", f"unknown format {excerpt(found)}, expected {DB_FORMAT!r}"
        )
    return con


def load_domain_db(path: str | Path) -> Domain:
    """The planning domain stored in a configuration database file."""
    con = open_database(path)
    try:
        return domain_from_db(con, str(path))
    except sqlite3.DatabaseError as exc:
        raise DatabaseError(str(path), "", f"damaged database ({one_line(str(exc))})") from None
    finally:
        con.close()


class _Rows:
    """The rows of the tables, each value checked like a field of a file (names, flags,
    capacities, durations), raising :class:`DatabaseError` naming the table, row and column."""

    def __init__(self, con: sqlite3.Connection, source: str) -> None:
        self.con = con
        self.r = Reader(source, DatabaseError)

    def rows(
        self, table: str, columns: str, kinds: str, where: str = "", args: tuple[Any, ...] = ()
    ) -> Iterator[tuple[Any, ...]]:
        """``SELECT columns FROM table [where]`` with each value checked by its kind: ``n``
        name, ``o`` optional name, ``f`` flag (0 or 1), ``c`` capacity, ``d`` duration."""
        names = [c.strip() for c in columns.split(",")]
        sql = f"SELECT {columns} FROM {table} {where}"
        for k, row in enumerate(self.con.execute(sql, args).fetchall()):
            yield tuple(
                self._value(v, kind, f"{table} row {k + 1}.{col}")
                for v, kind, col in zip(row, kinds, names, strict=True)
            )

    def _value(self, v: Any, kind: str, entry: str) -> Any:
        r = self.r
        if kind == "n":
            return r.name(v, entry)
        if kind == "o":
            return r.optional_name(v, entry)
        if kind == "f":
            return bool(r.integer(v, entry, minimum=0, maximum=1))
        if kind == "c":
            return r.integer(v, entry, minimum=1, maximum=MAX_CAPACITY)
        if kind == "d":
            return r.number(v, entry)
        if kind == "x":
            return None if v is None else r.number(v, entry, minimum=None, maximum=MAX_COORD)
        raise ValueError(kind)


def _refuse_unknown(
    source: str, table: str, column: str, first: dict[str, int], known: set[str], what: str
) -> None:
    """Refuse a row whose ``column`` names no ``what`` of ``known`` (it would be dropped
    silently); ``first`` maps each name to the first row (1-based) that gives it."""
    for name, k in first.items():
        if name not in known:
            raise DatabaseError(
                source, f"{table} row {k}.{column}", f"unknown {what} {excerpt(name)}"
            )


def domain_from_db(con: sqlite3.Connection, source: str = "<database>") -> Domain:
    """Build the :class:`Domain` from the tables (``GetInformationFromDB``), every value
    checked first."""
    db = _Rows(con, source)
    meta = con.execute("SELECT value FROM meta WHERE key = 'scenario'").fetchone()
    if meta is None:
        raise DatabaseError(source, "meta", "no 'scenario' row")
    scenario = db.r.name(meta[0], "meta.scenario")
    travel: dict[str, dict[tuple[str, str], float]] = defaultdict(dict)
    travel_row: dict[str, int] = {}
    for k, (ee, a, b, d) in enumerate(db.rows("travel", "ee, from_ws, to_ws, duration", "nnnd")):
        travel[ee][(a, b)] = d
        travel_row.setdefault(ee, k + 1)
    ees = tuple(
        EndEffector(name, kind, movable, capacity, home, dict(travel.get(name, {})))
        for name, kind, movable, capacity, home in db.rows(
            "end_effectors", "name, kind, movable, capacity, home", "nnfco", "ORDER BY idx"
        )
    )
    _refuse_unknown(source, "travel", "ee", travel_row, {e.name for e in ees}, "end-effector")
    workspaces = tuple(
        Workspace(name, ((x0, y0, z0), (x1, y1, z1)))
        for name, x0, y0, z0, x1, y1, z1 in db.rows(
            "workspaces", "name, xmin, ymin, zmin, xmax, ymax, zmax", "nxxxxxx", "ORDER BY idx"
        )
    )
    displacements: dict[str, list[tuple[str, str, float]]] = defaultdict(list)
    displacement_row: dict[str, int] = {}
    for k, (ee, a, b, d) in enumerate(
        db.rows("displacements", "ee, from_ws, to_ws, duration", "nnnd", "ORDER BY rowid")
    ):
        displacements[ee].append((a, b, d))
        displacement_row.setdefault(ee, k + 1)
    _refuse_unknown(
        source, "displacements", "ee", displacement_row, {e.name for e in ees}, "end-effector"
    )
    types = {t for (t,) in db.rows("object_types", "name", "n")}
    for table in ("grasps", "grasp_transitions"):
        rows = enumerate(db.rows(table, "object_type", "n", "ORDER BY rowid"))
        first: dict[str, int] = {}
        for k, (t,) in rows:
            first.setdefault(t, k + 1)
        _refuse_unknown(source, table, "object_type", first, types, "object type")
    arcs_by_type: dict[str, tuple[Arc, ...]] = {}
    for (tname,) in db.rows("object_types", "name", "n", "ORDER BY rowid"):
        arcs: list[Arc] = []
        for ee, g in db.rows(
            "grasps", "ee, grasp", "nn", "WHERE object_type = ? ORDER BY rowid", (tname,)
        ):
            for a, b, d in displacements.get(ee, ()):
                arcs.append(Arc(State(ee, g, a), State(ee, g, b), d))
        for ws, ei, ga, ej, gb, d in db.rows(
            "grasp_transitions",
            "workspace, from_ee, from_grasp, to_ee, to_grasp, duration",
            "nnnnnd",
            "WHERE object_type = ? ORDER BY rowid",
            (tname,),
        ):
            arcs.append(Arc(State(ei, ga, ws), State(ej, gb, ws), d))
        arcs_by_type[tname] = tuple(arcs)
    objects = tuple(
        ObjectSpec(
            name, release, State(ie, ig, iw), State(ge, gg, gw), arcs_by_type.get(otype, ()), otype
        )
        for name, otype, release, ie, ig, iw, ge, gg, gw in db.rows(
            "objects",
            "name, type, release, init_ee, init_grasp, init_ws, goal_ee, goal_grasp, goal_ws",
            "nndnnnnnn",
            "ORDER BY idx",
        )
    )
    return Domain(scenario, ees, workspaces, objects).check(source)


# --------------------------------------------------------------------------- motion durations

#: the tables of the motion-duration cache (mhandling.sim.durations): one row per computed set
#: (a scene's fingerprint), one per arc or travel duration of it. They live in a configuration
#: database or, for a scenario file (whose database is in memory), in :func:`cache_file`.
MOTION_SCHEMA = """
CREATE TABLE IF NOT EXISTS motion_sets (fingerprint TEXT PRIMARY KEY, scenario TEXT NOT NULL,
  plannings INTEGER NOT NULL, seconds REAL NOT NULL);
CREATE TABLE IF NOT EXISTS motion_durations (
  fingerprint TEXT NOT NULL REFERENCES motion_sets(fingerprint),
  kind TEXT NOT NULL CHECK (kind IN ('arc', 'travel', 'infeasible')), owner TEXT NOT NULL,
  source TEXT NOT NULL, target TEXT NOT NULL, duration REAL NOT NULL CHECK (duration >= 0),
  PRIMARY KEY (fingerprint, kind, owner, source, target));
"""

#: environment variable naming the folder of the persistent cache file
CACHE_ENV = "MHANDLING_CACHE"
#: name of the cache file in that folder
CACHE_NAME = "motion_durations.db"


@dataclass(frozen=True)
class StoredDurations:
    """One set of motion durations [s] as stored.

    Attributes:
        arcs: By ``(object, source state, target state)``, the states as printed
            (``ee/grasp@workspace``).
        travel: By ``(end-effector, from workspace, to workspace)``.
        plannings: Motion plannings their computation made.
        seconds: Wall time of that computation [s].
        infeasible: The arcs ``(object, source, target)`` whose conversion failed (rows of
            kind ``infeasible``, duration 0).
    """

    arcs: dict[tuple[str, str, str], float]
    travel: dict[tuple[str, str, str], float]
    plannings: int = 0
    seconds: float = 0.0
    infeasible: frozenset[tuple[str, str, str]] = frozenset()


def cache_file() -> Path:
    """The persistent cache of motion durations for scenario files: ``$MHANDLING_CACHE``/
    :data:`CACHE_NAME`, else under ``$XDG_CACHE_HOME/mhandling`` (``~/.cache/mhandling``)."""
    folder = os.environ.get(CACHE_ENV)
    if not folder:
        base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        folder = str(Path(base) / "mhandling")
    return Path(folder) / CACHE_NAME


def read_motion_durations(con: sqlite3.Connection, fingerprint: str) -> StoredDurations | None:
    """The set stored under ``fingerprint``, None when there is none (or no such table)."""
    try:
        head = con.execute(
            "SELECT plannings, seconds FROM motion_sets WHERE fingerprint = ?", (fingerprint,)
        ).fetchone()
        if head is None:
            return None
        rows = con.execute(
            "SELECT kind, owner, source, target, duration FROM motion_durations "
            "WHERE fingerprint = ?",
            (fingerprint,),
        ).fetchall()
    except sqlite3.OperationalError:  # no such table
        return None
    arcs = {(o, s, t): float(d) for k, o, s, t, d in rows if k == "arc"}
    travel = {(o, s, t): float(d) for k, o, s, t, d in rows if k == "travel"}
    infeasible = frozenset((o, s, t) for k, o, s, t, _ in rows if k == "infeasible")
    return StoredDurations(arcs, travel, int(head[0]), float(head[1]), infeasible)


def write_motion_durations(
    con: sqlite3.Connection, fingerprint: str, scenario: str, stored: StoredDurations
) -> None:
    """Store ``stored`` under ``fingerprint``, replacing the sets of other fingerprints of the
    same scenario (a changed scene invalidates them), and commit."""
    con.executescript(MOTION_SCHEMA)
    old = [
        r[0]
        for r in con.execute(
            "SELECT fingerprint FROM motion_sets WHERE scenario = ?", (scenario,)
        ).fetchall()
    ]
    for f in [*old, fingerprint]:
        con.execute("DELETE FROM motion_durations WHERE fingerprint = ?", (f,))
        con.execute("DELETE FROM motion_sets WHERE fingerprint = ?", (f,))
    con.execute(
        "INSERT INTO motion_sets VALUES (?, ?, ?, ?)",
        (fingerprint, scenario, stored.plannings, stored.seconds),
    )
    rows = [("arc", *k, d) for k, d in sorted(stored.arcs.items())]
    rows += [("travel", *k, d) for k, d in sorted(stored.travel.items())]
    rows += [("infeasible", *k, 0.0) for k in sorted(stored.infeasible)]
    con.executemany(
        "INSERT INTO motion_durations VALUES (?, ?, ?, ?, ?, ?)",
        [(fingerprint, *r) for r in rows],
    )
    con.commit()
