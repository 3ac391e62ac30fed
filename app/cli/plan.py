"""``motion-transfer plan``: transfer a demonstration to new containers; JSON and playback CSV."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from app.cli.demo import parse_task, resolve_demo_dir
from app.cli.library import add_budget_arguments
from app.cli.startup import preload_numba_blas
from app.errors import CliError
from planner.defaults import PLAYBACK_SPEED_FRACTION, TILT_THRESHOLD_DEG
from planner.files import write_text_atomic

if TYPE_CHECKING:  # the planner loads pinocchio: import it only when a command plans
    from planner.demonstration import Demonstration
    from planner.library import LibraryAttempt, LibraryPlan
    from planner.options import InvalidOptionError, PassivePlacement, PlanningOptions
    from planner.transfer import Method, Plan, TaskInstance

__all__ = [
    "EXIT_FAILED_CHECKS",
    "add_parser",
    "parse_methods",
    "planning_options",
    "report_table",
    "unchecked_marker_path",
]

BOTH = "both"
# Exit status of a plan that was made but failed a check (bad input: 2, from app.cli.main).
EXIT_FAILED_CHECKS = 1


def parse_methods(value: str) -> list[Method]:
    """``"cframe"``, ``"baseline"`` or ``"both"`` as the methods to plan with."""
    from planner.errors import InvalidInputError
    from planner.transfer import Method

    if value == BOTH:
        return list(Method)
    try:
        return [Method.parse(value)]
    except InvalidInputError:
        names = ", ".join(m.value for m in Method)
        raise CliError(f"--method must be {names} or {BOTH}, got {value!r}") from None


def _write_output(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, text)


def report_table(plans: Sequence[Plan]) -> str:
    """One aligned row per plan: status, collisions, the task's checks, time (a pour's:
    pours in and its tilt outside the rim; a scoop's: tip in the contents and carried level)."""
    from planner.export import export_refusal

    scoop = any(plan.report.task == "scoop" for plan in plans)
    task_columns = ("tip enters", "carried level") if scoop else ("pours in", "max tilt out")
    rows = [("method", "status", "collision-free", "table-free", *task_columns, "time")]
    for plan in plans:
        r = plan.report
        # "converged" only for a plan that passed every check (the one a CSV may be made of)
        status = r.status if export_refusal(r) is None or not r.reached_goal else "failed checks"
        task_cells = (
            (
                f"{'yes' if r.tip_enters else 'no'} ({r.tip_depth_m * 100:.1f} cm)",
                f"{'yes' if r.carried_level else 'no'} ({r.max_carry_tilt_deg:.0f}°)",
            )
            if scoop
            else ("yes" if r.pours_in else "no", f"{r.max_tilt_outside_deg:.1f}°")
        )
        rows.append(
            (
                plan.method.value,
                f"{status} (re-routed)" if r.rerouted else status,
                "yes" if r.collision_free else f"no ({len(r.colliding_steps)} steps)",
                "yes" if r.table_collision_free else "no",
                *task_cells,
                f"{r.planning_time_s * 1000:.1f} ms",
            )
        )
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    return "\n".join(
        "  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)) for row in rows
    )


# The command line's spelling of the options (planner.options) whose errors name them.
FLAGS = {
    "tilt_threshold_deg": "--tilt-threshold",
    "x_m": "--x",
    "y_m": "--y",
    "yaw_rad": "--yaw",
    "reroute": "--no-reroute",
    "candidate_search": "--no-search",
    "allow_non_pour": "--allow-non-pour",
    "lip_rule": "--lip-rule",
}


def _option_error(exc: InvalidOptionError) -> CliError:
    return CliError(f"{FLAGS.get(exc.option, exc.option)} {exc.problem}, got {exc.value!r}")


def planning_options(args: argparse.Namespace) -> PlanningOptions:
    """The planner's options of the command line (the API's ``options``).

    Raises:
        CliError: A value out of its range, naming the flag.
    """
    from planner.options import InvalidOptionError, PlanningOptions

    try:
        return PlanningOptions(
            tilt_threshold_deg=args.tilt_threshold,
            reroute=not args.no_reroute,
            lip_rule=args.lip_rule,
            candidate_search=not args.no_search,
            allow_non_pour=args.allow_non_pour,
        )
    except InvalidOptionError as exc:
        raise _option_error(exc) from None


