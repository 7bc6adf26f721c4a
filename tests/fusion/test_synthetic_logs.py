"""The synthetic log makers agree with each other on every contact law (the fleet twin's logs come from one)."""

import numpy as np
import pytest

from feedmix.fusion.synthetic import synthetic_log, working_day_log
from feedmix.params import MixerParams

P = MixerParams()


@pytest.mark.parametrize("contact", ["sine", "tyre"])
@pytest.mark.parametrize("design, mass, omega", [("baseline", 3875.0, 3.43), ("two-way", 3563.0, 2.87)])
def test_working_day_log_matches_the_simulator(contact, design, mass, omega):
    """working_day_log's own RK4 at constant speed and load gives the simulator's slip energy.

    Before the tyre law's patch states were carried, its RK4 kept a 10-entry state vector and the tyre law
    read past its end: 1074 MJ per auger hour on the baseline at 3.43 rad/s against the simulator's 4.5 MJ.
    Both integrate the same equations from rest with 10 s of warm-up, so they agree to the integrators'
    error (1e-8 measured); 1e-5 leaves room for the step-size control of the simulator.
    """
    p = P.replace(m=mass, omega=omega, m2=P.m2 + mass - P.m)
    _, rk4 = working_day_log(p, design, 20.0, 50.0, seed=1, contact=contact)
    _, ref = synthetic_log(p, design, 20.0, 50.0, seed=1, contact=contact)
    assert rk4["contact"] == contact
    np.testing.assert_allclose(rk4["slip_energy"], ref["slip_energy"], rtol=1e-5)
