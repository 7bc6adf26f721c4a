"""The report's contact-law section: the gains under several contact laws, the breakaway margins, the gain map.

It formats what the pipeline's ``contact`` stage wrote (``datasets/contact_laws``,
``datasets/breakaway``, ``datasets/gain_map``, ``datasets/breakaway_lines``,
``contact_summary.json``) and computes nothing: every number comes from those outputs.
"""

from __future__ import annotations

import math

from . import figures as fg
from ..laws import LAWS
from .build import Run, design_roles, num, pct
from .document import Para, Section, Table

#: The catalog entries this section formats (all written by the ``contact`` stage).
READS = ("contact_laws", "breakaway", "gain_map", "breakaway_lines", "contact_summary")

#: How each contact law is described in the table (the law registry's line).
LAW_TEXT = {name: law.description for name, law in LAWS.items()}


def _kn(x) -> str:
    return num(float(x) / 1e3, 3)


def _why(summary: dict, laws) -> str:
    """Two sentences: why the tyre law is feedmix's default (numbers from the run's outputs)."""
    sine = laws[laws["contact"] == "sine"]
    slide = (f" and make {pct(float(sine['standstill_share'].iloc[0]), False, 0)} of the baseline's slip energy "
             "with the mixer standing") if len(sine) else ""
    worst = summary.get("smallest_margin", {})
    demand = ", ".join(f"{_kn(v['demand'])} kN ({name})" for name, v in worst.items())
    mu_n = {round(v["mu_N"]) for v in worst.values()}
    limit = f" against µN = {_kn(mu_n.pop())} kN" if len(mu_n) == 1 else ""
    return (f"The paper's sine law has no stick: it acts as a viscous damper, so the standing tyres slide on every "
            f"auger turn{slide}. A real tyre sticks until the lateral force asked of it exceeds µN, and at these "
            f"parameters the peak demand per tyre, {demand}{limit}, "
            + ("stays below it" if all(v["sticks"] for v in worst.values()) else "does not stay below it everywhere")
            + ", which only the tyre law represents (a brush contact patch with relaxation length, Pacejka 2012, "
            "behind the carcass's spring and damper); the sine law's result stays beside it in the table.")


