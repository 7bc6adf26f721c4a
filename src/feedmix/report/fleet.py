"""The report's fleet parts: the evidence ladder for the headline and the fleet section (formatting only).

Every number comes from ``fleet_summary.json`` and the ``datasets/fleet_*``
tables the fleet stage wrote (:mod:`feedmix.fleet`), and from ``gain_summary.json``
for the ladder's first rung.
"""

from __future__ import annotations

import math

from .document import Para, Section, Table
from . import fleet_figures as ff


def _pct(x) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x * 100:+.1f} %"


def _interval(r: dict) -> str:
    return f"{_pct(r['p05'])} to {_pct(r['p95'])}"


def _date(value) -> str:
    """A date cell: ISO date, or "beyond a century" where the dataset holds none (a tyre that hardly wears)."""
    if value is None or (isinstance(value, float) and math.isnan(value)) or str(value) in ("", "NaT", "None"):
        return "beyond a century"
    return str(value)[:10]


#: Words of a fusion warning that says a machine's estimates are not to be trusted.
UNRELIABLE = "not reliable"


def unreliable_machines(fs: dict) -> set[str]:
    """Machines whose fusion warnings say their estimates are not reliable (``fusion_warnings``: "machine M03: ...")."""
    out = set()
    for w in map(str, fs.get("fusion_warnings") or []):
        if UNRELIABLE in w and w.startswith("machine ") and ":" in w:
            out.add(w[len("machine "):].split(":", 1)[0].strip())
    return out


def ladder(gain_summary: dict, fleet_summary: dict | None) -> list[tuple[str, dict, str]]:
    """The evidence ladder: (rung, {median, p05, p95}, what it rests on), the least evidence first."""
    out = [("model and assumptions only", gain_summary,
            f"the model on the definition's duty cycle, every parameter over its study band (n = {gain_summary['n']})")]
    if fleet_summary:
        r = fleet_summary["rungs"]
        n = fleet_summary["machines"]
        out.append(("+ measured duty cycles", r["duty_cycles"],
                    f"{n} machines' fused logs (slip energy, shares, speed, load); wear law from the study bands; "
                    "every model variant the fusion tried"))
        if "tread" in r:
            fit = fleet_summary["fit"] or {}
            out.append(("+ tread readings", r["tread"],
                        f"{fit.get('readings', 0)} readings of {fit.get('tyres', 0)} tyres: the posterior of the "
                        "wear law" + ("" if fit.get("separated") else
                                      " (k_a and the background NOT separated: the interval is the bands')")))
    return out


def ladder_rows(gain_summary: dict, fleet_summary: dict | None) -> list[tuple[str, str, str]]:
    """Headline rows of the ladder (label, median, interval and what it rests on)."""
    synthetic = " **Synthetic fleet twin, not measured data.**" if fleet_summary and fleet_summary.get("example") \
        else ""
    rows = []
    for label, r, what in ladder(gain_summary, fleet_summary):
        rows.append((f"Gain G, {label}", f"median {_pct(r['median'])}",
                     f"5-95 % {_interval(r)}; {what}" + (synthetic if label != "model and assumptions only" else "")))
    return rows


