"""Report stage: turn a run's results into report.html, report.md and figures/*.png.

:func:`render_report` is the pipeline's report node: it takes the run's datasets and
summaries as loaded through the catalog (:mod:`feedmix.pipeline.catalog`) and returns
the report's files as bytes; ``feedmix report --out DIR`` calls :func:`build_report`,
which loads a finished run folder through the same catalog and writes the files.  The
report formats; every number it shows comes from a result the study or the fusion
wrote (``wear_summary.json``, ``gain_summary.json``, ``simulate_summary.json``, the
datasets), under one key.
"""

from __future__ import annotations

import io
import json
import math
import time
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

import numpy as np
import pandas as pd

from .. import __version__
from ..errors import FeedmixError
from ..study import regime_verdict
from ..fleet.wearfit import K_A_UNCONSTRAINED, NOT_SEPARATED
from . import figures as fg
from . import fleet as fleet_report
from . import html as html_render
from . import markdown as md_render
from .document import Answer, Bullets, Document, Figure, Headline, Para, Pre, Section, Table


class ReportInputError(FeedmixError, FileNotFoundError):
    """The folder is not a finished run: a required input of the report is missing or unreadable."""


#: Packages whose versions the provenance lists.
PACKAGES = ("feedmix", "numpy", "scipy", "pandas", "pyarrow", "filterpy", "matplotlib")


@dataclass
class FieldLog:
    """One fused field log of the run."""

    stem: str
    ingest: dict | None
    fusion: pd.DataFrame | None
    summary: dict | None


@dataclass
class Run:
    """The run's results that the report formats (loaded through the catalog)."""

    name: str
    wear_summary: dict
    gain_summary: dict
    simulate_summary: dict
    reproduction: pd.DataFrame
    slip: pd.DataFrame | None
    wear: pd.DataFrame
    tyres: pd.DataFrame
    gain: pd.DataFrame
    sensitivity: pd.DataFrame
    timeseries: dict  # {(design, phase): DataFrame}
    windows: pd.DataFrame | None = None
    logs: list[FieldLog] = field(default_factory=list)
    lock: dict | None = None
    config_text: str | None = None
    run_info: dict | None = None
    contact: dict = field(default_factory=dict)  # the contact stage's outputs by name (report.contact.READS)
    #: The fleet's results (None without a [fleet]): summary and its tables.
    fleet_summary: dict | None = None
    fleet_machines: pd.DataFrame | None = None
    fleet_tyres: pd.DataFrame | None = None
    fleet_posterior: pd.DataFrame | None = None
    fleet_prior: pd.DataFrame | None = None
    fleet_gain_map: pd.DataFrame | None = None
    #: The pipeline's stage names in order (the provenance table's order; given by the runner).
    stage_order: tuple = ()
    #: The friction regime the evidence supports (:func:`feedmix.study.regime_verdict`; empty for a
    #: Monte Carlo without regimes).
    regime: dict = field(default_factory=dict)

    @classmethod
    def from_inputs(cls, inputs: dict, run_files: dict) -> "Run":
        """The run from the report stage's inputs (catalog names -> data) and the run's bookkeeping files."""
        from .contact import READS as contact_reads
        ingest = inputs.get("ingest_reports") or {}
        fusion = inputs.get("fusion") or {}
        summaries = inputs.get("fusion_summaries") or {}
        fusion_by_stem = {key[0]: key for key in fusion}
        logs = [FieldLog(stem, ingest.get(stem), fusion[fusion_by_stem[stem]] if stem in fusion_by_stem else None,
                         summaries.get(stem))
                for stem in sorted(set(ingest) | set(fusion_by_stem) | set(summaries))]
        gain_summary = inputs["gain_summary"]
        regime = (regime_verdict(gain_summary["regimes"], summaries.values(),
                                 inputs["wear_summary"]["comparison"].get("baseline", "baseline"))
                  if gain_summary.get("regimes") else {})
        return cls(name=run_files.get("name", "run"), wear_summary=inputs["wear_summary"],
                   gain_summary=inputs["gain_summary"],
                   simulate_summary=inputs.get("simulate_summary") or {},
                   reproduction=inputs["reproduction"], slip=inputs.get("slip"), wear=inputs["wear"],
                   tyres=inputs["tyres"], gain=inputs["gain"], sensitivity=inputs["sensitivity"],
                   timeseries=dict(inputs["timeseries"].items()), windows=inputs.get("windows"), logs=logs,
                   lock=run_files.get("lock"), config_text=run_files.get("config_text"),
                   run_info=run_files.get("run_info"), fleet_summary=inputs.get("fleet_summary"),
                   fleet_machines=inputs.get("fleet_machines"), fleet_tyres=inputs.get("fleet_tyres"),
                   fleet_posterior=inputs.get("fleet_posterior"), fleet_prior=inputs.get("fleet_prior"),
                   fleet_gain_map=inputs.get("fleet_gain_map"),
                   contact={n: inputs.get(n) for n in contact_reads},
                   stage_order=tuple(run_files.get("stage_order") or ()), regime=regime)


# ------------------------------------------------------------------------------------------- formatting

def pct(x, signed=True, digits=1) -> str:
    """A fraction as a percentage: 0.118 -> '+11.8 %'."""
    if x is None or not np.isfinite(x):
        return "n/a"
    return f"{x * 100:+.{digits}f} %" if signed else f"{x * 100:.{digits}f} %"


def band_text(band) -> str:
    """A band of fractions as percentages: (0.16, 0.2) -> '16-20 %'."""
    return f"{band[0] * 100:.0f}-{band[1] * 100:.0f} %"


