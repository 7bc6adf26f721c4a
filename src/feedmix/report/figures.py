"""The report's figures: pure functions from tables to matplotlib Figures.

Each function takes DataFrames (SI units, the run folder's columns) and plain numbers,
draws inside :func:`feedmix.report.style.context`, and returns a
:class:`matplotlib.figure.Figure`; it writes nothing and does not modify its inputs.
Axes are labelled in the units a reader expects (mm of tread, MJ per day, %), converted
here at the edge.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from matplotlib.ticker import MaxNLocator

from . import style

if TYPE_CHECKING:  # the return annotations only
    from matplotlib.figure import Figure


_SUPERSCRIPTS = {"^-1": "⁻¹", "^-2": "⁻²", "^-3": "⁻³", "^2": "²", "^3": "³", "^-1/2": "⁻¹ᐟ²"}


def unit_text(unit: str) -> str:
    """A unit as a reader writes it: ``mm^3 J^-1`` -> ``mm³ J⁻¹``; ``1`` (dimensionless) -> ``-``."""
    if unit == "1":
        return "-"
    for k in sorted(_SUPERSCRIPTS, key=len, reverse=True):
        unit = unit.replace(k, _SUPERSCRIPTS[k])
    return unit  # the paper's claimed durability gain (Abstract, Conclusions 3)


def _design_label(name: str, role: str) -> str:
    return name if role == "baseline" or name == "two-way" else f"{name} (improved)"


def _overlay(ax, frames, column, scale=1.0):
    for (name, role), df in frames.items():
        ax.plot(df["t"], df[column] * scale, label=_design_label(name, role), **style.design_style(role))


def lateral_timeseries(frames: dict) -> "Figure":
    """Displacement, velocity and acceleration of the wheels and the hopper (like the paper's Fig. 3 and 6).

    Parameters
    ----------
    frames : dict
        ``{(design name, role): DataFrame}`` with ``t`` [s], ``x1, x2, x3`` [m],
        ``v1, v2, v3`` [m s^-1], ``a1, a2, a3`` [m s^-2]; role is ``baseline`` or ``improved``.
    """
    rows = (("x", "displacement [m]"), ("v", "velocity [m/s]"), ("a", "acceleration [m/s²]"))
    with style.context():
        fig, axes = style.figure(3, 2, height=6.4, sharex=True)
        for i, (q, label) in enumerate(rows):
            for j, (col, title) in enumerate(((f"{q}1", "wheels x1 (= x3)"), (f"{q}2", "hopper x2"))):
                ax = axes[i, j]
                _overlay(ax, frames, col)
                ax.set_ylabel(f"{col[0]}{col[1]} {label}" if q == "x" else f"{q}{col[1]} {label}")
                if i == 0:
                    ax.set_title(title)
        for ax in axes[-1]:
            ax.set_xlabel("time t [s]")
        style.title(fig, "Lateral response from rest: wheels and hopper")
        style.top_legend(fig, axes[0, 0])
    return fig


#: Length of the angular figure's close-up [s]: at the paper's 3.14 rad/s two auger turns, and
#: about a dozen cycles of the hopper's angular mode (19.4 rad/s) -- few enough to follow one.
ANGULAR_WINDOW = 4.0
#: The angular figure's envelope takes its min and max over 1/ENVELOPE_BINS of the run.
ENVELOPE_BINS = 40


def envelope(t: np.ndarray, y: np.ndarray, bins: int = ENVELOPE_BINS):
    """Running minimum and maximum of ``y`` over a centred window of ``len(y) / bins`` samples.

    A plotting reduction: the band a curve fills when it oscillates faster than the page
    can show.  Returns ``t``, the lower and the upper envelope.
    """
    k = max(1, len(y) // max(1, bins))
    r = pd.Series(np.asarray(y, dtype=float)).rolling(k, center=True, min_periods=1)
    return np.asarray(t, dtype=float), r.min().to_numpy(), r.max().to_numpy()


def angular_timeseries(frames: dict, window: float = ANGULAR_WINDOW) -> "Figure":
    """Angle, angular velocity and angular acceleration of the hopper (like the paper's Fig. 4 and 7).

    The angle oscillates about 60 times in the paper's 20 s: the left column shows the whole
    run as each design's envelope (min to max per stretch), the right one the first ``window``
    seconds from rest as curves (shaded on the left).

    Parameters
    ----------
    frames : dict
        ``{(design name, role): DataFrame}`` with ``t`` [s], ``phi`` [rad],
        ``dphi`` [rad s^-1], ``ddphi`` [rad s^-2].
    window : float
        Length of the close-up from the start [s].
    """
    rows = (("phi", "angle φ [rad]"), ("dphi", "ang. velocity φ' [rad/s]"),
            ("ddphi", "ang. acceleration φ'' [rad/s²]"))
    t0 = min(float(df["t"].iloc[0]) for df in frames.values())
    t1 = max(float(df["t"].iloc[-1]) for df in frames.values())
    w_end = min(t0 + window, t1)
    with style.context():
        fig, axes = style.figure(3, 2, height=6.4, sharex="col", sharey="row",
                                 gridspec_kw={"width_ratios": (1.0, 1.6)})
        for (env_ax, ax), (col, label) in zip(axes, rows):
            for (name, role), df in frames.items():
                st = style.DESIGN_STYLE[role]
                tm, lo, hi = envelope(df["t"].to_numpy(), df[col].to_numpy())
                # baseline opaque and dark, the (smaller) two-way light and dotted on top: both show in grey
                env_ax.fill_between(tm, lo, hi, facecolor=st["color"], edgecolor="black" if role == "improved"
                                    else st["color"], hatch=st["hatch"] if role == "improved" else None,
                                    linewidth=0.3, alpha=1.0 if role == "improved" else 0.85)
                sel = (df["t"] >= t0) & (df["t"] <= w_end)
                ax.plot(df["t"][sel], df[col][sel], label=_design_label(name, role), **style.design_style(role))
            env_ax.axvspan(t0, w_end, facecolor="none", edgecolor="black", linestyle=":", linewidth=0.9)
            env_ax.set_ylabel(label)
            ax.tick_params(labelleft=True)  # same scale as the envelope, and readable on its own
        axes[0, 0].set_title(f"whole run: envelope (min-max over {(t1 - t0) / ENVELOPE_BINS:.2g} s)", fontsize=8)
        axes[0, 1].set_title(f"first {w_end - t0:.3g} s (dotted box on the left)", fontsize=8)
        axes[0, 0].set_xlim(t0, t1)
        axes[0, 1].set_xlim(t0, w_end)
        for ax in axes[-1]:
            ax.set_xlabel("time t [s]")
        fig.align_ylabels(axes[:, 0])
        style.title(fig, "Hopper angle from rest: whole run and close-up")
        style.top_legend(fig, axes[0, 1])
    return fig


def slip_energy_bars(wear: pd.DataFrame, roles: dict) -> "Figure":
    """Slip energy per day, stacked by duty-cycle phase, one bar per design and tyre.

    Parameters
    ----------
    wear : DataFrame
        ``design, phase, tyre, slip_energy`` [J per day] (``datasets/wear``).
    roles : dict
        ``{design name: role}``, baseline first.
    """
    phases = list(dict.fromkeys(wear["phase"]))
    bars = [(d, t) for d in roles for t in sorted(wear.loc[wear["design"] == d, "tyre"].unique())]
    with style.context():
        fig, ax = style.figure(height=3.4)
        x = np.arange(len(bars))
        bottom = np.zeros(len(bars))
        for k, ph in enumerate(phases):
            vals = np.array([wear.loc[(wear["design"] == d) & (wear["tyre"] == t) & (wear["phase"] == ph),
                                      "slip_energy"].sum() for d, t in bars]) / 1e6
            ax.bar(x, vals, 0.62, bottom=bottom, label=ph, color=style.PHASE_COLOURS[k % len(style.PHASE_COLOURS)],
                   hatch=style.PHASE_HATCHES[k % len(style.PHASE_HATCHES)], edgecolor="black", linewidth=0.6)
            bottom += vals
        for xi, total in zip(x, bottom):
            ax.annotate(f"{total:.2f}", (xi, total), xytext=(0, 2), textcoords="offset points", ha="center",
                        va="bottom", fontsize=8)
        ax.set_xticks(x, [f"{d}\ntyre {t}" for d, t in bars])
        ax.set_ylabel("slip energy per day [MJ]")
        ax.set_ylim(0, bottom.max() * 1.15 if bottom.max() > 0 else 1)
        ax.legend(title="phase", loc="upper right", ncols=2)
        ax.grid(axis="x", visible=False)
        style.title(fig, "Slip energy per tyre and day, by duty-cycle phase")
    return fig


def tread_depth(tyres: pd.DataFrame, roles: dict, tread_depth_m: float, replacement_wear: float,
                operating_hours_per_day: float) -> "Figure":
    """Tread depth against operating hours for each design's first-worn tyre, with the replacement line.

    Parameters
    ----------
    tyres : DataFrame
        ``design, tyre, tread_loss_day`` [m per day], ``life_hours`` [h] (``datasets/tyres``).
    roles : dict
        ``{design name: role}``.
    tread_depth_m : float
        New tread depth [m].
    replacement_wear : float
        Fraction of the tread worn at replacement [-].
    operating_hours_per_day : float
        Operating hours per day [h], to turn the daily loss into a rate per hour.
    """
    limit = tread_depth_m * (1 - replacement_wear) * 1e3
    with style.context():
        fig, ax = style.figure(height=3.2)
        hmax = 0.0
        for name, role in roles.items():
            rows = tyres[tyres["design"] == name]
            row = rows.loc[rows["life_hours"].idxmin()]
            life = float(row["life_hours"])
            rate = float(row["tread_loss_day"]) / operating_hours_per_day * 1e3  # [mm/h]
            h = np.linspace(0.0, life, 50)
            depth = np.maximum(tread_depth_m * 1e3 - rate * h, 0.0)
            # the line, and one point at the end of its life (the number in its label)
            ax.plot(h, depth, label=f"{_design_label(name, role)}: {life:,.0f} h", **style.design_style(role))
            ax.plot([life], [limit], markersize=7, **style.design_points(role))
            hmax = max(hmax, life * 1.1)
        ax.axhline(limit, color="black", linestyle=":", linewidth=1.2,
                   label=f"replacement at {replacement_wear:.0%} wear ({limit:.1f} mm)")
        ax.set_xlim(0, hmax)
        ax.set_ylim(0, tread_depth_m * 1e3 * 1.05)
        ax.set_xlabel("operating hours [h]")
        ax.set_ylabel("tread depth [mm]")
        ax.legend(loc="upper right")
        style.title(fig, "Tread depth against operating hours, first-worn tyre (default parameters)")
    return fig


#: The gain histogram's axis reaches this many times the claim's high end (then one bar for the tail).
REGION = 2.5


def gain_distribution(samples: pd.DataFrame, summary: dict, gain_default: float,
                      gain_calibrated: float | None, band: tuple) -> "Figure":
    """Monte Carlo histogram of the durability gain G with the paper's band, and G against the mixer share s.

    Parameters
    ----------
    samples : DataFrame
        ``gain`` [-], ``share`` [-], ``ratio`` [-] per sample (``datasets/gain``).
    summary : dict
        :func:`feedmix.study.summarize` of the samples (median, p05, p95).
    gain_default, gain_calibrated : float
        G at the default parameters and with the calibrated abradability [-].
    band : (float, float)
        The claim checked, e.g. the paper's 16-20 % (``wear_summary.json``, comparison.claim) [-].
    """
    samples = samples[np.isfinite(samples["gain"])]  # failed samples (no steady state) carry NaN
    g = samples["gain"].to_numpy() * 100
    with style.context():
        fig, (ax, bx) = style.figure(1, 2, height=3.8, width=style.WIDTH)
        # the bins cover the region that matters: the claim's band up to REGION times its high end, the
        # median, and the points drawn (a long tail would squeeze the bulk and the band into a few bars);
        # they stop at the 99th percentile when the samples end sooner; the samples beyond get one separate,
        # labelled bar (a broken axis) and the percentiles beyond it are named in the legend
        marks = [gain_default, gain_calibrated if gain_calibrated is not None else np.nan, summary["median"]]
        top = np.percentile(g, 99) if len(g) > 20 else g.max()
        hi = max([min(top, band[1] * 100 * REGION), band[1] * 100 * 1.5]
                 + [m * 100 * 1.05 for m in marks if np.isfinite(m)])
        bins = np.linspace(min(0.0, g.min()), hi, 30)
        over = g > bins[-1]
        ax.axvspan(band[0] * 100, band[1] * 100, facecolor=style.BAND, edgecolor="black", hatch="xx",
                   alpha=0.6, linewidth=0.5, label=f"paper: +{band[0]:.0%}-{band[1]:.0%}")
        counts, _, _ = ax.hist(g[~over], bins=bins, color=style.DARK, edgecolor="white", linewidth=0.5,
                               alpha=0.9, label=f"Monte Carlo, n = {len(g)}")
        right = bins[-1]
        if over.any():
            width = bins[1] - bins[0]
            left = bins[-1] + 0.6 * width  # set apart from the bins by a gap: it is not one of them
            ax.bar(left, int(over.sum()), width, align="edge", facecolor=style.GREY, edgecolor="black",
                   hatch="////", linewidth=0.5,
                   label=f"{int(over.sum())} samples > {bins[-1]:.0f} % (largest {g.max():.0f} %)")
            ax.annotate(f"{int(over.sum())}\n> {bins[-1]:.0f} %", (left + width / 2, int(over.sum())),
                        xytext=(0, 2), textcoords="offset points", ha="center", va="bottom", fontsize=8)
            right = left + 1.4 * width
        # ticks only under the bins: the axis does not run on under the overflow bar
        ax.set_xticks([t for t in MaxNLocator(6).tick_values(bins[0], bins[-1]) if bins[0] <= t <= bins[-1]])
        # head room: the legend sits above the tallest bar, the lines run on below it
        ax.set_ylim(0, max(counts.max(), int(over.sum()), 1) * 1.9)
        ax.axvline(summary["median"] * 100, color="black", linestyle="-", linewidth=1.4,
                   label=f"median {summary['median']:+.1%}")
        beyond = [f"{q[1:].lstrip('0')} % at {summary[q]:+.0%}" for q in ("p05", "p95") if summary[q] * 100 > bins[-1]]
        for q in ("p05", "p95"):
            if summary[q] * 100 <= bins[-1]:
                ax.axvline(summary[q] * 100, color="black", linestyle="--", linewidth=1.0,
                           label="5 % and 95 %" if not beyond else f"{q[1:].lstrip('0')} %")
        if beyond:  # off the axis: said, not drawn
            ax.plot([], [], linestyle="none", label=", ".join(beyond) + " (beyond the axis)")
        ax.axvline(gain_default * 100, color=style.LIGHT, linestyle="-.", linewidth=1.6,
                   label=f"defaults {gain_default:+.1%}")
        if gain_calibrated is not None and np.isfinite(gain_calibrated):
            ax.axvline(gain_calibrated * 100, color=style.GREY, linestyle=":", linewidth=1.8,
                       label=f"calibrated k_a {gain_calibrated:+.1%}")
        ax.set_xlim(bins[0], right)
        ax.set_xlabel("durability gain G [%]")
        ax.set_ylabel("samples")
        # one column in the free upper right: two columns above the axes overlapped their long labels
        ax.legend(loc="upper right", ncols=1, fontsize=8, frameon=True, framealpha=0.95, edgecolor="none")
        # G against s: the closed form G = 1/(1 - s(1 - r)) - 1 at the median r
        r = float(np.median(samples["ratio"])) if "ratio" in samples else np.nan
        s = samples["share"].to_numpy() * 100 if "share" in samples else None
        if s is not None:
            bx.axhspan(band[0] * 100, band[1] * 100, facecolor=style.BAND, edgecolor="black", hatch="xx",
                       alpha=0.6, linewidth=0.5, label=f"paper: +{band[0]:.0%}-{band[1]:.0%}")
            bx.plot(s, g, linestyle="none", marker="o", markersize=3, color=style.DARK, alpha=0.6,
                    label="Monte Carlo samples")
            ss = np.linspace(0, max(s.max(), 30) / 100, 200)
            bx.plot(ss * 100, (1 / (1 - ss * (1 - r)) - 1) * 100, color="black", linestyle="--",
                    label=f"G(s) at r = {r:.3f}")
            bx.set_xlim(0, min(max(s.max() * 1.05, 30), 100))
            bx.set_ylim(min(0.0, g.min() * 1.05), max(g.max() * 1.05, band[1] * 100 * 1.5))  # every sample
            bx.set_xlabel("mixer share of baseline wear s [%]")
            bx.set_ylabel("durability gain G [%]")
            bx.legend(loc="lower left", bbox_to_anchor=(0, 1.02, 1, 0.3), mode="expand", ncols=2, fontsize=8)
        style.title(fig, "Durability gain of the two-way auger: Monte Carlo over the uncertain parameters")
    return fig


def tornado(sens: pd.DataFrame) -> "Figure":
    """One-at-a-time sensitivity of G: each parameter at its low and high end (``datasets/sensitivity``).

    Parameters
    ----------
    sens : DataFrame
        ``parameter, unit, low, high, gain_low, gain_high, gain_default`` [-], largest swing first.
    """
    df = sens.sort_values("swing", ascending=True)
    g0 = float(df["gain_default"].iloc[0]) * 100
    with style.context():
        fig, ax = style.figure(height=0.32 * len(df) + 1.3)
        y = np.arange(len(df))
        lo = df["gain_low"].to_numpy() * 100 - g0
        hi = df["gain_high"].to_numpy() * 100 - g0
        ax.barh(y, lo, left=g0, height=0.6, color=style.DARK, edgecolor="black", linewidth=0.5, hatch="//",
                label="parameter at its low end")
        ax.barh(y, hi, left=g0, height=0.6, color=style.LIGHT, edgecolor="black", linewidth=0.5, hatch="..",
                label="parameter at its high end")
        ax.axvline(g0, color="black", linewidth=1.0)
        labels = [f"{p} [{unit_text(u)}]\n{_num(a)} to {_num(b)}" if u else f"{p}\n{_num(a)} to {_num(b)}"
                  for p, u, a, b in zip(df["parameter"], df["unit"], df["low"], df["high"])]
        ax.set_yticks(y, labels, fontsize=7)
        ax.set_xlabel(f"durability gain G [%] (defaults: {g0:+.1f} %)")
        ax.grid(axis="y", visible=False)
        ax.legend(loc="lower right")
        style.title(fig, "Sensitivity of the durability gain, one parameter at a time")
    return fig


def _num(x: float) -> str:
    return f"{x:,.0f}" if abs(x) >= 1000 else f"{x:.3g}"


# ------------------------------------------------------------------------------------------- field logs

def _log_title(text: str, log: str | None) -> str:
    return f"{text}: log {log}" if log else text


def spectrum_limits(frequency, psd_measured, psd_simulated) -> tuple[tuple[float, float], tuple[float, float]]:
    """Axis limits of the spectrum figure: ``(f_min, f_max)`` [Hz] and ``(psd_min, psd_max)``.

    The measured spectrum bottoms out at the log's noise floor (taken as its lowest decile);
    the noise-free model keeps falling for decades below it, which says nothing about the
    comparison.  The y-axis starts a decade below that floor; the x-axis ends at 1.5 times
    the highest frequency where either spectrum stands out of the floor (the measured one by
    a factor 10, the model at all).  Plotting choices only: nothing here enters a result.
    """
    f = np.asarray(frequency, dtype=float)
    pm, ps = np.asarray(psd_measured, dtype=float), np.asarray(psd_simulated, dtype=float)
    ok = (f > 0) & np.isfinite(pm) & (pm > 0)
    if not ok.any():
        return (0.0, float(np.nanmax(f)) if f.size else 1.0), (1e-12, 1.0)
    f, pm, ps = f[ok], pm[ok], ps[ok]
    floor = float(np.percentile(pm, 10))
    above = (pm > 10 * floor) | (np.isfinite(ps) & (ps > floor))
    f_hi = float(f.max())
    if above.any():
        f_hi = min(f_hi, max(1.5 * float(f[above].max()), 5 * float(f[0])))
    band = f <= f_hi
    top = float(np.nanmax(np.concatenate([pm[band], ps[band][np.isfinite(ps[band])]])))
    return (0.0, f_hi), (floor / 10, top * 3)


def spectra(comparison: dict, log: str | None = None) -> "Figure":
    """Measured against simulated lateral-acceleration spectra (power spectral densities).

    The axes are limited to the measured noise floor and the band where the spectra rise
    above it (:func:`spectrum_limits`).

    Parameters
    ----------
    comparison : dict
        :func:`feedmix.fusion.compare_with_model`: ``frequency`` [Hz],
        ``psd_measured``, ``psd_simulated`` [(m s^-2)^2 Hz^-1].
    log : str, optional
        The log's name, for the title.
    """
    f = np.asarray(comparison["frequency"], dtype=float)
    ok = f > 0
    xlim, ylim = spectrum_limits(f, comparison["psd_measured"], comparison["psd_simulated"])
    with style.context():
        fig, ax = style.figure(height=3.0)
        ax.semilogy(f[ok], np.asarray(comparison["psd_measured"])[ok], label="measured (log)",
                    **style.design_style("baseline"))
        ax.semilogy(f[ok], np.asarray(comparison["psd_simulated"])[ok], label="simulated (model, noise-free)",
                    **style.design_style("improved"))
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("PSD [(m/s²)²/Hz]")
        ax.legend(loc="upper right")
        style.title(fig, _log_title("Lateral acceleration spectrum, measured against model", log))
    return fig


def fused_states(fusion: pd.DataFrame, window: float = 20.0, log: str | None = None) -> "Figure":
    """Smoothed states with their 95 % bands over a window of the log: x2, phi, v1.

    Parameters
    ----------
    fusion : DataFrame
        ``t`` [s], ``x2, phi, v1`` and their ``_std`` columns (``datasets/fusion``).
    window : float
        Length of the shown stretch [s], taken from the middle of the log.
    log : str, optional
        The log's name, for the title.
    """
    t = fusion["t"].to_numpy()
    mid = 0.5 * (t[0] + t[-1])
    sel = (t >= mid - window / 2) & (t <= mid + window / 2)
    rows = (("x2", "hopper x2 [m]"), ("phi", "angle φ [rad]"), ("v1", "wheel velocity v1 [m/s]"))
    with style.context():
        fig, axes = style.figure(3, 1, height=5.4, sharex=True)
        for ax, (col, label) in zip(axes, rows):
            m = fusion[col].to_numpy()[sel]
            s = fusion[col + "_std"].to_numpy()[sel]
            ax.fill_between(t[sel], m - 1.96 * s, m + 1.96 * s, facecolor=style.BAND, edgecolor=style.GREY,
                            hatch="////", linewidth=0.0, label="95 % band")
            ax.plot(t[sel], m, label="smoothed estimate", **style.design_style("baseline"))
            ax.set_ylabel(label)
            # the band is often thinner than the line: say how wide it is
            ax.set_title(f"95 % band: ± {1.96 * np.median(s):.2g} (median half-width)", loc="right", fontsize=7)
        axes[-1].set_xlabel("time in the log [s]")
        fig.align_ylabels(axes)
        style.title(fig, _log_title("Fused states with their 95 % bands", log))
        style.top_legend(fig, axes[0])
    return fig


def unbalance(fusion: pd.DataFrame, nominal: float | None = None, log: str | None = None) -> "Figure":
    """Estimated amplitude of the rotating unbalance force with its 95 % band, against the design's nominal.

    Parameters
    ----------
    fusion : DataFrame
        ``t`` [s], ``unbalance_force``, ``unbalance_force_std`` [N].
    nominal : float, optional
        The design's nominal m omega^2 R [N].
    log : str, optional
        The log's name, for the title.
    """
    t = fusion["t"].to_numpy()
    m = fusion["unbalance_force"].to_numpy() / 1e3
    s = fusion["unbalance_force_std"].to_numpy() / 1e3
    with style.context():
        fig, ax = style.figure(height=2.8)
        ax.fill_between(t, m - 1.96 * s, m + 1.96 * s, facecolor=style.BAND, edgecolor=style.GREY, hatch="////",
                        linewidth=0.0, label="95 % band")
        ax.plot(t, m, label="estimate", **style.design_style("baseline"))
        if nominal is not None:
            ax.axhline(nominal / 1e3, color="black", linestyle=":", linewidth=1.3,
                       label=f"design nominal m ω² R = {nominal / 1e3:.2f} kN")
        # the axis covers the band over most of the time (its 10th to 90th percentiles): at a log's ends,
        # where the smoother has data on one side only, the band can be a hundred times wider and would
        # flatten the rest; a note says where it leaves the axes
        lo, hi = np.nanpercentile(m - 1.96 * s, 10), np.nanpercentile(m + 1.96 * s, 90)
        if nominal is not None:
            lo, hi = min(lo, nominal / 1e3), max(hi, nominal / 1e3)
        pad = 0.1 * max(hi - lo, 0.01 * abs(hi))
        ax.set_ylim(lo - pad, hi + pad)
        outside = (m - 1.96 * s < lo - pad) | (m + 1.96 * s > hi + pad)
        if np.any(outside):
            ax.annotate(f"the band leaves the axes over {np.mean(outside):.0%} of the log "
                        f"(half-width up to {1.96 * np.nanmax(s):.2g} kN)", (0.5, 0.03), xycoords="axes fraction",
                        ha="center", va="bottom", fontsize=7,
                        bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.85, "pad": 1.5})
        ax.set_xlabel("time in the log [s]")
        ax.set_ylabel("unbalance force [kN]")
        style.title(fig, _log_title("Estimated unbalance force", log))
        style.top_legend(fig, ax, ncols=3)
    return fig


def slip_measured_vs_model(comparison: dict, log: str | None = None) -> "Figure":
    """Slip energy per wheel over the log: the measurement's (fused) minus the model's, with its 95 % interval.

    Bars of two nearly equal energies hide a 0.1 % agreement; the difference, in per cent of
    the model's value (in kJ where that is zero), shows it, and each point is labelled with
    both energies.  The interval is the fused estimate's (±1.96σ); the model's value has none.

    Parameters
    ----------
    comparison : dict
        ``slip_energy_fused``, ``slip_energy_fused_std``, ``slip_energy_simulated`` [J] per wheel (1, 3).
    log : str, optional
        The log's name, for the title.
    """
    fused = np.asarray(comparison["slip_energy_fused"], dtype=float) / 1e3
    sd = np.asarray(comparison["slip_energy_fused_std"], dtype=float) / 1e3
    sim = np.asarray(comparison["slip_energy_simulated"], dtype=float) / 1e3
    relative = bool(np.all(np.abs(sim) > 0))
    scale = 100 / sim if relative else np.ones_like(sim)
    diff, err = (fused - sim) * scale, 1.96 * sd * np.abs(scale)
    with style.context():
        fig, ax = style.figure(height=2.9)
        x = np.arange(len(fused))
        ax.axhline(0.0, color="black", linewidth=1.0, linestyle=":", label="measurement = model")
        ax.errorbar(x, diff, yerr=err, capsize=6, elinewidth=1.3, markersize=6,
                    label="measurement − model, 95 % interval", **style.design_points("baseline"))
        for xi, d, e, fu, s_, si in zip(x, diff, err, fused, sd, sim):
            ax.annotate(f"measured {fu:,.1f} ± {1.96 * s_:,.1f} kJ\nmodel {si:,.1f} kJ", (xi, d + e), xytext=(0, 4),
                        textcoords="offset points", ha="center", va="bottom", fontsize=7)
        reach = float(np.nanmax(np.abs(diff) + err)) if len(diff) else 1.0
        reach = reach if reach > 0 else 1.0
        ax.set_ylim(-1.9 * reach, 1.9 * reach)  # zero in the middle, room for the labels above
        ax.set_xlim(-0.6, len(x) - 0.4)
        ax.set_xticks(x, [f"wheel {w}" for w in (1, 3)[:len(x)]])
        ax.set_ylabel("measurement − model [% of model]" if relative else "measurement − model [kJ]")
        ax.grid(axis="x", visible=False)
        ax.legend(loc="lower center", ncols=1, fontsize=7)
        style.title(fig, _log_title("Slip energy over the log, measured against model", log))
    return fig


__all__ = ["angular_timeseries", "fused_states", "gain_distribution", "lateral_timeseries", "slip_energy_bars",
           "slip_measured_vs_model", "spectra", "tornado", "tread_depth", "unbalance"]


# ------------------------------------------------------------------------------------------- contact laws

def gain_map(table: pd.DataFrame, lines: pd.DataFrame, roles: dict, default_point: dict | None = None,
             default_gain: float | None = None, contact: str | None = None) -> "Figure":
    """The durability gain over friction coefficient and auger speed, with the breakaway lines drawn.

    Parameters
    ----------
    table : DataFrame
        ``f`` [-], ``omega`` [rad s^-1], ``gain`` [-] on a regular grid (``datasets/gain_map``).
    lines : DataFrame
        ``design, phase, omega`` [rad s^-1], ``f_breakaway`` [-] (``datasets/breakaway_lines``); per
        design the highest line over its standstill phases is drawn (where its tyres first break loose).
    roles : dict
        ``{design name: role}``, baseline first.
    default_point : dict, optional
        ``f`` [-] and ``omega`` [rad s^-1] of the study's defaults, marked on the map.
    default_gain : float, optional
        G at the defaults [-], written beside the mark.
    contact : str, optional
        The map's contact law, for the title.
    """
    import matplotlib.patheffects as pe

    grid = table.pivot_table(index="f", columns="omega", values="gain") * 100
    f, w = grid.index.to_numpy(dtype=float), grid.columns.to_numpy(dtype=float)
    with style.context():
        fig, ax = style.figure(height=4.0)
        mesh = ax.pcolormesh(w, f, grid.to_numpy(), shading="nearest", cmap="cividis")
        bar = fig.colorbar(mesh, ax=ax, pad=0.02)
        bar.set_label("durability gain G [%]")
        halo = [pe.Stroke(linewidth=3.6, foreground="white"), pe.Normal()]
        for name, role in roles.items():
            sub = lines[lines["design"] == name]
            if sub.empty:
                continue
            line = sub.groupby("omega")["f_breakaway"].max()
            ax.plot(line.index, line.to_numpy(), color="black", linestyle=style.DESIGN_STYLE[role]["linestyle"],
                    linewidth=1.8, path_effects=halo,
                    label=f"{_design_label(name, role)}: standing tyres slide below this line")
        if default_point and default_point.get("f") is not None:
            text = f"defaults, G = {default_gain:+.1%}" if default_gain is not None else "defaults"
            ax.plot([default_point["omega"]], [default_point["f"]], marker="X", markersize=9, color="white",
                    markeredgecolor="black", linestyle="none", label=text)
        ax.set_xlim(w.min() - 0.5 * (w[1] - w[0]), w.max() + 0.5 * (w[1] - w[0]))
        ax.set_ylim(f.min() - 0.5 * (f[1] - f[0]), f.max() + 0.5 * (f[1] - f[0]))
        ax.set_xlabel("auger speed ω [rad/s]")
        ax.set_ylabel("friction coefficient f [-]")
        ax.grid(visible=False)
        law = f" ({contact} law)" if contact else ""
        style.title(fig, f"Durability gain{law} over friction and auger speed, with the tyres' breakaway lines")
        style.top_legend(fig, ax, ncols=1)
    return fig


__all__ += ["gain_map"]