def _placement(x: float, y: float, yaw: float) -> PassivePlacement:
    """The passive's place on the table (the API's ``passive_pose``), checked: finite, in the
    table's workspace, yaw within a turn either way."""
    from planner.options import InvalidOptionError, PassivePlacement

    try:
        return PassivePlacement(x, y, yaw)
    except InvalidOptionError as exc:
        raise _option_error(exc) from None


def _instance(args: argparse.Namespace, demo: Demonstration) -> TaskInstance:
    """The task to plan: what the command line says, the rest as the demonstration recorded it.

    With no placement given the passive stays exactly where it was recorded (the identity
    transfer when the containers are the recorded ones too; the recorded pose is not held to
    the workspace); a placement given in part puts the passive on the table with the recorded
    x, y or yaw for what is missing, and the whole placement must pass the API's checks.
    """
    from planner.presets import parse_container, parse_tool
    from planner.se3 import yaw_of
    from planner.transfer import TaskInstance

    task = demo.task
    primary = task.primary if args.primary is None else parse_container(args.primary)
    passive = task.passive if args.passive is None else parse_container(args.passive)
    tool = None if args.tool is None else parse_tool(args.tool)
    placement = (args.x, args.y, args.yaw)
    if all(v is None for v in placement):
        return TaskInstance(primary, passive, demo.T_world_passive, tool=tool)
    x0, y0 = demo.T_world_passive[:2, 3]
    recorded = (float(x0), float(y0), yaw_of(demo.T_world_passive))
    x, y, yaw = (r if v is None else v for v, r in zip(placement, recorded, strict=True))
    return _placement(x, y, yaw).instance(primary, passive, tool=tool)


def _library_instance(args: argparse.Namespace) -> TaskInstance:
    """The task of a library plan: containers and placement must be given (no recording's
    own stands for the library)."""
    from planner.presets import parse_container, parse_tool

    missing = [f"--{n}" for n in ("primary", "passive", "x", "y") if getattr(args, n) is None]
    if missing:
        raise CliError(f"--library needs {', '.join(missing)} (the new task instance)")
    placement = _placement(args.x, args.y, 0.0 if args.yaw is None else args.yaw)
    tool = None if args.tool is None else parse_tool(args.tool)
    primary, passive = parse_container(args.primary), parse_container(args.passive)
    return placement.instance(primary, passive, tool=tool)


def _attempt_lines(attempts: Sequence[LibraryAttempt]) -> list[str]:
    lines = []
    for a in attempts:
        mark = "→" if a.taken else " "
        lines.append(
            f"{mark} {a.ranking.rank + 1}. {a.demonstration}: {a.outcome.value}: {a.reason}"
        )
    return lines


@dataclass(frozen=True)
class _Outcome:
    """What ``plan`` prints and writes, but the files' names: made by planning, or read from
    the disk cache when the same request was answered before (:func:`_request`).

    Attributes:
        summary: The lines printed before any file is written (the report table …).
        refusals: Each plan's export refusal, ``None`` for a plan that passed every check
            (the first is the CSV's).
        document: The JSON written with ``--out``, else ``None``.
        playback: The CSV written with ``--csv`` (the first plan's), else ``None``; also
            ``None`` for a refused plan without ``--force`` (nothing is written then).
    """

    summary: str
    refusals: tuple[str | None, ...]
    document: str | None
    playback: str | None


# A request's answer is cached with the code of the command line too (the planner's code is
# in every key of planner.prepared_cache): the size and mtime of each module of app/cli.
_CLI_DIR = Path(__file__).resolve().parent


def _cli_code() -> tuple[str, ...]:
    return tuple(
        f"{path.name}|{st.st_size}|{st.st_mtime_ns}"
        for path in sorted(_CLI_DIR.glob("*.py"))
        for st in (path.stat(),)
    )


def _folder_texts(folder: Path) -> tuple[tuple[str, bytes], ...]:
    """Each file of a demonstration folder (not its subfolders) by name with its bytes: what
    reading the recording reads (its three files), known without parsing it (numpy's import
    alone is ~0.1 s). Raises OSError when the folder cannot be listed or read."""
    return tuple((p.name, p.read_bytes()) for p in sorted(folder.iterdir()) if p.is_file())


