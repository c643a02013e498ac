"""``run.sqlite``: every evaluation and every generation summary of a run.

SQLite in WAL mode with ``synchronous=FULL`` (a committed transaction survives a power loss;
readers in other processes see the last commit while a writer writes). ``PRAGMA application_id``
is ``0x52455631`` ("REV1") and ``meta(key, value)`` holds ``schema_version``. Tables::

    evaluations(id INTEGER PRIMARY KEY, generation, iteration, candidate INT, role TEXT,
                design TEXT (JSON object, SI units), genome TEXT (JSON list) NULL,
                objective REAL NULL, feasible INT 0/1, failure TEXT NULL,
                metrics TEXT (JSON object name -> number), seeds TEXT (JSON list of ints),
                wall_time REAL, UNIQUE(generation, iteration, candidate, role))
    generations(generation INTEGER PRIMARY KEY, candidate_design TEXT, best_design TEXT,
                best_objective REAL NULL, best_so_far REAL NULL, standard_objective REAL NULL,
                evaluations INT, failures INT, wall_time REAL, metrics TEXT)
    episodes(generation, iteration, candidate INT, role TEXT, episode INT, seed INT,
             objective REAL NULL, failure TEXT NULL, metrics TEXT (JSON), conditions TEXT
             (JSON object name -> value, see roachevo/sim/conditions.py),
             PRIMARY KEY(generation, iteration, candidate, role, episode))
    fronts(generation INTEGER PRIMARY KEY, metrics TEXT (JSON list of names),
           reference TEXT (JSON list, the metrics' units), hypervolume REAL (normalised, [-]),
           members TEXT (JSON list of {generation, iteration, candidate, genome, design,
           objective, metrics}))

``evaluations`` holds each design's aggregate over its episodes (``evaluation.aggregate``;
a search row with fewer ``seeds`` than ``evaluation.episodes`` and no failure is a design
pruned after those episodes, ``roachevo/evolve/staged.py``);
``episodes`` (schema 3) holds every episode of it, enough to redraw any figure or recompute
any aggregate without simulating again. ``fronts`` (schema 4) holds, for a pareto run, the
non-dominated set of the search so far after each generation and its hypervolume
(``roachevo/evolve/front.py``). A schema-2 database (roachevo 0.1) has no ``episodes`` table: it
opens read-only (``show``, ``compare``, ``verify``), never for writing. A schema-3 one gains the
empty ``fronts`` table when it is opened for writing.

Every row carries ``checksum``: the SHA-256 (hex, first 32 digits) of the JSON list of its
stored values in column order; reading a row whose values no longer match (a hand edit, a
corrupted page that SQLite did not notice) raises :class:`StoreError` naming the file and row.

An objective column is NULL when the Python value is not finite (inf, NaN) or ``None``; NULL
reads back as ``math.inf``. JSON is written with sorted keys; non-finite metrics are written as the
``Infinity``/``NaN`` tokens Python's json reads back. Every sqlite3 error becomes a
:class:`StoreError` naming the file.
"""

from __future__ import annotations

import hashlib
import json
import math
import sqlite3
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager, suppress
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, TypeVar

from roachevo.store.manifest import StoreError

SCHEMA_VERSION = 4  # 2: per-row checksums; 3: the episodes table; 4: the fronts table
READABLE_VERSIONS = (2, 3, 4)
APPLICATION_ID = 0x52455631
_SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE evaluations (
    id INTEGER PRIMARY KEY, generation INT NOT NULL, iteration INT NOT NULL,
    candidate INT NOT NULL, role TEXT NOT NULL, design TEXT NOT NULL, genome TEXT,
    objective REAL, feasible INT NOT NULL, failure TEXT, metrics TEXT NOT NULL,
    seeds TEXT NOT NULL, wall_time REAL NOT NULL, checksum TEXT NOT NULL,
    UNIQUE (generation, iteration, candidate, role));
CREATE TABLE generations (
    generation INTEGER PRIMARY KEY, candidate_design TEXT NOT NULL, best_design TEXT NOT NULL,
    best_objective REAL, best_so_far REAL, standard_objective REAL,
    evaluations INT NOT NULL, failures INT NOT NULL, wall_time REAL NOT NULL,
    metrics TEXT NOT NULL, checksum TEXT NOT NULL);
CREATE TABLE episodes (
    generation INT NOT NULL, iteration INT NOT NULL, candidate INT NOT NULL,
    role TEXT NOT NULL, episode INT NOT NULL, seed INT NOT NULL, objective REAL,
    failure TEXT, metrics TEXT NOT NULL, conditions TEXT NOT NULL, checksum TEXT NOT NULL,
    PRIMARY KEY (generation, iteration, candidate, role, episode));
