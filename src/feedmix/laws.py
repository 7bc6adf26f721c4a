"""The registry of contact laws: each law's modelling facts, resolved once from its name.

A study, a command or a stage names its contact law once (``study.contact``,
``--contact``); everything that differs between laws is looked up here instead
of being re-dispatched on the name:

* which kernel law runs in a phase (:meth:`ContactModel.at`: ``physical`` is the
  rolling law while driving and the regularised Coulomb law standing);
* whether the law has internal states (the ``tyre`` law's patch positions) and a
  periodic steady state at standstill, and the step and closure tolerance of its
  periodic orbits (:func:`feedmix.simulate.periodic_orbit`);
* which law the Kalman fusion linearises for it (:attr:`ContactModel.fused_as`);
* the one line the report and the CLI help describe it with.

The force laws themselves are pure functions of :mod:`feedmix.dynamics`
(:class:`feedmix.dynamics.ContactLaw` for one wheel at given parameters); this
module holds only what a *choice* of law means for the study.  Adding a law:
its kernel code in :data:`feedmix.dynamics.CONTACT_LAWS` and its force in the
kernel (:mod:`feedmix.dynamics`), its entry here, its band parameters in
:mod:`feedmix.bands` if it has any (docs/model.md, "Adding a contact law").

Examples
--------
>>> get_law("physical").at(standing=True), get_law("physical").at(standing=False)
('coulomb', 'rolling')
>>> get_law("tyre").stateful, get_law("tyre").standstill_orbit
(True, True)
>>> get_law("coulomb").standstill_orbit
False
"""

from __future__ import annotations

from dataclasses import dataclass

from .errors import ParameterError

#: Largest integration step of the periodic orbits [s] unless a law says otherwise.
DEFAULT_ORBIT_STEP = 1e-3
#: Closure tolerance of the periodic orbits [-] unless a law says otherwise.
DEFAULT_ORBIT_TOL = 1e-10


@dataclass(frozen=True)
class ContactModel:
    """One contact law as a modelling choice of the study.

    Attributes
    ----------
    name : str
        The law's name in definitions and on the command line.
    description : str
        One line for the report's contact-law table and the CLI help.
    standing, driving : str
        Kernel law (a key of :data:`feedmix.dynamics.CONTACT_LAWS`) in the phases that stand
        (V = 0) and drive (V > 0); the same for every law but ``physical``.
    stateful : bool
        The law has internal states (appended to the state vector: the ``tyre`` law's patch
        positions and damper energies).
    standstill_orbit : bool
        Standing phases have a periodic steady state (False for regularised Coulomb friction:
        nothing damps the stuck wheels' free oscillation, so every day integrates them).
    needs_speed : bool
        The law has no force at V = 0 (the rolling law): no auger-on phase may stand.
    orbit_max_step : float
        Largest integration step of the law's periodic orbits [s].  The ``tyre`` law's orbits
        are taken at 2.5 ms (at the RK4 stability limit of its 26 kg wheels on the tyre damper):
        against 0.25 ms the mean slip power differs by <= 1e-5 relative, stick, sliding and
        rolling alike.
    orbit_tol : float
        Closure tolerance of the periodic orbits [-].  The ``tyre`` law's Newton shooting converges
        quadratically; at 1e-6 its mean slip powers differ from those at 1e-10 by less than 1e-6
        relative (a test holds the day to 1e-5), and the Monte Carlo needs one Newton step less.
    fused_as : str
        The kernel law the Kalman fusion linearises for a log of a study on this law
        (``physical``: the ``tyre`` law, the same friction limit with the carcass's damping,
        which has a stuck-patch model at standstill; the fusion fuses driving runs with the
        memoryless rolling law either way, docs/fusion.md).
    map_as : str
        The law of the study's gain map: a law without a standstill steady state would
        integrate every standing phase of every grid day, so its map is of the ``tyre`` law.
    breakaway : bool
        The law is linear below a friction limit (the ``tyre`` law: patch stuck, or the linear
        cornering slip when rolling), so its regime changes exactly where the linear demand reaches
        mu N (:func:`feedmix.demand.demand_ratio`); the fast day splits mass ramps there.
    varied : tuple of str
        The law's own mixer parameters that the uncertainty study varies (the ``tyre`` law's
        cornering coefficient, relaxation length, contact half length and damping).
    """

    name: str
    description: str
    standing: str
    driving: str
    stateful: bool = False
    standstill_orbit: bool = True
    needs_speed: bool = False
    orbit_max_step: float = DEFAULT_ORBIT_STEP
    orbit_tol: float = DEFAULT_ORBIT_TOL
    fused_as: str = ""
    map_as: str = ""
    breakaway: bool = False
    #: Mixer parameters of the law the uncertainty study varies over their bands (:mod:`feedmix.bands`).
    varied: tuple = ()

    @property
    def composite(self) -> bool:
        """The law switches kernel laws between standing and driving phases (``physical``)."""
        return self.standing != self.driving

    def at(self, standing: bool) -> str:
        """The kernel law of a phase that stands (``standing``) or drives."""
        return self.standing if standing else self.driving

    def of_phase(self, phase) -> str:
        """The kernel law of a duty-cycle phase (:class:`feedmix.dutycycle.Phase`; standing when V = 0)."""
        return self.at(phase.V <= 0.0)