def _request(args: argparse.Namespace, folder: Path, speed: float) -> tuple[object, ...]:
    """What the answer of ``plan <folder>`` follows from: the folder's name and files, every
    flag but the output files' names, and the command line's code. Flags as given: a bad one
    never made an answer, so it misses and fails as it would."""
    flags = (
        args.primary,
        args.passive,
        args.tool,
        args.x,
        args.y,
        args.yaw,
        args.method,
        args.task,
        args.tilt_threshold,
        args.no_reroute,
        args.lip_rule,
        args.no_search,
        args.allow_non_pour,
        speed,
        args.out is not None,
        args.csv is not None,
        args.force,
    )
    recorded = (folder.resolve().name, _folder_texts(folder))
    return ("plan-command-v2", recorded, flags, _cli_code())


def _summary(plans: Sequence[Plan], refusals: Sequence[str | None]) -> list[str]:
    """The report table and, per plan, why it is refused and what the C-frame changed."""
    from planner.cframes import PassiveHeading

    lines = [report_table(plans)]
    for plan, refusal in zip(plans, refusals, strict=True):
        r = plan.report
        if refusal is not None:
            lines.append(f"{plan.method.value}: {refusal}")
        if plan.method.value == "cframe":
            changes = (
                [f"lip {r.lip_label} ({r.lip_angle_deg:.0f}°, {r.lip_rule} rule)"]
                if r.task == "pour"
                else [f"C-frame at the {r.lip_label}"]
            )
            heading = PassiveHeading(r.passive_heading).words
            if heading is not None:
                changes.append(f"passive C-frame with {heading}")
            if r.approach_poses:
                changes.append("carried upright to above the passive before the pour")
            if r.lift_m > 0:
                changes.append(f"lifted up to {r.lift_m * 100:.1f} cm")
            if r.pour_scale < 1:
                changes.append(f"{r.task} narrowed to {r.pour_scale:.2f}×")
            lines.append(f"cframe: {', '.join(changes)}; {r.candidates_tried} candidate(s) planned")
    return lines


def _planned(args: argparse.Namespace, speed: float, folder: Path | None) -> _Outcome:
    """Plan what the command line asks (from the recording in ``folder``, or from the
    ``--library``), time the plans the files need and render what is printed and written."""
    from planner.demonstration import format_joint_angles, read_demonstration
    from planner.resolved_rate import prefer_kernels

    # One request's kernels take less interpreted than numba's start (~0.75 s); a --library
    # search that plans on and on switches to the compiled ones (planner.resolved_rate),
    # scipy's BLAS loaded alone before numba then (app.cli.startup), not in every plan.
    prefer_kernels("auto", before_compiling=preload_numba_blas)
    from planner.document import plan_to_dict
    from planner.export import export_refusal, recording_from_timing
    from planner.prepared_cache import prepare_cached
    from planner.timing import time_parametrize_cached
    from planner.transfer import plan_transfer

    methods = parse_methods(args.method)
    task = parse_task(args.task)
    options = planning_options(args).transfer_options()
    lines: list[str] = []
    lp: LibraryPlan | None = None
    if folder is None:
        from app.cli.library import library_folders
        from planner.library import DemonstrationLibrary, LibraryBudget, plan_from_library
        from planner.library.coverage import read_coverage

        instance = _library_instance(args)
        budget = LibraryBudget(args.max_recordings, args.max_plans)
        prior = read_coverage(args.coverage) if args.coverage else None
        library = DemonstrationLibrary.read(library_folders(args.library), options)
        lp = plan_from_library(library, instance, methods[0], options, budget, prior)
        demo = library.get(lp.demonstration).demo
        plans = [lp.plan]
    else:
        demo = read_demonstration(folder)
        instance = _instance(args, demo)
        prepared = prepare_cached(demo, options, task)
        plans = [plan_transfer(prepared, instance, m, options) for m in methods]
        if prepared.tool is not None:  # as held: a preset is held as the recording's tool
            lines.append(f"tool: {plans[0].report.tool}")
    refusals = tuple(export_refusal(plan.report) for plan in plans)
    lines += _summary(plans, refusals)
    if lp is not None:
        lines.append(f"library: planned with {demo.name}")
        lines += _attempt_lines(lp.attempts)
    # A refused CSV without --force writes nothing (not the JSON either): nothing is timed.
    written = args.csv is None or refusals[0] is None or args.force
    exported = written and args.csv is not None
    # Timed once for the JSON and the CSV, and by content (planner.timing); the CSV is the
    # first plan's only: with --csv alone the others need no timing.
    timed = plans if args.out and written else plans[:1] if exported else []
    timings = [time_parametrize_cached(p.q, speed) for p in timed]
    document = None
    if args.out and written:
        docs = [plan_to_dict(p, True, speed, t) for p, t in zip(plans, timings, strict=True)]
        doc: dict[str, object] = docs[0] if len(plans) == 1 else {"plans": docs}
        if len(plans) > 1:
            doc["report"] = {p.method.value: d["report"] for p, d in zip(plans, docs, strict=True)}
        doc["demonstration"] = demo.name
        if lp is not None:
            from planner.library.document import library_plan_to_dict

            whole = library_plan_to_dict(lp, False, speed, timings[0])
            doc["library"] = whole["library"]
        document = json.dumps(doc, indent=1)
    playback = None
    if exported:  # plan_to_csv(force=True) of the timing at hand
        playback = format_joint_angles(recording_from_timing(timings[0], demo.recording))
    return _Outcome("\n".join(lines), refusals, document, playback)


