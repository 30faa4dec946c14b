"""Scenario files that extend others: the merge rule, chains, errors, and the committed files."""

from __future__ import annotations

from pathlib import Path

import pytest

from tensegrity_sim import ConfigError
from tensegrity_sim.config.physics import named
from tensegrity_sim.config.scenario import load_scenario

SCEN = Path(__file__).resolve().parents[3] / "scenarios"
PAPER = SCEN / "paper_fig3.toml"
SETUP = SCEN / "fig3_setup.toml"
NAMES_AND_FIGURES = ("name", "description", "published")


def _without(d: dict, keys=NAMES_AND_FIGURES) -> dict:
    return {k: v for k, v in d.items() if k not in keys}


def _write(folder: Path, name: str, text: str) -> Path:
    f = folder / name
    f.parent.mkdir(parents=True, exist_ok=True)
    f.write_text(text)
    return f


def test_every_committed_scenario_loads():
    """Every file in scenarios/ resolves and validates; none keeps an ``extends`` key."""
    files = sorted(SCEN.glob("*.toml"))
    assert len(files) >= 7
    for f in files:
        s = load_scenario(f)
        assert "extends" not in s.to_dict() and "extends" not in s.to_toml()


def test_paper_fig3_is_the_setup_plus_the_published_figures():
    """paper_fig3.toml adds only its name, description, the paper's figures and the standard
    physics (docs/integration.md) to the set-up: under the set-up's own (legacy) physics it
    is the set-up, and the set-up under the standard physics is it."""
    paper, setup = load_scenario(PAPER, named("legacy")), load_scenario(SETUP)
    assert paper.hash() == setup.hash()
    assert _without(paper.to_dict()) == _without(setup.to_dict())
    assert setup.published == {} and set(paper.published) == {"k0", "k1e6"}
    assert load_scenario(SETUP, named("standard")).hash() == load_scenario(PAPER).hash()


def test_normal_tool_is_paper_fig3_with_the_convention_override():
    """fig3_normal_tool.toml resolves to paper_fig3 with --set rcm.convention=normal (under
    the set-up's physics, which the normal-tool file keeps)."""
    normal = load_scenario(SCEN / "fig3_normal_tool.toml")
    overridden = load_scenario(PAPER, {"rcm.convention": "normal", **named("legacy")})
    assert normal.path.convention == "normal"
    assert normal.hash() == overridden.hash()
    assert _without(normal.to_dict()) == _without(overridden.to_dict())
    assert normal.published == {} and normal.name == "fig3_normal_tool"


def test_controller_comparisons_share_the_variants_and_the_setups():
    """controllers_paper/normal run the same six variants on the two Fig. 3 set-ups."""
    cp, cn = (
        load_scenario(SCEN / "controllers_paper.toml"),
        load_scenario(SCEN / "controllers_normal.toml"),
    )
    assert cp.hash() == load_scenario(SETUP).hash()
    assert cn.hash() == load_scenario(SCEN / "fig3_normal_tool.toml").hash()
    assert cp.variants == cn.variants and len(cp.variants) == 6
    assert [v.name for v in cp.variants][:2] == ["eq13", "eq14_ha"]
    assert cp.published == cn.published == {}


def test_tables_merge_key_by_key_and_arrays_of_tables_replace(tmp_path):
    """A child's [controller] changes one key and keeps the rest; its waypoints and variants
    replace the base's whole arrays; the result equals the hand-merged flat file."""
    base = _write(tmp_path, "base.toml", SETUP.read_text())
    child = _write(tmp_path, "child.toml", '''extends = "base.toml"
name = "child"
[controller]
k = 5e5
[sim]
hold_time = 1.0
[[path.waypoint]]
name = "P"
R0 = 0.235
phi = 0.0
[[path.waypoint]]
name = "Q"
R0 = 0.22
phi = 0.0
[[compare.variant]]
name = "only"
set = {}
''')  # fmt: skip
    b, c = load_scenario(base), load_scenario(child)
    assert c.controller.k == 5e5 and b.controller.k == 1e6
    assert c.controller.law == b.controller.law and c.controller.P == b.controller.P
    assert c.sim.hold_time == 1.0 and c.sim.control_rate == b.sim.control_rate
    assert [w.name for w in c.path.waypoints] == ["P", "Q"]
    assert [v.name for v in c.variants] == ["only"]
    assert c.path.speed == b.path.speed and c.path.rcm == b.path.rcm
    # the same scenario written flat: same resolved data, same hash
    flat_file = _write(tmp_path, "flat.toml", c.to_toml())
    f = load_scenario(flat_file)
    assert f.to_dict() == c.to_dict() and f.hash() == c.hash()