def num(x, digits=3) -> str:
    """A number with ``digits`` significant digits, thousands separated; '-' for None/NaN."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–" if x is None else ("∞" if x == math.inf else "n/a")
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return f"{x:,d}"
    ax = abs(x)
    if ax != 0 and (ax < 1e-3 or ax >= 1e7):
        return f"{x:.{digits}g}"
    if ax >= 10 ** digits:
        return f"{x:,.0f}"
    return f"{x:.{digits}g}"


def _png(fig) -> bytes:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


class _Figures:
    """Numbers the figures in order; :meth:`render` turns them into PNG bytes once the report is assembled.

    Rendering last gives the progress its true total from the start (a total guessed before the
    sections are built grew while they were: 10/10, then 11/11).
    """

    def __init__(self, progress=None):
        self.progress = progress
        self.pending: list[tuple[Figure, object]] = []

    def __call__(self, name, fig, caption, alt) -> Figure:
        f = Figure(name=name, png=b"", caption=caption, alt=alt, number=len(self.pending) + 1)
        self.pending.append((f, fig))
        return f

    def render(self) -> None:
        """PNG bytes of every figure, in order, with the progress (done, total)."""
        total = len(self.pending)
        for done, (f, fig) in enumerate(self.pending, 1):
            f.png = _png(fig)
            if self.progress:
                self.progress(done, total)
        self.pending = []


# ---------------------------------------------------------------------------------------------- sections

#: Beginnings of the fleet fit's warnings that say the readings leave k_a open.
K_A_NOT_FIXED = (K_A_UNCONSTRAINED, NOT_SEPARATED)


def design_roles(run: Run) -> dict:
    """``{design name: "baseline" | "improved"}`` of the run's comparison."""
    c = run.wear_summary.get("comparison", {})
    return {c.get("baseline", "baseline"): "baseline", c.get("improved", "two-way"): "improved"}


#: What the regime verdicts say, in words.
REGIME_WORDS = {"stick": "standing tyres stick", "slide": "baseline's standing tyres slide",
                "undecided": "undecided: depends on the yard", "unknown": "unknown"}


def regime_row(verdict: dict, regimes: dict, roles) -> tuple[str, str, str]:
    """The headline's row of the friction regime: the verdict, what it rests on, G in each regime."""
    def within(key):
        r = regimes.get(key) or {}
        return (f"{pct(r['median'])} ({pct(r['p05'])} to {pct(r['p95'])}, n = {r['n']})" if r.get("n")
                else "no samples")
    p = (regimes.get("p_slide") or {}).get("improved")
    other = f"; the {roles[1]}'s slide in {pct(p, False, 0)} of the samples" if p is not None else ""
    return ("Friction regime of the standing tyres", REGIME_WORDS.get(verdict.get("supported"), "unknown"),
            f"from {verdict.get('basis')}; G where the {roles[0]}'s standing tyres stick {within('stick')}, where "
            f"they slide {within('slide')}{other}. {verdict.get('decides', '').capitalize()}.")


def param_words(key: str) -> str:
    """A parameter's key in words for prose: ``mixer.omega`` -> ``the auger speed ω (mixer.omega)``-like text.

    The parameter's own description (:meth:`feedmix.params.ParamSet.spec`) with the key in brackets; the key
    alone where it names no parameter (a phase duration).
    """
    from ..params import MixerParams
    from ..wear import WearParams

    table, _, name = str(key).partition(".")
    cls = {"mixer": MixerParams, "wear": WearParams}.get(table)
    if cls is None or name not in cls.names() or not cls.spec(name).get("description"):
        return str(key)
    return f"{cls.spec(name)['description'].split(';')[0]} ({key})"


#: What the verdict's word says, after "The paper's claim (G >= x): <word>" (feedmix.verdict).
_VERDICT_SAYS = {
    "above": "the whole 5-95 % interval lies at or above it",
    "below": "the whole 5-95 % interval lies below it",
    "undecided": "the interval runs from under half the claim to over twice it: this evidence cannot tell",
    "overlaps": "the interval holds it: the claim is possible, and P says how likely",
}


def regime_text(verdict: dict) -> str:
    """The friction regime the answer rests on, for the answer's "rests on" text ('' when the run does not say).

    ``verdict`` is the run's :func:`feedmix.study.regime_verdict` (:attr:`Run.regime`): the regime the
    evidence supports, what it rests on and what would decide it.
    """
    if not verdict or not verdict.get("supported"):
        return ""
    word = REGIME_WORDS.get(verdict["supported"], "unknown")
    return f"friction regime: {word} ({verdict.get('basis')}; {verdict.get('decides')})"


def best_evidence(run: Run) -> tuple[str, object, str]:
    """The best rung of evidence the run has: (label, gain samples [-], what it rests on).

    Tread readings over measured duty cycles over the model alone (:func:`feedmix.report.fleet.ladder`).
    """
    g = run.gain_summary
    fs = run.fleet_summary
    if fs and "tread" in fs["rungs"] and run.fleet_posterior is not None and len(run.fleet_posterior):
        fit = fs.get("fit") or {}
        return ("measured duty cycles and tread readings", run.fleet_posterior["gain"],
                f"{fs['machines']} machines' fused logs and {fit.get('readings', 0)} tread readings of "
                f"{fit.get('tyres', 0)} tyres (the fleet's fit of the wear law)"
                + ("" if fit.get("separated") else "; the readings do NOT separate k_a from the background wear, "
                   "so the interval is mostly the study bands'")
                + ("; the readings hardly constrain the abradability k_a (the fit's warning below): the answer "
                   "rests on the measured slip energies more than on the readings"
                   if fit.get("separated") and any(str(w).startswith(K_A_NOT_FIXED) for w in fs.get("warnings") or [])
                   else ""))
    if fs and run.fleet_prior is not None and len(run.fleet_prior):
        return ("measured duty cycles", run.fleet_prior["gain"],
                f"{fs['machines']} machines' fused logs; the wear law from the study bands (no tread readings)")
    return ("model only", run.gain["gain"],
            f"the model alone: no field measurement; every uncertain parameter over its study band, n = {g['n']}")


def answer_block(run: Run) -> Answer:
    """The one answer at the top of the report (the best evidence's G, its verdict on the claim, its basis)."""
    from ..verdict import claim_verdict

    claim = tuple(run.wear_summary["comparison"]["claim"])
    label, samples, basis = best_evidence(run)
    v = claim_verdict(samples, claim)
    regime = regime_text(run.regime)
    synthetic = (" **Synthetic fleet twin, not measured data.**"
                 if run.fleet_summary and run.fleet_summary.get("example") and label != "model only" else "")
    return Answer(
        label=f"Durability gain G of the two-way design, on the best evidence this run has ({label})",
        value=f"G = {pct(v.median)}", interval=f"(5-95 % interval {pct(v.p05)} to {pct(v.p95)})",
        verdict=f"The paper's claim, G ≥ {pct(claim[0], False, 0)}: **{v.word}**, P(G ≥ {pct(claim[0], False, 0)}) = "
                f"{pct(v.p_at_least, False, 0)}; {_VERDICT_SAYS[v.word]}.",
        word=v.word,
        basis=f"Rests on: {basis}" + (f"; {regime}" if regime else "") + "." + synthetic
              + " The other rungs of evidence are in the table below.")


