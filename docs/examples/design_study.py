"""The design study's figures and tables (docs/design-study.md), from the robot files and the
outputs of the study's commands.

    python docs/examples/design_study.py stills                 # docs/design-study-stacks.png
    python docs/examples/design_study.py workspaces DIR...      # docs/design-study-workspaces.png
    python docs/examples/design_study.py compliance             # the compliance table
    python docs/examples/design_study.py runs DIR5 DIR50        # a tracking table (Eq. 14, QP)
    python docs/examples/design_study.py tension                # the tension-feasible table
    python docs/examples/design_study.py pulls DIRHOLD DIRRAMP  # plant vs model pulls
    python docs/examples/design_study.py regions DIR...         # the tension-feasible regions

``workspaces`` reads the ``workspace.json`` of each stack's ``tensegrity-sim workspace`` folder
(DIR...: one per stack, in the order of ``STACKS``); ``runs`` the two ``compare`` folders of
scenarios/design_stacks.toml and design_stacks_50mms.toml.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
STACKS = ("paper", "cables_bars", "bars_cables_cables", "tapered3", "four_stage")
RCM = (0.0, 0.5)


def _robot(name: str):
    from controllers.model.robotfile import load_robot

    return load_robot(ROOT / "scenarios" / "robots" / f"{name}.toml")


def _q_at_a(robot) -> np.ndarray:
    """The h_a-optimal configuration at the path's first waypoint A (R0 = 235 mm, phi = 0)."""
    from controllers.laws import ik, registry
    from tensegrity_sim.config.path import pose_from_rcm

    x = pose_from_rcm(0.235, 0.0, RCM, "paper")
    return ik.self_motion_optimum(x, robot, registry.make_cost("joint_limits", robot))


def stills(out: Path = ROOT / "docs" / "design-study-stacks.png") -> None:
    """A front view of each stack at A (its h_a optimum), side by side, with its label."""
    import mujoco
    from PIL import Image, ImageDraw

    from tensegrity_sim.plant.mjcf import ROBOT_FILE, robot_xml, scene_xml
    from tensegrity_sim.plant.stack_plant import make_plant

    tiles = []
    for name in STACKS:
        robot = _robot(name)
        plant = make_plant(robot)
        plant.reset(_q_at_a(robot))
        with tempfile.TemporaryDirectory() as tmp:
            (Path(tmp) / ROBOT_FILE).write_text(robot_xml(robot))
            (Path(tmp) / "scene.xml").write_text(scene_xml(ROBOT_FILE, RCM))
            m = mujoco.MjModel.from_xml_path(str(Path(tmp) / "scene.xml"))
        d = mujoco.MjData(m)
        d.qpos[:] = plant.data.qpos
        mujoco.mj_forward(m, d)
        with mujoco.Renderer(m, height=600, width=800) as r:
            r.update_scene(d, camera="front")
            img = Image.fromarray(r.render()).crop((200, 60, 600, 600))
        label = name if name != "paper" else "paper (Table 1)"
        ImageDraw.Draw(img).text((10, 8), f"{label}: N = {len(plant.ids.actuator) // 2}",
                                 fill=(0, 0, 0), font_size=18)  # fmt: skip
        tiles.append(img)
    sheet = Image.new("RGB", (sum(t.width for t in tiles), tiles[0].height), "white")
    x = 0
    for t in tiles:
        sheet.paste(t, (x, 0))
        x += t.width
    sheet.save(out)
    print(f"wrote {out}")


