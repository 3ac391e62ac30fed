"""Storage across restarts and kills: what was acknowledged is never lost."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from collections.abc import Callable
from pathlib import Path

from fastapi.testclient import TestClient

from api.support import demo_files, plan_body

REPO = Path(__file__).resolve().parents[2]


def test_new_app_on_the_same_data_dir_sees_plans_and_uploads(
    app_factory: Callable[..., TestClient], tmp_path: Path
) -> None:
    data = tmp_path / "persist"
    first = app_factory(data_dir=data)
    upload = first.post("/api/demonstrations", files=demo_files(), data={"name": "kept"})
    assert upload.status_code == 201
    demo_id = upload.json()["id"]
    plan = first.post("/api/plans", json=plan_body(demonstration_id=demo_id)).json()
    demos_before = first.get("/api/demonstrations").json()
    first.__exit__(None, None, None)

    second = app_factory(data_dir=data)
    assert second.get("/api/demonstrations").json() == demos_before  # builtins not duplicated
    assert second.get(f"/api/plans/{plan['id']}").json() == plan
    assert second.get(f"/api/plans/{plan['id']}/csv").status_code == 200
    assert second.get(f"/api/demonstrations/{demo_id}").json()["plan_count"] == 1
    # New ids continue after the old ones.
    again = second.post("/api/plans", json=plan_body(method="baseline")).json()
    assert again["id"] > plan["id"]


def test_acknowledged_plan_survives_sigkill(tmp_path: Path) -> None:
    data = tmp_path / "killed"
    script = textwrap.dedent(
        f"""
        import os, signal, sys, warnings
        warnings.simplefilter("ignore")
        sys.path.insert(0, {str(REPO / "tests")!r})
        from fastapi.testclient import TestClient
        from api.support import demo_files, make_settings, plan_body
        from app.api.main import create_app
        from pathlib import Path
        client = TestClient(create_app(make_settings(Path({str(data)!r}))))
        client.__enter__()
        up = client.post("/api/demonstrations", files=demo_files(), data={{"name": "k"}})
        plan = client.post("/api/plans", json=plan_body())
        print(up.status_code, up.json()["id"], plan.status_code, plan.json()["id"], flush=True)
        os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    env = {k: v for k, v in os.environ.items() if not k.startswith("MOTION_TRANSFER_")}
    done = subprocess.run(
        [sys.executable, "-c", script],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == -9, done.stderr
    up_status, demo_id, plan_status, plan_id = done.stdout.split()
    assert (up_status, plan_status) == ("201", "201")

    from api.support import make_settings
    from app.api.main import create_app

    with TestClient(create_app(make_settings(data))) as client:
        assert client.get(f"/api/demonstrations/{demo_id}").json()["name"] == "k"
        assert client.get(f"/api/plans/{plan_id}").status_code == 200