def _law(name, description, **kw) -> ContactModel:
    kernel = kw.pop("kernel", name)
    standing, driving = kw.pop("standing", kernel), kw.pop("driving", kernel)
    return ContactModel(name, description, standing, driving, **kw)


#: Every contact law a study, a command or a stage may name, by name.
LAWS: dict[str, ContactModel] = {law.name: law for law in (
    _law("sine", "sine: the paper's F_k sin(v), eq. (5)", fused_as="sine", map_as="sine"),
    _law("rolling", "rolling: F_k tanh(C_α v / (V F_k))", needs_speed=True, fused_as="rolling",
         map_as="rolling"),
    _law("coulomb", "coulomb: regularised sign law", standstill_orbit=False, fused_as="coulomb", map_as="tyre"),
    _law("tyre", "tyre: carcass spring-damper and brush patch with relaxation length", stateful=True,
         orbit_max_step=2.5e-3, orbit_tol=1e-6, fused_as="tyre", map_as="tyre", breakaway=True,
         varied=("tyre_cornering_coefficient", "tyre_relaxation_length", "tyre_contact_half_length",
                 "tyre_damping")),
    _law("physical", "physical: rolling tanh law when driving, regularised Coulomb standing", standing="coulomb",
         driving="rolling", standstill_orbit=False, fused_as="tyre", map_as="tyre"),
)}

#: The laws a single simulation runs (one kernel law throughout; ``physical`` needs a duty cycle).
KERNEL_LAWS = tuple(name for name, law in LAWS.items() if not law.composite)

#: The study's contact law unless a definition names another (:class:`feedmix.settings.StudySettings`).
DEFAULT_LAW = "tyre"

#: The law of the paper reproduction and the runs from rest: the paper's sine law, eq. (5).
PAPER_LAW = "sine"


def get_law(law: "str | ContactModel") -> ContactModel:
    """The registry entry of ``law`` (a name, or an entry, returned as it is).

    Raises
    ------
    ParameterError
        For a name that is not a law, with the known names.
    """
    if isinstance(law, ContactModel):
        return law
    try:
        return LAWS[law]
    except (KeyError, TypeError):
        raise ParameterError(f"unknown contact law {law!r}; known laws: {', '.join(LAWS)}") from None


def orbit_settings(kernel_law: str) -> tuple[float, float]:
    """Largest step [s] and closure tolerance [-] of the periodic orbits of a kernel law."""
    law = LAWS.get(kernel_law)
    return (law.orbit_max_step, law.orbit_tol) if law else (DEFAULT_ORBIT_STEP, DEFAULT_ORBIT_TOL)