def headline_section(run: Run, fig: _Figures) -> Section:
    ws = run.wear_summary
    c = ws["comparison"]
    g = run.gain_summary
    claim = tuple(c["claim"])
    k_claim = c["k_a_for_claim"]
    k_a = ws["params"]["wear"]["k_a"]
    cal = ws["calibration"]
    g_cal = ws["gain_calibrated"]
    inside = g["claim_inside_interval"]
    k16, k20 = (k_claim[f"{x:.2f}"] for x in claim)
    band = band_text(claim)
    rows = [
        ("Durability gain G of the two-way design (Monte Carlo)",
         f"median {pct(g['median'])}",
         f"5-95 % interval {pct(g['p05'])} to {pct(g['p95'])}, n = {g['n']} samples"
         + (f" ({g['n_failed']} without a result)" if g["n_failed"] else "")),
        ("The paper's claim", f"{pct(claim[0])} to {pct(claim[1])}",
         f"Abstract and Conclusions 3: the two-way auger makes the tyres last {band} longer"),
        ("Claim inside the model-only 5-95 % interval?", "yes" if inside else "no",
         f"{pct(g['fraction_in_claim'], False, 0)} of the model's Monte Carlo samples fall inside the paper's band"),
        ("Gain at the default parameters", pct(c["gain"]),
         f"mixer share of baseline wear s = {pct(c['share'], False)}, slip-work ratio r = {c['ratio']:.3f}"),
        ("Abradability k_a that gives the claim",
         f"{num(k16)} to {num(k20)} mm³/J",
         f"for G = {claim[0]:.0%} and {claim[1]:.0%}; the default k_a = {num(k_a)} mm³/J is assumed"),
    ]
    if cal:
        src = ws["calibration_source"] or {}
        example = " **The file is an example, not a measurement.**" if src.get("example") else ""
        rows.append(("Gain with the calibrated k_a", pct(g_cal) if g_cal is not None else "n/a",
                     f"k_a fitted to {cal['n']} tread-depth measurements"
                     + (f" ({src['file']})" if src.get("file") else "") + f": {num(cal['k_a'])} ± "
                     f"{num(cal['k_a_std'], 2)} mm³/J (1σ), with the background life held at "
                     f"{num(cal.get('L_bg_hours', ws['params']['wear']['L_bg']))} h (dk_a/dL_bg = {num(cal['dk_a_dL_bg'], 2)} mm³/J "
                     f"per h)" + (f", under the {cal['contact']} contact law" if cal.get("contact") else "") + "."
                     + (" By contact law: " + ", ".join(f"{law} {num(k)}" for law, k in cal["k_a_by_law"].items())
                        + " mm³/J." if len(cal.get("k_a_by_law") or {}) > 1 else "")
                     + "".join(f" Warning: {w}." for w in cal.get("warnings") or []) + example))
    else:
        fleet_fit = bool(run.fleet_summary and "tread" in run.fleet_summary["rungs"])
        rows.append(("Gain with a k_a calibrated on one design's tread CSV",
                     "see the tread-readings rung" if fleet_fit else "not calibrated",
                     "the fleet's tread readings calibrate the wear law (the rung '+ tread readings' above); "
                     "no single-design tread CSV is named" if fleet_fit
                     else "the run's definition names no tread-depth CSV"))
    if run.regime:
        rows.insert(1, regime_row(run.regime, g["regimes"], roles=list(design_roles(run))))
    if run.fleet_summary:  # the evidence ladder first (its first rung is the Monte Carlo's row)
        rows = fleet_report.ladder_rows(g, run.fleet_summary) + rows[1:]
    top = g["largest_swing"]
    s_needed = c["share_for_claim"]
    blocks = [
        answer_block(run),
        Headline(rows),
        Para(f"**Reading.** The two-way auger's net unbalance radius is {c['radius_ratio']:.2f} of the baseline's, "
             f"so the slip work per day falls to r = {c['ratio']:.2f} of the baseline's. How much longer the tyres "
             f"last depends on the share s of the baseline's wear that the mixer's slip causes at all, "
             f"G = 1 / (1 - s (1 - r)) - 1: the paper's {band} needs s = {pct(s_needed[0], False, 0)} to "
             f"{pct(s_needed[1], False, 0)}; the defaults give s = {pct(c['share'], False)}. The share is set by "
             f"the abradability k_a against the background wear (rolling, turning, road crown), neither of which "
             f"the paper measures; the Monte Carlo samples both over their plausible bands, and the tornado chart "
             f"shows which parameter moves G most: {param_words(top['parameter'])} ({pct(top['gain_low'])} to "
             f"{pct(top['gain_high'])} over its band)."),
    ]
    if run.fleet_summary:
        top = fleet_report.ladder(g, run.fleet_summary)[-1]
        said = list(run.fleet_summary.get("warnings") or [])
        k_free = any(w.startswith(K_A_NOT_FIXED) for w in said)
        blocks.append(Para(f"**Field evidence.** With {top[0][2:]} of {run.fleet_summary['machines']} machines the "
                           f"fleet's gain is {pct(top[1]['median'])} ({pct(top[1]['p05'])} to {pct(top[1]['p95'])}), "
                           f"against {pct(g['median'])} ({pct(g['p05'])} to {pct(g['p95'])}) from the model and "
                           "assumptions alone: "
                           + ("the measured slip energies set this answer, not the readings: they do not fix the "
                              "abradability k_a (below)" if k_free else
                              "the measurements, not the assumed abradability, set this answer")
                           + " (section 'Field evidence: the fleet').", "note"))
        if said:  # the fit's own doubts, next to its number
            blocks.append(Para("**The fleet fit warns:** " + " ".join(f"{w}." if not w.endswith(".") else w
                                                                       for w in said), "warning"))
    if inside:
        blocks.append(Para("The paper's band lies inside the model-only 5-95 % interval: the claim is consistent with "
                           "the model, but so are gains several times smaller or larger. The model does not confirm "
                           f"the {band} figure; it shows what it rests on.", "note"))
    else:
        blocks.append(Para("The paper's band does not lie inside the 5-95 % interval of the model-only Monte Carlo.",
                           "note"))
    failed = int(g["n_failed"])
    if failed:
        reasons = "; ".join(f"{n} × {r}" for r, n in sorted(g["failures"].items(), key=lambda x: -x[1])[:3])
        blocks.append(Para(f"{failed} of the {g['n']} Monte Carlo samples have no result and are left out of the "
                           f"interval, so the percentiles describe only the samples that have one ({reasons}). "
                           "Their parameters are in datasets/gain, column 'failure'.", "warning"))
    roles = list(design_roles(run))
    blocks.append(Para(f"Study settings: model {c['model']}, contact law {c['contact']}, day method "
                       f"{c['method']}, {num(c['operating_hours_per_day'])} operating hours per day; "
                       f"designs {roles[0]} against {roles[1]}."))
    return Section("headline", f"Headline: durability gain against the paper's {band}", blocks)