def _cmd_plan(args: argparse.Namespace) -> int:
    if (args.demo_dir is None) == (args.library is None):
        raise CliError("give a demonstration folder or --library PATTERN (one of the two)")
    if args.coverage and args.library is None:
        raise CliError("--coverage ranks the recordings of a --library; give --library too")
    speed = PLAYBACK_SPEED_FRACTION if args.speed_fraction is None else args.speed_fraction
    if args.speed_fraction is not None:  # planner.timing loads no toppra (planner.topp does)
        from planner.errors import InvalidInputError
        from planner.timing import scaled_limits

        try:
            scaled_limits(speed)  # a bad one fails before any planning
        except InvalidInputError as exc:
            raise CliError(f"--speed-fraction: {exc}") from None
    if args.csv and args.method == BOTH:
        raise CliError("--csv needs a single --method (cframe or baseline)")
    if args.library is not None and args.method == BOTH:
        raise CliError("--library plans with one --method (cframe or baseline)")
    folder = None if args.library is not None else resolve_demo_dir(args.demo_dir)
    if folder is None or not folder.is_dir():  # a missing folder: read_demonstration says so
        outcome = _planned(args, speed, folder)
    else:
        # The same request again (the same folder's files, flags and code) is answered from
        # the disk cache of planner.prepared_cache: no numpy, kinematics, kernels nor TOPP-RA.
        from planner.prepared_cache import value_cached

        request = _request(args, folder, speed)
        outcome = value_cached(
            "plan-command", _Outcome, lambda: _planned(args, speed, folder), request
        )
    return _emit(args, outcome)


def _emit(args: argparse.Namespace, outcome: _Outcome) -> int:
    """Print the outcome and write its files; the exit status."""
    print(outcome.summary)
    refusal = outcome.refusals[0]
    if args.csv and refusal is not None and not args.force:
        # Nothing is written: a failed plan must not end up on the robot by accident.
        print(
            f"motion-transfer: plan not exportable to the robot: {refusal}; nothing "
            "written (--force writes the CSV anyway, with a .UNCHECKED.txt file beside it)",
            file=sys.stderr,
        )
        return EXIT_FAILED_CHECKS
    if args.out and outcome.document is not None:
        _write_output(Path(args.out), outcome.document)
        print(f"wrote {args.out}")
    if args.csv and outcome.playback is not None:
        csv_path = Path(args.csv)
        _write_output(csv_path, outcome.playback)
        print(f"wrote {args.csv}")
        # The CSV cannot carry the mark (a comment line breaks Rethink's playback reader).
        marker = unchecked_marker_path(csv_path)
        if refusal is not None:
            _write_output(
                marker,
                f"UNCHECKED: {csv_path.name} was written with --force from a plan that did not "
                f"pass the planner's checks:\n{refusal}\n",
            )
            print(f"wrote {marker} (the plan failed its checks)")
        else:
            marker.unlink(missing_ok=True)  # an old mark must not stay beside a checked file
    return EXIT_FAILED_CHECKS if any(r is not None for r in outcome.refusals) else 0


