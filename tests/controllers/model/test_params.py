"""Params: Table 1 defaults, TOML round trip, and validation messages."""

from __future__ import annotations

import dataclasses
import math

import pytest

import tensegrity_sim
from controllers.errors import ConfigError, TensegrityError
from controllers.model.params import Params, load_params, params_from_mapping, params_to_toml

FIELDS = [f.name for f in dataclasses.fields(Params)]


def _mm(v: float) -> float:
    return v / 1000.0


# Table 1 of the paper, in the paper's units, converted here: mm -> m, N/mm -> N/m.
TABLE1_SI = {
    "L": _mm(200),
    "K": 0.25 * 1000.0,
    "l0b": _mm(140),
    "delta_eb": _mm(140),  # the row reads "l0b, delta_eb | 140 | (mm)": both 140 mm
    "l0c": _mm(100),
    "delta_ec": _mm(100),
    "lp": _mm(20),
    "mb": 0.25,
    "mp": 0.25,
    "rho_b_min": _mm(200),
    "rho_b_max": _mm(500),
    "rho_c_min": _mm(20),
    "rho_c_max": _mm(170),
    "damping": 20.0,  # Section 3: 20 N.s/m in the springs' dampers and the prismatic joints
}


def _write(tmp_path, text: str, name: str = "robot.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _error_for(tmp_path, **changes) -> tuple[str, str]:
    """Load a file holding Table 1 with some changes; return (file path, error message)."""
    data = {**TABLE1_SI, **changes}
    body = "\n".join(f"{k} = {v!r}" for k, v in data.items())
    path = _write(tmp_path, "[params]\n" + body + "\n")
    with pytest.raises(ConfigError) as exc:
        load_params(path)
    return str(path), str(exc.value)


def test_defaults_equal_table1():
    """Params() is Table 1 exactly, field by field, with no field missing or extra."""
    p = Params()
    assert set(FIELDS) == set(TABLE1_SI)
    for name, value in TABLE1_SI.items():
        assert getattr(p, name) == value, name
    assert p.q_min == (0.2, 0.2, 0.02, 0.02)
    assert p.q_max == (0.5, 0.5, 0.17, 0.17)


def test_params_is_frozen_and_replace_validates():
    """Params is immutable; replace() returns a validated copy."""
    p = Params()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.K = 1.0  # type: ignore[misc]
    assert p.replace(K=100.0).K == 100.0
    assert p.K == 250.0
    with pytest.raises(ConfigError, match=r"params\.K = -1\.0"):
        p.replace(K=-1.0)


def test_integers_are_accepted_as_floats():
    """Integer values are accepted and stored as floats."""
    p = Params(K=300, damping=0)
    assert p.K == 300.0 and isinstance(p.K, float)
    assert p.damping == 0.0 and isinstance(p.damping, float)


def test_toml_round_trip_is_exact(tmp_path, param_sets):
    """params_to_toml + load_params reproduces every float exactly (Table 1 and alternatives)."""
    for i, p in enumerate([Params(), *param_sets]):
        path = _write(tmp_path, params_to_toml(p), name=f"p{i}.toml")
        back = load_params(path)
        assert back == p
        for name in FIELDS:
            assert getattr(back, name) == getattr(p, name)


def test_toml_top_level_keys_are_accepted(tmp_path):
    """A file with top-level keys (no [params] table) loads like a [params] table."""
    path = _write(tmp_path, "K = 300.0\nlp = 0.03\n")
    p = load_params(path)
    assert p == Params(K=300.0, lp=0.03)


def test_config_error_is_a_tensegrity_error():
    """ConfigError derives from the package's TensegrityError (and ValueError)."""
    assert issubclass(ConfigError, TensegrityError)
    assert issubclass(ConfigError, ValueError)
    assert tensegrity_sim.ConfigError is ConfigError
    assert tensegrity_sim.TensegrityError is TensegrityError
    with pytest.raises(TensegrityError):
        Params(L=-1.0)


def test_unknown_key_names_key_and_lists_valid_keys(tmp_path):
    """An unknown key is rejected with the file, the key and the full list of valid keys."""
    path = _write(tmp_path, "[params]\nK = 250.0\nstiffness = 3.0\n")
    with pytest.raises(ConfigError) as exc:
        load_params(path)
    msg = str(exc.value)
    assert str(path) in msg
    assert "params.stiffness" in msg
    assert "unknown key" in msg
    tail = msg.split("valid keys:")[1]
    assert [k.strip() for k in tail.split(",")] == FIELDS


def test_unknown_key_without_file():
    """params_from_mapping rejects unknown keys too (no file prefix)."""
    with pytest.raises(ConfigError, match=r"params\.foo: unknown key; valid keys: L, K, l0b"):
        params_from_mapping({"foo": 1.0})


def test_extra_top_level_key_next_to_params_table(tmp_path):
    """A [params] file with another top-level key is rejected, naming that key."""
    path = _write(tmp_path, "seed = 3\n[params]\nK = 250.0\n")
    with pytest.raises(ConfigError) as exc:
        load_params(path)
    assert str(path) in str(exc.value) and "seed" in str(exc.value)


def test_missing_and_malformed_files(tmp_path):
    """A missing file or invalid TOML raises ConfigError naming the file."""
    missing = tmp_path / "nope.toml"
    with pytest.raises(ConfigError, match="no such parameter file") as exc:
        load_params(missing)
    assert str(missing) in str(exc.value)
    bad = _write(tmp_path, "K = = 3\n", name="bad.toml")
    with pytest.raises(ConfigError, match="not valid TOML") as exc:
        load_params(bad)
    assert str(bad) in str(exc.value)


@pytest.mark.parametrize(
    ("toml_value", "shown", "type_name"),
    [('"0.2"', "'0.2'", "str"), ("true", "True", "bool"), ("[0.2]", "[0.2]", "list")],
)
def test_wrong_type(tmp_path, toml_value, shown, type_name):
    """A non-number value is rejected with file, key, value and the expected type."""
    path = _write(tmp_path, f"[params]\nL = {toml_value}\n")
    with pytest.raises(ConfigError) as exc:
        load_params(path)
    msg = str(exc.value)
    assert str(path) in msg
    assert f"params.L = {shown}" in msg
    assert "expected a number" in msg and type_name in msg


@pytest.mark.parametrize("key", ["L", "l0b", "delta_eb", "l0c", "delta_ec", "lp"])
def test_negative_length(tmp_path, key):
    """A negative length is rejected with file, key, value and the allowed range (> 0)."""
    path, msg = _error_for(tmp_path, **{key: -0.05})
    assert path in msg
    assert f"params.{key} = -0.05" in msg
    assert "allowed a finite value > 0" in msg


def test_negative_damping_and_nan(tmp_path):
    """Negative damping and NaN stiffness are rejected with their allowed ranges."""
    path, msg = _error_for(tmp_path, damping=-1.0)
    assert path in msg and "params.damping = -1.0" in msg and "allowed a finite value >= 0" in msg
    path, msg = _error_for(tmp_path, K=math.nan)
    assert path in msg and "params.K = nan" in msg and "allowed a finite value > 0" in msg


@pytest.mark.parametrize(
    ("changes", "key", "shown", "allowed"),
    [
        ({"rho_b_min": 0.5, "rho_b_max": 0.4}, "rho_b_min", "0.5", "< rho_b_max = 0.4 m"),
        ({"rho_b_min": 0.3, "rho_b_max": 0.3}, "rho_b_min", "0.3", "< rho_b_max = 0.3 m"),
        ({"rho_c_min": 0.1, "rho_c_max": 0.05}, "rho_c_min", "0.1", "< rho_c_max = 0.05 m"),
        ({"rho_c_min": 0.17}, "rho_c_min", "0.17", "< rho_c_max = 0.17 m"),
    ],
)
def test_min_not_below_max(tmp_path, changes, key, shown, allowed):
    """A stroke with min >= max is rejected with file, key, value and the bound."""
    path, msg = _error_for(tmp_path, **changes)
    assert path in msg
    assert f"params.{key} = {shown} is out of range" in msg
    assert f"allowed {allowed}" in msg


def test_rho_b_min_too_small_for_bar_springs(tmp_path):
    """rho_b_min below sqrt(2)*l0b (s < l0b at the box corner) is rejected with the bound."""
    path, msg = _error_for(tmp_path, rho_b_min=0.15)
    bound = math.sqrt(2.0) * 0.140
    assert path in msg
    assert "params.rho_b_min = 0.15 is out of range" in msg
    assert f">= sqrt(2)*l0b = {bound:.6g} m" in msg
    assert "below l0b" in msg
    # Exactly at the bound is allowed (the springs are at their free length there).
    assert Params(rho_b_min=bound).rho_b_min == bound


def test_rho_b_min_too_large_for_bar_springs(tmp_path):
    """rho_b_min above sqrt(2)*(l0b + delta_eb) (no admissible bar pose) is rejected."""
    path, msg = _error_for(tmp_path, rho_b_min=0.45)
    bound = math.sqrt(2.0) * 0.280
    assert path in msg
    assert "params.rho_b_min = 0.45 is out of range" in msg
    assert f"<= sqrt(2)*(l0b + delta_eb) = {bound:.6g} m" in msg


def test_rho_c_max_too_large_for_cable_springs(tmp_path):
    """rho_c_max above sqrt(L^2 - l0c^2) (a < l0c) is rejected with the bound."""
    path, msg = _error_for(tmp_path, rho_c_max=0.18)
    bound = math.sqrt(0.2**2 - 0.1**2)
    assert path in msg
    assert "params.rho_c_max = 0.18 is out of range" in msg
    assert f"<= sqrt(L^2 - l0c^2) = {bound:.6g} m" in msg
    assert "below l0c" in msg


def test_rho_c_max_too_small_for_any_admissible_cable_configuration(tmp_path):
    """rho_c_max below sqrt(L^2 - (l0c+delta_ec)^2) (a > l0c + delta_ec over the whole box: no
    admissible cable configuration) is rejected with the bound, as rho_b_min is for the bars."""
    path, msg = _error_for(tmp_path, delta_ec=0.09, rho_c_min=0.02, rho_c_max=0.05)
    bound = math.sqrt(0.2**2 - 0.19**2)
    assert path in msg
    assert "params.rho_c_max = 0.05 is out of range" in msg
    assert f">= sqrt(L^2 - (l0c + delta_ec)^2) = {bound:.6g} m" in msg
    assert "no admissible cable configuration" in msg
    assert Params(delta_ec=0.09, rho_c_min=0.02, rho_c_max=0.07).rho_c_max == 0.07


def test_one_spring_range_policy_for_both_crosses():
    """A stroke whose long-spring corner leaves the springs' range is a valid design for the
    cable cross as for the bar cross (Table 1's bar box does): the corner's configurations are
    refused one by one, the rest of the box is admissible."""
    from controllers.model import kinematics

    p = Params(L=0.24, l0c=0.11, delta_ec=0.12, rho_c_min=0.03, rho_c_max=0.19)
    assert math.sqrt(p.L**2 - p.rho_c_min**2) > p.l0c + p.delta_ec  # corner beyond the range
    corner = [0.3, 0.3, p.rho_c_min, p.rho_c_min]
    assert any(m.startswith("spring c_") for m in kinematics.admissibility(corner, p))
    assert not kinematics.admissibility([0.3, 0.3, 0.12, 0.12], p)
    t1 = Params()  # the bar cross of Table 1: its upper corner exceeds l0b + delta_eb
    assert math.hypot(t1.rho_b_max, t1.rho_b_max) / 2 > t1.l0b + t1.delta_eb
    upper = kinematics.admissibility([t1.rho_b_max, t1.rho_b_max, 0.1, 0.1], t1)
    assert any(m.startswith("spring b_") for m in upper)


def test_direct_construction_has_no_file_prefix():
    """Without a file the message starts at the key."""
    with pytest.raises(ConfigError) as exc:
        Params(rho_c_max=0.18)
    assert str(exc.value).startswith("params.rho_c_max = 0.18 is out of range")