def _param_rows(rows: list[dict]) -> list[list[str]]:
    out = []
    for d in rows:
        band = d["band"]
        out.append([d["name"], num(d["value"], 4) + (" (set)" if d["value"] != d["default"] else ""),
                    fg.unit_text(d["unit"]), d["description"], d["source"], "assumed" if d["assumed"] else "",
                    f"{num(band[0])} to {num(band[1])}" if band else ""])
    return out


def assumptions_section(run: Run) -> Section:
    ws = run.wear_summary
    cols = ["parameter", "value", "unit", "meaning", "source", "assumed", "study band"]
    blocks = [
        Para("Every number behind the gain, with its source. Values marked 'assumed' are not in the paper or a "
             "cited measurement; 'study band' is the range the Monte Carlo and the sensitivity study vary "
             "the parameter over (the definition's [bands]; empty: held fixed). '(set)' marks a value the run's "
             "definition changed from the default."),
        Table(cols, _param_rows(ws["assumptions"]["mixer"]), "Mixer (the paper's model)", {1, 6}, small=True),
        Table(cols, _param_rows(ws["assumptions"]["wear"]), "Tyre and wear law", {1, 6}, small=True),
    ]
    dc = ws["duty_cycle"]
    rows = [[p["name"], num(p["duration"]), num(p["repeats"]), num(p["omega"]),
             f"{num(p['mass_start'])} → {num(p['mass_end'])}", num(p["V"]), num(p["f"]), p["source"]]
            for p in dc["phases"]]
    blocks.append(Table(["phase", "duration [s]", "per day", "auger ω [rad/s]", "mixture mass [kg]",
                         "speed V [m/s]", "friction f", "source"], rows,
                        f"Duty cycle: {dc['name']}", {1, 2, 3, 5, 6}, small=True))
    spread = run.wear_summary["comparison"]["duration_spread"]
    blocks.append(Para(f"{num(dc['operating_hours_per_day'])} operating hours per day, "
                       f"{num(dc['operating_days_per_year'])} operating days per year. Source: "
                       f"{dc['source'] or 'not given'}. Phase durations vary by ±{spread:.0%} (assumed) in the "
                       "uncertainty study."))
    return Section("assumptions", "Assumptions", blocks)


EQUATION_NOTES = [
    "**Eq. (6) drops the friction's sign and sine.** As printed, -(m1 + m2/2) g f is a constant 18.5 kN push "
    "on each wheel that would park the unit about 3 m off-centre, contradicting Fig. 3 (0.18-0.19 m oscillation "
    "about zero). feedmix uses the friction of eq. (5) instead.",
    "**Eq. (5)'s F_k sin(x') is read literally, as the sine of the wheel's lateral velocity** (the 'sine law', "
    "sin(v / 1 m/s)). It reproduces the baseline figures fairly well; for small velocities it is a viscous "
    "damper of F_k [N s/m], close to a rolling tyre's C_alpha / V at 5 km/h.",
    "**Eq. (7)'s term C2 d sin(omega t) is taken as a misprint for C2 d sin(phi).** As printed it is a 248 kN "
    "forcing, ten times the unbalance, that gives displacements of about 12 m against Fig. 6's 0.04 m; the "
    "lateral offset of a centre of mass at height d on a body tilted by phi is d sin(phi).",
    "**The two-way numbers are not reproduced.** The paper gives the improved design only as R = 0.3 m instead "
    "of 0.6 m. The model is nearly linear, so halving R roughly halves every response, while the paper's Fig. 6 "
    "and 7 values are 2-3 times smaller still (e.g. phi 0.034 rad quoted, about 0.09 rad simulated). No parameter "
    "was tuned to close this gap; the table shows it as it is.",
]


def reproduction_section(run: Run) -> Section:
    t = run.reproduction
    rs = run.simulate_summary["reproduction"]
    rows = [[r["figure"], r["design"], r["quantity"], r["statistic"], fg.unit_text(r["unit"]), num(float(r["paper"])),
             num(float(r["feedmix"])), pct(float(r["deviation"]), True, 0)] for _, r in t.iterrows()]
    blocks = [
        Para("Peak values read off the paper's time-series figures against the same statistic of feedmix's "
             f"simulation from rest ({num(rs['window_seconds'])} s window; 'range' = peak-to-peak, 'peak' = "
             "largest absolute value)."),
        Table(["figure", "design", "quantity", "statistic", "unit", "paper", "feedmix", "deviation"], rows,
              "Paper reproduction", {5, 6, 7}, small=True),
        Para(f"Baseline (Fig. 3, 4): deviations from {pct(rs['baseline_deviation_min'], True, 0)} to "
             f"{pct(rs['baseline_deviation_max'], True, 0)}. Two-way (Fig. 6, 7): feedmix gives "
             f"{num(rs['improved_ratio_min'], 2)} to {num(rs['improved_ratio_max'], 2)} times the paper's values."
             if rs["baseline_deviation_min"] is not None else "No baseline rows."),
        Para("**The paper's equations and how feedmix reads them** (the reasoning in full: docs/model.md, "
             "section 4)"),
        Bullets(EQUATION_NOTES),
    ]
    return Section("reproduction", "Reproduction of the paper", blocks)


