"""Fixtures shared by the planner tests: the arm model and the shipped demonstrations."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import pytest

from planner.data import DEMONSTRATIONS_DIR as DEMOS
from planner.demonstration import Demonstration, read_demonstration
from planner.robot import BaxterLeftArm, load_left_arm
from planner.transfer import PreparedDemonstration, prepare_demonstration

# The CLI caches prepared recordings on disk: during the tests in a folder of their own, not
# in the user's cache (made at the session's start, removed at its end).
_PREPARED_CACHE = Path(tempfile.mkdtemp(prefix="mt-prepared-cache-"))


def pytest_sessionstart(session: pytest.Session) -> None:
    """Compile the planner's kernels before the first test (once after a fresh install, ~10 s;
    later sessions load numba's cache), so that no test with a deadline pays for it."""
    from planner.resolved_rate import warm_up

    os.environ["MOTION_TRANSFER_CACHE_DIR"] = str(_PREPARED_CACHE)
    warm_up()


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    shutil.rmtree(_PREPARED_CACHE, ignore_errors=True)


_BLAS_THREADS = "OPENBLAS_NUM_THREADS"


@pytest.fixture(autouse=True)
def _blas_threads_restored(monkeypatch: pytest.MonkeyPatch) -> None:
    """``app.cli.main`` asks for one BLAS thread in ``os.environ`` (:mod:`app.cli.startup`);
    a test that runs it in-process must not leave that to the tests after it (their
    subprocesses would inherit it or not depending on the order the tests run in)."""
    original = os.environ.get(_BLAS_THREADS)
    # setenv records the original for monkeypatch's undo after the test; an unset variable
    # is unset again at once, so the test itself starts with the environment as it was.
    monkeypatch.setenv(_BLAS_THREADS, "1" if original is None else original)
    if original is None:
        monkeypatch.delenv(_BLAS_THREADS)


@pytest.fixture(scope="session")
def arm() -> BaxterLeftArm:
    return load_left_arm()


@pytest.fixture(scope="session")
def demo1() -> Demonstration:
    return read_demonstration(DEMOS / "demo1_soup_can_bowl")


@pytest.fixture(scope="session")
def demo2() -> Demonstration:
    return read_demonstration(DEMOS / "demo2_cracker_box_plate")


@pytest.fixture(scope="session")
def prepared1(demo1: Demonstration) -> PreparedDemonstration:
    return prepare_demonstration(demo1)


@pytest.fixture(scope="session")
def prepared2(demo2: Demonstration) -> PreparedDemonstration:
    return prepare_demonstration(demo2)


@pytest.fixture(scope="session")
def demo3() -> Demonstration:
    """Sideways pour after a quick approach, wrist rolled left (lip at +90°)."""
    return read_demonstration(DEMOS / "demo3_soup_can_bowl_side_left")


@pytest.fixture(scope="session")
def demo4() -> Demonstration:
    """Sideways pour after a quick approach, wrist rolled right (lip at −90°)."""
    return read_demonstration(DEMOS / "demo4_soup_can_bowl_side_right")


@pytest.fixture(scope="session")
def prepared3(demo3: Demonstration) -> PreparedDemonstration:
    return prepare_demonstration(demo3)


@pytest.fixture(scope="session")
def prepared4(demo4: Demonstration) -> PreparedDemonstration:
    return prepare_demonstration(demo4)
