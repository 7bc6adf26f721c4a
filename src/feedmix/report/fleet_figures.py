"""The report's fleet figures: the gain map over the wear law and the evidence ladder (pure plotting)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from . import style

if TYPE_CHECKING:  # the return annotations only
    from matplotlib.figure import Figure


def fleet_gain_map(gmap: pd.DataFrame, posterior: pd.DataFrame | None, summary: dict) -> "Figure":
    """The fleet's gain G over k_a x L_bg with the posterior samples and, when not separated, the measured line.

    Parameters
    ----------
    gmap : DataFrame
        ``k_a`` [mm^3 J^-1], ``L_bg`` [km or h], ``gain`` [-] on a grid (``datasets/fleet_gain_map``).
    posterior : DataFrame or None
        ``k_a``, ``c``, ``L_bg`` samples; drawn as k_a c (the map is at c = 1).
    summary : dict
        ``fleet_summary.json`` (bands, unit of L_bg, the fit's degenerate line).
    """
    ks = np.sort(gmap["k_a"].unique())
    ls = np.sort(gmap["L_bg"].unique())
    g = gmap.pivot(index="L_bg", columns="k_a", values="gain").loc[ls, ks].to_numpy() * 100
    unit = summary.get("L_bg_unit", "km")
    with style.context():
        fig, ax = style.figure(height=3.6)
        levels = [1, 2, 5, 10, 16, 20, 30, 50, 100, 200]
        cs = ax.contour(ks, ls, g, levels=[v for v in levels if np.nanmin(g) < v < np.nanmax(g)], colors="black",
                        linewidths=0.8)
        ax.clabel(cs, fmt=lambda v: f"{v:g} %", fontsize=7)
        ax.contourf(ks, ls, g, levels=[16, 20], colors=[style.LIGHT], alpha=0.6)
        if posterior is not None and len(posterior):
            ax.scatter(posterior["k_a"] * posterior["c"], posterior["L_bg"], s=2, color=style.DARK, alpha=0.25,
                       label="posterior samples (k_a c)", rasterized=True)
        fit = summary.get("fit") or {}
        if fit and not fit.get("separated"):
            ln = fit["degenerate_line"]
            ax.plot([ln["L_bg_low"]["k_a"], ln["L_bg_high"]["k_a"]], [ln["L_bg_low"]["L_bg"], ln["L_bg_high"]["L_bg"]],
                    color="black", linestyle="--", linewidth=1.5, label="what the readings measure (a line)")
        ax.set_xscale("log")
        ax.set_xlim(ks[0], ks[-1])
        ax.set_ylim(ls[0], ls[-1])
        ax.set_xlabel("abradability k_a [mm³ J⁻¹]")
        ax.set_ylabel(f"background life L_bg [{unit}]")
        ax.plot([], [], color=style.LIGHT, linewidth=6, label="the paper's 16-20 %")
        ax.legend(loc="upper right", fontsize=7)
        style.title(fig, "Fleet gain G over the wear law, with what the tread readings allow")
    return fig


def evidence_ladder(rungs: list[tuple[str, dict]]) -> "Figure":
    """Median and 5-95 % interval of G for each rung of evidence (``[(label, {median, p05, p95})]``)."""
    with style.context():
        fig, ax = style.figure(height=0.55 * len(rungs) + 1.2)
        y = np.arange(len(rungs))[::-1]
        for yi, (label, r) in zip(y, rungs):
            ax.plot([r["p05"] * 100, r["p95"] * 100], [yi, yi], color="black", linewidth=2)
            ax.plot([r["median"] * 100], [yi], "o", color=style.DARK)
        ax.axvspan(16, 20, color=style.LIGHT, alpha=0.6, label="the paper's 16-20 %")
        ax.set_yticks(y, [label for label, _ in rungs], fontsize=7)
        ax.set_xscale("symlog", linthresh=10)
        lo = min(0.0, min(r["p05"] for _, r in rungs) * 100)
        hi = max(30.0, max(r["p95"] for _, r in rungs) * 100)
        ax.set_xlim(lo - 1.0 if lo < 0 else 0.0, hi * 1.3)
        ax.set_xlabel("durability gain G [%] (median and 5-95 % interval)")
        ax.legend(loc="lower right", fontsize=7)
        style.title(fig, "What each kind of evidence buys")
    return fig