def timeseries_section(run: Run, fig: _Figures) -> Section:
    roles = design_roles(run)
    frames = {(d, r): run.timeseries[(d, "paper")] for d, r in roles.items() if (d, "paper") in run.timeseries}
    blocks = []
    if not frames:
        blocks.append(Para("The run has no 'paper' time series (datasets/timeseries/design=*/phase=paper).", "warning"))
        return Section("timeseries", "Time series like the paper's Fig. 3, 4, 6 and 7", blocks)
    win = run.windows
    paper_rows = win[win["phase"] == "paper"] if win is not None else None
    asym = float(paper_rows["max_wheel_asymmetry"].max()) if paper_rows is not None and len(paper_rows) else None
    settings = run.simulate_summary["series"]
    names = " and ".join(d for d, _ in frames)
    blocks.append(fig("fig3_fig6_lateral", fg.lateral_timeseries(frames),
                      f"Lateral displacement, velocity and acceleration of the wheels and the hopper's centre of mass, "
                      f"{names} overlaid, from rest (like the paper's Fig. 3 and Fig. 6). The wheels move alike "
                      f"(largest |x1 - x3| = {num(asym, 2)} m), so only x1 is drawn.",
                      "Lateral displacement, velocity and acceleration against time for both designs"))
    blocks.append(fig("fig4_fig7_angular", fg.angular_timeseries(frames),
                      f"Angular deflection, angular velocity and angular acceleration of the hopper, {names} "
                      "overlaid, from rest (like the paper's Fig. 4 and Fig. 7). Left: the whole run as each "
                      "design's envelope (the band between the running minimum and maximum; the two-way band "
                      f"dotted, on top); right: the first {num(fg.ANGULAR_WINDOW)} s as curves (the dotted box on "
                      "the left). In the paper's model the angle is undamped, so its free oscillation at "
                      f"sqrt(C_K/I2) = {num(settings['angular_frequency'])} rad/s never dies out.",
                      "Angle, angular velocity and angular acceleration against time for both designs"))
    if win is not None:
        rows = [[r["phase"], r["design"], num(r["mass"]), num(r["peak_x2"]), num(r["peak_phi"]), num(r["peak_a2"]),
                 num(r["window_slip_power"]), num(r["phase_slip_power"])]
                for _, r in win[win["phase"] != "paper"].iterrows()]
        if rows:
            blocks.append(Table(["phase", "design", "mixture mass [kg]", "peak |x2| [m]", "peak |φ| [rad]",
                                 "peak |a2| [m/s²]", "slip power in the window [W]", "phase mean slip power [W]"],
                                rows, f"Duty-cycle phases: {num(settings['window_seconds'])} s windows at "
                                f"{num(settings['window_rate'])} Hz on their steady state at {settings['window_mass']}"
                                "; the phase mean covers the whole ramp (per wheel)", {2, 3, 4, 5, 6, 7}, small=True))
    return Section("timeseries", "Time series like the paper's Fig. 3, 4, 6 and 7", blocks)


def wear_section(run: Run, fig: _Figures) -> Section:
    roles = design_roles(run)
    c = run.wear_summary["comparison"]
    wear_p = run.wear_summary["params"]["wear"]
    blocks = [fig("slip_energy", fg.slip_energy_bars(run.wear, roles),
                  "Slip energy per tyre and day, stacked by duty-cycle phase (totals in MJ on top). The return "
                  "trip has the auger off and adds nothing.", "Stacked bars of slip energy per day by phase")]
    t = run.tyres
    rows = [[r["design"], str(int(r["tyre"])), num(r["slip_energy_day"] / 1e6), num(r["mean_slip_power"]),
             num(r["tread_loss_day"] * 1e3), num(r["life_hours"]), num(r["life_days"]), pct(r["mixer_share"], False),
             pct(r["gain"]) if roles.get(r["design"]) == "improved" else "–"] for _, r in t.iterrows()]
    blocks.append(Table(["design", "tyre", "slip energy [MJ/day]", "mean slip power [W]", "tread loss [mm/day]",
                         "life [operating h]", "life [calendar days]", "mixer share", "gain"], rows,
                        "Tyres", {2, 3, 4, 5, 6, 7, 8}, small=True))
    blocks.append(fig("tread_depth", fg.tread_depth(t, roles, wear_p["tread_depth"], wear_p["replacement_wear"],
                                                    c["operating_hours_per_day"]),
                      f"Tread depth of each design's first-worn tyre against operating hours, at the default "
                      f"parameters; the tyre is replaced at {wear_p['replacement_wear']:.0%} wear (dotted line). "
                      "Wear is linear in operating time: background wear plus the mixer's slip wear.",
                      "Tread depth against operating hours for both designs with the replacement line"))
    return Section("wear", "Slip energy and tyre life", blocks)


def gain_section(run: Run, fig: _Figures) -> Section:
    c = run.wear_summary["comparison"]
    g = run.gain_summary
    claim = tuple(c["claim"])
    blocks = [fig("gain_histogram", fg.gain_distribution(run.gain, g, c["gain"], run.wear_summary["gain_calibrated"],
                                                         claim),
                  f"Left: durability gain G over {g['n']} paired Monte Carlo samples (both designs see the same "
                  f"parameters), the paper's {band_text(claim)} shaded (cross-hatched), median solid, 5 % and 95 % "
                  f"dashed (a percentile beyond the axis is named in the legend), the defaults dash-dotted; the axis "
                  f"covers the region that matters, up to {fg.REGION:g} times the claim's high end (or the 99th "
                  "percentile, where the samples end sooner), and the samples beyond it are counted in one grey, "
                  "hatched bar set apart on the right (its label gives their number and the largest gain). Right: "
                  "each sample's G, all of them, against the mixer's share s of baseline wear, with the closed form "
                  "G = 1/(1 - s(1 - r)) - 1: the gain is a function of s, and s is what is uncertain.",
                  "Histogram of the durability gain with the paper's band, and gain against mixer share")]
    sens = run.sensitivity
    blocks.append(fig("tornado", fg.tornado(sens),
                      "One-at-a-time sensitivity of G: each parameter at the low (hatched //) and high (dotted) end "
                      "of its study band, the others at their defaults; largest swing on top.",
                      "Tornado chart of the sensitivity of the durability gain"))
    rows = [[r["parameter"], fg.unit_text(r["unit"]), num(r["default"]), f"{num(r['low'])} to {num(r['high'])}",
             pct(r["gain_low"]), pct(r["gain_high"]), pct(r["swing"], False)] for _, r in sens.iterrows()]
    blocks.append(Table(["parameter", "unit", "default", "band", "G at low end", "G at high end", "swing"], rows,
                        "Sensitivity", {2, 4, 5, 6}, small=True))
    return Section("gain", "Uncertainty and sensitivity of the gain", blocks)


