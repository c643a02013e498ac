"""A run directory ``RUNS_DIR/NAME/`` and the files in it.

    spec.yaml            the canonical resolved spec (``LoadedSpec.canonical_yaml()``), written once
    manifest.json        name, spec hash, status, versions, progress (see ``manifest.py``)
    run.sqlite           evaluations, their episodes and generation summaries (``database.py``)
    validation.json      held-out validation of the best designs (``validation.py``), once done
    atlas.json           the design atlas and its elites' validation (``atlas_validation.py``)
    checkpoint.pt        the loop's latest state, self-verifying (see ``checkpoint.py``)
    checkpoint.prev.pt   the one before it, the fallback when the latest is damaged
    .lock                the writer's flock (see ``lock.py``)

A directory is a run when it holds ``manifest.json``, ``spec.yaml`` and ``run.sqlite``.
:meth:`RunDir.create` builds the three in a hidden sibling ``.NAME.creating-PID`` and renames
it onto ``NAME`` in one step, so a kill during creation never leaves a half-made run under the
real name (only a hidden leftover, safe to delete). Writers hold :meth:`RunDir.lock`.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shlex
import shutil
from pathlib import Path
from typing import Any

from roachevo.spec.errors import SpecError
from roachevo.spec.loader import LoadedSpec, legacy_spec_hash, load_text
from roachevo.store import checkpoint
from roachevo.store.database import Database, open_readonly
from roachevo.store.lock import RunLock
from roachevo.store.manifest import (
    FIELDS,
    VERSIONED,
    StoreError,
    atomic_write,
    fsync_dir,
    new_manifest,
    os_problem,
    read_manifest,
    result_versions,
    utc_now,
    write_fsync,
    write_manifest,
)

SPEC = "spec.yaml"
VALIDATION = "validation.json"
ATLAS = "atlas.json"
MANIFEST = "manifest.json"
DATABASE = "run.sqlite"
CHECKPOINT = "checkpoint.pt"
PREVIOUS = "checkpoint.prev.pt"
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
PRE_RESTART_OVERRIDE = "evolution.restart=per_generation"
_READ_ONLY = ("format_version", "name", "spec_hash", "created", "versions", *VERSIONED)


def is_run_dir(path: str | Path) -> bool:
    """Whether ``path`` is a real (not symlinked) directory holding the files of a run."""
    p = Path(path)
    return (
        p.is_dir()
        and not p.is_symlink()
        and all((p / name).is_file() for name in (MANIFEST, SPEC, DATABASE))
    )


def check_name(name: str) -> None:
    """Refuse run names that are not one plain path component (letters, digits, ``._-``)."""
    if not _NAME.fullmatch(name) or name in (".", ".."):
        raise StoreError(
            f"run name {name!r} is not allowed: use letters, digits, '.', '_' and '-', "
            "starting with a letter or digit (no '/', '..' or absolute paths)"
        )


class RunDir:
    """An existing run directory; get one with :meth:`create` or :meth:`open`."""

    def __init__(self, path: Path, manifest: dict[str, Any]) -> None:
        self.path = path
        self._spec_hash = str(manifest["spec_hash"])
        self.name = str(manifest["name"])

    @classmethod
    def create(
        cls,
        runs_dir: str | Path,
        name: str,
        loaded_spec: LoadedSpec,
        generations_planned: int,
        command: list[str],
    ) -> RunDir:
        """Create ``runs_dir/name`` with its spec, empty database and manifest (status running)."""
        check_name(name)
        runs = Path(runs_dir)
        target = runs / name
        _refuse_existing(target, name)
        try:
            runs.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise os_problem(runs, exc, "creating the runs directory") from None
        if target.resolve().parent != runs.resolve():
            raise StoreError(f"{target}: resolves outside {runs}; choose another name")
        staging = runs / f".{name}.creating-{os.getpid()}"
        try:
            _populate(staging, name, loaded_spec, generations_planned, command)
            os.rename(staging, target)
            fsync_dir(runs)
        except OSError as exc:
            shutil.rmtree(staging, ignore_errors=True)
            if target.exists():
                _refuse_existing(target, name)
            raise os_problem(target, exc, "creating the run directory") from None
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
        return cls.open(target)

    @classmethod
    def open(cls, path: str | Path) -> RunDir:
        """Open an existing run directory; a clear :class:`StoreError` when it is not one."""
        p = Path(path)
        if p.is_symlink():
            raise StoreError(f"{p} is a symbolic link; open the run directory it points to")
        if not p.exists():
            raise StoreError(f"{p}: no such run directory")
        if not p.is_dir():
            raise StoreError(f"{p} is a file, not a run directory")
        for filename in (MANIFEST, SPEC, DATABASE):
            if not (p / filename).is_file():
                raise StoreError(f"{p} is not a roachevo run directory (no {filename})")
        return cls(p, read_manifest(p / MANIFEST))

    is_run_dir = staticmethod(is_run_dir)

    @property
    def spec_path(self) -> Path:
        return self.path / SPEC

    @property
    def manifest_path(self) -> Path:
        return self.path / MANIFEST

    @property
    def database_path(self) -> Path:
        return self.path / DATABASE

    @property
    def checkpoint_path(self) -> Path:
        return self.path / CHECKPOINT

    @property
    def prev_checkpoint_path(self) -> Path:
        return self.path / PREVIOUS

    @property
    def spec_hash(self) -> str:
        """The spec hash recorded in the manifest at creation."""
        return self._spec_hash

    def spec_text(self) -> str:
        """The text of ``spec.yaml``."""
        try:
            return self.spec_path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise StoreError(f"{self.spec_path}: cannot read: {exc}") from None

    def loaded_spec(self) -> LoadedSpec:
        """Validate ``spec.yaml``; its hash must be the manifest's."""
        try:
            loaded = load_text(self.spec_text(), str(self.spec_path))
        except SpecError as exc:
            first = exc.problems[0] if exc.problems else "invalid"
            raise StoreError(f"{self.spec_path}: no longer a valid spec ({first})") from None
        legacy = self.versions()["metrics_version"] == 1
        if loaded.hash != self.spec_hash and "restart" not in self.spec_text():
            # made before evolution.restart existed: every generation restarted then
            loaded = load_text(
                self.spec_text(), str(self.spec_path), overrides=[PRE_RESTART_OVERRIDE]
            )
        if loaded.hash != self.spec_hash and not (
            legacy and legacy_spec_hash(loaded.spec) == self.spec_hash
        ):
            raise StoreError(
                f"{self.spec_path}: its hash differs from the one in {MANIFEST}; the file was "
                "edited, or this roachevo resolves specs differently from the one that "
                "created the run (see versions in the manifest)"
            )
        return loaded

    def manifest(self) -> dict[str, Any]:
        """A fresh read of ``manifest.json``."""
        return read_manifest(self.manifest_path)

    def versions(self) -> dict[str, int]:
        """``{"metrics_version", "seed_scheme"}`` the run was made with (1 and 1 before 0.2)."""
        return result_versions(self.manifest())

    def check_continuable(self) -> None:
        """Refuse to continue a run whose metrics or seeds this roachevo computes otherwise."""
        made = self.versions()
        here = result_versions(None)
        if made != here:
            raise StoreError(
                f"{self.path}: made with metrics_version {made['metrics_version']} and "
                f"seed_scheme {made['seed_scheme']}; this roachevo computes metrics_version "
                f"{here['metrics_version']} and seed_scheme {here['seed_scheme']} and never "
                "continues a run with other numbers: start it again with `roachevo run`, or "
                f"re-score its designs with `roachevo verify {self.path}`"
            )

    def update_manifest(self, **fields: Any) -> dict[str, Any]:
        """Change some fields (``updated`` is set to now); written atomically; returns it all."""
        unknown = sorted(set(fields) - set(FIELDS))
        fixed = sorted(set(fields) & set(_READ_ONLY))
        if unknown or fixed:
            raise ValueError(f"cannot update manifest field(s) {', '.join(unknown + fixed)}")
        data = self.manifest()
        data.update(fields, updated=utc_now())
        write_manifest(self.manifest_path, data)
        return data

    def database(self, *, readonly: bool = False) -> Database:
        """The run's database, for writing (hold the lock) or read-only (any process)."""
        if readonly:
            return open_readonly(self.database_path)
        return Database.open(self.database_path)

    def lock(self) -> RunLock:
        """The run's lock, to be used as ``with run.lock(): ...``."""
        return RunLock(self.path)

    @property
    def validation_path(self) -> Path:
        return self.path / VALIDATION

    def save_validation(self, result: dict[str, Any]) -> None:
        """Write ``validation.json`` atomically, with the SHA-256 of its content inside."""
        self._save_json(self.validation_path, result, "writing the validation")

    def load_validation(self) -> dict[str, Any] | None:
        """The run's validation, or ``None`` when it has none; a damaged file is an error."""
        return self._load_json(self.validation_path)

    @property
    def atlas_path(self) -> Path:
        return self.path / ATLAS

    def save_atlas(self, atlas: dict[str, Any]) -> None:
        """Write ``atlas.json`` atomically, with the SHA-256 of its content inside."""
        self._save_json(self.atlas_path, atlas, "writing the atlas")

    def load_atlas(self) -> dict[str, Any] | None:
        """The run's atlas, or ``None`` when it has none; a damaged file is an error."""
        return self._load_json(self.atlas_path)

    @staticmethod
    def _save_json(path: Path, result: dict[str, Any], what: str) -> None:
        body = {k: v for k, v in result.items() if k != "checksum"}
        data = {**body, "checksum": _json_digest(body)}
        text = json.dumps(data, indent=1, sort_keys=True, allow_nan=False) + "\n"
        atomic_write(path, text.encode("utf-8"), what=what)

    def _load_json(self, path: Path) -> dict[str, Any] | None:
        if not path.is_file():
            return None
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise StoreError(f"{path}: cannot read: {exc}") from None
        if not isinstance(data, dict) or data.get("checksum") != _json_digest(
            {k: v for k, v in data.items() if k != "checksum"}
        ):
            raise StoreError(
                f"{path}: does not match its checksum (edited by hand or corrupted); "
                f"redo it with `roachevo verify {self.path}`"
            )
        return data

    def save_checkpoint(self, generation: int, state: Any) -> None:
        """Atomically save the loop's state after ``generation`` (see ``checkpoint.py``)."""
        checkpoint.save_checkpoint(
            self.checkpoint_path,
            self.prev_checkpoint_path,
            spec_hash=self.spec_hash,
            generation=generation,
            state=state,
        )

    def load_checkpoint(self) -> tuple[int, Any, str | None] | None:
        """``(generation, state, warning)`` or ``None`` when no checkpoint was saved yet."""
        return checkpoint.load_checkpoint(
            self.checkpoint_path, self.prev_checkpoint_path, self.spec_hash
        )

    def __repr__(self) -> str:
        return f"RunDir({str(self.path)!r})"


def _json_digest(data: dict[str, Any]) -> str:
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _refuse_existing(target: Path, name: str) -> None:
    if target.is_symlink():
        raise StoreError(f"{target} is a symbolic link; a run directory must be a real one")
    if is_run_dir(target):
        raise StoreError(
            f"{target} already holds a run; `roachevo resume {shlex.quote(str(target))}` "
            "continues it, or choose another name"
        )
    if target.exists() and (not target.is_dir() or any(target.iterdir())):
        raise StoreError(f"{target} already exists and is not a run directory; choose another name")


def _populate(
    staging: Path, name: str, loaded: LoadedSpec, generations_planned: int, command: list[str]
) -> None:
    """Write spec, database and manifest (last) into a fresh staging directory."""
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir()
    write_fsync(staging / SPEC, loaded.canonical_yaml().encode("utf-8"))
    Database.create(staging / DATABASE).close()
    manifest = new_manifest(name, loaded.hash, generations_planned, command)
    write_manifest(staging / MANIFEST, manifest)
    fsync_dir(staging)
