"""Persistence of stream definitions in SQLite (stdlib ``sqlite3``, no server needed).

One row per stream: its id and its :class:`~service.worker.StreamSpec` as JSON, so that a
new field does not need a migration. Calls are short and serialised by a lock; the API
calls them from a thread (``asyncio.to_thread``) because a commit waits for the disk.
"""

from __future__ import annotations

import json
import sqlite3
import threading
from dataclasses import asdict
from pathlib import Path

from .worker import StreamSpec


class StoreError(RuntimeError):
    pass


class Store:
    def __init__(self, path: Path) -> None:
        self.path = path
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
            raise StoreError(f"cannot open the stream store {path} (FLOWSENTRY_DB): {e}") from e
        self._lock = threading.Lock()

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
        with self._lock, self._db:
            self._db.execute(
                "INSERT OR REPLACE INTO streams (id, spec, created_at) VALUES (?, ?, ?)",
                (spec.id, json.dumps(asdict(spec)), spec.created_at),
            )

    def delete(self, stream_id: str) -> None:
        with self._lock, self._db:
            self._db.execute("DELETE FROM streams WHERE id = ?", (stream_id,))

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