def unchecked_marker_path(csv_path: Path) -> Path:
    """The file marking ``csv_path`` as forced: ``plan.csv`` → ``plan.UNCHECKED.txt``."""
    return csv_path.with_name(f"{csv_path.stem}.UNCHECKED.txt")


def add_parser(subparsers: Any) -> None:
    """Register ``plan``."""
    plan = subparsers.add_parser(
        "plan",
        help="plan a demonstration for new containers",
        epilog="The planner's kernels run interpreted while a request is short (no numba "
        "start-up) and compiled after; MOTION_TRANSFER_KERNELS=compiled|python|auto chooses "
        "(the plans are the same to the bit).",
    )
    plan.add_argument(
        "demo_dir",
        nargs="?",
        help="demonstration folder (or a shipped demonstration's name); or give --library",
    )
    plan.add_argument(
        "--library",
        nargs="+",
        metavar="PATTERN",
        help="plan from a library instead: folders, shipped names or quoted globs "
        "('recordings/*'); the recordings are ranked for the instance and tried in turn "
        "(needs --primary, --passive, --x, --y)",
    )
    plan.add_argument(
        "--coverage",
        help="with --library: a coverage.json of the library, so recordings that passed "
        "most in the instance's region are tried first",
    )
    add_budget_arguments(plan)
    recorded = "(default: the demonstration's own)"
    plan.add_argument("--primary", help=f"preset name or a,b,n,h in metres {recorded}")
    plan.add_argument("--passive", help=f"preset name or a,b,n,h in metres {recorded}")
    workspace = "; inside the table's workspace, as the API's passive_pose"
    plan.add_argument("--x", type=float, help=f"passive x on the table [m] {recorded}{workspace}")
    plan.add_argument("--y", type=float, help=f"passive y on the table [m] {recorded}{workspace}")
    plan.add_argument(
        "--yaw", type=float, help=f"passive yaw [rad] {recorded}; one turn either way, in ±2π"
    )
    plan.add_argument("--method", default="cframe", help=f"cframe | baseline | {BOTH}")
    plan.add_argument(
        "--task",
        help="declare the demonstration's task: pour | scoop (default: task.json, else recognised)",
    )
    plan.add_argument(
        "--tool",
        help="the scooping tool of the new instance: a tool preset (spoon, ladle, mug) or "
        "shape,a,b,n,h[,handle_length] in metres (default: the demonstration's, declared or "
        "estimated)",
    )
    plan.add_argument(
        "--tilt-threshold",
        type=float,
        default=TILT_THRESHOLD_DEG,
        help=f"tilt of the primary from vertical at which it pours [deg] (default "
        f"{TILT_THRESHOLD_DEG:g}; strictly between 0 and 180)",
    )
    plan.add_argument(
        "--no-reroute",
        action="store_true",
        help="fail instead of re-routing the approach to the first guiding pose through "
        "another arm configuration when the screws cannot be followed",
    )
    plan.add_argument(
        "--lip-rule",
        choices=("demonstration", "paper"),
        default="demonstration",
        help="the new primary's lip: the valid lip placed like the demonstrated one "
        "(default) or the paper's rule",
    )
    plan.add_argument(
        "--no-search",
        action="store_true",
        help="plan only the first C-frame candidate (no other lips, headings, lifts, narrowing)",
    )
    plan.add_argument(
        "--allow-non-pour",
        action="store_true",
        help="plan even if the demonstration does not look like its task (a pour into its "
        "passive, a scoop from it) or its task is unclear",
    )
    plan.add_argument(
        "--speed-fraction",
        type=float,
        default=None,
        help="playback speed as a fraction of the joint velocity and acceleration limits, "
        "in [0.01, 1] (default 0.3); the JSON's row times use the same clock",
    )
    plan.add_argument("--out", help="write the plan as JSON here")
    plan.add_argument(
        "--csv",
        help="write a Baxter playback CSV here (only for a plan that passed every check)",
    )
    plan.add_argument(
        "--force",
        action="store_true",
        help="write the CSV even for a plan that failed its checks, marked by a "
        "<name>.UNCHECKED.txt file beside it",
    )
    plan.set_defaults(func=_cmd_plan)