def contact_section(run: Run, fig) -> Section:
    """The section: the laws side by side, why the default, the gain map, the breakaway margins."""
    data = run.contact
    if not data or data.get("contact_laws") is None:
        return Section("contact", "Contact law", [Para("This run has no contact-law comparison (datasets/"
                                                       "contact_laws): run the pipeline's contact stage.", "warning")])
    summary, laws, margins = data["contact_summary"], data["contact_laws"], data["breakaway"]
    roles = design_roles(run)
    names = list(roles)
    study = summary["study_contact"]
    lead = ("**Why the tyre law is the default.** " if study == "tyre" else
            f"**This run uses the {study} law; feedmix's default is the tyre law, and this is why.** ")
    blocks = [Para(lead + _why(summary, laws))]
    rows = []
    for _, r in laws.iterrows():
        label = LAW_TEXT.get(r["contact"], str(r["contact"])) + (" (this run)" if r["study_law"] else "")
        rows.append([label, f"{num(r['slip_energy_baseline'] / 1e6)} / {num(r['slip_energy_improved'] / 1e6)}",
                     pct(r["standstill_share"], False), num(r["ratio"]), pct(r["share"], False), pct(r["gain"]),
                     f"{num(r['life_baseline'])} → {num(r['life_improved'])}"])
    blocks.append(Table(["contact law", f"slip energy per tyre and day, {names[0]} / {names[1]} [MJ]",
                         "standing share of the baseline's slip", "ratio r", "mixer share s", "gain G",
                         "tyre life [h]"], rows,
                        "The same day and wear law under each contact law (default parameters; the baseline's "
                        "first-worn tyre)", {1, 2, 3, 4, 5, 6}, small=True))
    for _, r in laws.iterrows():
        if isinstance(r["warnings"], str) and r["warnings"]:
            blocks.append(Para(f"The {r['contact']} law has no periodic steady state in some phases, which were "
                               f"integrated from rest instead, so its result depends on that start: {r['warnings']}.",
                               "warning"))
    if "physical" not in set(laws["contact"]):
        blocks.append(Para("The physical law (rolling when driving, Coulomb standing) is not in this run's table: "
                           "its standing phases have no steady state and are integrated over the whole phase "
                           "(about 40 s of CPU for the default day), and its standstill slip is an artefact of the "
                           "Coulomb law's regularisation. Add it with -S 'study.contact_laws=[\"sine\", "
                           "\"physical\", \"tyre\"]'.", "note"))
    blocks.append(Para("The Monte Carlo, the sensitivity and the headline's interval are of this run's law only; the "
                       "other laws' rows are at the default parameters, without an interval. The paper reproduction "
                       "and the runs from rest (like the paper's Fig. 3, 4, 6 and 7) use the paper's sine law "
                       "whatever the run's law: they set feedmix against the paper's own figures."))
    gm, lines = data["gain_map"], data["breakaway_lines"]
    point = summary.get("default_point") or {}
    own = laws[laws["contact"] == summary["map_contact"]]
    g0 = float(own["gain"].iloc[0]) if len(own) else None
    law_note = ("" if summary["map_contact"] == study else
                f" The map is of the {summary['map_contact']} law, not this run's {study} law: that law has no "
                "steady state at standstill, and a map of it would integrate every grid point's standing phases.")
    if summary["map_contact"] != "tyre":
        law_note += (f" The lines are the tyre law's; the {summary['map_contact']} law has no stick, so its gain "
                     "does not change at them.")
    blocks.append(fig("gain_map", fg.gain_map(gm, lines, roles, point, g0, summary["map_contact"]),
                      f"Durability gain G of {names[1]} against {names[0]} under the {summary['map_contact']} law, "
                      f"over the friction coefficient f (every phase) and the auger speed ω (the fastest phase; the "
                      f"others scaled with it), {summary['map_points']} × {summary['map_points']} days on the study "
                      f"bands f {num(summary['f_band'][0])}-{num(summary['f_band'][1])} and ω "
                      f"{num(summary['omega_band'][0])}-{num(summary['omega_band'][1])} rad/s, each cell one day. "
                      "The lines are where each design's standing tyres break loose (peak lateral force of the "
                      "linear, stuck tyre equal to µN, at the phase's largest mixture mass): below a line that "
                      "design's tyres slide while the mixer stands, and the gain jumps where the baseline slides "
                      "and the two-way does not." + law_note,
                      "Map of the durability gain over friction coefficient and auger speed with breakaway lines"))
    rows = []
    for _, r in margins.iterrows():
        rows.append([str(r["design"]), str(r["phase"]), num(r["V"]), num(r["mass"]), _kn(r["demand"]), _kn(r["mu_N"]),
                     num(r["margin_ratio"]), "sticks" if r["sticks"] else "slides", num(r["f_breakaway"]),
                     _threshold(r["omega_breakaway"]), _threshold(r["mass_breakaway"])])
    blocks.append(Table(["design", "phase", "V [m/s]", "mixture mass [kg]", "peak tyre force [kN]", "µN [kN]",
                         "µN / force", "tyre", "breaks loose below f", "… above ω [rad/s]", "… above mass [kg]"],
                        rows, "Breakaway margins of the tyre law per design and phase (at the phase's worst mass; "
                        "'–': not within 20 rad/s or three times the phase's mass)", {2, 3, 4, 5, 6, 8, 9, 10},
                        small=True))
    blocks.append(Para("The margins are of the tyre law's linear response below breakaway (the stuck or linearly "
                       "rolling tyre), whatever law the run uses; at the default parameters the thresholds found by "
                       "simulating the nonlinear law lie within 3 % of them (docs/contact.md)."))
    return Section("contact", "Contact law: stick, slide and the gain", blocks)


def _threshold(x) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else num(float(x))
