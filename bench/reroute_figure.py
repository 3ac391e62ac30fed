"""Figure of one re-routed plan: demonstration #1 replayed (baseline) with the bowl in front
and to the right of the robot, where the direct screws run the wrist into its limits.

Writes ``assets/figures/reroute_example.png``: the tool path seen from above and from the
side (direct attempt and re-routed plan), the wrist joints w1 and w2 against their limits,
and the held container's tilt from vertical. Run: ``.venv/bin/python bench/reroute_figure.py``.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from planner.data import ASSETS_DIR, DATA_ROOT, DEMONSTRATIONS_DIR
from planner.demonstration import read_demonstration
from planner.motion import JointPath, plan_through_poses
from planner.options import motion_options
from planner.robot import load_left_arm
from planner.transfer import Method, TaskInstance, prepare_demonstration, transfer_guiding_poses

OUT = ASSETS_DIR / "figures" / "reroute_example.png"
PASSIVE_XY = (0.759, -0.124)


def _tilt_deg(path: JointPath) -> np.ndarray:
    """Tilt from vertical of the side-grasped container's axis (tool −x)."""
    return np.degrees(np.arccos(np.clip(-path.T_world_gripper[:, 2, 0], -1.0, 1.0)))


def main() -> None:
    arm = load_left_arm()
    prepared = prepare_demonstration(read_demonstration(DEMONSTRATIONS_DIR / "demo1_soup_can_bowl"))
    task = prepared.demo.task
    instance = TaskInstance.on_table(task.primary, task.passive, *PASSIVE_XY, 0.0)
    goals = transfer_guiding_poses(prepared, instance, Method.BASELINE).T_world_gripper
    direct = plan_through_poses(arm, prepared.q_start, goals, motion_options(reroute=False))
    rerouted = plan_through_poses(arm, prepared.q_start, goals)
    assert rerouted.rerouted and rerouted.converged, rerouted.message

    fig = Figure(figsize=(13, 8.5), layout="constrained")
    axes = fig.subplots(2, 2)
    first = rerouted.goal_rows[0]
    for ax, (i, j, label) in zip(axes[0], ((0, 1, "y"), (0, 2, "z")), strict=True):
        P = rerouted.T_world_gripper[:, :3, 3]
        D = direct.T_world_gripper[:, :3, 3]
        ax.plot(D[:, i], D[:, j], color="tab:red", lw=2, label=f"direct: {direct.status.value}")
        ax.plot(
            P[: first + 1, i],
            P[: first + 1, j],
            color="tab:orange",
            lw=2,
            label="re-routed approach (tilt held, yaw and position free)",
        )
        ax.plot(P[first:, i], P[first:, j], color="tab:blue", lw=2, label="screws from there")
        G = goals[:, :3, 3]
        ax.scatter(G[:, i], G[:, j], color="k", s=18, zorder=3, label="guiding poses")
        ax.scatter(P[0, i], P[0, j], marker="s", color="k", s=40, zorder=3, label="start")
        ax.set_xlabel("x [m]")
        ax.set_ylabel(f"{label} [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axes[0, 0].set_title("tool path from above")
    axes[0, 1].set_title("tool path from the side")
    axes[0, 0].legend(fontsize=8, loc="best")

    ax = axes[1, 0]
    for k, name, color in ((5, "w1", "tab:green"), (6, "w2", "tab:purple")):
        ax.plot(direct.q[:, k], color=color, ls="--", label=f"{name} direct")
        ax.plot(rerouted.q[:, k], color=color, label=f"{name} re-routed")
        for limit in (arm.lower[k], arm.upper[k]):
            ax.axhline(limit, color=color, lw=0.8, alpha=0.5)
    ax.axvline(first, color="0.5", lw=0.8)
    ax.set_xlabel("path step")
    ax.set_ylabel("joint [rad]")
    ax.set_title("wrist joints (thin lines: their limits; grey: first guiding pose reached)")
    ax.legend(fontsize=8, ncol=2)
    ax.grid(alpha=0.3)

    ax = axes[1, 1]
    ax.plot(_tilt_deg(direct), color="tab:red", ls="--", label="direct")
    ax.plot(_tilt_deg(rerouted), color="tab:blue", label="re-routed")
    ax.axvline(first, color="0.5", lw=0.8)
    ax.set_xlabel("path step")
    ax.set_ylabel("container tilt from vertical [deg]")
    ax.set_title("held container's tilt (the pour is the peak)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)

    fig.suptitle(
        f"Demonstration #1, baseline, bowl at ({PASSIVE_XY[0]}, {PASSIVE_XY[1]}) m: "
        f"direct {direct.goals_reached}/{len(goals)} guiding poses; re-routed "
        f"{rerouted.goals_reached}/{len(goals)}"
    )
    OUT.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT, dpi=90)
    print(f"wrote {OUT.relative_to(DATA_ROOT)}")


if __name__ == "__main__":
    main()
