"""Auger designs: windings -> rotating unbalance force.

A design is a list of windings, each carrying a share of the mixture mass
at a radius and a phase angle.  All windings turn with the auger shaft at
the same speed, so their centrifugal forces add as vectors (phasors) into
one rotating unbalance of net radius ``R_net`` and phase ``phase_net``:

    sum_i s_i R_i exp(j theta_i) = R_net exp(j phase_net)

and the lateral projection of the unbalance force is (paper eq. (5))

    F(t) = m omega^2 R_net cos(omega t + phase_net).

Examples
--------
>>> r, ph = net_unbalance(DESIGNS["baseline"])
>>> round(r, 6), round(ph, 6)
(0.6, 0.0)
>>> r, ph = net_unbalance(DESIGNS["two-way"])
>>> round(r, 6), round(ph, 6)
(0.3, 0.0)
"""

from __future__ import annotations

import math
import unicodedata
from dataclasses import dataclass

import numpy as np

from .errors import DesignError


@dataclass(frozen=True)
class Winding:
    """One helical winding of an auger.

    Attributes
    ----------
    mass_share : float
        Share of the mixture mass carried eccentrically by this winding [-].
    radius : float
        Eccentricity of that mass (radius of the winding's upper turn) [m].
    phase : float
        Angular position of the winding on the shaft [rad].
    """

    mass_share: float
    radius: float
    phase: float = 0.0


@dataclass(frozen=True)
class Design:
    """An auger design: a name, its windings and where the numbers come from."""

    name: str
    windings: tuple[Winding, ...]
    description: str = ""
    source: str = ""


def net_unbalance(design: Design) -> tuple[float, float]:
    """Net unbalance radius [m] and phase [rad] of a design (vector sum of its windings).

    Parameters
    ----------
    design : Design

    Returns
    -------
    (float, float)
        ``R_net`` [m], the radius at which the whole mixture mass would give
        the same unbalance, and its phase ``phase_net`` [rad].
    """
    z = sum(w.mass_share * w.radius * complex(math.cos(w.phase), math.sin(w.phase)) for w in design.windings)
    return abs(z), (math.atan2(z.imag, z.real) if abs(z) > 0 else 0.0)


def unbalance_force(t, m, omega, r_net, phase_net=0.0):
    """Lateral projection of the rotating unbalance force, eq. (5).

    Parameters
    ----------
    t : array_like
        Time [s].
    m : float
        Mixture (unbalanced) mass [kg].
    omega : float
        Auger angular speed [rad s^-1].
    r_net : float
        Net unbalance radius [m], from :func:`net_unbalance`.
    phase_net : float
        Net unbalance phase [rad].

    Returns
    -------
    numpy.ndarray
        F = m omega^2 R cos(omega t + phase) [N].

    Examples
    --------
    >>> float(unbalance_force(0.0, 4000.0, 3.14, 0.6))
    23663.04
    """
    return m * omega**2 * r_net * np.cos(omega * np.asarray(t, dtype=float) + phase_net)


# The paper gives only the two-way design's simulation input R = 0.3 m and the
# pi/2 phase shift between its screws.  The two windings below are an assumed
# geometry that reproduces exactly that input: equal mass shares at radius
# 0.3*sqrt(2) m, placed at -pi/4 and +pi/4 (pi/2 apart), sum to R_net = 0.3 m
# at phase 0, so the forcing is the paper's m omega^2 (0.3 m) cos(omega t).
_TWO_WAY_R = 0.3 * math.sqrt(2.0)

DESIGNS: dict[str, Design] = {
    "baseline": Design(
        "baseline",
        (Winding(1.0, 0.6, 0.0),),
        "single-thread conical auger",
        "paper, simulation inputs for Fig. 3-4: R = 0.6 m",
    ),
    "two-way": Design(
        "two-way",
        (Winding(0.5, _TWO_WAY_R, -math.pi / 4), Winding(0.5, _TWO_WAY_R, math.pi / 4)),
        "two-way conical auger, screws shifted by pi/2 (patent UA 62767)",
        "paper, simulation inputs for Fig. 6-7: R = 0.3 m; winding geometry assumed (equal shares, pi/2 apart)",
    ),
}


#: Longest design or phase name [characters]: it becomes part of a folder name (at most 255 bytes).
MAX_NAME = 100
#: ... and [bytes] in UTF-8: room for ``phase=`` and a file's suffix (``_spectra.png``) within 255.
MAX_NAME_BYTES = 200