def readable(v) -> str:
    """A value of a summary as a reader writes it: ``{'delimiter': 'comma', 'decimal': 'point'}`` ->
    ``delimiter comma, decimal point``; lists joined by commas; numbers by :func:`num`; None -> '–'."""
    if isinstance(v, dict):
        return ", ".join(f"{k} {readable(x)}" for k, x in v.items()) or "none"
    if isinstance(v, (list, tuple)):
        return ", ".join(readable(x) for x in v) or "none"
    if v is None or isinstance(v, (bool, np.bool_, int, np.integer)):
        return num(v)
    if isinstance(v, (float, np.floating)):
        return num(float(v), 4)
    return str(v)


def _ingest_blocks(stem: str, rep: dict) -> list:
    dropped = rep.get("rows_dropped") or {}
    gaps = rep.get("gaps") or {}
    rate = rep.get("rate_hz") or {}
    fmt = str(rep.get("format", "?")) + (" (detected)" if rep.get("format_detected") else "")
    rows = [["file", str(rep.get("file", stem))], ["format", fmt],
            ["variant", readable(rep["variant"]) if rep.get("variant") else "–"],
            ["rows read", num(rep.get("rows_read"))], ["rows used", num(rep.get("rows_used"))],
            ["rows dropped", ", ".join(f"{k}: {v}" for k, v in dropped.items()) or "none"],
            ["rows out of order", num(rep.get("rows_out_of_order"))],
            ["rate", f"{num(rate.get('input_median'))} Hz in, {num(rate.get('output'))} Hz out"],
            ["duration", f"{num(rep.get('duration_s'))} s"],
            ["gaps", f"{gaps.get('count', 0)} ({num(gaps.get('total_s', 0.0))} s in total); rule: {gaps.get('rule', '')}"],
            ["samples marked invalid", num(rep.get("samples_invalid"))],
            ["lateral axis", str((rep.get("axes") or {}).get("used", {}).get("lateral", "?"))]]
    if rep.get("clock"):
        rows.insert(3, ["clock", readable(rep["clock"])])
    out = [Table(["ingestion", ""], rows, f"Ingestion of {stem}", small=True)]
    listed = gaps.get("listed") or []
    if listed:
        out.append(Table(["gap after [s]", "before [s]", "length [s]", "source line"],
                         [[num(x.get("after_s")), num(x.get("before_s")), num(x.get("duration_s")), num(x.get("line"))]
                          for x in listed[:20]], f"Gaps (first {min(len(listed), 20)} of {gaps.get('count')})",
                         {0, 1, 2, 3}, small=True))
    if rep.get("notes"):
        out.append(Bullets([f"Ingestion note: {n}" for n in rep["notes"]]))
    return out


#: Keys of the fusion summary's ``calibration`` that :func:`_calibration_blocks` lays out itself.
_CALIBRATION_KEYS = ("params", "std", "start", "fitted_description", "log_likelihood", "success", "message",
                     "window_s")


def _calibration_blocks(cal: dict) -> list:
    """The likelihood calibration as one row per fitted parameter, and a line on how the fit went."""
    fitted, std, start = (cal.get(k) or {} for k in ("params", "std", "start"))
    desc = cal.get("fitted_description") or {}
    rows = []
    for name, value in fitted.items():
        text = str(desc.get(name, ""))
        meaning, _, unit = text.rpartition(" [") if text.endswith("]") else (text, "", "")
        rows.append([str(name), meaning, fg.unit_text(unit.rstrip("]")) if unit else "",
                     readable(start.get(name)), readable(value), readable(std.get(name))])
    blocks = [Table(["parameter", "meaning", "unit", "start value", "fitted", "1σ (curvature)"], rows,
                    "Calibration by maximum likelihood", {3, 4, 5}, small=True)]
    how = (f"The fit used the first {readable(cal.get('window_s'))} s of the log (log-likelihood "
           f"{readable(cal.get('log_likelihood'))}).")
    extra = [f"{k}: {readable(v)}" for k, v in cal.items() if k not in _CALIBRATION_KEYS]
    if extra:
        how += " " + "; ".join(extra) + "."
    if cal.get("success"):
        blocks.append(Para(how + " The parameters are identified: " + str(cal.get("message", "")).rstrip(".") + "."))
    else:
        blocks.append(Para(how + " **The parameters are not identified**: " + str(cal.get("message", "")).rstrip(".")
                           + ". Read the fitted values and their 1σ as the optimiser's end point, not as estimates.",
                           "warning"))
    return blocks


def _comparison(summary: dict | None) -> dict | None:
    """The fusion summary's model-vs-measurement data (its ``model_comparison`` key), if any."""
    return (summary or {}).get("model_comparison")


#: What NIS is, said where the report first uses it.
NIS_EXPLAINED = ("NIS (normalised innovation squared) is each measurement's surprise for the filter: the squared "
                 "difference between what it measured and what the filter predicted, divided by the variance the "
                 "filter expected. Where the filter's noise model fits the data it averages 1 per channel and 95 % "
                 "of its values lie inside their chi-square band")

#: Whiteness: with 95 % bounds about 95 % of the innovations' autocorrelation lags lie inside; of 20 lags,
#: 17 or more inside has a probability of 98 % for white innovations, so fewer than 85 % inside is a failed check.
WHITE_MIN_INSIDE = 0.85


