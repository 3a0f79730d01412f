"""Persistence in SQLite (stdlib ``sqlite3``, no server needed): stream definitions and
object events.

One row per stream: its id and its :class:`~service.model.StreamSpec` as JSON, so that a
new field does not need a migration. One row per event (:class:`~service.model.Event`):
the columns it is searched by, and the rest as JSON. Calls are short and serialised by a
lock; the API calls them from a thread (``asyncio.to_thread``) because a commit waits for
the disk.
"""

from __future__ import annotations

import builtins
import json
import sqlite3
import threading
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any
from urllib.parse import quote

from .model import Event, StreamSpec

_EVENTS_TABLE = (
    "CREATE TABLE IF NOT EXISTS events ("
    " id TEXT PRIMARY KEY, stream_id TEXT NOT NULL, start_time REAL NOT NULL,"
    " end_time REAL, last_seen REAL NOT NULL, kind TEXT NOT NULL, zones TEXT NOT NULL,"
    " has_snapshot INTEGER NOT NULL DEFAULT 0, data TEXT NOT NULL)"
)
_EVENTS_INDEX = "CREATE INDEX IF NOT EXISTS events_by_start ON events (start_time, id)"


@dataclass(frozen=True)
class EventQuery:
    """``GET /v1/events``'s filters; None: any. An event matches ``since``/``until`` when it
    was tracked at some time in between; ``zone``: it entered that zone; ``kind``: its
    latest lifecycle message. ``after``: the page's cursor, ``(start_time, id)`` of the last
    event of the page before (events come newest first)."""

    stream: str | None = None
    zone: str | None = None
    since: float | None = None
    until: float | None = None
    kind: str | None = None
    limit: int = 100
    after: tuple[float, str] | None = None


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
            self._db.execute(_EVENTS_TABLE)
            self._db.execute(_EVENTS_INDEX)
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
            [(spec.id, json.dumps(asdict(spec)), spec.created_at)],
        )

    def delete(self, stream_id: str) -> None:
        self._write("DELETE FROM streams WHERE id = ?", [(stream_id,)])

    # --- events --------------------------------------------------------------------

    def put_events(self, events: Iterable[Event]) -> None:
        """Insert or update, in one transaction; StoreError when it cannot be written."""
        rows = [
            (
                e.id,
                e.stream_id,
                e.start_time,
                e.end_time,
                e.last_seen,
                e.kind,
                json.dumps(e.entered_zones),
                json.dumps({k: v for k, v in asdict(e).items() if k != "has_snapshot"}),
            )
            for e in events
        ]
        self._write(
            "INSERT INTO events (id, stream_id, start_time, end_time, last_seen, kind, zones,"
            " data) VALUES (?, ?, ?, ?, ?, ?, ?, ?) ON CONFLICT(id) DO UPDATE SET"
            " end_time = excluded.end_time, last_seen = excluded.last_seen,"
            " kind = excluded.kind, zones = excluded.zones, data = excluded.data",
            rows,
        )

    def mark_snapshots(self, event_ids: Iterable[str]) -> None:
        self._write("UPDATE events SET has_snapshot = 1 WHERE id = ?", [(i,) for i in event_ids])

    def end_dangling(self, stream_id: str | None = None) -> None:
        """End the events left open by a stream that stopped without ending them (deleted,
        or the service killed): at the time each was last seen."""
        where = "end_time IS NULL" + ("" if stream_id is None else " AND stream_id = ?")
        self._write(
            f"UPDATE events SET end_time = last_seen, kind = 'end' WHERE {where}",
            [() if stream_id is None else (stream_id,)],
        )

    def prune_events(self, max_count: int, oldest: float) -> builtins.list[str]:
        """Delete the events over ``max_count`` (the oldest first) and those that ended (or
        were last seen) before ``oldest``; their ids, for their snapshots."""
        sql = (
            "DELETE FROM events WHERE COALESCE(end_time, last_seen) < ? OR id IN"
            " (SELECT id FROM events ORDER BY start_time DESC, id DESC LIMIT -1 OFFSET ?)"
            " RETURNING id"
        )
        if self.read_only:
            raise StoreError(self.write_error)
        try:
            with self._lock, self._db:
                return [r[0] for r in self._db.execute(sql, (oldest, max_count)).fetchall()]
        except sqlite3.Error as e:
            raise StoreError(f"events not pruned: {e}") from e

    def events(self, q: EventQuery) -> tuple[builtins.list[Event], tuple[float, str] | None]:
        """The matching events, newest first, and the cursor of the next page (None: last)."""
        where: builtins.list[str] = ["1"]
        args: builtins.list[Any] = []
        for clause, value in (
            ("stream_id = ?", q.stream),
            ("EXISTS (SELECT 1 FROM json_each(events.zones) WHERE value = ?)", q.zone),
            ("COALESCE(end_time, last_seen) >= ?", q.since),
            ("start_time <= ?", q.until),
            ("kind = ?", q.kind),
        ):
            if value is not None:
                where.append(clause)
                args.append(value)
        if q.after is not None:
            where.append("(start_time, id) < (?, ?)")
            args += list(q.after)
        sql = (
            "SELECT data, end_time, kind, has_snapshot, start_time, id FROM events"
            f" WHERE {' AND '.join(where)} ORDER BY start_time DESC, id DESC LIMIT ?"
        )
        rows = self._read(sql, (*args, q.limit + 1))
        page = [_event(r) for r in rows[: q.limit]]
        more = len(rows) > q.limit
        return page, ((page[-1].start_time, page[-1].id) if more else None)

    def event(self, event_id: str) -> Event | None:
        rows = self._read(
            "SELECT data, end_time, kind, has_snapshot FROM events WHERE id = ?", (event_id,)
        )
        return _event(rows[0]) if rows else None

    def _read(self, sql: str, args: tuple[Any, ...]) -> builtins.list[Any]:
        try:
            with self._lock:
                return self._db.execute(sql, args).fetchall()
        except sqlite3.Error as e:
            raise StoreError(f"the event store {self.path} cannot be read: {e}") from e

    # --- internals -------------------------------------------------------------------

    def _write(self, sql: str, rows: Sequence[tuple[object, ...]]) -> None:
        """One statement for each of ``rows``, in one transaction."""
        if self.read_only:
            raise StoreError(self.write_error)
        try:
            with self._lock, self._db:
                self._db.executemany(sql, rows)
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


def _event(row: tuple[Any, ...]) -> Event:
    """A stored event: its JSON with the columns that change after it was written (an event
    ended by :meth:`Store.end_dangling` is in no zone any more)."""
    data, end_time, kind, has_snapshot = row[:4]
    known = set(Event.__dataclass_fields__)
    d = {k: v for k, v in json.loads(data).items() if k in known}
    if end_time is not None:
        d.update(current_zones=[], loitering=[])
    return Event(**{**d, "end_time": end_time, "kind": kind, "has_snapshot": bool(has_snapshot)})
