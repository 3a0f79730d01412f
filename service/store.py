"""Persistence of stream definitions in SQLite (stdlib ``sqlite3``, no server needed).

One row per stream: its id and its :class:`~service.model.StreamSpec` as JSON, so that a
new field does not need a migration. Calls are short and serialised by a lock; the API
calls them from a thread (``asyncio.to_thread``) because a commit waits for the disk.
"""

from __future__ import annotations

import json
import sqlite3
import threading
from dataclasses import asdict
from pathlib import Path
from urllib.parse import quote

from .model import StreamSpec


class StoreError(RuntimeError):
    pass


class Store:
    """The stream store. An existing store that cannot be opened for writing (a read-only
    file system) is opened read-only: its streams are restored and run, and every write
    raises :class:`StoreError` saying so (the API answers 503, ``/readyz`` shows it)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.write_error = ""  # why the last write failed; empty once one succeeds
        self.read_only = False
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            self._db = sqlite3.connect(str(path), check_same_thread=False, timeout=5.0)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute(
                "CREATE TABLE IF NOT EXISTS streams ("
                " id TEXT PRIMARY KEY, spec TEXT NOT NULL, created_at REAL NOT NULL)"
            )
            self._db.commit()
        except (OSError, sqlite3.Error) as e:
            self._db = self._open_read_only(e)
            self.read_only = True
            self.write_error = (
                f"the stream store {path} (FLOWSENTRY_DB) is read-only: it could not be "
                f"opened for writing ({e})"
            )
        self._lock = threading.Lock()

    def _open_read_only(self, why: Exception) -> sqlite3.Connection:
        # immutable: nothing can change a file on a read-only file system, and a WAL
        # database cannot otherwise be read without creating its -shm file.
        uri = f"file:{quote(str(self.path))}?immutable=1"
        try:
            if not self.path.is_file():
                raise FileNotFoundError(self.path)
            db = sqlite3.connect(uri, uri=True, check_same_thread=False)
            db.execute("SELECT 1 FROM streams LIMIT 1").fetchall()
        except (OSError, sqlite3.Error):
            raise StoreError(
                f"cannot open the stream store {self.path} (FLOWSENTRY_DB): {why}"
            ) from why
        return db

    def list(self) -> list[StreamSpec]:
        with self._lock:
            rows = self._db.execute("SELECT spec FROM streams ORDER BY created_at, id").fetchall()
        known = set(StreamSpec.__dataclass_fields__)
        out = []
        for (text,) in rows:
            d = json.loads(text)
            out.append(StreamSpec(**{k: v for k, v in d.items() if k in known}))
        return out

    def put(self, spec: StreamSpec) -> None:
        """Insert or replace; raises StoreError when it cannot be written (the transaction
        is rolled back: what was stored stays as it was)."""
        self._write(
            "INSERT OR REPLACE INTO streams (id, spec, created_at) VALUES (?, ?, ?)",
            (spec.id, json.dumps(asdict(spec)), spec.created_at),
        )

    def delete(self, stream_id: str) -> None:
        self._write("DELETE FROM streams WHERE id = ?", (stream_id,))

    def _write(self, sql: str, args: tuple[object, ...]) -> None:
        if self.read_only:
            raise StoreError(self.write_error)
        try:
            with self._lock, self._db:
                self._db.execute(sql, args)
        except sqlite3.Error as e:
            self.write_error = (
                f"the stream store {self.path} (FLOWSENTRY_DB) cannot be written: {e}"
            )
            raise StoreError(self.write_error) from e
        self.write_error = ""

    def ping(self) -> bool:
        try:
            with self._lock:
                self._db.execute("SELECT 1").fetchone()
            return True
        except sqlite3.Error:
            return False

    def close(self) -> None:
        with self._lock:
            self._db.close()