def failed_checks(diag: dict) -> list[str]:
    """The fusion's consistency checks that its diagnostics fail, one sentence each (empty when all pass).

    Read from the same ``diagnostics`` the summary table shows: the mean NIS per channel outside its
    band, and innovations that are not white (too few autocorrelation lags inside their 95 % bound).
    """
    out = []
    band = diag.get("nis_mean_band")
    if diag.get("nis_mean_in_band") is False and band:
        out.append(f"the mean NIS per channel, {num(diag.get('nis_mean_per_dof'))}, lies outside its 95 % band "
                   f"{num(band[0])} to {num(band[1])}: the filter's assumed noise does not match this log's, so its "
                   "±σ are not exact")
    for ch, w in (diag.get("whiteness") or {}).items():
        inside = w.get("fraction_inside")
        if isinstance(inside, (int, float)) and inside < WHITE_MIN_INSIDE:
            out.append(f"the innovations of channel {ch} are not white: {inside:.0%} of their autocorrelation lags "
                       f"lie inside the ±{num(w.get('bound_95'), 2)} bound (about 95 % if white; largest "
                       f"{num(w.get('max_abs'), 2)}): the model leaves a pattern in the data unexplained")
    return out


def fieldlog_section(run: Run, fig: _Figures) -> list[Section]:
    if not run.logs:
        fs = run.fleet_summary
        text = ("This run fuses no single field log (the definition's sensors.logs is empty); "
                f"the fleet's {fs['machines']} machines' logs are fused in the fleet stage: see 'Field evidence: "
                "the fleet'." if fs else
                "This run has no field logs (the definition's sensors.logs is empty), so there is no measured data "
                "to set against the model.")
        return [Section("field", "Field logs", [Para(text)])]
    out = [Section("field", "Field logs", [Para(f"{len(run.logs)} field log(s) were ingested and fused with the model "
                                                "(Kalman filter and smoother); the estimates below carry their "
                                                f"uncertainty. {NIS_EXPLAINED}.")])]
    for lg in run.logs:
        sec = Section(f"log-{lg.stem}", f"Log {lg.stem}", [], level=3)
        s = lg.summary or {}
        for w in s.get("warnings", []):
            sec.blocks.append(Para(f"Fusion warning: {w}", "warning"))
        if s:
            e, sd = s.get("slip_energy_J", {}), s.get("slip_energy_std_J", {})
            ub = s.get("unbalance_force_N", {})
            diag = s.get("diagnostics", {})
            om = s.get("omega", {})
            rows = [["design", str(s.get("design", ""))],
                    ["samples", f"{num(s.get('n_samples'))} at {num(s.get('rate_hz'))} Hz "
                                f"({num(s.get('duration_s'))} s)"],
                    ["sensor height above the centre of mass", f"{num(s.get('sensor_height_m'))} m"],
                    ["auger speed", f"{num(om.get('value_rad_s'), 4)} rad/s (from {om.get('source', '?')})"],
                    ["slip energy, wheel 1", f"{num(e.get('wheel_1', float('nan')) / 1e3)} ± "
                                             f"{num(sd.get('wheel_1', float('nan')) / 1e3, 2)} kJ (1σ)"],
                    ["slip energy, wheel 3", f"{num(e.get('wheel_3', float('nan')) / 1e3)} ± "
                                             f"{num(sd.get('wheel_3', float('nan')) / 1e3, 2)} kJ (1σ)"],
                    ["unbalance force amplitude", f"{num(ub.get('mean', float('nan')) / 1e3)} ± "
                                                  f"{num(ub.get('std', float('nan')) / 1e3, 2)} kN; design nominal "
                                                  f"{num(ub.get('design_nominal', float('nan')) / 1e3)} kN"],
                    ["NIS inside its band", f"{diag.get('nis_fraction_in_band', float('nan')):.1%} (expected "
                                            f"{diag.get('nis_confidence', 0.95):.0%}); mean NIS per channel "
                                            f"{num(diag.get('nis_mean_per_dof'))} (expected 1)"],
                    ["filter diverged", "yes" if diag.get("diverged") else "no"]]
            rows.insert(4, ["model and contact law", f"{s.get('model', '?')} / {s.get('contact', '?')}"])
            patch = s.get("tyre_patch")
            if patch:
                rows.append(["tyre patch (held stuck in the filter)",
                             f"may slide {patch.get('sliding_fraction', float('nan')):.1%} of the standstill "
                             f"time; peak demand {num(patch.get('peak_demand_ratio'))} × µN"])
            unc = s.get("uncertainty") or {}
            fits = unc.get("consistent_with_declared_unbalance")
            if fits is not None:
                rows.append(["variants the declared unbalance fits",
                             ", ".join(f"{v['model']}/{v['contact']}" for v in fits) or "none"])
            failed = failed_checks(diag)
            if failed:
                rows.append(["consistency checks", f"{len(failed)} FAILED (the warning below the table)"])
            sec.blocks.append(Table(["fusion", ""], rows, "Fusion summary", small=True))
            if failed:  # beside the numbers they qualify, even where the fusion's own warnings are silent
                sec.blocks.append(Para("**The fusion's consistency checks fail:** " + "; ".join(failed) + ".",
                                       "warning"))
        cmp_ = _comparison(lg.summary)
        if cmp_ is None and s:
            sec.blocks.append(Para("The fusion summary holds no model-vs-measurement data (its 'model_comparison' "
                                   "key), so the spectra and the slip energy against the model are not shown.",
                                   "note"))
        if cmp_ is not None and cmp_.get("psd_measured") is None:
            sec.blocks.append(Para("The log has no stretch without gaps long enough for a spectrum (about 20 s), "
                                   "so the spectra are not shown.", "note"))
        if cmp_ is not None and cmp_.get("psd_measured") is not None:
            sec.blocks.append(fig(f"{lg.stem}_spectra", fg.spectra(cmp_, lg.stem),
                                  "Power spectral density of the lateral acceleration: the log against the model "
                                  "simulated at the fused auger speed and seen by the same sensor (gravity term "
                                  "g sin(φ) and the sensor height included). The y-axis starts a decade below the "
                                  "log's noise floor and the frequency axis ends where both spectra have sunk into "
                                  "it: the noise-free model keeps falling below the floor, which says nothing "
                                  "about the match.",
                                  "Measured and simulated acceleration spectra"))
        if lg.fusion is not None and not lg.fusion.empty:
            sec.blocks.append(fig(f"{lg.stem}_states", fg.fused_states(lg.fusion, log=lg.stem),
                                  "Smoothed states over 20 s from the middle of the log with their 95 % bands "
                                  "(±1.96σ of the smoother's posterior).", "Estimated states with uncertainty bands"))
            sec.blocks.append(fig(f"{lg.stem}_unbalance",
                                  fg.unbalance(lg.fusion, (s.get("unbalance_force_N") or {}).get("design_nominal"),
                                               lg.stem),
                                  "Estimated amplitude of the rotating unbalance force over the log, with its 95 % band "
                                  "and the design's nominal m ω² R. The axis spans the band over most of the log; where "
                                  "the band is wider (it can be at the log's ends, where the smoother has data on one "
                                  "side only), a note in the figure says how much of the log that is.",
                                  "Estimated unbalance force against time"))
        if cmp_ is not None:
            sec.blocks.append(fig(f"{lg.stem}_slip", fg.slip_measured_vs_model(cmp_, lg.stem),
                                  "Slip energy per wheel over the log: the estimate from the measurement minus the "
                                  "model's simulation of the same stretch, in per cent of the model's; error bars: "
                                  "the estimate's 95 % interval (the simulation carries none). Each point is "
                                  "labelled with both energies.",
                                  "Slip energy from the measurement against the model"))
        cal = s.get("calibration") if s else None
        if cal:
            sec.blocks.extend(_calibration_blocks(cal))
        elif s:
            sec.blocks.append(Para("No model calibration was run on this log (fusion.calibrate = false): the "
                                   "fusion used the configured parameters."))
        if lg.ingest:
            sec.blocks.extend(_ingest_blocks(lg.stem, lg.ingest))
        else:
            sec.blocks.append(Para("No ingestion report for this log.", "note"))
        out.append(sec)
    return out