def workspaces(dirs: list[str], out: Path = ROOT / "docs" / "design-study-workspaces.png") -> None:
    """The reachable (R0, phi) sets of the stacks overlaid, the path on top; a table row each:
    reachable share of the grid, its area, the path's least margins."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 5.2), layout="constrained")
    print("| stack | reachable share of the grid | area [mm deg] | least self-motion extent on "
          "the path [mm] | least joint margin on the path [mm] | least room to grow / shrink "
          "R0 [mm] |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- |")
    for name, d, col in zip(STACKS, dirs, plt.cm.tab10.colors, strict=False):
        w = json.loads((Path(d) / "workspace.json").read_text())
        m = w["maps"][0]
        R0, phi = np.array(m["R0_mm"]), np.array(m["phi_deg"])
        ok = np.array(m["reachable"], dtype=float)
        ax.contour(phi, R0, ok, levels=[0.5], colors=[col], linewidths=1.8)
        ax.plot([], [], color=col, label=name)
        cell = (R0[1] - R0[0]) * (phi[1] - phi[0])
        c = w["path"]["closest"]

        def v(key, c=c):
            x = c[key]["value"]
            return "> 60" if x is None else f"{x:.1f}"

        print(f"| {name} | {100 * ok.mean():.1f} % | {ok.sum() * cell:.0f} | "
              f"{v('self_motion_arc_mm')} | {v('best_joint_margin_mm')} | "
              f"{v('radial_clearance_out_mm')} / {v('radial_clearance_in_mm')} |")  # fmt: skip
    path = w["path"]
    ax.plot(path["phi_deg"], path["R0_mm"], "k-", lw=2, label="path ABCDEA")
    ax.set_xlabel("tool angle φ [deg]")
    ax.set_ylabel("tool distance R0 from the RCM [mm]")
    ax.set_title("Reachable workspaces about the paper's RCM (boundaries), convention 'paper'")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


def compliance() -> None:
    """The tool's compliance at the path's waypoints (h_a optimum, gravity-free), per stack."""
    from tensegrity_sim.analyses.compliance import compliance_map
    from tensegrity_sim.config.scenario import load_scenario

    base = load_scenario(ROOT / "scenarios" / "design_stacks.toml")
    R0, phi = np.array([0.2, 0.235]), np.radians([-35.0, 0.0, 35.0])
    print("| stack | O_m per N at O_m [mm/N], median / max | RCM point per N [mm/N], median / "
          "max | smallest stiffness at O_m [N/mm] |")  # fmt: skip
    print("| --- | --- | --- | --- |")
    for name in STACKS:
        s = base if name == "paper" else base.with_overrides(
            {"robot.file": f"robots/{name}.toml"})  # fmt: skip
        cm = compliance_map(s, R0, phi)
        t, r, k = cm.tool_mm_per_n, cm.rcm_mm_per_n, cm.min_stiffness_n_per_mm
        print(f"| {name} | {np.nanmedian(t):.2f} / {np.nanmax(t):.2f} | {np.nanmedian(r):.2f} / "
              f"{np.nanmax(r):.2f} | {np.nanmin(k):.3f} |")  # fmt: skip


def runs(dir5: str, dir50: str) -> None:
    """Eq. 14's tracking errors, pulls, saturation and cost at 5 and 50 mm/s, per stack."""
    print("| stack | speed | mean / max radius error [mm] | mean angle error [deg] | min cable "
          "pull [N] | slack ticks [%] | saturated [% ticks] | QP solved [% ticks] | wall time "
          "[s] |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name in STACKS:
        for d, speed in ((dir5, 5), (dir50, 50)):
            s = json.loads((Path(d) / name / "summary.json").read_text())
            pull = round(s["min_cable_tension_N"], 2) + 0.0  # a slack cable: 0, not -0.00
            slack, sat = s["health"]["slack_fraction"], s["saturation_any_fraction"]
            rep = s.get("controller_report") or {}  # tension_qp's counters
            qp = f"{100 * rep['qp_ticks'] / rep['ticks']:.1f}" if "qp_ticks" in rep else "—"
            print(f"| {name} | {speed} mm/s | {s['mean_radius_error_mm']:.3f} / "
                  f"{s['max_radius_error_mm']:.2f} | {s['mean_angle_error_deg']:.3f} | "
                  f"{pull:.2f} | {100 * slack:.1f} | {100 * sat:.1f} | {qp} | "
                  f"{s['wall_time_s']:.1f} |")  # fmt: skip


WAYPOINTS = {"A": (0.235, 0.0), "B": (0.235, -35.0), "C": (0.2, -35.0), "D": (0.2, 35.0),
             "E": (0.235, 35.0)}  # fmt: skip
"""The path's corners: R0 [m], phi [deg] (convention ``paper``, B at -35 deg)."""
T_MINS = (1.0, 3.0, 5.0)  # [N] the least pulls asked of every cable


def tension(n: int = 256, seeds: tuple[int, ...] = (0, 1, 2, 3, 4)) -> None:
    """The sampled tension-feasible self-motion at the path's corners, per stack
    (``controllers.laws.stack_feasible``, gravity-free pulls): the admissible draws of seed
    0, the share of them holding T_MINS, and the best least pull found over ``seeds`` (least /
    largest across the seeds; the paper's robot also exactly, ``controllers.model.feasible``)."""
    from controllers.laws.stack_feasible import sample_self_motion
    from controllers.model.feasible import best_min_pulls
    from controllers.model.params import Params
    from controllers.model.stack import Stack

    print("| stack | d | corner | admissible of " + str(n) + " draws | share holding "
          + " / ".join(f"{t:g}" for t in T_MINS) + " N | best least pull found, seeds "
          f"{seeds[0]}–{seeds[-1]} [N] | exact [N] |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name in STACKS:
        robot = _robot(name)
        stack = Stack.from_params(robot) if isinstance(robot, Params) else robot
        for corner, (R0, phi) in WAYPOINTS.items():
            x = pose_from_rcm_paper(R0, np.radians(phi))
            share = [sample_self_motion(x, stack, t, n=n, rounds=0) for t in T_MINS]
            best = [sample_self_motion(x, stack, 0.0, n=n, seed=s).best_min_pull for s in seeds]
            exact = (f"{best_min_pulls(x[None], robot).pull[0]:.3f}"
                     if isinstance(robot, Params) else "—")  # fmt: skip
            print(f"| {name} | {share[0].dimension} | {corner} | {share[0].admissible} | "
                  + " / ".join(f"{100 * r.fraction_feasible:.0f} %" for r in share)
                  + f" | {min(best):.3f} / {max(best):.3f} | {exact} |")  # fmt: skip


def regions(dirs: list[str]) -> None:
    """The tension-feasible region about the RCM per stack, from each stack's ``tensegrity-sim
    workspace`` folder (DIR...: in the order of ``STACKS``): the grid's share where some
    (sampled) self-motion holds T_min, the largest T_min the path admits and where, and the
    least sampled share of the self-motion holding T_min on the path (stacks only)."""
    print("| stack | map | grid poses holding T_min | largest T_min the path admits [N], at "
          "(R0 [mm], φ [deg]) | least share of the sampled self-motion holding T_min on the "
          "path |")  # fmt: skip
    print("| --- | --- | --- | --- | --- |")
    for name, d in zip(STACKS, dirs, strict=True):
        t = json.loads((Path(d) / "workspace.json").read_text())["tension"]
        m, w = t["map"], t["path"]["worst"]
        kind = "sampled" if "sampled" in m else "exact"
        share = t["path"].get("share_feasible")
        least = "—" if share is None else f"{100 * min(v for v in share if v is not None):.0f} %"
        at = w["at"]
        print(f"| {name} | {kind}, {len(m['R0_mm'])} × {len(m['phi_deg'])}, T_min = "
              f"{m['min_pull_N']:g} N | {100 * m['fraction_feasible']:.1f} % | "
              f"{w['largest_feasible_min_pull_N']:.2f} at ({at['R0_mm']:.0f}, "
              f"{at['phi_deg']:+.1f}) | {least} |")  # fmt: skip


def pulls(dir_hold: str, dir_ramp: str) -> None:
    """The plant's least pulls against the law's model (the gravity-free pulls at the measured
    lengths) under ``hold`` and ``ramp`` drives, from two ``compare`` folders of
    scenarios/design_stacks_qp.toml, after the first second."""
    from controllers.model import stack_statics as ss
    from controllers.model.dynamics import ServoGains
    from controllers.model.params import Params
    from controllers.model.stack import Stack

    print("| stack | drive | plant's least pull [N] | model's least pull [N] | plant − model "
          "[N], least / largest | kp ρ̇ Δt, largest [N] | the gap against −kp ρ̇ Δt: "
          "correlation, slope |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name in STACKS:
        robot = _robot(name)
        stack = Stack.from_params(robot) if isinstance(robot, Params) else robot
        acts = ("b1", "b2", "c1", "c2") if isinstance(robot, Params) else stack.actuator_names
        cab = list(stack.cable_actuators)
        for d, drive in ((dir_hold, "hold"), (dir_ramp, "ramp")):
            with (Path(d) / name / "timeseries.csv").open() as f:
                head = f.readline().strip().split(",")
                data = np.loadtxt(f, delimiter=",", ndmin=2)
            col = {h: i for i, h in enumerate(head)}
            t = data[:, col["t"]]
            q = data[:, [col[f"rho_{a}"] for a in acts]]
            plant = data[:, [col[f"tension_{acts[i]}"] for i in cab]]
            rate = data[:, [col[f"qdot_{acts[i]}"] for i in cab]]
            model = ss.tensions(q, stack).actuators[:, cab]
            late = t >= 1.0
            gap, step = (plant - model)[late], -ServoGains.kp_cable * rate[late] * (t[1] - t[0])
            r = np.corrcoef(gap.ravel(), step.ravel())[0, 1]
            slope = float(gap.ravel() @ step.ravel() / (step.ravel() @ step.ravel()))
            print(f"| {name} | {drive} | {plant[late].min():.3f} | {model[late].min():.3f} | "
                  f"{gap.min():+.3f} / {gap.max():+.3f} | {np.abs(step).max():.3f} | "
                  f"{r:.3f}, {slope:.2f} |")  # fmt: skip


def pose_from_rcm_paper(R0: float, phi: float) -> np.ndarray:
    """The pose [x, y, phi] of O_m for a tool R0 [m] from the paper's RCM at phi [rad]."""
    from tensegrity_sim.config.path import pose_from_rcm

    return pose_from_rcm(R0, phi, RCM, "paper")


if __name__ == "__main__":
    cmd, *rest = sys.argv[1:] or ["stills"]
    {"stills": lambda: stills(), "workspaces": lambda: workspaces(rest),
     "compliance": compliance, "runs": lambda: runs(*rest), "tension": tension,
     "pulls": lambda: pulls(*rest), "regions": lambda: regions(rest)}[cmd]()  # fmt: skip
