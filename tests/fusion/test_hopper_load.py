"""The fusion's hopper carries the fused load (FusionSettings.hopper_follows_load)."""

import numpy as np
import pytest

from feedmix.fusion import FusionSettings, fuse
from feedmix.fusion.smoothing import LOAD_BAND, with_load
from feedmix.fusion.inputs import prepare
from feedmix.fusion.synthetic import working_day_log
from feedmix.params import MixerParams, friction_limit

from .conftest import H

P = MixerParams()


def test_with_load_moves_the_hopper_mass_and_the_friction_limit():
    prep = prepare(working_day_log(P, "baseline", 30.0, 50.0, sensor_height=H, seed=1)[0], P, "baseline",
                   FusionSettings(sensor_height=H))
    q = with_load(prep, 3100.0)
    assert q.params.m == 3100.0 and q.params.m2 == P.m2 - 900.0
    # eq. (5): F_k = (m1 + m2/2) g f
    assert q.contact_law.fk == pytest.approx(friction_limit(P.replace(m2=P.m2 - 900.0)), rel=1e-12)
    assert with_load(prep, P.m) is prep


@pytest.mark.parametrize("mass", [3100.0, 4300.0])
def test_a_load_off_the_declared_one_is_followed(mass):
    """A 3100 kg load declared as 4000 kg read 13 % high before (the hopper's inertia was the declared one)."""
    p = P.replace(m=mass, m2=P.m2 + mass - P.m)           # the truth: the hopper holds the mixture
    log, truth = working_day_log(p, "baseline", 120.0, 50.0, sensor_height=H, seed=3)
    follow = fuse(log, P, "baseline", FusionSettings(sensor_height=H, model_uncertainty=False))
    fixed = fuse(log, P, "baseline", FusionSettings(sensor_height=H, model_uncertainty=False,
                                                     hopper_follows_load=False))
    e = lambda r: r.summary["slip_energy_J"]["wheel_1"] / truth["slip_energy"][0] - 1.0  # noqa: E731
    # measured: 3100 kg +1.1 % (+13.3 % fixed), 4300 kg -0.04 % (-3.6 % fixed)
    assert abs(e(follow)) < 0.02
    assert abs(e(follow)) < 0.5 * abs(e(fixed))
    seg = follow.summary["segments"][0]
    # the model's load is the fixed point on the linearisation window's middle (72 s of coarse passes),
    # measured 2.2 % high at 3100 kg; the whole log's fused mass is within 1 %
    assert seg["model_mixture_mass_kg"] == pytest.approx(mass, rel=0.03)
    assert follow.summary["mixture_mass_kg"]["mean"] == pytest.approx(mass, rel=0.02)


def test_a_load_outside_the_plausible_band_is_not_followed():
    """Half the unbalance (a two-way auger declared as the baseline) is not taken as half the load."""
    log, truth = working_day_log(P, "two-way", 120.0, 50.0, sensor_height=H, seed=4)
    res = fuse(log, P, "baseline", FusionSettings(sensor_height=H, model_uncertainty=False))
    assert LOAD_BAND[0] > 0.6      # the two-way's unbalance is about half the baseline's
    assert res.summary["segments"][0]["model_mixture_mass_kg"] == P.m
    assert "unbalance_vs_design" in res.summary["warning_kinds"]
    np.testing.assert_allclose(res.summary["slip_energy_J"]["wheel_1"], truth["slip_energy"][0], rtol=0.02)


def test_at_the_declared_load_nothing_moves():
    log, _ = working_day_log(P, "baseline", 60.0, 50.0, sensor_height=H, seed=2)
    a = fuse(log, P, "baseline", FusionSettings(sensor_height=H, model_uncertainty=False))
    b = fuse(log, P, "baseline", FusionSettings(sensor_height=H, model_uncertainty=False, hopper_follows_load=False))
    # within LOAD_TOLERANCE the declared load is kept: the same passes, the same numbers
    assert a.summary["slip_energy_J"] == b.summary["slip_energy_J"]