"""
_FRONTS = """
CREATE TABLE fronts (
    generation INTEGER PRIMARY KEY, metrics TEXT NOT NULL, reference TEXT NOT NULL,
    hypervolume REAL, members TEXT NOT NULL, checksum TEXT NOT NULL);
"""
_Row = TypeVar("_Row", "EvaluationRow", "GenerationRow", "EpisodeRow", "FrontRow")
_EVAL_ORDER = "generation, iteration, role, candidate"
_PROBLEMS = {
    5: "the database is locked by another process",
    6: "the database is locked by another connection",
    8: "the database is read-only here",
    10: "I/O error (failing disk or file removed?)",
    11: "the database is corrupted",
    13: "disk full; free some space, then `roachevo resume` continues the run",
    14: "cannot open the database file",
    26: "not a SQLite database (corrupted, or not a roachevo file)",
}


def unpruned(rows: Sequence[Any], episodes: int) -> list[Any]:
    """The evaluation rows that ran all ``episodes`` or failed: a staged search's pruned rows
    (``roachevo.evolve.staged``: unfailed, fewer seeds) hold a mean over a prefix of their
    episodes, which must not compete with complete ones for the best, validation or an atlas
    cell."""
    return [r for r in rows if r.failure is not None or len(r.seeds) >= episodes]


@dataclass(frozen=True)
class EvaluationRow:
    """One evaluated design; ``objective`` is ``math.inf`` for failed or infeasible ones."""

    generation: int
    iteration: int
    candidate: int
    role: str
    design: dict[str, Any]
    genome: tuple[float, ...] | None
    objective: float
    feasible: bool
    failure: str | None
    metrics: dict[str, float]
    seeds: tuple[int, ...]
    wall_time: float
    id: int | None = None

    def __post_init__(self) -> None:
        genome = None if self.genome is None else tuple(float(g) for g in self.genome)
        object.__setattr__(self, "genome", genome)
        object.__setattr__(self, "seeds", tuple(int(s) for s in self.seeds))


@dataclass(frozen=True)
class GenerationRow:
    """The summary of one generation; non-finite objectives are ``math.inf``."""

    generation: int
    candidate_design: dict[str, Any]
    best_design: dict[str, Any]
    best_objective: float
    best_so_far: float
    standard_objective: float
    evaluations: int
    failures: int
    wall_time: float
    metrics: dict[str, float]


@dataclass(frozen=True)
class EpisodeRow:
    """One episode of an evaluated design; ``objective`` is ``math.inf`` when it failed."""

    generation: int
    iteration: int
    candidate: int
    role: str
    episode: int
    seed: int
    objective: float
    failure: str | None
    metrics: dict[str, float]
    conditions: dict[str, float]


@dataclass(frozen=True)
class FrontRow:
    """The non-dominated search designs after ``generation`` and their hypervolume [-]."""

    generation: int
    metrics: tuple[str, ...]
    reference: tuple[float, ...]
    hypervolume: float
    members: list[dict[str, Any]]

    def __post_init__(self) -> None:
        object.__setattr__(self, "metrics", tuple(str(m) for m in self.metrics))
        object.__setattr__(self, "reference", tuple(float(r) for r in self.reference))


_JSON_COLUMNS = {
    "members",
    "reference",
    "design",
    "genome",
    "metrics",
    "seeds",
    "candidate_design",
    "best_design",
    "conditions",
}
_REAL_COLUMNS = {
    "objective",
    "best_objective",
    "best_so_far",
    "standard_objective",
    "hypervolume",
}


def _json(value: Any) -> str:
    return json.dumps(value, sort_keys=True, default=_plain)


def _plain(value: Any) -> Any:
    tolist = getattr(value, "tolist", None)  # numpy scalars and arrays
    if callable(tolist):
        return tolist()
    raise TypeError(f"cannot store a {type(value).__name__} as JSON")


def _encode(column: str, value: Any) -> Any:
    """Python value -> SQLite value of ``column``."""
    if column in _REAL_COLUMNS:
        return None if value is None or not math.isfinite(value) else float(value)
    if column in _JSON_COLUMNS:
        return None if value is None else _json(value)
    if column == "feasible":
        return int(bool(value))
    return value


def _decode(column: str, value: Any) -> Any:
    """SQLite value of ``column`` -> Python value."""
    if column in _REAL_COLUMNS:
        return math.inf if value is None else float(value)
    if column in _JSON_COLUMNS:
        return None if value is None else json.loads(value)
    if column == "feasible":
        return bool(value)
    return value


def _digest(values: Iterable[Any]) -> str:
    text = json.dumps(list(values), sort_keys=True, allow_nan=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:32]


def _params(
    row: EvaluationRow | GenerationRow | EpisodeRow | FrontRow, columns: list[str]
) -> list[Any]:
    values = [_encode(c, getattr(row, c)) for c in columns]
    return [*values, _digest(values)]


def _from_sql(cls: type[_Row], r: sqlite3.Row, columns: list[str], path: Path) -> _Row:
    is_eval = cls is EvaluationRow
    if _digest(r[c] for c in columns) != r["checksum"]:
        key = f"id {r['id']}" if is_eval else f"generation {r['generation']}"
        names = {EvaluationRow: "evaluations", GenerationRow: "generations", FrontRow: "fronts"}
        table = names.get(cls, "episodes")
        if cls is EpisodeRow:
            key += f", iteration {r['iteration']}, candidate {r['candidate']}, {r['role']}"
            key += f", episode {r['episode']}"
        raise StoreError(
            f"{path}: {table} row {key} does not match its checksum (edited by hand or "
            "corrupted); restore the run from a backup or start it again"
        )
    fields_ = {c: _decode(c, r[c]) for c in columns}
    if is_eval:
        fields_["id"] = r["id"]
    return cls(**fields_)


_EVAL_COLUMNS = [f.name for f in fields(EvaluationRow) if f.name != "id"]
_GEN_COLUMNS = [f.name for f in fields(GenerationRow)]
_EPISODE_COLUMNS = [f.name for f in fields(EpisodeRow)]
_EPISODE_ORDER = "generation, iteration, role, candidate, episode"
_FRONT_COLUMNS = [f.name for f in fields(FrontRow)]


def _insert(table: str, columns: list[str]) -> str:
    names = [*columns, "checksum"]
    return f"INSERT INTO {table} ({', '.join(names)}) VALUES ({', '.join('?' * len(names))})"


class Database:
    """A connection to ``run.sqlite``; use :meth:`create`, :meth:`open` or :func:`open_readonly`.

    Writers must hold the run lock. Methods raise :class:`StoreError`, never ``sqlite3.Error``.
    """

    def __init__(self, path: Path, conn: sqlite3.Connection, readonly: bool) -> None:
        self.path = path
        self.readonly = readonly
        self.schema_version = SCHEMA_VERSION
        self._conn = conn

    @classmethod
    def create(cls, path: str | Path) -> Database:
        """Create a new, empty database at ``path`` (which must not exist)."""
        path = Path(path)
        if path.exists():
            raise StoreError(f"{path}: already exists")
        db = cls._connect(path, "rwc", readonly=False)
        with db._guard("creating the schema"):
            db._conn.execute(f"PRAGMA application_id = {APPLICATION_ID}")
            db._conn.executescript(
                f"BEGIN; {_SCHEMA} {_FRONTS} INSERT INTO meta VALUES ('schema_version', "
                f"'{SCHEMA_VERSION}'); COMMIT;"
            )
        return db

    @classmethod
    def open(cls, path: str | Path) -> Database:
        """Open an existing database for writing (checks integrity and schema version)."""
        return cls._connect(Path(path), "rw", readonly=False)._checked()

    @classmethod
    def _connect(cls, path: Path, mode: str, readonly: bool) -> Database:
        if mode != "rwc" and not path.is_file():
            raise StoreError(f"{path}: no such file")
        uri = f"{path.resolve().as_uri()}?mode={mode}"
        try:
            conn = sqlite3.connect(uri, uri=True, timeout=30.0, isolation_level=None)
        except sqlite3.Error as exc:
            raise _problem(path, exc, "opening") from None
        conn.row_factory = sqlite3.Row
        db = cls(path, conn, readonly)
        with db._guard("opening"):
            if not readonly:
                conn.execute("PRAGMA journal_mode = WAL")
                conn.execute("PRAGMA synchronous = FULL")
        return db

    def _checked(self) -> Database:
        try:
            with self._guard("checking"):
                self._check()
        except StoreError:
            self.close()
            raise
        return self

    def _check(self) -> None:
        conn = self._conn
        status = conn.execute("PRAGMA quick_check").fetchone()[0]
        if status != "ok":
            raise StoreError(f"{self.path}: the database is corrupted ({status})")
        app = conn.execute("PRAGMA application_id").fetchone()[0]
        names = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if app != APPLICATION_ID or not {"meta", "evaluations", "generations"} <= names:
            raise StoreError(f"{self.path}: a SQLite database, but not a roachevo run database")
        row = conn.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
        version = int(row[0]) if row is not None and str(row[0]).isdigit() else None
        if version is None:
            raise StoreError(f"{self.path}: no schema_version in its meta table")
        if version > SCHEMA_VERSION:
            raise StoreError(
                f"{self.path}: schema_version {version} was written by a newer roachevo "
                f"(this one reads {SCHEMA_VERSION}); upgrade roachevo"
            )
        if version not in READABLE_VERSIONS:
            raise StoreError(
                f"{self.path}: schema_version {version} was written by an older development "
                f"version of roachevo (without row checksums); rerun the experiment"
            )
        if version == 3 and not self.readonly:
            conn.executescript(
                f"BEGIN; {_FRONTS} UPDATE meta SET value = '{SCHEMA_VERSION}' "
                "WHERE key = 'schema_version'; COMMIT;"
            )
            version = SCHEMA_VERSION
        if version < SCHEMA_VERSION and not self.readonly:
            raise StoreError(
                f"{self.path}: schema_version {version} was written by roachevo 0.1; it can be "
                "read (show, compare, verify) but not continued: start the run again"
            )
        self.schema_version = version

    @contextmanager
    def _guard(self, doing: str) -> Iterator[None]:
        try:
            yield
        except sqlite3.Error as exc:
            raise _problem(self.path, exc, doing) from None

    @contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        """``BEGIN IMMEDIATE`` ... ``COMMIT`` (rolled back on any error)."""
        with self._guard("writing"):
            self._conn.execute("BEGIN IMMEDIATE")
            try:
                yield self._conn
                self._conn.execute("COMMIT")
            except BaseException:
                self._rollback()
                raise

    def _rollback(self) -> None:
        with suppress(sqlite3.Error):  # the original error is the one worth reporting
            if self._conn.in_transaction:
                self._conn.execute("ROLLBACK")

    def add_evaluations(self, rows: Iterable[EvaluationRow]) -> None:
        """Insert evaluation rows in one transaction; a duplicate key stores none of them."""
        self._insert_all("evaluations", _EVAL_COLUMNS, rows, _evaluation_key)

    def add_episodes(self, rows: Iterable[EpisodeRow]) -> None:
        """Insert episode rows in one transaction; a duplicate key stores none of them."""
        self._insert_all("episodes", _EPISODE_COLUMNS, rows, _episode_key)

    def _insert_all(
        self,
        table: str,
        columns: list[str],
        rows: Iterable[EvaluationRow | EpisodeRow],
        key: Callable[[Any], str],
    ) -> None:
        sql = _insert(table, columns)
        with self.transaction() as conn:
            for row in rows:
                try:
                    conn.execute(sql, _params(row, columns))
                except sqlite3.IntegrityError:
                    raise StoreError(
                        f"{self.path}: {key(row)} is already stored; nothing of this batch "
                        "was written"
                    ) from None

    def episodes(self, generation: int | None = None, role: str | None = None) -> list[EpisodeRow]:
        """Episode rows, filtered, in evaluation order then episode order (none in schema 2)."""
        if self.schema_version < 3:
            return []
        where, params = _filters(generation, role)
        sql = f"SELECT * FROM episodes{where} ORDER BY {_EPISODE_ORDER}"
        rows = self._select(sql, params)
        return [_from_sql(EpisodeRow, r, _EPISODE_COLUMNS, self.path) for r in rows]

    def add_generation(self, row: GenerationRow) -> None:
        """Insert the summary of one generation."""
        with self.transaction() as conn:
            try:
                conn.execute(_insert("generations", _GEN_COLUMNS), _params(row, _GEN_COLUMNS))
            except sqlite3.IntegrityError:
                raise StoreError(
                    f"{self.path}: generation {row.generation} is already stored"
                ) from None

    def add_front(self, row: FrontRow) -> None:
        """Insert the front after one generation."""
        with self.transaction() as conn:
            try:
                conn.execute(_insert("fronts", _FRONT_COLUMNS), _params(row, _FRONT_COLUMNS))
            except sqlite3.IntegrityError:
                raise StoreError(
                    f"{self.path}: the front of generation {row.generation} is already stored"
                ) from None

    def fronts(self) -> list[FrontRow]:
        """Every stored front, by generation (none before schema 4, or for a weighted run)."""
        if self.schema_version < 4:
            return []
        rows = self._select("SELECT * FROM fronts ORDER BY 1")
        return [_from_sql(FrontRow, r, _FRONT_COLUMNS, self.path) for r in rows]

    def _select(self, sql: str, params: tuple[Any, ...] = ()) -> list[sqlite3.Row]:
        with self._guard("reading"):
            return self._conn.execute(sql, params).fetchall()

    def evaluations(
        self, generation: int | None = None, role: str | None = None
    ) -> list[EvaluationRow]:
        """Evaluation rows, filtered, ordered by generation, iteration, role, candidate."""
        where, params = _filters(generation, role)
        sql = f"SELECT * FROM evaluations{where} ORDER BY {_EVAL_ORDER}"
        rows = self._select(sql, params)
        return [_from_sql(EvaluationRow, r, _EVAL_COLUMNS, self.path) for r in rows]

    def count_evaluations(self, generation: int | None = None, role: str | None = None) -> int:
        """How many evaluation rows match."""
        where, params = _filters(generation, role)
        return int(self._select(f"SELECT COUNT(*) FROM evaluations{where}", params)[0][0])

    def generations(self) -> list[GenerationRow]:
        """Every generation row, in order."""
        rows = self._select("SELECT * FROM generations ORDER BY 1")
        return [_from_sql(GenerationRow, r, _GEN_COLUMNS, self.path) for r in rows]

    def last_generation(self) -> int | None:
        """The highest generation with a summary row, or ``None``."""
        value = self._select("SELECT MAX(generation) FROM generations")[0][0]
        return None if value is None else int(value)

    def delete_after(self, generation: int) -> int:
        """Remove evaluation and generation rows with generation > ``generation``; count them."""
        with self.transaction() as conn:
            a = conn.execute("DELETE FROM evaluations WHERE generation > ?", (generation,))
            b = conn.execute("DELETE FROM generations WHERE generation > ?", (generation,))
            c = conn.execute("DELETE FROM episodes WHERE generation > ?", (generation,))
            d = conn.execute("DELETE FROM fronts WHERE generation > ?", (generation,))
            return int(a.rowcount + b.rowcount + c.rowcount + d.rowcount)

    def dump_rows(self, exclude: Iterable[str] = ("id", "wall_time")) -> list[tuple[Any, ...]]:
        """Every row of both tables as ``(table, *stored values)``, canonically ordered."""
        skip = set(exclude)
        out: list[tuple[Any, ...]] = []
        tables = [
            ("evaluations", ["id", *_EVAL_COLUMNS], _EVAL_ORDER),
            ("generations", _GEN_COLUMNS, "generation"),
        ]
        if self.schema_version >= 3:
            tables.append(("episodes", _EPISODE_COLUMNS, _EPISODE_ORDER))
        if self.schema_version >= 4:
            tables.append(("fronts", _FRONT_COLUMNS, "generation"))
        for table, columns, order in tables:
            names = ", ".join(c for c in columns if c not in skip)
            rows = self._select(f"SELECT {names} FROM {table} ORDER BY {order}")
            out.extend((table, *r) for r in rows)
        return out

    def close(self) -> None:
        """Close the connection."""
        self._conn.close()

    def __enter__(self) -> Database:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


def open_readonly(path: str | Path) -> Database:
    """Open for reading only (``mode=ro``): safe while another process writes."""
    return Database._connect(Path(path), "ro", readonly=True)._checked()


def _evaluation_key(row: EvaluationRow) -> str:
    return (
        f"evaluation (generation {row.generation}, iteration {row.iteration}, candidate "
        f"{row.candidate}, role {row.role!r})"
    )


def _episode_key(row: EpisodeRow) -> str:
    return (
        f"episode {row.episode} of (generation {row.generation}, iteration {row.iteration}, "
        f"candidate {row.candidate}, role {row.role!r})"
    )


def _filters(generation: int | None, role: str | None) -> tuple[str, tuple[Any, ...]]:
    pairs = [(c, v) for c, v in (("generation", generation), ("role", role)) if v is not None]
    where = " AND ".join(f"{c} = ?" for c, _ in pairs)
    return (f" WHERE {where}" if pairs else ""), tuple(v for _, v in pairs)


def _problem(path: Path, exc: sqlite3.Error, doing: str) -> StoreError:
    code = getattr(exc, "sqlite_errorcode", None)
    problem = _PROBLEMS.get(code & 0xFF) if isinstance(code, int) else None
    return StoreError(f"{path}: {problem or str(exc)} (while {doing})")
