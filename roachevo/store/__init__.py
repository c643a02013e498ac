"""The run store: run directories, the SQLite evaluation store, atomic checkpoints, the lock.

Everything a user can get wrong here raises :class:`StoreError` with one line naming the file.
Importing this package does not import torch (checkpoints import it when used).
"""

from roachevo.store.database import (
    Database,
    EpisodeRow,
    EvaluationRow,
    FrontRow,
    GenerationRow,
    open_readonly,
    unpruned,
)
from roachevo.store.lock import RunLock
from roachevo.store.manifest import STATUSES, StoreError
from roachevo.store.rundir import RunDir, is_run_dir

__all__ = [
    "STATUSES",
    "Database",
    "EpisodeRow",
    "EvaluationRow",
    "FrontRow",
    "GenerationRow",
    "RunDir",
    "RunLock",
    "StoreError",
    "is_run_dir",
    "open_readonly",
    "unpruned",
]
