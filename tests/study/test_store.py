"""planner.study.store: records survive the writer's kill -9 though fsync is batched."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

from study.support import REPO

RECORDS = 300

# A writer that appends RECORDS records, says so, then waits to be killed (never closed).
WRITER = textwrap.dedent(
    """
    import sys, time
    from pathlib import Path
    from planner.study.store import AppendOnlyStore, meta_path_for

    class Store(AppendOnlyStore):
        def __init__(self, path):
            self.path = Path(path)
            self.meta_path = meta_path_for(path)
            self.meta = {"format": "test", "sessions": []}
            self._start({"backend": "test"})

    store = Store(sys.argv[1])
    for i in range(int(sys.argv[2])):
        store._write_record(f"record {i}\\n", plans=2)
    print("written", flush=True)
    time.sleep(120)
    """
)


def test_every_written_record_survives_a_kill_of_the_writer(tmp_path: Path) -> None:
    path = tmp_path / "results.csv"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    child = subprocess.Popen(
        [sys.executable, "-c", WRITER, str(path), str(RECORDS)],
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert child.stdout is not None
        assert child.stdout.readline().strip() == "written"
        child.send_signal(signal.SIGKILL)
        child.wait(30)
    finally:
        child.kill()
    lines = path.read_text(encoding="utf-8").splitlines()
    assert lines == [f"record {i}" for i in range(RECORDS)]
    # The sidecar was written when the session started and still reads.
    meta = json.loads((tmp_path / "results.meta.json").read_text(encoding="utf-8"))
    assert meta["sessions"][0]["state"] == "running"
