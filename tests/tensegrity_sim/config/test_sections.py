"""The scenario's declared sections: each key declared once (type, default, range, unit,
meaning), read and written by the same class, and a new section added as one class without
changing the files or hashes of existing scenarios."""

from __future__ import annotations

import glob
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import pytest

from controllers.errors import ConfigError
from controllers.laws.settings import Setting, setting
from controllers.model import tomlio
from tensegrity_sim.config import sections
from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.config.section import Section
from tensegrity_sim.config.tension import DriveSettings, TensionSettings

ROOT = Path(__file__).resolve().parents[3]
PAPER = ROOT / "scenarios" / "paper_fig3.toml"


@dataclass(frozen=True)
class ProbeSettings(Section):
    """A section as a coming issue adds it: one class, written only when set."""

    section: ClassVar[str] = "probe"
    omit_default: ClassVar[bool] = True

    gain: float = setting(0.0, Setting.number(lo=0.0, hi=50.0, unit="1/s", doc="a probe gain"))


@pytest.mark.parametrize("cls", sections.SECTIONS, ids=lambda c: c.section)
def test_every_section_declares_documented_keys_and_valid_defaults(cls):
    """Each section names its table, documents every key, and its defaults pass its checks."""
    assert cls.section and cls.specs()
    assert all(spec.doc for spec in cls.specs().values()), cls
    if cls is not sections.PathSettings:  # the waypoints are required
        s = cls()
        s.check({"sim": sections.SimSettings()}, "f.toml")
        assert cls.from_mapping({}, "f.toml") == s


def test_sections_of_every_scenario_round_trip_through_toml():
    """Every scenario's sections, written as TOML and read back, are equal."""
    files = sorted(glob.glob(str(ROOT / "scenarios" / "*.toml")))
    assert len(files) > 10
    for f in files:
        s = load_scenario(f)
        for name, sec in s.sections.items():
            text = tomlio.dumps({name: sec.to_dict()})
            assert type(sec).from_mapping(tomllib.loads(text)[name], f) == sec, (f, name)


def test_a_new_section_is_one_class_and_keeps_old_hashes(monkeypatch, tmp_path):
    """A section added to SECTIONS with omit_default leaves an existing scenario's resolved
    file and hash as they were; set, it is read, validated, written back and hashed."""
    before = load_scenario(PAPER)
    monkeypatch.setattr(sections, "SECTIONS", (*sections.SECTIONS, ProbeSettings))
    same = load_scenario(PAPER)
    assert same.to_toml() == before.to_toml() and same.hash() == before.hash()
    assert same.sections["probe"] == ProbeSettings()
    probed = load_scenario(PAPER, {"probe.gain": 2.0})
    assert probed.sections["probe"].gain == 2.0
    assert probed.to_dict()["probe"] == {"gain": 2.0} and probed.hash() != before.hash()
    f = tmp_path / "probed.toml"
    f.write_text(probed.to_toml())
    assert load_scenario(f).to_dict() == probed.to_dict()
    with pytest.raises(ConfigError) as e:
        load_scenario(PAPER, {"probe.gain": 80.0})
    msg = str(e.value)
    assert str(PAPER) in msg and "probe.gain = 80.0 is out of range" in msg
    assert "a finite value in [0, 50] 1/s" in msg


def test_tension_and_drive_are_written_only_when_set(tmp_path):
    """[tension] and [drive] (the sections of the tension issue) leave every bundled scenario's
    file and hash as they were; set, they are read, written back and change the hash."""
    before = load_scenario(PAPER)
    assert "tension" not in before.to_dict() and "drive" not in before.to_dict()
    assert before.tension == TensionSettings() and before.drive == DriveSettings()
    pulled = load_scenario(PAPER, {"tension.min_pull": 2.0, "drive.model": "ramp"})
    d = pulled.to_dict()
    assert d["tension"] == {"min_pull": 2.0} and d["drive"]["model"] == "ramp"
    assert list(d)[-2:] == ["tension", "drive"] and pulled.hash() != before.hash()
    f = tmp_path / "pulled.toml"
    f.write_text(pulled.to_toml())
    assert load_scenario(f).to_dict() == d


def test_keys_declared_omit_default_are_written_only_when_set():
    """feedback.latency and initial.q are written only when set; [reference] and [load]
    only when they differ from their defaults (the hashes of older scenarios)."""
    d = load_scenario(PAPER).to_dict()
    assert "latency" not in d["feedback"] and "q" not in d["initial"]
    assert "reference" not in d and "load" not in d
    late = load_scenario(PAPER, {"feedback.kind": "pose", "feedback.latency": 0.004}).to_dict()
    assert late["feedback"]["latency"] == 0.004
    loaded = load_scenario(PAPER, {"load.payload": 0.1}).to_dict()
    assert loaded["load"]["payload"] == 0.1 and list(loaded)[-1] == "load"


@pytest.mark.parametrize(
    ("override", "needle"),
    [
        ({"sim.control_rate": 0.5}, "sim.control_rate = 0.5 is out of range: allowed a finite "
         "value in [1, 2000] Hz"),
        ({"sim.timestep": 1e-3, "sim.control_rate": 1500.0}, "[1, 1000] Hz"),
        ({"feedback.kind": "pose", "feedback.latency": 0.003}, "a multiple of the control "
         "period 1/control_rate = 0.004 s"),
        ({"reference.kind": "path", "reference.start": 1.0}, "reference.start: unknown key; "
         "valid keys: kind"),
        ({"reference.kind": "step"}, "an amplitude != 0 on R0 or phi"),
        ({"path.waypoint": []}, "path.waypoint = [] is out of range: allowed an array of at "
         "least two [[path.waypoint]] tables"),
        ({"load.force": [2000.0, 0.0]}, "load.force = [2000.0, 0.0] is out of range"),
    ],
)  # fmt: skip
def test_checks_between_keys_name_the_key_and_what_is_allowed(override, needle):
    """A range that depends on another key (control_rate <= 1/timestep), a check across
    sections (latency and control rate) and a key that another one rules out are named."""
    with pytest.raises(ConfigError) as e:
        load_scenario(PAPER, override)
    assert needle in str(e.value), str(e.value)