def fleet_section(fs: dict, machines, tyres, posterior, gmap, gain_summary: dict, fig) -> Section:
    """The fleet section: the ladder figure, the fit, the machines, the tyres, the gain map, the warnings."""
    blocks = []
    fit = fs.get("fit")
    unit = fs.get("L_bg_unit", "km")
    blocks.append(Para(
        f"{fs['machines']} of {fs['machines_listed']} machines have fused logs. Each machine's logs give its measured "
        "duty cycle (auger on at standstill and driving, auger speed, the mixture mass from the fused unbalance) and "
        "its slip energy per auger hour; the model gives the ratio of the other design's slip energy at that duty "
        "cycle, for every model variant the fusion tried. The tread readings then fit the abradability k_a and the "
        f"background wear (per {'km driven' if fs['background'] == 'distance' else 'operating hour'}) jointly; "
        "the variants are weighted by how well their slip energies explain the readings."))
    if fs.get("example"):
        blocks.append(Para("The fleet's files say they are synthetic (a twin made from a known wear law): "
                           "these numbers show the method, not a measurement.", "warning"))
    rungs = [(label, r) for label, r, _ in ladder(gain_summary, fs)]
    blocks.append(fig("fleet_ladder", ff.evidence_ladder(rungs),
                      "The durability gain with each kind of evidence: model and assumptions, + the fleet's measured "
                      "duty cycles, + its tread readings (median, 5-95 % interval; symmetric-log axis).",
                      "Evidence ladder of the durability gain"))
    if fit:
        rows = [["readings, tyres", f"{fit['readings']}, {fit['tyres']}", "tread readings in the fit"],
                ["k_a and background separated?", "yes" if fit["separated"] else "NO",
                 f"correlation, over the readings, of the slip energy each tyre had seen and its background wear "
                 f"(km or hours run): {fit['exposure_corr']:.3f}; at 0.98 or above the readings cannot tell the two "
                 "causes apart"],
                ["reading error (fitted)", f"{fit['residual_std_m'] * 1e3:.2f} mm", "standard deviation of the residuals"]]
        if fit["separated"]:
            k, L = fit["k_a"], fit["L_bg"]
            rows += [["abradability k_a", f"{k['median']:.3g} mm³/J", f"5-95 % {k['p05']:.3g} to {k['p95']:.3g}; "
                      f"band {fs['k_a_band'][0]:g} to {fs['k_a_band'][1]:g}"],
                     [f"background life L_bg [{unit}]", f"{L['median']:,.0f}",
                      f"5-95 % {L['p05']:,.0f} to {L['p95']:,.0f}; band {fs['L_bg_band'][0]:,.0f} to "
                      f"{fs['L_bg_band'][1]:,.0f}"]]
        else:
            ln = fit["degenerate_line"]
            rows.append(["what the readings measure", "a line, not a point",
                         f"k_a = {ln['L_bg_low']['k_a']:.3g} mm³/J at L_bg = {ln['L_bg_low']['L_bg']:,.0f} {unit} "
                         f"to {ln['L_bg_high']['k_a']:.3g} at {ln['L_bg_high']['L_bg']:,.0f} {unit}"])
        weights = ", ".join(f"{v} {w:.0%}" for v, w in sorted(fit["variant_weights"].items(), key=lambda x: -x[1]))
        rows.append(["model variants (weight)", fit["preferred_variant"], weights])
        blocks.append(Table(["quantity", "value", "comment"], rows, "The joint fit of the wear law", {1}))
    blocks.append(fig("fleet_gain_map", ff.fleet_gain_map(gmap, posterior, fs),
                      f"The fleet's gain G over the abradability k_a and the background life L_bg [{unit}] (contours, "
                      f"variant {fs['gain_map_variant']}, parameter factor c = 1), the paper's 16-20 % shaded, the "
                      "posterior samples as dots (each at k_a × c, its abradability times its parameter factor c, since the map is "
                      "drawn at c = 1)" + ("" if not fit or fit["separated"] else
                                                             ", and the line the readings measure (dashed)") + ".",
                      "Map of the fleet gain over k_a and L_bg"))
    # the answers first (retrofit gain, life; replacement date, remaining hours): on a phone they are the
    # columns on screen, the duty cycle behind them is a pan away
    flagged = unreliable_machines(fs)
    mrows = [[str(r["machine"]) + (" *" if str(r["machine"]) in flagged else ""), _pct(r["gain"]),
              f"{_pct(r['gain_p05'])} to {_pct(r['gain_p95'])}", f"{r['life_hours']:,.0f}", str(r["design"]),
              f"{r['mean_omega']:.2f}", f"{r['mean_mixture_mass']:,.0f}", f"{r['slip_per_auger_hour'] / 1e6:.2f}",
              f"{r['auger_share']:.2f}", f"{r['km_per_hour']:.1f}", f"{r['hours_per_day']:.1f}"]
             for _, r in machines.iterrows()]
    blocks.append(Table(["machine", "retrofit G", "G 5-95 %", "life [h]", "design", "ω [rad/s]", "mixture [kg]",
                         "slip [MJ/auger h]", "auger share", "km/h", "h/day"], mrows,
                        "Per machine: the gain of the two-way over the baseline at its measured duty cycle, the tyre "
                        "life on its own design (first-wearing tyre, median), then the duty cycle: auger speed, "
                        "mixture mass, slip energy per auger hour (filter's model), share of auger time, speed and "
                        "hours per day (logs per machine and the sources of each rate: datasets/fleet_machines)"
                        + ("; * the fusion warned that this machine's estimates are not reliable (warnings below)"
                           if flagged else ""),
                        set(range(1, 11)) - {4}, small=True))
    if tyres is not None and len(tyres):
        trows = [[str(r["machine"]), str(r["tyre"]), _date(r["replacement_date"]), f"{r['remaining_hours']:,.0f}",
                  f"{r['remaining_hours_p05']:,.0f} to {r['remaining_hours_p95']:,.0f}", f"{r['remaining_days']:,.0f}",
                  _date(r["last_reading"]), f"{r['depth_last_mm']:.1f}", f"{r['depth_fitted_mm']:.2f}"]
                 for _, r in tyres.iterrows()]
        blocks.append(Table(["machine", "tyre", "replacement (median)", "remaining [h]", "5-95 % [h]",
                             "remaining [d]", "last reading", "read [mm]", "fitted [mm]"], trows,
                            "Per tyre: the date it reaches the replacement depth (median), the remaining operating "
                            "hours with their interval and days, then the last reading: its date and depth (read "
                            "and fitted)", {3, 4, 5, 7, 8}, small=True))
    warn = fs.get("warnings") or []
    if warn:
        blocks.append(Para("Warnings of the fleet assessment: " + " · ".join(warn), "warning"))
    fw = fs.get("fusion_warnings") or []
    if fw:
        blocks.append(Para(f"{len(fw)} warning(s) of the fusion of the fleet's logs: " + " · ".join(fw[:12])
                           + (" · ..." if len(fw) > 12 else "") + " (all in fleet_summary.json).", "warning"))
    notes = fs.get("notes") or []
    if notes:
        remarks = sorted(set(n.split(": ", 1)[1] for n in notes))
        blocks.append(Para("Remarks of the assessment: " + " · ".join(remarks), "note"))
    return Section("fleet", "Field evidence: the fleet", blocks)
