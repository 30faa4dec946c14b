"""Compliance map: how far a 1 N tool force moves the tool and its RCM point, over (R0, phi).

For each grid pose about the scenario's RCM (its convention), the configuration is the initial
cost's optimum on the self-motion manifold (``ik.self_motion_optimum``), moved onto the loaded
manifold when the scenario has a load (``equilibrium.project_to_pose_loaded``); there
``controllers.model.equilibrium.compliance`` gives the 3x3 compliance C of the pose of O_m per
wrench at O_m (springs, gravity pre-stress, servo stiffness). Reported per pose:

* ``tool_mm_per_n``: the largest displacement of O_m under 1 N at O_m, any direction:
  sqrt(max eig(C_xx C_xx^T)) (C_xx the 2x2 position block);
* ``rcm_mm_per_n``: the largest displacement of the tool's point at the RCM (O_m + R0 t, t the
  tool axis) under 1 N applied there: the force's moment about O_m included;
* ``min_stiffness_n_per_mm``: the smallest eigenvalue of the 2x2 translational stiffness
  (C_xx^-1) at O_m.

Poses whose loaded equilibrium is not admissible (slack cable, spring below free length,
unstable) or not reachable are NaN and counted.

A stack of crosses with a load is mapped as the paper's robot is (its loaded equilibrium);
without one at its gravity-free equilibrium: C = D K^-1 D^T with K the Hessian of its
springs' and servos' energy (``controllers.model.dynamics.stiffness_matrix``, the paper's
formula without the loads' pre-stress) and D = d pose/dz.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from controllers.errors import TensegrityError
from controllers.laws import ik
from controllers.model import dynamics
from controllers.model.equilibrium import (
    NoEquilibriumError,
    compliance,
    equilibrium_loaded,
    project_to_pose_loaded,
)
from controllers.model.stack import Stack
from controllers.model.stack_coordinates import pose_jacobian
from tensegrity_sim.config.path import pose_from_rcm, tool_axis
from tensegrity_sim.io.progress import Progress

if TYPE_CHECKING:
    from tensegrity_sim.config.scenario import Scenario

__all__ = ["ComplianceMap", "compliance_map", "plot_compliance"]


class ComplianceMap(NamedTuple):
    """The map over the grid (R0 rows, phi columns).

    Attributes:
        R0: Tool distances [m], shape (n,).
        phi: Orientations [rad], shape (m,).
        stiffness: Cartesian stiffness at O_m [N/m, N, N m/rad], shape (n, m, 3, 3) (NaN where
            not admissible).
        tool_mm_per_n: Worst-direction displacement of O_m per N at O_m [mm/N], (n, m).
        rcm_mm_per_n: Worst-direction displacement of the tool's RCM point per N there
            [mm/N], (n, m).
        min_stiffness_n_per_mm: Smallest translational stiffness at O_m [N/mm], (n, m).
        reason: Why a pose is NaN ("" where admissible), shape (n, m).
    """

    R0: np.ndarray
    phi: np.ndarray
    stiffness: np.ndarray
    tool_mm_per_n: np.ndarray
    rcm_mm_per_n: np.ndarray
    min_stiffness_n_per_mm: np.ndarray
    reason: np.ndarray

    def to_json(self) -> dict:
        """Plain data (NaN as None)."""

        def clean(a):
            return [None if not np.isfinite(v) else float(v) for v in np.ravel(a)]

        return {
            "R0_m": self.R0.tolist(), "phi_rad": self.phi.tolist(),
            "shape": list(self.tool_mm_per_n.shape),
            "tool_mm_per_N": clean(self.tool_mm_per_n), "rcm_mm_per_N": clean(self.rcm_mm_per_n),
            "min_stiffness_N_per_mm": clean(self.min_stiffness_n_per_mm),
            "stiffness_3x3_row_major": clean(self.stiffness),
            "not_admissible": int(np.sum(self.reason != "")),
        }  # fmt: skip


def compliance_map(
    scenario: Scenario,
    R0: np.ndarray,
    phi: np.ndarray,
    progress: bool | None = None,
) -> ComplianceMap:
    """The compliance map of the scenario's robot, load and RCM over the grid R0 x phi.

    Args:
        scenario: The scenario (robot, RCM, convention, load, initial cost).
        R0: Tool distances [m], shape (n,).
        phi: Orientations [rad], shape (m,).
        progress: Show a progress bar.
    """
    from tensegrity_sim.runs.loop import build_cost

    p, ld, mass = scenario.params, scenario.load(), scenario.mass_model()
    loaded = scenario.has_load()
    cost = build_cost(scenario, scenario.initial.cost)
    rcm, conv = scenario.path.rcm, scenario.path.convention
    n, m = len(R0), len(phi)
    K = np.full((n, m, 3, 3), np.nan)
    tool, at_rcm, kmin = (np.full((n, m), np.nan) for _ in range(3))
    reason = np.full((n, m), "", dtype=object)
    with Progress(n * m, "compliance", enabled=progress) as bar:
        for i, r0 in enumerate(R0):
            for j, ph in enumerate(phi):
                bar.update(i * m + j + 1)
                x = pose_from_rcm(r0, ph, rcm, conv)
                if isinstance(p, Stack) and not loaded:
                    try:
                        C = _stack_compliance(ik.self_motion_optimum(x, p, cost), p)
                    except TensegrityError as e:
                        reason[i, j] = str(e).split(":")[0] or "unreachable"
                        continue
                    K[i, j], tool[i, j], at_rcm[i, j], kmin[i, j] = _figures(C, r0, ph, conv)
                    continue
                try:
                    q = ik.self_motion_optimum(x, p, cost)
                    if loaded:
                        q = project_to_pose_loaded(q, x, p, ld, mass)
                    eq = equilibrium_loaded(q, p, ld, mass)
                except (NoEquilibriumError, TensegrityError) as e:
                    reason[i, j] = str(e).split(":")[0] or "unreachable"
                    continue
                if eq.problems:
                    reason[i, j] = "; ".join(eq.problems)
                    continue
                C = compliance(eq, p).compliance
                K[i, j], tool[i, j], at_rcm[i, j], kmin[i, j] = _figures(C, r0, ph, conv)
    return ComplianceMap(np.asarray(R0), np.asarray(phi), K, tool, at_rcm, kmin, reason)


def _figures(C: np.ndarray, r0: float, ph: float, conv: str):
    """(stiffness, O_m [mm/N], the RCM point [mm/N], smallest stiffness [N/mm]) of C."""
    Cxx = C[:2, :2]
    tool = np.sqrt(np.linalg.eigvalsh(Cxx @ Cxx.T).max()) * 1e3
    rx, ry = float(r0) * tool_axis(ph, conv)
    G = np.array([[1.0, 0.0], [0.0, 1.0], [-ry, rx]])  # force at P -> wrench at O_m
    CP = G.T @ C @ G  # and the pose change -> motion of P (the same map)
    at_rcm = np.abs(np.linalg.eigvalsh(0.5 * (CP + CP.T))).max() * 1e3
    kmin = np.linalg.eigvalsh(np.linalg.inv(Cxx)).min() * 1e-3
    return np.linalg.inv(C), tool, at_rcm, kmin


def _stack_compliance(q: np.ndarray, stack: Stack) -> np.ndarray:
    """The 3x3 compliance of a stack's pose at O_m at the gravity-free equilibrium of q:
    D K^-1 D^T (springs and servos held at their set-points)."""
    z0, u0 = dynamics.equilibrium(q, stack)
    K = dynamics.stiffness_matrix(z0, u0, stack)
    _, D = pose_jacobian(z0, stack)
    C = D @ np.linalg.solve(K, D.T)
    return 0.5 * (C + C.T)


def plot_compliance(cm: ComplianceMap, scenario: Scenario, out_stem: str) -> list[str]:
    """Three maps side by side (tool, RCM point, stiffness) with the path; PNG and SVG.

    Args:
        cm: The map.
        scenario: Its scenario (the path's waypoints are drawn).
        out_stem: Output path without suffix.

    Returns:
        The written files.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tensegrity_sim.analyses.workspace_figures import _save_figure

    ph = np.degrees(cm.phi)
    r = cm.R0 * 1e3
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6), constrained_layout=True)
    panels = (
        (cm.tool_mm_per_n, "O_m under 1 N at O_m, worst direction [mm/N]"),
        (cm.rcm_mm_per_n, "tool point at the RCM under 1 N there [mm/N]"),
        (cm.min_stiffness_n_per_mm, "smallest translational stiffness at O_m [N/mm]"),
    )
    wp = scenario.path.waypoints
    for ax, (data, title) in zip(axes, panels, strict=True):
        im = ax.pcolormesh(ph, r, data, shading="nearest", cmap="viridis")
        fig.colorbar(im, ax=ax)
        ax.plot([np.degrees(w.phi) for w in wp], [w.R0 * 1e3 for w in wp], "w-", lw=1.5)
        ax.set_xlabel("phi [deg]")
        ax.set_ylabel("R0 [mm]")
        ax.set_title(title, fontsize=10)
    ld = scenario.load()
    fig.suptitle(
        f"{scenario.name}: compliance (gravity {list(ld.gravity)} m/s^2, payload "
        f"{scenario.mass_model().payload:g} kg, convention {scenario.path.convention}); "
        "white: the path; blank: not admissible under the load"
    )
    files = [str(_save_figure(fig, f"{out_stem}.{ext}")) for ext in ("png", "svg")]
    plt.close(fig)
    return files
