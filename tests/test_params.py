"""Parameter set: defaults from the paper, TOML loading, overrides and refusals."""

import pytest

from feedmix.errors import InputFileError, ParameterError
from feedmix.config import ConfigError, load_config
from feedmix.params import (MixerParams, describe, friction_limit, names,
                            spec)

# Source: paper, "Results and discussion", simulation inputs (identical for both designs).
PAPER_VALUES = {"m": 4000, "d": 1, "m1": 26, "m3": 26, "m2": 7500, "omega": 3.14, "C1": 6000,
                "C2": 248000, "C_K": 271989, "f": 0.5, "I2": 720}


def test_defaults_are_the_papers_values():
    p = MixerParams()
    for key, value in PAPER_VALUES.items():
        assert getattr(p, key) == value, key


def test_every_parameter_has_unit_and_source():
    for row in describe():
        assert row["unit"], row["name"]
        assert row["source"], row["name"]
        if row["assumed"]:
            assert "assumed" in row["source"], row["name"]


def test_friction_limit_matches_eq5():
    # paper eq. (5): F_k = (m1 + m2/2) g f = 18.5 kN
    assert friction_limit(MixerParams()) == pytest.approx(18.5e3, rel=1e-3)


def test_params_are_immutable():
    with pytest.raises(AttributeError):
        MixerParams().m = 1.0


def load_params(path=None, overrides=()):
    """The mixer parameters of a definition, as every command reads them (the one -S grammar)."""
    return load_config(path, overrides, require_cycle=False).params


def test_load_from_toml_with_mixer_table(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("[mixer]\nm = 3000\nC2 = 2.5e5\n")
    p = load_params(f, ["f=0.4"])  # a bare KEY is mixer.KEY
    assert (p.m, p.C2, p.f, p.m2) == (3000.0, 250000.0, 0.4, 7500.0)
    assert load_params(f, ["mixer.f=0.3"]).f == 0.3


@pytest.mark.parametrize("override, pattern", [
    ("m2=-5", r"'m2'.*-5.0.*out of range.*kg, > 0"),
    ("m=-1", r"'m'.*out of range.*>= 0"),
    ("foo=1", r"unknown parameter 'foo'; known parameters: m, d"),
    ("C2=stiff", r"'C2'.*'stiff' is not a number.*N m\^-1"),
    ("f=5", r"'f'.*out of range.*<= 2"),
    ("m=nan", r"'m'.*nan.*not allowed"),
    ("m", r"expected TABLE.KEY=VALUE"),
])
def test_overrides_refused_with_key_value_and_allowed(override, pattern):
    with pytest.raises((ParameterError, ConfigError), match=pattern):
        load_params(None, [override])


def test_toml_wrong_type_names_file_and_key(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('[mixer]\nm2 = "heavy"\n')
    with pytest.raises(ConfigError, match=r"bad.toml \[mixer\].*'m2'.*'heavy'"):
        load_params(f)
    f.write_text("[mixer]\nm2 = true\n")
    with pytest.raises(ConfigError, match=r"'m2'.*boolean"):
        load_params(f)


def test_toml_missing_and_malformed_file(tmp_path):
    with pytest.raises(InputFileError, match="nope.toml: file not found"):
        load_params(tmp_path / "nope.toml")
    f = tmp_path / "broken.toml"
    f.write_text("[mixer\nm=1")
    with pytest.raises(InputFileError, match="broken.toml: not valid TOML"):
        load_params(f)


def test_spec_and_names_agree():
    assert names()[0] == "m"
    assert spec("C_K")["unit"] == "N m rad^-1"


def test_tyre_parameters_and_their_stiffnesses():
    from feedmix.params import tyre_stiffnesses, wheel_load

    p = MixerParams()
    st = tyre_stiffnesses(p)
    assert wheel_load(p) == pytest.approx(37.03e3, rel=1e-3)
    # C_alpha = 0.15 F_z per degree (Gillespie), k = C_alpha / sigma: about 100 times the paper's C1
    assert st["C_alpha"] == pytest.approx(0.15 * wheel_load(p) * 180 / 3.141592653589793, rel=2e-3)
    assert st["k"] / p.C1 == pytest.approx(106, rel=0.01)
    assert st["k_tread"] > st["k"]
    for name in ("tyre_cornering_coefficient", "tyre_relaxation_length", "tyre_contact_half_length",
                 "tyre_damping"):
        lo, hi = spec(name)["plausible"]
        assert lo < getattr(p, name) < hi, name
    with pytest.raises(ParameterError, match="exceeds tyre_relaxation_length"):
        p.replace(tyre_contact_half_length=0.6)
    with pytest.raises(ParameterError, match="'tyre_damping'"):
        p.replace(tyre_damping=0.0)


def test_sensor_format_is_checked_when_the_definition_is_read():
    # a misspelt format stops the run before any stage writes, not in the ingest stage
    with pytest.raises(ConfigError, match=r"sensors.format = 'phyfox'; expected one of auto, phyphox, .*picoquake"):
        load_config(None, ['sensors.format="phyfox"'], require_cycle=False)
    assert load_config(None, ['sensors.format="physicstoolbox"'], require_cycle=False).sensors["format"] == \
        "physicstoolbox"