def _short(v) -> str:
    if isinstance(v, str) and len(v) >= 32 and all(ch in "0123456789abcdef" for ch in v):
        return v[:16] + "…"
    if isinstance(v, (dict, list)):
        return json.dumps(v, default=str, sort_keys=True)[:120]
    return str(v)


def provenance_section(run: Run) -> Section:
    vers = []
    for p in PACKAGES:
        try:
            vers.append([p, metadata.version(p)])
        except metadata.PackageNotFoundError:
            vers.append([p, "not installed"])
    blocks = [Table(["package", "version when the report was built"], vers, "Versions", small=True)]
    stages = (run.lock or {}).get("stages", {}) if run.lock else {}
    if stages:
        order = {n: i for i, n in enumerate(run.stage_order)}
        rows, inputs = [], []
        total = 0.0
        for name in sorted(stages, key=lambda n: (order.get(n, len(order)), n)):
            rec = stages[name]
            dur = rec["seconds"]
            total += dur
            files, upstream = rec["files"], rec["upstream"]
            rows.append([name, str(rec["version"]), str(rec["finished"]), num(float(dur)),
                         num(len(files) + len(upstream)), num(len(rec["params"])), _short(rec["outputs_hash"])])
            inputs += [[name, f"file {k}", _short(v)] for k, v in files.items()]
            inputs += [[name, f"output of stage {k}", _short(v)] for k, v in upstream.items()]
        blocks.append(Table(["stage", "feedmix", "finished", "duration [s]", "inputs", "parameters",
                             "outputs hash"], rows,
                            f"Stages (feedmix.lock.json): {num(total)} s of stage run time in total",
                            {3, 4, 5}, small=True))
        if inputs:
            blocks.append(Table(["stage", "input", "SHA-256 (first 16 hex)"], inputs, "Input hashes", small=True))
        blocks.append(Para("Each stage's parameter values are recorded in feedmix.lock.json; they are the config "
                           "below with the overrides applied."))
    else:
        blocks.append(Para("The run folder has no feedmix.lock.json: stage hashes and run times are unknown.", "note"))
    if run.run_info:
        ov = run.run_info.get("overrides") or []
        blocks.append(Para(f"Run: config {run.run_info.get('config', '?')}; overrides "
                           f"{', '.join(ov) if ov else 'none'}; extra field logs "
                           f"{', '.join(map(str, run.run_info.get('sensors') or [])) or 'none'}."))
    if run.config_text:
        blocks.append(Pre(run.config_text, "Pipeline definition (config.toml)"))
    else:
        blocks.append(Para("The run folder has no config.toml.", "note"))
    return Section("provenance", "Provenance", blocks)


def assemble(run: Run, progress=None) -> Document:
    """The report of a run as a :class:`Document` (figures rendered to PNG)."""
    fig = _Figures(progress)
    c = run.wear_summary["comparison"]
    doc = Document(
        title="Tyre wear of the mobile feed mixer: single-thread against two-way auger",
        subtitle=f"feedmix {__version__} report of {run.name}, built "
                 f"{time.strftime('%Y-%m-%d %H:%M')}; designs {c.get('baseline')} and {c.get('improved')}.")
    doc.sections.append(headline_section(run, fig))
    doc.sections.append(assumptions_section(run))
    doc.sections.append(reproduction_section(run))
    doc.sections.append(timeseries_section(run, fig))
    doc.sections.append(wear_section(run, fig))
    doc.sections.append(gain_section(run, fig))
    from .contact import contact_section
    doc.sections.append(contact_section(run, fig))
    doc.sections.extend(fieldlog_section(run, fig))
    if run.fleet_summary:
        doc.sections.append(fleet_report.fleet_section(run.fleet_summary, run.fleet_machines, run.fleet_tyres,
                                                       run.fleet_posterior, run.fleet_gain_map, run.gain_summary,
                                                       fig))
    doc.sections.append(provenance_section(run))
    fig.render()
    return doc


def render_report(inputs: dict, run_files: dict, progress=None) -> dict:
    """The report's files as ``{path relative to the run folder: bytes}``.

    Parameters
    ----------
    inputs : dict
        The report stage's datasets and summaries by catalog name (:mod:`feedmix.pipeline.catalog`).
    run_files : dict
        ``name``, ``lock``, ``config_text`` and ``run_info`` of the run (:func:`feedmix.pipeline.runner.run_files`).
    progress : callable, optional
        Called with (figures done, figures total) as figures are rendered.
    """
    return _files(assemble(Run.from_inputs(inputs, run_files), progress))


def _files(doc: Document) -> dict:
    files = {f"figures/{f.name}.png": f.png for f in doc.figures()}
    files["report.md"] = md_render.render(doc).encode("utf-8")
    files["report.html"] = html_render.render(doc).encode("utf-8")
    return files