def test_nested_tables_merge_key_by_key(tmp_path):
    """Nested tables ([published.k0]) merge key by key too; the name is inherited."""
    child = _write(tmp_path, "child.toml", f'''extends = "{PAPER.name}"
[published.k0]
max_radius_error_mm = 2.5
''')  # fmt: skip
    (tmp_path / PAPER.name).write_text(PAPER.read_text())
    (tmp_path / SETUP.name).write_text(SETUP.read_text())
    s = load_scenario(child)
    assert s.published["k0"] == {"mean_radius_error_mm": 0.88, "mean_angle_error_deg": 0.22,
                                 "max_radius_error_mm": 2.5}  # fmt: skip
    assert s.published["k1e6"] == load_scenario(PAPER).published["k1e6"]
    assert s.name == "paper_fig3"  # inherited: the child names none


def test_chains_resolve_in_order_and_paths_are_relative_to_each_file(tmp_path):
    """a -> sub/b -> c: each extends is relative to its own file; the nearest file wins."""
    _write(tmp_path, "c.toml", SETUP.read_text())
    up = Path("..") / "c.toml"  # the base is one folder up from b.toml
    _write(tmp_path, "sub/b.toml", f'extends = "{up}"\nseed = 7\n[controller]\nk = 1.0\n')
    a = _write(tmp_path, "a.toml", 'extends = "sub/b.toml"\n[controller]\nk = 2.0\n')
    s = load_scenario(a)
    assert s.seed == 7 and s.controller.k == 2.0
    assert s.name == "a"  # no file of the chain names it: the loaded file's stem
    assert load_scenario(tmp_path / "sub" / "b.toml").controller.k == 1.0


def test_run_folder_scenario_is_resolved_and_has_the_flat_hash(tmp_path):
    """scenario.toml of a run folder (Scenario.to_toml) holds no extends and reloads equal."""
    s = load_scenario(SCEN / "controllers_normal.toml", {"controller.k": 0.0})
    f = _write(tmp_path, "scenario.toml", s.to_toml())
    assert "extends" not in f.read_text()
    r = load_scenario(f)
    assert r.to_dict() == s.to_dict() and r.hash() == s.hash()


def test_a_cycle_names_every_file_of_the_chain(tmp_path):
    a = _write(tmp_path, "a.toml", 'extends = "b.toml"\n')
    _write(tmp_path, "b.toml", 'extends = "c.toml"\n')
    _write(tmp_path, "c.toml", 'extends = "a.toml"\n')
    with pytest.raises(ConfigError) as e:
        load_scenario(a)
    msg = str(e.value)
    assert "cycle" in msg and "c.toml: extends = 'a.toml'" in msg
    chain = [Path(f).name for f in msg.split("cycle: ", 1)[1].split(" -> ")]
    assert chain == ["a.toml", "b.toml", "c.toml", "a.toml"]
    self_ref = _write(tmp_path, "self.toml", 'extends = "self.toml"\n')
    with pytest.raises(ConfigError, match="cycle"):
        load_scenario(self_ref)


def test_a_missing_base_names_the_chain(tmp_path):
    a = _write(tmp_path, "a.toml", 'extends = "b.toml"\n')
    _write(tmp_path, "b.toml", 'extends = "nowhere.toml"\n')
    with pytest.raises(ConfigError) as e:
        load_scenario(a)
    msg = str(e.value)
    assert "b.toml: extends = 'nowhere.toml': no such scenario file" in msg
    assert "a.toml -> " in msg and "b.toml -> " in msg and msg.rstrip(")").endswith("nowhere.toml")


def test_extends_must_be_a_file_name(tmp_path):
    f = _write(tmp_path, "a.toml", "extends = 3\n")
    with pytest.raises(ConfigError, match=r"a\.toml: extends = 3: allowed the name of a"):
        load_scenario(f)


def test_a_bad_inherited_value_names_the_chain(tmp_path):
    """A value that fails validation may come from a base: the message lists the files."""
    _write(tmp_path, "base.toml", SETUP.read_text().replace("k = 1e6 ", "k = -1.0 "))
    a = _write(tmp_path, "a.toml", 'extends = "base.toml"\n')
    with pytest.raises(ConfigError) as e:
        load_scenario(a)
    msg = str(e.value)
    assert "controller.k = -1.0" in msg and "a.toml -> " in msg and "base.toml" in msg
