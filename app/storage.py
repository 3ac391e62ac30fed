"""SQLite persistence of demonstrations and plans.

Durability: the database runs in WAL mode with ``synchronous=FULL``, and every write commits
before the method returns, so anything acknowledged to a client survives the process being
killed right after (the WAL is fsynced at each commit).

Concurrency: one connection per thread (WAL lets readers proceed while one writer commits);
SQLite serialises the writers, ``busy_timeout`` makes them wait instead of failing.

Schema versions are tracked in ``PRAGMA user_version``; :data:`MIGRATIONS` are applied in
order on open. Deleting a demonstration that still has plans is refused by a foreign key
(``ON DELETE RESTRICT``); :meth:`Storage.delete_demonstration` can cascade explicitly.

All SQL of the program is in this module. Constraint violations leave it as the service's
errors (:class:`~app.errors.Conflict`, :class:`~app.errors.NotFound`), never as
``sqlite3.IntegrityError``.
"""

from __future__ import annotations

import sqlite3
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from app.errors import Conflict, NotFound, StorageError

__all__ = [
    "MIGRATIONS",
    "DemonstrationRow",
    "PlanRow",
    "Storage",
    "read_demonstration_texts",
    "utc_now",
]

MIGRATIONS: tuple[str, ...] = (
    # 1: demonstrations and plans
    """
    CREATE TABLE demonstrations (
        id INTEGER PRIMARY KEY AUTOINCREMENT,
        name TEXT NOT NULL UNIQUE,
        created_at TEXT NOT NULL,
        builtin INTEGER NOT NULL DEFAULT 0 CHECK (builtin IN (0, 1)),
        joint_angles TEXT NOT NULL,
        object_poses TEXT NOT NULL,
        task_json TEXT
    );
    CREATE TABLE plans (
        id INTEGER PRIMARY KEY AUTOINCREMENT,
        demonstration_id INTEGER NOT NULL
            REFERENCES demonstrations(id) ON DELETE RESTRICT,
        method TEXT NOT NULL,
        request_json TEXT NOT NULL,
        report_json TEXT NOT NULL,
        result_json TEXT NOT NULL,
        created_at TEXT NOT NULL
    );
    CREATE INDEX plans_by_demonstration ON plans(demonstration_id);
    """,
    # 2: where a plan came from (the REST API, or the 3D scene's Save button)
    """
    ALTER TABLE plans ADD COLUMN source TEXT NOT NULL DEFAULT 'api'
        CHECK (source IN ('api', 'scene'));
    """,
)


def utc_now() -> str:
    """Current time as ISO 8601 UTC with milliseconds (sortable text)."""
    return datetime.now(UTC).isoformat(timespec="milliseconds")


@dataclass(frozen=True)
class DemonstrationRow:
    """A stored demonstration; the three texts are ``None`` when not requested."""

    id: int
    name: str
    created_at: str
    builtin: bool
    joint_angles: str | None = None
    object_poses: str | None = None
    task_json: str | None = None


@dataclass(frozen=True)
class PlanRow:
    """A stored plan; ``result_json`` is ``None`` when not requested; ``source`` is
    ``"api"`` or ``"scene"``."""

    id: int
    demonstration_id: int
    method: str
    request_json: str
    report_json: str
    created_at: str
    result_json: str | None = None
    source: str = "api"


