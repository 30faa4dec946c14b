"""Plug-ins: a control law and a cost defined in this file, registered by name, used from a
scenario file in process and through the CLI in a subprocess; and the errors of bad settings.

The plug-in part (everything above the tests) is what a new law and a new cost need: a
``Controller`` subclass and its ``LawSettings``, a cost class and its ``CostSettings``, and a
function registering them, named in the scenario as ``plugins = ["test_plugins:register"]``.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest

from controllers.errors import ConfigError
from controllers.laws.base import Controller
from controllers.laws.registry import (
    CONTROLLERS,
    COSTS,
    make_controller,
    register_cost,
    register_law,
    unregister_cost,
    unregister_law,
)
from controllers.laws.settings import CostSettings, LawSettings, Setting, setting
from controllers.laws.task import WithCost
from controllers.laws.units import PAPER_GAINS_SI, k_from_paper
from controllers.model import checks, tomlio
from controllers.model.kinematics import forward, jacobian
from controllers.model.linalg import null_vector, pinv_3x4
from controllers.model.params import Params
from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.runs.loop import COLUMNS, build_controller, simulate

ROOT = Path(__file__).resolve().parents[3]
PAPER = ROOT / "scenarios" / "paper_fig3.toml"
PLUGIN = f"{__name__}:register"  # this module, as the scenario names it

# --- the plug-in: a cost -----------------------------------------------------------------------


@dataclass(frozen=True)
class QuarticCentreCost:
    """h_4 = w/4 sum_i ((q_i - c_i) / r_i)^4, c_i and r_i the centre and half-length of stroke i
    [dimensionless]: flat in the middle of the box, steep near its walls.

    Attributes:
        params: Robot parameters.
        w: Weight [dimensionless].
    """

    params: Params
    w: float = 1.0
    unit: ClassVar[str] = "1"
    gradient_unit: ClassVar[str] = "1/m"
    h_paper_to_si: ClassVar[float] = 1.0  # dimensionless in both unit systems
    k_units: ClassVar[tuple[str, str]] = ("mm²/s", "m²/s")

    def _cr(self) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = np.asarray(self.params.q_min), np.asarray(self.params.q_max)
        return 0.5 * (lo + hi), 0.5 * (hi - lo)

    def value(self, q: np.ndarray) -> float | np.ndarray:
        """h_4(q) for q [m] of shape (4,) (a float) or (n, 4) (shape (n,))."""
        q = np.asarray(q, dtype=float)
        c, r = self._cr()
        h = 0.25 * self.w * np.sum(((q - c) / r) ** 4, axis=-1)
        return float(h) if q.ndim == 1 else h

    def gradient(self, q: np.ndarray) -> np.ndarray:
        """dh_4/dq_i = w (q_i - c_i)^3 / r_i^4 [1/m], shape of q."""
        c, r = self._cr()
        return self.w * (np.asarray(q, dtype=float) - c) ** 3 / r**4

    def gradient_list(self, q: list[float]) -> list[float]:
        """``gradient`` on 4 floats."""
        return self.gradient(np.asarray(q)).tolist()


@dataclass(frozen=True)
class QuarticCentreSettings(CostSettings):
    """Scenario key of cost "quartic_centre": its weight ``w``."""

    w: float = setting(1.0, Setting.number(lo=0.0, hi=100.0, doc="weight of h_4"))
    symbol: ClassVar[str] = "h_4"


# --- the plug-in: a law --------------------------------------------------------------------------


class DampedDescent(Controller):
    """qdot = J^T (J J^T + lam^2 I)^-1 P (x - x*) - k_h n n^T grad h, written with numpy
    (``velocity``; the base class derives ``velocity_list``) and counting its ticks.

    Built as ``DampedDescent(params, settings)``: the base class keeps both (and checks the
    settings' class); the law reads its values from its frozen settings."""

    def __init__(self, params: Params, settings: DampedDescentSettings | None = None) -> None:
        super().__init__(params, settings)
        self.cost = self.settings.build_cost(params)  # the chosen cost, with its keys
        self.ticks = 0

    def velocity(self, q, x, x_ref, xdot_ref=None) -> np.ndarray:
        """The law on ndarrays (module docstring), q [m], poses ([m], [m], [rad])."""
        s = self.settings  # frozen and validated: read where needed
        J = jacobian(q, self.params)
        qd = pinv_3x4(J, s.lam) @ (-np.asarray(s.gains) * (np.asarray(x) - np.asarray(x_ref)))
        n = null_vector(J)
        self.ticks += 1
        return qd - s.k_h * n * (n @ self.cost.gradient(q))

    def report(self) -> dict[str, Any]:
        """The number of ticks."""
        return {"ticks": self.ticks}


@dataclass(frozen=True)
class DampedDescentSettings(WithCost, LawSettings):
    """Scenario keys of law "damped_descent": SI gains, the damping and the null-space gain,
    and the cost h with its own keys (``WithCost``)."""

    # not "P": a key shared with other laws must mean the same (theirs may be in paper units)
    gains: tuple[float, float, float] = setting(
        PAPER_GAINS_SI, Setting.vector(3, lo=0.0, lo_open=True, unit="1/s", doc="-diag(P), SI")
    )
    lam: float = setting(0.01, Setting.number(lo=0.0, hi=0.5, doc="DLS factor [-]"))
    k_h: float = setting(0.0, Setting.number(lo=0.0, hi=10.0, unit="m^2/s", doc="null gain"))

    def label(self) -> str:
        """E.g. "damped descent, lambda = 0.02, h_4"."""
        return f"damped descent, lambda = {self.lam:g}, {self.cost_settings.label()}"


def register() -> None:
    """Register the plug-in (the scenario's ``plugins`` calls it; idempotent)."""
    register_cost("quartic_centre", QuarticCentreCost, QuarticCentreSettings)
    register_law("damped_descent", DampedDescent, DampedDescentSettings)


# --- tests ---------------------------------------------------------------------------------------


@pytest.fixture
def plugin():
    """The plug-in registered for one test, removed afterwards (other tests see the built-ins)."""
    register()
    yield
    unregister_law("damped_descent")
    unregister_cost("quartic_centre")


def _scenario_file(tmp_path: Path, controller: dict[str, Any] | None = None, **top: Any) -> Path:
    """The paper's scenario, 0.5 s long, with the plug-in law and cost."""
    data = load_scenario(PAPER).to_dict()
    data["sim"]["duration"] = 0.5
    data["controller"] = controller or {
        "law": "damped_descent",
        "gains": [2.0, 2.0, 5.0],
        "lam": 0.02,
        "k_h": 0.5,
        "cost": "quartic_centre",
        "w": 2.0,
    }
    data["initial"] = {"rule": "optimal", "cost": "quartic_centre"}
    del data["compare"], data["published"]
    f = tmp_path / "plugin.toml"
    f.write_text(tomlio.dumps({"plugins": [PLUGIN], **data, **top}))
    return f


def test_plugin_law_and_cost_run_in_a_closed_loop(tmp_path, plugin):
    """The scenario's [controller] goes to the plug-in's settings; the loop runs the law (its
    velocities equal the formula), logs h of the plug-in cost and takes the law's report."""
    s = load_scenario(_scenario_file(tmp_path))
    c = s.controller
    assert type(c) is DampedDescentSettings and c.law == "damped_descent"
    assert (c.gains, c.lam, c.k_h, c.cost, c.w) == (
        (2.0, 2.0, 5.0),
        0.02,
        0.5,
        "quartic_centre",
        2.0,
    )
    assert c.label() == "damped descent, lambda = 0.02, h_4"
    assert CONTROLLERS["damped_descent"] is DampedDescent
    assert COSTS["quartic_centre"] is QuarticCentreCost

    ctl = build_controller(s)
    assert type(ctl) is DampedDescent and ctl.cost == QuarticCentreCost(s.params, 2.0)
    q = np.array([0.32, 0.30, 0.09, 0.11])
    x = forward(q, s.params)
    x_ref = x + np.array([1e-3, -2e-3, 0.01])
    J = jacobian(q, s.params)
    Jd = J.T @ np.linalg.inv(J @ J.T + 0.02**2 * np.eye(3))
    n = null_vector(J)
    grad = (
        2.0
        * (q - (np.array(s.params.q_min) + s.params.q_max) / 2) ** 3
        / ((np.array(s.params.q_max) - s.params.q_min) / 2) ** 4
    )
    want = Jd @ (-np.array([2.0, 2.0, 5.0]) * (x - x_ref)) - 0.5 * n * (n @ grad)
    np.testing.assert_allclose(ctl.velocity_list(q.tolist(), x.tolist(), x_ref.tolist()), want,
                               rtol=1e-12, atol=1e-15)  # fmt: skip

    log = simulate(s, progress=False)
    assert log.status == "ok" and log.error is None
    assert len(log.data) == round(0.5 * s.sim.control_rate) + 1
    assert log.controller_report == {"ticks": len(log.data)}
    q_log = log.data[:, [COLUMNS.index(f"rho_{a}") for a in ("b1", "b2", "c1", "c2")]]
    np.testing.assert_allclose(log.data[:, COLUMNS.index("h")],
                               QuarticCentreCost(s.params, 2.0).value(q_log))  # fmt: skip


def test_plugin_runs_through_the_cli_in_a_subprocess(tmp_path, plugin):
    """``python -m tensegrity_sim run`` in a fresh process registers the plug-in from the
    scenario's ``plugins`` key; the run folder says ok, names the law's label, and its resolved
    scenario.toml loads back to the same scenario."""
    f = _scenario_file(tmp_path)
    out = tmp_path / "run"
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), str(Path(__file__).parent)])
    proc = subprocess.run(
        [sys.executable, "-m", "tensegrity_sim", "run", str(f), "--out", str(out), "--quiet"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok"
    assert summary["controller_label"] == "damped descent, lambda = 0.02, h_4"
    assert summary["controller_report"] == {"ticks": summary["rows"]}
    assert summary["scenario"]["plugins"] == [PLUGIN]
    back = load_scenario(out / "scenario.toml")
    assert back.to_dict() == load_scenario(f).to_dict()


def test_keys_of_other_laws_are_checked_by_their_owner_and_kept(tmp_path, plugin):
    """A key of another registered law (sns's ``margin``) or of a cost not chosen (``w``) is
    validated by its owner's range and written back; a variant switching ``law`` uses it."""
    ctl = {"law": "damped_descent", "cost": "joint_limits", "margin": 0.004, "w": 2.0}
    s = load_scenario(_scenario_file(tmp_path, ctl))
    assert s.controller_extra == {"margin": 0.004, "w": 2.0}
    assert s.to_dict()["controller"]["margin"] == 0.004
    sns = s.with_overrides({"controller.law": "sns"})
    assert sns.controller.margin == 0.004 and sns.controller.law == "sns"
    assert set(sns.controller_extra) == {"gains", "lam", "k_h", "w"}  # damped_descent's, h_4's
    with pytest.raises(ConfigError, match=r"controller\.margin = 0\.2 is out of range.*0\.05\] m"):
        load_scenario(_scenario_file(tmp_path, {"law": "damped_descent", "margin": 0.2}))


@pytest.mark.parametrize(
    ("controller", "needles"),
    [
        ({"law": "nope"}, ["controller.law = 'nope'", "'damped_descent'", "'pinv'"]),
        ({"law": "damped_descent", "cost": "nope"},
         ["controller.cost = 'nope'", "'quartic_centre'", "'joint_limits'"]),
        ({"law": "damped_descent", "cost": "quartic_centre", "bogus": 1},
         ["controller.bogus: unknown key", "valid keys: law, cost, gains, lam, k_h, w"]),
        ({"law": "damped_descent", "lam": 0.9},
         ["controller.lam = 0.9 is out of range", "a finite value in [0, 0.5]"]),
        ({"law": "damped_descent", "lam": math.nan}, ["controller.lam = nan", "[0, 0.5]"]),
        ({"law": "damped_descent", "k_h": math.inf}, ["controller.k_h = inf", "[0, 10] m^2/s"]),
        ({"law": "damped_descent", "w": -1.0}, ["controller.w = -1.0", "[0, 100]"]),
        ({"law": "damped_descent", "gains": [1.0, 0.0, 1.0]},
         ["controller.gains = [1.0, 0.0, 1.0]", "3 finite values > 0"]),
        ({"law": "damped_descent", "lam": "big"},
         ["controller.lam = 'big': expected a number, got str"]),
        ({"law": "damped_descent", "cost": "joint_limits", "w": 200.0},
         ["controller.w = 200.0 is out of range", "[0, 100]"]),
    ],
)  # fmt: skip
def test_bad_plugin_settings_name_file_key_value_and_range(tmp_path, plugin, controller, needles):
    """Unknown law, cost or key and out-of-range values fail when the scenario is read."""
    f = _scenario_file(tmp_path, controller)
    with pytest.raises(ConfigError) as e:
        load_scenario(f)
    msg = str(e.value)
    assert str(f) in msg
    for n in needles:
        assert n in msg, msg


def test_bad_plugins_and_registrations_are_config_errors(tmp_path, plugin):
    """A plug-in that does not import, a name taken by other classes, and a controller
    without a velocity are ConfigErrors; registering the same classes again is harmless."""
    f = _scenario_file(tmp_path)
    data = tomllib.loads(f.read_text())
    for bad, needle in ((["no_such_module_xyz"], "no_such_module_xyz"),
                        ([f"{__name__}:nothing"], "nothing"), ("mod", "an array")):  # fmt: skip
        f.write_text(tomlio.dumps(data | {"plugins": bad}))
        with pytest.raises(ConfigError, match="plugins") as e:
            load_scenario(f)
        assert needle in str(e.value)
    register()  # idempotent

    class Other(DampedDescent):
        """Another class under a taken name."""

    with pytest.raises(ConfigError, match="already registered"):
        register_law("damped_descent", Other, DampedDescentSettings)

    class NoVelocity(Controller):
        """Neither velocity nor velocity_list."""

    with pytest.raises(ConfigError, match="velocity"):
        register_law("no_velocity", NoVelocity, DampedDescentSettings)
    assert "no_velocity" not in CONTROLLERS


def test_make_controller_and_paper_units_see_the_plugin(plugin):
    """make_controller builds the plug-in law by name from a table of its keys (the cost by
    name with its own keys), and the paper-unit conversion of k knows the plug-in cost (its
    h_paper_to_si)."""
    p = Params()
    ctl = make_controller("damped_descent", p, {"lam": 0.1, "cost": "quartic_centre", "w": 3.0})
    assert ctl.settings.lam == 0.1 and ctl.cost == QuarticCentreCost(p, 3.0)
    assert ctl.settings == DampedDescentSettings.from_mapping({"lam": 0.1, "cost": "quartic_centre",
                                                               "w": 3.0})  # fmt: skip
    assert k_from_paper(1e6, "quartic_centre") == k_from_paper(1e6, "joint_limits")
    with pytest.raises(ConfigError, match=r"controller\.lambda: unknown key; valid keys: law, "
                       r"cost, gains, lam, k_h, p1, p2"):  # fmt: skip
        make_controller("damped_descent", p, {"lambda": 0.1})


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_validators_reject_nan_and_inf(bad):
    """Every real validator rejects NaN and +-inf with file, key, value and the range."""
    for call in (
        lambda: checks.real(bad, "sec.x", "f.toml"),
        lambda: checks.nonnegative(bad, "sec.x", "f.toml"),
        lambda: checks.positive(bad, "sec.x", "f.toml", unit="m"),
        lambda: checks.vector([1.0, bad], "sec.x", 2, "f.toml"),
        lambda: Setting.number(lo=0.0, hi=1.0).check(bad, "sec.x", "f.toml"),
    ):
        with pytest.raises(ConfigError) as e:
            call()
        msg = str(e.value)
        assert msg.startswith("f.toml: sec.x = ") and "is out of range: allowed" in msg, msg
        assert "finite" in msg, msg
