"""The motion-transfer command line: summaries, plans, exports, one-line errors."""

from __future__ import annotations

import ast
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from app.cli import main
from app.cli.plan import EXIT_FAILED_CHECKS
from planner.demonstration import parse_joint_angles


def test_demo_inspect_prints_a_summary(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "inspect", "demo1_soup_can_bowl"]) == 0
    out = capsys.readouterr().out
    for word in ("rows", "duration", "rate", "guiding poses", "tool path", "max tilt"):
        assert word in out


def test_demo_inspect_prints_the_quality_grade(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "inspect", "demo1_soup_can_bowl"]) == 0
    lines = capsys.readouterr().out.splitlines()
    (grade,) = [line for line in lines if line.startswith("quality ")]
    assert grade.startswith("quality         good: ") and "probe transfers pass" in grade
    assert main(["demo", "inspect", "demo1_soup_can_bowl", "--no-quality"]) == 0
    assert "quality " not in capsys.readouterr().out


PLAN = "plan demo1_soup_can_bowl"
LIBRARY = "plan --library demo1_soup_can_bowl --primary chips_can --passive bowl"
# A plan was made, whether or not it passed its checks (bad input would be 2).
PLANNED = (0, EXIT_FAILED_CHECKS)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["demo", "inspect", "/nonexistent/demo"], "does not exist"),
        (f"{PLAN} --primary soup --passive bowl --x 0.9 --y 0.2".split(), "unknown preset 'soup'"),
        (f"{PLAN} --primary 0.03,0.03,2 --passive bowl --x 0.9 --y 0.2".split(), "a,b,n,h"),
        (f"{PLAN} --primary chips_can --passive bowl --x nan --y 0.2".split(), "finite"),
        (
            f"{PLAN} --primary chips_can --passive bowl --x 0.9 --y 0.2 --method magic".split(),
            "--method",
        ),
        (
            f"{PLAN} --primary chips_can --passive bowl --x 0.9 --y 0.2 "
            "--speed-fraction 1.5".split(),
            "speed fraction must be in [0.01, 1]",
        ),
        # The options the API checks (planner.options), named by their flags.
        (
            f"{PLAN} --tilt-threshold nan".split(),
            "--tilt-threshold must be a finite number of degrees in (0, 180), got nan",
        ),
        (f"{PLAN} --tilt-threshold -5".split(), "--tilt-threshold must be"),
        (f"{PLAN} --tilt-threshold 180".split(), "--tilt-threshold must be"),
        (f"{PLAN} --x 0.9 --y 0.9".split(), "is off the table workspace"),
        (f"{PLAN} --y 0.9".split(), "is off the table workspace"),  # with the recorded x
        (f"{PLAN} --yaw 7".split(), "--yaw must be in [-6.2832, 6.2832] rad"),
        (f"{PLAN} --yaw inf".split(), "--yaw must be a finite number"),
        (f"{LIBRARY} --x 0.9 --y 0.9".split(), "is off the table workspace"),
        (f"{LIBRARY} --x 0.9 --y 0.2 --tilt-threshold 0".split(), "--tilt-threshold must be"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


@pytest.mark.parametrize(
    ("option", "message"),
    [
        (["--tilt-threshold", "abc"], "argument --tilt-threshold: invalid float value: 'abc'"),
        (["--lip-rule", "best"], "argument --lip-rule: invalid choice: 'best'"),
    ],
)
def test_an_option_argparse_refuses_is_one_line_and_exit_2_too(
    option: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as done:
        main([*PLAN.split(), *option])
    assert done.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err and "usage" not in err


def test_plan_writes_json_and_playback_csv(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out, csv = tmp_path / "plan.json", tmp_path / "plan.csv"
    argv = ["plan", "demo1_soup_can_bowl", "--primary", "master_chef_can", "--passive", "bowl"]
    argv += ["--x", "0.9", "--y", "0.2", "--yaw", "0.3", "--out", str(out), "--csv", str(csv)]
    assert main(argv) == 0
    table = capsys.readouterr().out
    assert "collision-free" in table and "cframe" in table
    doc = json.loads(out.read_text())
    assert {"collision_free", "pours_in", "max_tilt_outside_deg", "status"} <= set(doc["report"])
    recording = parse_joint_angles(csv.read_text(), str(csv))
    assert recording.n_rows > 10


def test_plan_both_methods_reports_each(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "both.json"
    argv = ["plan", "demo2_cracker_box_plate", "--primary", "sugar_box", "--passive", "plate"]
    argv += ["--x", "0.85", "--y", "0.25", "--method", "both", "--out", str(out)]
    assert main(argv) == 0
    doc = json.loads(out.read_text())
    assert set(doc["report"]) == {"cframe", "baseline"} and len(doc["plans"]) == 2


def test_demo_inspect_reports_the_recorded_pour_and_the_lip(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["demo", "inspect", "demo3_soup_can_bowl_side_left"]) == 0
    out = capsys.readouterr().out
    assert "recorded path   pours in: yes, collision-free: yes, table clear: yes" in out
    assert "tilted past 40° near the passive" in out
    assert "lip             90°" in out  # the sideways pour, a quarter turn from the fingers
    assert "WARNING" not in out


def test_demo_inspect_warns_about_a_recording_that_is_not_a_pour(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    shipped = Path(__file__).resolve().parents[1] / "assets/demonstrations/demo1_soup_can_bowl"
    lines = (shipped / "joint_angles.csv").read_text().splitlines()
    (tmp_path / "joint_angles.csv").write_text("\n".join(lines[:301]) + "\n")  # before the tilt
    (tmp_path / "object_poses.csv").write_text((shipped / "object_poses.csv").read_text())
    assert main(["demo", "inspect", str(tmp_path)]) == 0
    assert "WARNING         the held container never tilts past 40°" in capsys.readouterr().out
    argv = f"plan {tmp_path} --primary tomato_soup_can --passive bowl --x 0.85 --y 0.3".split()
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "allow_non_pour" in err[0]
    assert main([*argv, "--allow-non-pour"]) in PLANNED


def test_plan_lip_rule_and_search_flags(capsys: pytest.CaptureFixture[str]) -> None:
    base = f"{PLAN} --primary chips_can --passive bowl --x 0.9 --y 0.0".split()
    assert main(base) == 0
    out = capsys.readouterr().out
    assert "demonstration rule" in out and "candidate(s) planned" in out
    assert main([*base, "--lip-rule", "paper", "--no-search"]) in PLANNED
    out = capsys.readouterr().out
    assert "paper rule); 1 candidate(s) planned" in out


# The baseline with a tall can as the passive: the held soup can runs into it.
COLLIDING = (
    f"{PLAN} --primary tomato_soup_can --passive master_chef_can --x 0.85 --y 0.3 --method baseline"
).split()


def test_csv_of_a_failed_plan_is_refused_and_nothing_is_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out, csv = tmp_path / "plan.json", tmp_path / "plan.csv"
    assert main([*COLLIDING, "--out", str(out), "--csv", str(csv)]) == EXIT_FAILED_CHECKS
    captured = capsys.readouterr()
    assert "failed checks" in captured.out and "converged" not in captured.out
    err = captured.err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "not exportable" in err and "hits the passive" in err and "--force" in err
    assert list(tmp_path.iterdir()) == []


def test_a_plan_that_fails_a_check_exits_1_and_says_why(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert EXIT_FAILED_CHECKS == 1
    assert main(COLLIDING) == 1
    captured = capsys.readouterr()
    assert "failed checks" in captured.out and "hits the passive" in captured.out
    assert captured.err == ""  # not an input error


def test_bad_options_exit_2_in_a_fresh_process_without_a_traceback() -> None:
    code = "import sys; from app.cli import main; sys.exit(main(sys.argv[1:]))"
    for option in (["--tilt-threshold", "nan"], ["--yaw", "7"]):
        argv = [sys.executable, "-c", code, *PLAN.split(), *option]
        done = subprocess.run(argv, capture_output=True, text=True, timeout=120)
        assert done.returncode == 2, done.stderr
        assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr
        assert done.stderr.startswith(f"motion-transfer: error: {option[0]} ")


def test_forced_csv_of_a_failed_plan_is_marked_beside_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    csv = tmp_path / "plan.csv"
    assert main([*COLLIDING, "--csv", str(csv), "--force"]) == EXIT_FAILED_CHECKS  # written
    marker = tmp_path / "plan.UNCHECKED.txt"
    assert "hits the passive" in marker.read_text()
    # The CSV itself stays in the recorder layout (no comment line for the robot's reader).
    assert parse_joint_angles(csv.read_text(), str(csv)).n_rows > 10
    # A passing plan written to the same name takes the stale mark away.
    argv = [*COLLIDING[:-1], "cframe", "--csv", str(csv)]
    argv[argv.index("master_chef_can")] = "bowl"
    assert main(argv) == 0, capsys.readouterr().err
    assert csv.exists() and not marker.exists()


def test_speed_fraction_sets_the_clock_of_both_json_and_csv(tmp_path: Path) -> None:
    out, csv = tmp_path / "plan.json", tmp_path / "plan.csv"
    argv = [*f"{PLAN} --primary tomato_soup_can --passive bowl --x 0.85 --y 0.3".split()]
    assert main([*argv, "--out", str(out), "--csv", str(csv), "--speed-fraction", "1"]) == 0
    doc = json.loads(out.read_text())
    recording = parse_joint_angles(csv.read_text(), str(csv))
    assert doc["timing"]["speed_fraction"] == 1.0
    assert doc["timing"]["duration_s"] == recording.time_s[-1] - recording.time_s[0]
    assert doc["path"]["time_s"][-1] < recording.time_s[-1]
    slow = tmp_path / "slow.csv"
    assert main([*argv, "--csv", str(slow)]) == 0  # the default, 0.3
    assert parse_joint_angles(slow.read_text(), str(slow)).n_rows > recording.n_rows


def test_plan_without_a_placement_transfers_onto_the_recorded_task(tmp_path: Path) -> None:
    from planner.data import DEMONSTRATIONS_DIR
    from planner.demonstration import read_demonstration
    from planner.se3 import yaw_of

    demo = read_demonstration(DEMONSTRATIONS_DIR / "demo3_soup_can_bowl_side_left")
    identity, moved = tmp_path / "identity.json", tmp_path / "moved.json"
    assert main(["plan", "demo3_soup_can_bowl_side_left", "--out", str(identity)]) == 0
    task = json.loads(identity.read_text())["instance"]
    assert task["T_world_passive"] == demo.T_world_passive.tolist()
    assert task["primary"]["a"] == demo.task.primary.a

    # Only x given: y and yaw stay as recorded, the passive stands on the table.
    argv = ["plan", "demo3_soup_can_bowl_side_left", "--x", "0.85", "--out", str(moved)]
    assert main(argv) == 0
    T = json.loads(moved.read_text())["instance"]["T_world_passive"]
    assert T[0][3] == 0.85 and T[1][3] == pytest.approx(demo.T_world_passive[1, 3])
    assert math.atan2(T[1][0], T[0][0]) == pytest.approx(yaw_of(demo.T_world_passive))


def test_help_and_the_error_types_load_no_kinematics() -> None:
    """``--help`` (and ``import planner.errors``) must not import pinocchio, FCL, trimesh,
    numba or toppra: the command line starts in a fraction of a second."""
    import subprocess
    import sys

    code = (
        "import sys, contextlib, io\n"
        "from app.cli import main\n"
        "import planner, planner.errors\n"
        "with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):\n"
        "    main(['--help'])\n"
        "heavy = {'pinocchio', 'fcl', 'trimesh', 'numba', 'toppra', 'matplotlib'}\n"
        "print(sorted(heavy & set(sys.modules)))\n"
        "assert planner.TaskInstance.__name__ == 'TaskInstance'  # the public names still load\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


SECOND_LOOK = (
    "import contextlib, io, sys\n"
    "from app.cli import main\n"
    "out = io.StringIO()\n"
    "with contextlib.redirect_stdout(out):\n"
    "    status = main(sys.argv[1:])\n"
    "heavy = {'pinocchio', 'fcl', 'coal', 'trimesh', 'numba', 'scipy', 'toppra', 'pydantic',\n"
    "         'fastapi', 'viser'}\n"
    "print(status, sorted(heavy & set(sys.modules)))\n"
    "print(out.getvalue(), end='')\n"
)


# Reading a task.json needs pydantic; a scoop's names a tool preset, whose grip is built with
# pinocchio. The lab's recordings come without one.
@pytest.mark.parametrize(
    ("name", "allowed"),
    [
        ("demo1_soup_can_bowl", {"pydantic"}),
        ("demo5_spoon_bowl_scoop", {"pydantic", "pinocchio", "coal"}),
        (None, set()),  # demo1's two files alone, as the lab records them
    ],
)
def test_a_second_inspect_of_the_same_content_loads_no_kinematics(
    name: str | None,
    allowed: set[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """The values shown are cached by content: a second look (a new process, as the command
    line runs) prints the same words without importing FCL, numba or scipy (nor pinocchio or
    pydantic, unless reading the folder needs them)."""
    from planner.data import DEMONSTRATIONS_DIR

    monkeypatch.setenv("MOTION_TRANSFER_CACHE_DIR", str(tmp_path / "cache"))
    if name is None:
        name = str(tmp_path / "recording")
        Path(name).mkdir()
        for file in ("joint_angles.csv", "object_poses.csv"):
            (Path(name) / file).write_bytes(
                (DEMONSTRATIONS_DIR / "demo1_soup_can_bowl" / file).read_bytes()
            )
    argv = ["demo", "inspect", name]
    assert main(argv) == 0
    first = capsys.readouterr().out
    assert "quality " in first and "recorded path " in first
    done = subprocess.run(
        [sys.executable, "-c", SECOND_LOOK, *argv],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    status, second = done.stdout.split("\n", 1)
    code, loaded = status.split(" ", 1)
    assert code == "0" and set(ast.literal_eval(loaded)) <= allowed, done.stderr
    assert second == first


def test_the_kernels_load_with_scipys_blas_alone_and_scipy_linalg_still_imports(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """app.cli.startup: a plan (no playback timing) loads numba's kernels without importing
    scipy.linalg, and the same plan is made; scipy.linalg imports and works afterwards."""
    code = (
        "import contextlib, io, sys\n"
        "from app.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()) as out:\n"
        "    status = main(['plan', 'demo1_soup_can_bowl', '--method', 'both'])\n"
        "print(status, 'numba' in sys.modules, 'scipy.linalg' in sys.modules)\n"
        "import numpy as np, scipy.linalg\n"
        "two = 2 * np.eye(2)\n"
        "print(np.array_equal(scipy.linalg.blas.dgemm(1.0, np.eye(2), two), two))\n"
        "print(out.getvalue(), end='')\n"
    )
    # No disk cache: the same plan answered from it would load no kernels at all; the
    # compiled kernels asked for (a plan's default runs them interpreted: no numba).
    env = {**os.environ, "MOTION_TRANSFER_CACHE_DIR": "", "MOTION_TRANSFER_KERNELS": "compiled"}
    done = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
        env=env,
    )
    loaded, blas, table = done.stdout.split("\n", 2)
    assert loaded == "0 True False", done.stderr
    assert blas == "True"
    assert main([*PLAN.split(), "--method", "both"]) == 0  # here scipy.linalg is imported

    def without_times(text: str) -> str:
        return " ".join(re.sub(r"[0-9.]+ ms", "", text).split())

    assert without_times(table) == without_times(capsys.readouterr().out)


def _plan_in_a_new_process(
    argv: list[str], cache: str, kernels: str = ""
) -> tuple[int, list[str], str, str]:
    """``motion-transfer <argv>`` in a new process with the disk cache at ``cache`` (empty:
    none) and ``MOTION_TRANSFER_KERNELS=kernels``: its exit status, the heavy modules it
    imported, its stdout and its stderr."""
    code = (
        "import contextlib, io, sys\n"
        "from app.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()) as out:\n"
        "    status = main(sys.argv[1:])\n"
        "heavy = {'toppra', 'scipy.interpolate', 'scipy.linalg', 'matplotlib', 'numba',\n"
        "         'pinocchio', 'planner.transfer', 'numpy'}\n"
        "print(status, *sorted(heavy & set(sys.modules)))\n"
        "print(out.getvalue(), end='')\n"
    )
    env = {**os.environ, "MOTION_TRANSFER_CACHE_DIR": cache, "MOTION_TRANSFER_KERNELS": kernels}
    done = subprocess.run(
        [sys.executable, "-c", code, *argv], capture_output=True, text=True, timeout=120, env=env
    )
    head, out = done.stdout.split("\n", 1)
    status, *loaded = head.split()
    return int(status), loaded, out, done.stderr


def _without_planning_times(text: str) -> str:
    """A plan document's JSON with each ``planning_time_s`` (a wall time) blanked."""
    return re.sub(r'"planning_time_s": [-0-9.e]+', '"planning_time_s": _', text)


def test_the_same_plan_again_is_answered_from_the_cache_with_the_same_files(
    tmp_path: Path,
) -> None:
    """A second ``plan … --out --csv`` of the same request (a new process) is answered from
    the disk cache: it imports none of numpy, the kinematics, kernels or TOPP-RA (the key is
    the folder's files, not the parsed recording), prints the same and writes byte for byte
    the same files; without the cache the files are the same too but for the planning times
    (wall times of the run that planned). The command runs the kernels interpreted (no
    numba) unless MOTION_TRANSFER_KERNELS asks for the compiled ones: the same plan."""
    cache, files = str(tmp_path / "cache"), {}
    for k, where, kernels in ((1, cache, ""), (2, cache, ""), (3, "", "compiled")):
        out, csv = tmp_path / f"{k}.json", tmp_path / f"{k}.csv"
        argv = [*PLAN.split(), "--method", "cframe", "--out", str(out), "--csv", str(csv)]
        status, loaded, stdout, stderr = _plan_in_a_new_process(argv, where, kernels)
        assert status == 0, stderr
        files[k] = (loaded, stdout.replace(str(tmp_path / str(k)), "X"), out.read_text())
        files[k] += (csv.read_text(),)
    (loaded1, out1, doc1, csv1), (loaded2, out2, doc2, csv2) = files[1], files[2]
    assert {"toppra", "pinocchio"} <= set(loaded1) and "numba" not in loaded1 and loaded2 == []
    assert out2 == out1 and doc2 == doc1 and csv2 == csv1
    loaded3, _, doc3, csv3 = files[3]
    assert "numba" in loaded3 and csv3 == csv1
    assert _without_planning_times(doc3) == _without_planning_times(doc1) != doc1


def test_another_request_or_recording_is_planned_again(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The cached answer is the request's: another flag, or the same recording edited,
    plans again (and a refused CSV is refused again, from the cache too)."""
    from planner.data import DEMONSTRATIONS_DIR

    cache = tmp_path / "cache"
    monkeypatch.setenv("MOTION_TRANSFER_CACHE_DIR", str(cache))
    folder = tmp_path / "demo"
    folder.mkdir()
    for name in ("joint_angles.csv", "object_poses.csv"):
        (folder / name).write_bytes(
            (DEMONSTRATIONS_DIR / "demo1_soup_can_bowl" / name).read_bytes()
        )
    out = tmp_path / "plan.json"
    argv = ["plan", str(folder), "--x", "0.85", "--out", str(out)]

    def entries() -> int:  # a request planned (not answered) writes new entries
        return len(list(cache.glob("*.pickle")))

    assert main(argv) == 0
    first, made = out.read_text(), entries()
    assert main(argv) == 0 and out.read_text() == first and entries() == made
    assert main([*argv[:3], "0.87", *argv[4:]]) == 0 and entries() > made
    assert json.loads(out.read_text())["instance"]["T_world_passive"][0][3] == 0.87
    made = entries()
    lines = (folder / "joint_angles.csv").read_text().splitlines()
    (folder / "joint_angles.csv").write_text("\n".join(lines[:-5]) + "\n")  # a shorter take
    assert main(argv) == 0 and entries() > made
    capsys.readouterr()
    for _ in range(2):
        csv = tmp_path / "refused.csv"
        assert main([*COLLIDING, "--csv", str(csv)]) == EXIT_FAILED_CHECKS
        err = capsys.readouterr().err
        assert "not exportable" in err and not csv.exists()


def test_demo_inspect_says_the_task_and_how_it_was_found(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["demo", "inspect", "demo1_soup_can_bowl"]) == 0
    assert "task            pour (detected: tilted" in capsys.readouterr().out
    assert main(["demo", "inspect", "demo1_soup_can_bowl", "--task", "pour"]) == 0
    assert "task            pour (declared; the recording: " in capsys.readouterr().out


def test_a_scoop_is_inspected_and_planned_with_its_tool(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from tasks.scoop_fixture import make_scoop

    from planner.demonstration import write_demonstration
    from planner.robot import load_left_arm

    folder = tmp_path / "scoop"
    write_demonstration(folder, make_scoop(load_left_arm()))
    assert main(["demo", "inspect", str(folder)]) == 0
    out = capsys.readouterr().out
    assert "task            scoop (detected: the held tool went" in out
    assert "tool            spoon: bowl 4.4 × 3.2 cm" in out and "tip enters: yes" in out
    assert main(["plan", str(folder), "--method", "both", "--tool", "spoon"]) == 0
    out = capsys.readouterr().out
    assert "tip enters" in out and "carried level" in out and "failed checks" not in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (f"{PLAN} --task stir".split(), "--task: unknown task 'stir'; choose one of: pour, scoop"),
        (f"{PLAN} --task scoop --tool fork".split(), "unknown preset 'fork'"),
        (f"{PLAN} --task scoop --tool spoon,1,2".split(), "expected 'shape,a,b,n,h'"),
        (["demo", "inspect", "demo1_soup_can_bowl", "--task", "stir"], "--task"),
    ],
)
def test_a_bad_task_or_tool_is_one_line_and_exit_2(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_a_bad_kernel_choice_is_one_line_and_exit_2(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("MOTION_TRANSFER_CACHE_DIR", "")  # planned, not answered from a cache
    monkeypatch.setenv("MOTION_TRANSFER_KERNELS", "fast")
    assert main(PLAN.split()) == 2
    err = capsys.readouterr().err
    assert "MOTION_TRANSFER_KERNELS must be one of compiled, python, auto, got 'fast'" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