def name_problem(name: str) -> str | None:
    """Why ``name`` cannot be a design or phase name (None when it can).

    Design and phase names become folder names in the datasets
    (``datasets/timeseries/design=NAME/phase=NAME``), so a name may not hold a
    folder separator (``/``, ``\\``), ``..``, NUL or any other control or
    line-break character, nor ``%`` (Hive partitioning reads ``%XX`` as an
    escape, so the name would read back differently), and has at most
    :data:`MAX_NAME` characters and :data:`MAX_NAME_BYTES` bytes in UTF-8 (a
    file name has at most 255).  Nor may it hold an invisible formatting
    character (a right-to-left override, a zero-width space: two machines would
    look like one), and it must be in Unicode normal form NFC (the same name
    typed on two systems is then the same name).

    Examples
    --------
    >>> name_problem("two-way") is None
    True
    >>> name_problem("x/../y")
    "the name must not contain '/' (it becomes a folder name)"
    """
    for bad in ("/", "\\", "..", "%"):
        if bad in name:
            return f"the name must not contain {bad!r} (it becomes a folder name)"
    for c in name:
        if unicodedata.category(c) in ("Cc", "Zl", "Zp"):
            return f"the name must not contain the control character {c!r} (it becomes a folder name)"
    if name.strip() in ("", "."):
        return "the name must not be empty, blank or '.' (it becomes a folder name)"
    for c in name:
        if unicodedata.category(c) == "Cf":
            return (f"the name must not contain the invisible formatting character U+{ord(c):04X} "
                    f"{unicodedata.name(c, '')} (two different names would look alike)")
    if unicodedata.normalize("NFC", name) != name:
        return (f"the name is not in Unicode normal form NFC (a letter and its accent written as two characters); "
                f"write it as {unicodedata.normalize('NFC', name)!r}")
    if len(name) > MAX_NAME:
        return f"the name has {len(name)} characters; at most {MAX_NAME} (it becomes a folder name)"
    if len(name.encode("utf-8")) > MAX_NAME_BYTES:
        return (f"the name has {len(name.encode('utf-8'))} bytes in UTF-8; at most {MAX_NAME_BYTES} (it becomes a "
                "file name, of at most 255 bytes)")
    return None


def design_from_mapping(name: str, table: dict, where: str = "") -> Design:
    """Build a design from a TOML table ``{windings = [{mass_share, radius, phase}, ...]}``.

    ``phase`` is in radians; ``phase_deg`` may be given instead.
    """
    prefix = f"{where}: design {name!r}" if where else f"design {name!r}"
    why = name_problem(name)
    if why:
        raise DesignError(f"{prefix}: {why}")
    if not isinstance(table, dict):
        raise DesignError(f"{prefix}: must be a table with a 'windings' list")
    unknown = set(table) - {"windings", "description", "source"}
    if unknown:
        raise DesignError(f"{prefix}: unknown key {sorted(unknown)[0]!r}; allowed: windings, description, source")
    rows = table.get("windings")
    if not isinstance(rows, list) or not rows:
        raise DesignError(f"{prefix}: 'windings' must be a non-empty list of tables")
    windings = []
    for i, row in enumerate(rows):
        wp = f"{prefix}, winding {i + 1}"
        if not isinstance(row, dict):
            raise DesignError(f"{wp}: must be a table with mass_share, radius and phase")
        bad = set(row) - {"mass_share", "radius", "phase", "phase_deg"}
        if bad:
            raise DesignError(f"{wp}: unknown key {sorted(bad)[0]!r}; allowed: mass_share, radius, phase, phase_deg")
        vals = {}
        for key in ("mass_share", "radius"):
            if key not in row:
                raise DesignError(f"{wp}: missing {key!r}")
            vals[key] = _number(row[key], f"{wp}, {key}")
        if "phase" in row and "phase_deg" in row:
            raise DesignError(f"{wp}: give 'phase' [rad] or 'phase_deg' [deg], not both")
        phase = _number(row.get("phase", 0.0), f"{wp}, phase")
        if "phase_deg" in row:
            phase = math.radians(_number(row["phase_deg"], f"{wp}, phase_deg"))
        if not 0.0 <= vals["mass_share"] <= 1.0:
            raise DesignError(f"{wp}: mass_share {vals['mass_share']!r} must lie in [0, 1]")
        if vals["radius"] < 0.0:
            raise DesignError(f"{wp}: radius {vals['radius']!r} must be >= 0 m")
        windings.append(Winding(vals["mass_share"], vals["radius"], phase))
    total = sum(w.mass_share for w in windings)
    if total > 1.0 + 1e-9:
        raise DesignError(f"{prefix}: mass shares add up to {total:g}; they must not exceed 1")
    return Design(name, tuple(windings), str(table.get("description", "")), str(table.get("source", "user-defined")))


def _number(value, where):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise DesignError(f"{where}: {value!r} is not a finite number")
    return float(value)


def resolve_designs(extra: dict | None = None, where: str = "") -> dict[str, Design]:
    """The built-in designs plus those defined in a ``[designs]`` TOML table."""
    out = dict(DESIGNS)
    for name, table in (extra or {}).items():
        out[name] = design_from_mapping(name, table, where)
    return out


def get_design(name: str, designs: dict[str, Design] | None = None) -> Design:
    """Look a design up by name, with an error that lists the known ones."""
    designs = designs or DESIGNS
    try:
        return designs[name]
    except KeyError:
        raise DesignError(f"unknown design {name!r}; known designs: {', '.join(designs)}") from None