class Storage:
    """The SQLite database at ``db_path`` (its folder is created if needed).

    Thread-safe: each thread gets its own connection.
    """

    def __init__(self, db_path: Path) -> None:
        self.db_path = Path(db_path)
        self.db_path.parent.mkdir(parents=True, exist_ok=True)
        self._local = threading.local()
        self._connections: list[sqlite3.Connection] = []
        self._lock = threading.Lock()
        self._closed = False
        self._migrate()

    # ------------------------------------------------------------------ connections

    def _connect(self) -> sqlite3.Connection:
        conn: sqlite3.Connection | None = getattr(self._local, "conn", None)
        if conn is not None:
            return conn
        if self._closed:
            raise StorageError("storage is closed")
        # isolation_level=None: we issue BEGIN/COMMIT ourselves.
        conn = sqlite3.connect(
            self.db_path, timeout=30.0, isolation_level=None, check_same_thread=False
        )
        conn.row_factory = sqlite3.Row
        conn.execute("PRAGMA journal_mode=WAL")
        conn.execute("PRAGMA synchronous=FULL")
        conn.execute("PRAGMA foreign_keys=ON")
        conn.execute("PRAGMA busy_timeout=30000")
        self._local.conn = conn
        with self._lock:
            self._connections.append(conn)
        return conn

    @contextmanager
    def _write(self) -> Iterator[sqlite3.Connection]:
        """A write transaction; committed (durably) when the block exits without error."""
        conn = self._connect()
        conn.execute("BEGIN IMMEDIATE")
        try:
            yield conn
        except BaseException:
            conn.execute("ROLLBACK")
            raise
        conn.execute("COMMIT")

    def close(self) -> None:
        """Close every connection (call once, at shutdown)."""
        with self._lock:
            self._closed = True
            for conn in self._connections:
                conn.close()
            self._connections.clear()
        self._local = threading.local()

    def _migrate(self) -> None:
        conn = self._connect()
        version = int(conn.execute("PRAGMA user_version").fetchone()[0])
        if version > len(MIGRATIONS):
            raise StorageError(
                f"{self.db_path}: database schema version {version} is newer than this "
                f"program's ({len(MIGRATIONS)}); upgrade motion-transfer"
            )
        for number in range(version, len(MIGRATIONS)):
            # executescript commits first; wrap each step so a failure leaves no half schema.
            conn.executescript(
                f"BEGIN IMMEDIATE;\n{MIGRATIONS[number]}\nPRAGMA user_version = {number + 1};\n"
                "COMMIT;"
            )

    @property
    def schema_version(self) -> int:
        return int(self._connect().execute("PRAGMA user_version").fetchone()[0])

    # ------------------------------------------------------------------ demonstrations

    _DEMO_META = "id, name, created_at, builtin"
    _DEMO_ALL = "id, name, created_at, builtin, joint_angles, object_poses, task_json"

    @staticmethod
    def _demo(row: sqlite3.Row) -> DemonstrationRow:
        keys = row.keys()
        return DemonstrationRow(
            id=int(row["id"]),
            name=str(row["name"]),
            created_at=str(row["created_at"]),
            builtin=bool(row["builtin"]),
            joint_angles=row["joint_angles"] if "joint_angles" in keys else None,
            object_poses=row["object_poses"] if "object_poses" in keys else None,
            task_json=row["task_json"] if "task_json" in keys else None,
        )

    def insert_demonstration(
        self,
        name: str,
        joint_angles: str,
        object_poses: str,
        task_json: str | None,
        builtin: bool = False,
    ) -> DemonstrationRow:
        """Store a demonstration.

        Raises:
            Conflict: The name is taken.
        """
        created = utc_now()
        try:
            with self._write() as conn:
                cur = conn.execute(
                    "INSERT INTO demonstrations "
                    "(name, created_at, builtin, joint_angles, object_poses, task_json) "
                    "VALUES (?, ?, ?, ?, ?, ?)",
                    (name, created, int(builtin), joint_angles, object_poses, task_json),
                )
                demo_id = int(cur.lastrowid or 0)
        except sqlite3.IntegrityError:
            raise Conflict(f"a demonstration called {name!r} already exists") from None
        return DemonstrationRow(
            demo_id, name, created, builtin, joint_angles, object_poses, task_json
        )

    def update_demonstration_texts(
        self, demo_id: int, joint_angles: str, object_poses: str, task_json: str | None
    ) -> None:
        with self._write() as conn:
            conn.execute(
                "UPDATE demonstrations SET joint_angles = ?, object_poses = ?, task_json = ? "
                "WHERE id = ?",
                (joint_angles, object_poses, task_json, demo_id),
            )

    def list_demonstrations(self) -> list[DemonstrationRow]:
        """All demonstrations (without their texts), oldest first."""
        rows = self._connect().execute(f"SELECT {self._DEMO_META} FROM demonstrations ORDER BY id")
        return [self._demo(r) for r in rows]

    def get_demonstration(self, demo_id: int, texts: bool = True) -> DemonstrationRow | None:
        cols = self._DEMO_ALL if texts else self._DEMO_META
        row = (
            self._connect()
            .execute(f"SELECT {cols} FROM demonstrations WHERE id = ?", (demo_id,))
            .fetchone()
        )
        return None if row is None else self._demo(row)

    def find_demonstration(self, name: str, texts: bool = True) -> DemonstrationRow | None:
        cols = self._DEMO_ALL if texts else self._DEMO_META
        row = (
            self._connect()
            .execute(f"SELECT {cols} FROM demonstrations WHERE name = ?", (name,))
            .fetchone()
        )
        return None if row is None else self._demo(row)

    def delete_demonstration(self, demo_id: int, cascade: bool = False) -> bool:
        """Delete a demonstration (and with ``cascade`` its plans); ``False`` if absent.

        Raises:
            Conflict: It still has plans and ``cascade`` is false.
        """
        try:
            with self._write() as conn:
                if cascade:
                    conn.execute("DELETE FROM plans WHERE demonstration_id = ?", (demo_id,))
                cur = conn.execute("DELETE FROM demonstrations WHERE id = ?", (demo_id,))
                return cur.rowcount > 0
        except sqlite3.IntegrityError:
            raise Conflict(
                f"demonstration {demo_id} has plans (one may have been stored meanwhile); "
                "delete them first or cascade"
            ) from None

    # ------------------------------------------------------------------ plans

    _PLAN_META = "id, demonstration_id, method, request_json, report_json, created_at, source"

    @staticmethod
    def _plan(row: sqlite3.Row) -> PlanRow:
        return PlanRow(
            id=int(row["id"]),
            demonstration_id=int(row["demonstration_id"]),
            method=str(row["method"]),
            request_json=str(row["request_json"]),
            report_json=str(row["report_json"]),
            created_at=str(row["created_at"]),
            result_json=row["result_json"] if "result_json" in set(row.keys()) else None,
            source=str(row["source"]),
        )

    def insert_plans(
        self,
        demonstration_id: int | Sequence[int],
        plans: Sequence[tuple[str, str, str, str]],
        source: str = "api",
    ) -> list[PlanRow]:
        """Store plans ``(method, request_json, report_json, result_json)`` in one transaction,
        all under ``demonstration_id`` or each under its own (a sequence, one id per plan: a
        library's plans are stored under the recording each used).

        Raises:
            NotFound: A demonstration does not exist (any more).
            Conflict: ``source`` is neither ``"api"`` nor ``"scene"``.
        """
        demo_ids = (
            [demonstration_id] * len(plans)
            if isinstance(demonstration_id, int)
            else [int(i) for i in demonstration_id]
        )
        if len(demo_ids) != len(plans):
            raise ValueError("insert_plans needs one demonstration id per plan")
        created = utc_now()
        out: list[PlanRow] = []
        try:
            with self._write() as conn:
                for demo_id, (method, request_json, report_json, result_json) in zip(
                    demo_ids, plans, strict=True
                ):
                    cur = conn.execute(
                        "INSERT INTO plans (demonstration_id, method, request_json, "
                        "report_json, result_json, created_at, source) "
                        "VALUES (?, ?, ?, ?, ?, ?, ?)",
                        (
                            demo_id,
                            method,
                            request_json,
                            report_json,
                            result_json,
                            created,
                            source,
                        ),
                    )
                    out.append(
                        PlanRow(
                            int(cur.lastrowid or 0),
                            demo_id,
                            method,
                            request_json,
                            report_json,
                            created,
                            result_json,
                            source,
                        )
                    )
        except sqlite3.IntegrityError as exc:
            if "CHECK" in str(exc):
                raise Conflict(f"plan source must be 'api' or 'scene', got {source!r}") from None
            missing = ", ".join(str(i) for i in dict.fromkeys(demo_ids))
            raise NotFound(f"demonstration {missing} not found (deleted?)") from None
        return out

    def get_plan(self, plan_id: int, result: bool = True) -> PlanRow | None:
        cols = self._PLAN_META + (", result_json" if result else "")
        row = (
            self._connect().execute(f"SELECT {cols} FROM plans WHERE id = ?", (plan_id,)).fetchone()
        )
        return None if row is None else self._plan(row)

    def list_plans(
        self, demonstration_id: int | None = None, limit: int = 100, offset: int = 0
    ) -> list[PlanRow]:
        """Plans without their result documents, newest first."""
        if demonstration_id is None:
            rows = self._connect().execute(
                f"SELECT {self._PLAN_META} FROM plans ORDER BY id DESC LIMIT ? OFFSET ?",
                (limit, offset),
            )
        else:
            rows = self._connect().execute(
                f"SELECT {self._PLAN_META} FROM plans WHERE demonstration_id = ? "
                "ORDER BY id DESC LIMIT ? OFFSET ?",
                (demonstration_id, limit, offset),
            )
        return [self._plan(r) for r in rows]

    def count_plans(self, demonstration_id: int | None = None) -> int:
        if demonstration_id is None:
            row = self._connect().execute("SELECT COUNT(*) FROM plans").fetchone()
        else:
            row = (
                self._connect()
                .execute(
                    "SELECT COUNT(*) FROM plans WHERE demonstration_id = ?", (demonstration_id,)
                )
                .fetchone()
            )
        return int(row[0])

    def delete_plan(self, plan_id: int) -> bool:
        with self._write() as conn:
            return conn.execute("DELETE FROM plans WHERE id = ?", (plan_id,)).rowcount > 0


def read_demonstration_texts(db_path: Path, demo_id: int) -> DemonstrationRow | None:
    """One demonstration with its texts, read through a short read-only connection.

    For worker processes, which read the server's database but never write it.
    """
    conn = sqlite3.connect(f"file:{db_path}?mode=ro", uri=True, timeout=30.0)
    conn.row_factory = sqlite3.Row
    try:
        row = conn.execute(
            f"SELECT {Storage._DEMO_ALL} FROM demonstrations WHERE id = ?", (demo_id,)
        ).fetchone()
    finally:
        conn.close()
    return None if row is None else Storage._demo(row)
