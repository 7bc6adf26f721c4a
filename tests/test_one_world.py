"""One world: the same definition gives the same answer on every path, and a value set once reaches every place.

Issue 22: the Python API, ``feedmix wear``, ``feedmix pipeline run`` and a definition that leaves out its
optional [study] lines answered +11.8 % and +1.9 % for the same question; ``-S mixer.f=0.3`` moved the Monte
Carlo but not the headline; the gain map ignored study.background.  Gains are compared to 1e-12 relative:
the paths run the same arithmetic, so anything above rounding is a second world.
"""

import json

import pytest
from click.testing import CliRunner

from feedmix.cli import _CONTACT_CHOICES, main
from feedmix.config import load_config
from feedmix.iotools import load_cycle
from feedmix.laws import KERNEL_LAWS, LAWS
from feedmix.params import MixerParams
from feedmix.settings import StudySettings
from feedmix.study import Study
from feedmix.wear import WearParams

DEFAULT = "pipelines/default.toml"
#: Small enough for a test, the same seed on every path.
FEW = ["study.monte_carlo_samples=6", "study.seed=4"]


def _without_logs(text: str) -> str:
    """The definition's text with no field log (its relative path would not resolve from a copy elsewhere)."""
    return text.replace('logs = ["../data/field_log_synthetic.csv"]', "logs = []")


@pytest.fixture(scope="module")
def default_gain():
    return Study.from_config(load_config(DEFAULT)).compare().gain


def test_the_registry_is_the_default_of_every_path():
    cfg = load_config(DEFAULT)
    api = Study(MixerParams(), WearParams(), load_cycle(DEFAULT))
    bare = load_config(None, require_cycle=False)  # a definition with nothing in it
    for key in ("model", "contact", "method", "background", "baseline", "improved"):
        assert getattr(api, key) == cfg.study[key] == bare.study[key] == getattr(StudySettings(), key), key
    # the fusion linearises the study's law, in a definition that says nothing of it
    assert cfg.fusion_settings.contact == bare.fusion_settings.contact == LAWS[cfg.study.contact].fused_as
    assert load_config(DEFAULT, ['study.contact="sine"']).fusion_settings.contact == "sine"
    assert load_config(DEFAULT, ['study.contact="sine"', 'fusion.contact="tyre"']).fusion_settings.contact == "tyre"
    assert _CONTACT_CHOICES == list(KERNEL_LAWS)


def test_python_api_and_a_definition_without_its_optional_lines_agree(tmp_path, default_gain):
    api = Study(MixerParams(), WearParams(), load_cycle(DEFAULT)).compare().gain
    assert api == pytest.approx(default_gain, rel=1e-12)
    text = open(DEFAULT, encoding="utf-8").read()
    lean = "\n".join(line for line in text.splitlines()
                     if not line.startswith(("contact =", "background =", "model =", "method =")))
    path = tmp_path / "lean.toml"
    path.write_text(_without_logs(lean), encoding="utf-8")
    assert Study.from_config(load_config(path)).compare().gain == pytest.approx(default_gain, rel=1e-12)


def test_a_mixer_value_set_once_moves_the_headline_and_the_monte_carlo_alike(tmp_path):
    """-S mixer.f=0.3 and a definition whose every phase sets f = 0.3 are one question: one answer."""
    once = load_config(DEFAULT, ["mixer.f=0.3"])
    assert {ph.f for ph in once.cycle.phases} == {0.3}
    raw = load_config(DEFAULT).raw
    text = open(DEFAULT, encoding="utf-8").read().replace("\nrepeats = 3", "\nf = 0.3\nrepeats = 3")
    path = tmp_path / "phases.toml"
    path.write_text(_without_logs(text), encoding="utf-8")
    every = load_config(path)
    assert "duty_cycle" in raw and {ph.f for ph in every.cycle.phases} == {0.3} and every.params.f == 0.5
    a, b = (Study.from_config(c, with_bands=True) for c in (once, every))
    assert a.compare().gain == pytest.approx(b.compare().gain, rel=1e-12)
    # the Monte Carlo varies each phase's effective f over the band that follows it: the same gains
    ga, gb = (s.monte_carlo(n=6, seed=4, jobs=1).samples["gain"] for s in (a, b))
    assert ga.to_numpy() == pytest.approx(gb.to_numpy(), rel=1e-9)
    # and it moved: f = 0.3 lies below the baseline's breakaway friction (docs/contact.md), the default does not
    assert a.compare().gain > 2 * Study.from_config(load_config(DEFAULT)).compare().gain


def test_the_gain_map_honours_the_background(default_gain):
    """At the study's own f and omega the map's cell is the study's answer, whatever the background."""
    for sets in ([], ["wear.L_bg_km=5000"], ['study.background="hours"']):
        study = Study.from_config(load_config(DEFAULT, sets))
        cell = study.gain_map([study.params.f], [3.14]).table["gain"].iloc[0]
        assert cell == pytest.approx(study.compare().gain, rel=1e-12), sets
    assert Study.from_config(load_config(DEFAULT, ["wear.L_bg_km=5000"])).compare().gain < default_gain


def test_a_shadowed_override_is_said_in_one_line(tmp_path):
    cfg = load_config(DEFAULT, ["mixer.omega=3.0"])
    assert len(cfg.notes) == 1 and "'return' (omega = 0.0)" in cfg.notes[0] and "other phases take it" in cfg.notes[0]
    assert load_config(DEFAULT, ["mixer.f=0.3"]).notes == []


@pytest.mark.slow
def test_feedmix_wear_pipeline_run_and_the_python_api_give_the_same_answer(tmp_path, default_gain):
    import numpy as np

    study = Study.from_config(load_config(DEFAULT, FEW), with_bands=True)
    median = float(np.median(study.monte_carlo(n=6, seed=4, jobs=1).samples["gain"].to_numpy()))
    sets = [a for s in FEW for a in ("-S", s)]
    runs = {"wear": ["wear", "--config", DEFAULT, *sets, "-q", "--jobs", "1", "--out", str(tmp_path / "wear")],
            # the whole pipeline, cut down: a 2 x 2 gain map, no field log
            "pipeline": ["pipeline", "run", "--config", DEFAULT, *sets, "-S", "study.gain_map_points=2",
                         "-S", "sensors.logs=[]", "-q", "--jobs", "1", "--out", str(tmp_path / "pipeline")]}
    for name, args in runs.items():
        res = CliRunner().invoke(main, args)
        assert res.exit_code == 0, (name, res.output)
        summary = json.loads((tmp_path / name / "wear_summary.json").read_text())
        assert summary["comparison"]["gain"] == pytest.approx(default_gain, rel=1e-12), name
        assert summary["comparison"]["contact"] == StudySettings().contact
        gain_summary = json.loads((tmp_path / name / "gain_summary.json").read_text())
        assert gain_summary["median"] == pytest.approx(median, rel=1e-12), name
    contact = json.loads((tmp_path / "pipeline" / "contact_summary.json").read_text())
    assert contact["laws"][StudySettings().contact]["gain"] == pytest.approx(default_gain, rel=1e-12)


def test_the_cli_stage_choices_are_the_pipeline_stages():
    from feedmix.cli import _STAGE_CHOICES
    from feedmix.pipeline.stages import STAGE_NAMES

    assert _STAGE_CHOICES == list(STAGE_NAMES)
