"""The shipped data reaches a regular (non-editable) install, and the server works from one."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import threading
import time
import tomllib
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from api.support import demo_files, free_port, plan_body, stop_process

from planner.data import ASSETS_DIR, DATA_ROOT, DEMONSTRATIONS_DIR, STATIC_DIR

ROOT = Path(__file__).resolve().parents[1]
SHARE = "share/motion-transfer"


def data_files() -> dict[str, list[str]]:
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    files: dict[str, list[str]] = pyproject["tool"]["setuptools"]["data-files"]
    return files


def test_the_source_tree_is_the_data_root_of_a_checkout() -> None:
    assert DATA_ROOT == ROOT
    assert (STATIC_DIR / "index.html").is_file() and (ASSETS_DIR / "objects.json").is_file()


def test_every_shipped_folder_is_in_the_data_files() -> None:
    listed = data_files()
    folders = [DEMONSTRATIONS_DIR / d.name for d in DEMONSTRATIONS_DIR.iterdir() if d.is_dir()]
    folders += [ASSETS_DIR / "experiments", STATIC_DIR]
    for folder in folders:
        key = f"{SHARE}/{folder.relative_to(ROOT).as_posix()}"
        assert listed.get(key) == [f"{folder.relative_to(ROOT).as_posix()}/*"], key
    assert listed[f"{SHARE}/assets"] == ["assets/objects.json"]


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh virtualenv with ``pip install <copy of the project>`` (not editable)."""
    work = tmp_path_factory.mktemp("install")
    source = work / "source"  # a copy, so the build writes nothing into the checkout
    source.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, source / name)
    skip = shutil.ignore_patterns("__pycache__", "studies", "figures", "screenshots")
    for name in ("app", "planner", "assets", "static"):
        shutil.copytree(ROOT / name, source / name, ignore=skip)
    venv = work / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    subprocess.run(
        [str(venv / "bin" / "pip"), "install", "--quiet", "--disable-pip-version-check", "."],
        cwd=source,
        check=True,
        capture_output=True,
    )
    shutil.rmtree(source)  # the install must not need its source any more
    # The planner's kernels are not compiled here: the server's first requests must work on
    # an empty kernel cache (its workers compile them at start, off every request's clock).
    assert not list(venv.glob("lib/python*/site-packages/planner/__pycache__/*.nbi"))
    return venv


@pytest.fixture(scope="module")
def served(installed: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """``motion-transfer serve`` of the installed copy, run outside the checkout."""
    home = tmp_path_factory.mktemp("served")
    port, viser_port = free_port(), free_port()
    env = {
        k: v
        for k, v in os.environ.items()
        if not k.startswith(("MOTION_TRANSFER_", "PYTHON", "NUMBA_"))  # the default kernel cache
    }
    command = [str(installed / "bin" / "motion-transfer"), "serve", "--port", str(port)]
    command += ["--viser-port", str(viser_port), "--data-dir", str(home / "data")]
    log = (home / "serve.log").open("w")
    server = subprocess.Popen(command, cwd=home, env=env, stdout=log, stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 120
        while True:
            try:
                if httpx.get(f"{base}/api/health", timeout=2).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            assert server.poll() is None, (home / "serve.log").read_text()
            assert time.monotonic() < deadline, "the installed server did not start"
            time.sleep(0.5)
        yield base
    finally:
        stop_process(server)
        log.close()


@pytest.mark.slow
def test_the_install_runs_its_own_copy_with_its_own_data(installed: Path) -> None:
    code = "import app, planner.data as d; print(app.__file__); print(d.DATA_ROOT)"
    # Without the caller's PYTHONPATH (the checkout when the tests run with it set), which
    # would put the checkout's app first, as in ``served``.
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    out = subprocess.run(
        [str(installed / "bin" / "python"), "-c", code],
        cwd=installed.parent,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    assert Path(out[0]).is_relative_to(installed)
    assert Path(out[1]) == installed / SHARE


@pytest.mark.slow
def test_the_first_upload_and_plan_of_a_fresh_install_are_201(served: str) -> None:
    # Sent at once, while the workers still compile the kernels (the first requests after
    # `pip install .`): the plan deadline counts the work, not the workers' start-up.
    demos = httpx.get(f"{served}/api/demonstrations", timeout=30).json()
    demo1 = next(d["id"] for d in demos if d["name"] == "demo1_soup_can_bowl")
    answers: dict[str, httpx.Response] = {}

    def upload() -> None:
        answers["upload"] = httpx.post(
            f"{served}/api/demonstrations",
            files=demo_files(DEMONSTRATIONS_DIR / "demo2_cracker_box_plate"),
            data={"name": "first upload"},
            timeout=600,
        )

    def plan() -> None:
        body = plan_body(demonstration_id=demo1)
        answers["plan"] = httpx.post(f"{served}/api/plans", json=body, timeout=600)

    threads = [threading.Thread(target=upload), threading.Thread(target=plan)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert answers["upload"].status_code == 201, answers["upload"].text
    assert answers["plan"].status_code == 201, answers["plan"].text
    assert answers["plan"].json()["report"]["reached_goal"] is True


@pytest.mark.slow
def test_an_installed_server_shows_the_landing_page(served: str) -> None:
    page = httpx.get(f"{served}/", timeout=10)
    assert page.status_code == 200 and "motion-transfer" in page.text
    assert httpx.get(f"{served}/style.css", timeout=10).status_code == 200


@pytest.mark.slow
def test_an_installed_server_lists_the_shipped_demonstrations_and_plans(served: str) -> None:
    demos = httpx.get(f"{served}/api/demonstrations", timeout=30).json()
    assert {"demo1_soup_can_bowl", "demo2_cracker_box_plate"} <= {d["name"] for d in demos}
    assert httpx.get(f"{served}/api/objects", timeout=10).json()
    demo1 = next(d["id"] for d in demos if d["name"] == "demo1_soup_can_bowl")
    r = httpx.post(f"{served}/api/plans", json=plan_body(demonstration_id=demo1), timeout=120)
    assert r.status_code == 201, r.text
    assert r.json()["report"]["reached_goal"] is True
