"""Fusion against the nonlinear simulator's truth (issue 5, item 6)."""

import numpy as np
import pytest

from feedmix.fusion import FusionSettings, fuse
from feedmix.dynamics import ContactLaw
from feedmix.fusion.slip_power import expected_slip_power

from .conftest import H


@pytest.fixture(scope="module")
def fused(design_log, params):
    design, log, truth = design_log
    return design, fuse(log, params, design, FusionSettings(sensor_height=H)), truth


@pytest.mark.slow
def test_slip_energy_within_5_percent(fused):
    # the requirement is 5 %; the statistically linearised filter reaches about 0.2 %
    design, res, truth = fused
    s = res.summary["slip_energy_J"]
    est = np.array([s["wheel_1"], s["wheel_3"]])
    np.testing.assert_allclose(est, truth["slip_energy"], rtol=0.05)


@pytest.mark.slow
def test_unbalance_amplitude_within_5_percent(fused):
    design, res, truth = fused
    assert res.summary["unbalance_force_N"]["mean"] == pytest.approx(truth["unbalance_force"], rel=0.05)
    assert res.summary["unbalance_mR_kg_m"]["estimate"] == pytest.approx(truth["mR"], rel=0.05)


@pytest.mark.slow
def test_nis_fraction_about_95_percent(fused):
    # the simulator's data are not exactly linear-Gaussian (sine law, sin(phi)); 0.93-0.97 is "about 95 %"
    design, res, truth = fused
    d = res.summary["diagnostics"]
    assert 0.93 <= d["nis_fraction_in_band"] <= 0.97
    assert 0.7 <= d["nis_mean_per_dof"] <= 1.3
    assert not d["diverged"]


@pytest.mark.slow
def test_auger_speed_from_spectrum(fused, params):
    # no omega channel: the tracked spectral peak, not the undamped angular mode at 19.4 rad/s
    design, res, truth = fused
    assert res.summary["omega"]["source"] == "spectrum"
    assert res.summary["omega"]["value_rad_s"] == pytest.approx(params.omega, rel=1e-4)


@pytest.mark.slow
def test_noise_level_from_spectrum_floor(fused):
    from feedmix.fusion.synthetic import AccelNoise

    design, res, truth = fused
    true_sd = np.hypot(AccelNoise().std(100.0), AccelNoise().quantum / np.sqrt(12))
    # the floor is a mean over about 5000 Welch bins: a few per cent of scatter
    assert res.summary["measurement_noise_std"]["acc_lat"] == pytest.approx(true_sd, rel=0.05)


@pytest.mark.slow
def test_states_track_truth_within_their_uncertainty(fused):
    design, res, truth = fused
    st = truth["states"]
    late = slice(3000, None)  # after the slow common wheel mode (-0.35 s^-1) has settled
    for i, name in enumerate(["x2", "phi", "v2", "dphi"], start=0):
        j = ["x1", "x2", "x3", "phi", "v1", "v2", "v3", "dphi"].index(name)
        err = res.x[late, j] - st[name].to_numpy()[late]
        # RMS error no larger than three times the stated standard deviation
        assert np.sqrt(np.mean(err**2)) < 3 * np.mean(res.std[late, j]) + 1e-12, name


def test_expected_slip_power_closed_form_matches_quadrature():
    mu = np.linspace(-0.8, 0.8, 9)
    var = np.full_like(mu, 0.01)
    e_sin, _ = expected_slip_power(mu, var, ContactLaw("sine", 18515.0, 1.0))
    # 20-point Gauss-Hermite is exact to ~1e-12 for these smooth integrands
    xg, wg = np.polynomial.hermite_e.hermegauss(40)
    v = mu[:, None] + 0.1 * xg
    quad = np.sum(18515.0 * np.sin(v) * v * wg, axis=1) / wg.sum()
    np.testing.assert_allclose(e_sin, quad, rtol=1e-10)
