"""The report's figures as a reader meets them: titled PNGs, no sample hidden, axes on what matters.

Checks on every figure of a real report (captured as the report renders them), and on the
figure functions with seeded synthetic inputs whose answers are known.
"""

from __future__ import annotations

import re

import matplotlib.colors as mcolors
import numpy as np
import pandas as pd
import pytest
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

from feedmix.pipeline.runner import read_run
from feedmix.report import build, figures, style


@pytest.fixture(scope="module")
def report_figures(run_folder, monkeypatch_module):
    """Every figure of the run's report, as the report renders it (before it is closed)."""
    seen = []
    original = build._png

    def capture(fig):
        seen.append({"title": fig._suptitle.get_text() if fig._suptitle else "",
                     "lines": [(ln.get_linestyle(), ln.get_marker(), len(ln.get_xdata()), ln.get_label())
                               for ax in fig.axes for ln in ax.get_lines()]})
        return original(fig)

    monkeypatch_module.setattr(build, "_png", capture)
    build.assemble(read_run(run_folder))
    return seen


@pytest.fixture(scope="module")
def monkeypatch_module():
    mp = pytest.MonkeyPatch()
    yield mp
    mp.undo()


@pytest.mark.slow
def test_every_png_has_a_title(report_figures):
    assert len(report_figures) == 11  # 6 study figures, the gain map, 4 for the field log
    titles = [f["title"] for f in report_figures]
    assert all(len(t) >= 15 for t in titles), titles  # a phrase, not a stray label
    assert len(set(titles)) == len(titles)  # each says which figure it is
    assert sum("field_log_synthetic" in t for t in titles) == 4  # the field-log figures name their log


@pytest.mark.slow
def test_no_markers_on_curves(report_figures):
    """A marker on a dense curve reads as a measured point: curves carry none, points carry no line."""
    for f in report_figures:
        for linestyle, marker, n, label in f["lines"]:
            if linestyle not in ("None", "none", "", " ") and n > 2:
                assert marker in ("None", "none", "", " ", None), (f["title"], label, marker)


def _gains(n=400, seed=3):
    rng = np.random.default_rng(seed)
    g = np.exp(rng.normal(np.log(0.1), 0.9, n))  # a long right tail, like the Monte Carlo's
    return pd.DataFrame({"gain": g, "share": g / (1 + g), "ratio": np.full(n, 0.25)})


def test_histogram_labels_its_overflow():
    samples = _gains()
    g = samples["gain"].to_numpy() * 100
    summary = {"median": float(np.median(samples["gain"])), "p05": float(np.percentile(samples["gain"], 5)),
               "p95": float(np.percentile(samples["gain"], 95))}
    fig = figures.gain_distribution(samples, summary, 0.118, None, (0.16, 0.20))
    ax = fig.axes[0]
    labels = ax.get_legend_handles_labels()[1]
    over = [lab for lab in labels if re.match(r"\d+ samples > \d+ %", lab)]
    assert len(over) == 1, labels
    n_over, edge = map(int, re.match(r"(\d+) samples > (\d+) %", over[0]).groups())
    # the label counts the samples past its edge (printed to 1 %, hence the half-per-cent either side)
    assert np.sum(g > edge + 0.5) <= n_over <= np.sum(g > edge - 0.5)
    assert n_over >= 1 and f"largest {g.max():.0f} %" in over[0]
    # every sample is in a bar: the bars' heights add up to n, none is dropped or silently clipped
    bars = [p for p in ax.patches if isinstance(p, Rectangle) and p.get_data_transform() == ax.transData
            and p.get_height() > 0]  # the paper's band (axvspan) spans the axes, not data
    assert sum(p.get_height() for p in bars) == pytest.approx(len(g))
    # the overflow bar stands apart: no ordinary bin reaches into it
    hatched = [p for p in bars if p.get_hatch()]
    assert len(hatched) == 1 and hatched[0].get_height() == n_over
    assert all(p.get_x() + p.get_width() < hatched[0].get_x() for p in bars if p is not hatched[0])
    # the scatter shows every sample: its y-axis reaches the largest gain
    assert fig.axes[1].get_ylim()[1] >= g.max()


def test_histogram_without_tail_has_no_overflow_bar():
    samples = pd.DataFrame({"gain": np.linspace(0.01, 0.25, 100), "share": np.linspace(0.01, 0.3, 100),
                            "ratio": np.full(100, 0.25)})
    fig = figures.gain_distribution(samples, {"median": 0.13, "p05": 0.02, "p95": 0.24}, 0.12, None, (0.16, 0.20))
    assert not any("samples >" in lab for lab in fig.axes[0].get_legend_handles_labels()[1])


def _spectrum(floor=1e-5, seed=1):
    """A measured PSD on a noise floor with a resonance at 3 Hz, and a noise-free model falling to 1e-16."""
    f = np.linspace(0, 50, 513)
    rng = np.random.default_rng(seed)
    peak = 1e3 * np.exp(-(((f - 3.0) / 0.2) ** 2))
    model = peak + 1e-16
    measured = peak + floor * rng.uniform(0.7, 1.3, f.size)
    return {"frequency": f, "psd_measured": measured, "psd_simulated": model}


def test_spectrum_axes_end_at_the_floor_and_the_band():
    floor = 1e-5
    cmp_ = _spectrum(floor)
    fig = figures.spectra(cmp_, "some_log")
    ax = fig.axes[0]
    lo, hi = ax.get_ylim()
    # the y-axis starts within a decade or two below the measured floor, not at the model's 1e-16
    assert floor / 100 <= lo <= floor
    assert hi >= 1e3  # the resonance stays on the axes
    f_lo, f_hi = ax.get_xlim()
    # the band: the resonance at 3 Hz is shown, the 45 Hz of flat noise beyond it are not
    assert 3.0 < f_hi < 25.0
    assert "some_log" in fig._suptitle.get_text()


def test_spectrum_limits_with_a_model_above_the_floor_everywhere():
    """When the model never sinks into the floor, the whole frequency range is the band."""
    cmp_ = _spectrum()
    cmp_["psd_simulated"] = np.full(cmp_["frequency"].size, 1.0)
    (f_lo, f_hi), _ = figures.spectrum_limits(**cmp_)
    assert f_hi == pytest.approx(50.0)


def test_slip_figure_shows_a_small_difference():
    """A 0.1 % agreement is invisible in bars from zero: the figure plots the difference, with its interval."""
    cmp_ = {"slip_energy_fused": [1.001e6, 0.999e6], "slip_energy_fused_std": [300.0, 300.0],
            "slip_energy_simulated": [1.0e6, 1.0e6]}
    fig = figures.slip_measured_vs_model(cmp_)
    ax = fig.axes[0]
    points = [ln for ln in ax.get_lines() if ln.get_marker() == style.DESIGN_STYLE["baseline"]["marker"]]
    assert len(points) == 1
    np.testing.assert_allclose(points[0].get_ydata(), [0.1, -0.1], rtol=1e-9)  # per cent of the model
    lo, hi = ax.get_ylim()
    assert lo < -0.1 and hi > 0.1 and hi - lo < 1.0  # a tenth of a per cent fills a real share of the axis
    assert "%" in ax.get_ylabel()


def test_angular_figure_shows_a_window_and_the_envelope():
    t = np.arange(0, 20, 0.01)
    df = pd.DataFrame({"t": t, "phi": 0.1 * np.sin(19.4 * t), "dphi": 1.94 * np.cos(19.4 * t),
                       "ddphi": -37.6 * np.sin(19.4 * t)})
    fig = figures.angular_timeseries({("baseline", "baseline"): df, ("two-way", "improved"): df * [1, .5, .5, .5]})
    envelope_axes, window_axes = fig.axes[0::2], fig.axes[1::2]
    assert envelope_axes[0].get_xlim() == pytest.approx((0.0, 19.99))
    assert window_axes[0].get_xlim() == pytest.approx((0.0, figures.ANGULAR_WINDOW))
    # the close-up holds a few cycles, not sixty
    cycles = figures.ANGULAR_WINDOW * 19.4 / (2 * np.pi)
    assert 3 <= cycles <= 20


def test_envelope_bounds_the_curve():
    rng = np.random.default_rng(7)
    t = np.arange(2000) * 0.01
    y = np.sin(19.4 * t) * (1 + 0.5 * np.sin(3.14 * t)) + 0.05 * rng.normal(size=t.size)
    tm, lo, hi = figures.envelope(t, y)
    assert np.all(lo <= y) and np.all(y <= hi)
    # and it is an envelope, not the curve: it spans most of the oscillation everywhere
    assert np.median(hi - lo) > 1.0


def _luminance(colour: str) -> float:
    r, g, b = mcolors.to_rgb(colour)
    return 0.2126 * r + 0.7152 * g + 0.0722 * b  # ITU-R BT.709 relative luminance of the sRGB values


def test_designs_stay_apart_in_greyscale():
    base, imp = style.DESIGN_STYLE["baseline"], style.DESIGN_STYLE["improved"]
    # a grey print keeps luminance: the two designs differ by more than a third of the scale
    assert abs(_luminance(base["color"]) - _luminance(imp["color"])) > 0.3
    assert base["linestyle"] != imp["linestyle"] and base["hatch"] != imp["hatch"]
    # a line style carries no marker; a point style carries no line
    assert style.design_style("improved")["marker"] == "none"
    assert style.design_points("improved")["linestyle"] == "none"
    # the phase ramp is monotone in luminance over its dark-to-light half, so stacked phases keep their order
    lum = [_luminance(c) for c in style.PHASE_COLOURS[:4]]
    assert lum == sorted(lum)


def test_figures_are_drawn_with_the_style_lines():
    """The line handed to a design is the style's: no figure overrides colour or dash of a design."""
    t = np.linspace(0, 4, 200)
    df = pd.DataFrame({"t": t, **{c: np.sin(t) for c in ("x1", "x2", "v1", "v2", "a1", "a2")}})
    fig = figures.lateral_timeseries({("baseline", "baseline"): df, ("two-way", "improved"): df})
    lines = [ln for ln in fig.axes[0].get_lines() if isinstance(ln, Line2D)]
    assert [ln.get_linestyle() for ln in lines] == ["-", "--"]
    assert [mcolors.to_hex(ln.get_color()) for ln in lines] == [style.DARK, style.LIGHT]


def test_unbalance_axis_follows_the_bulk_of_the_band():
    """A band a hundred times wider at the log's ends does not flatten the rest; the figure says it is cut."""
    t = np.linspace(0, 180, 1801)
    sd = np.where((t < 8) | (t > 172), 2000.0, 20.0)  # [N]
    fusion = pd.DataFrame({"t": t, "unbalance_force": np.full(t.size, 23_660.0), "unbalance_force_std": sd})
    fig = figures.unbalance(fusion, 23_663.0)
    lo, hi = fig.axes[0].get_ylim()
    assert hi - lo < 0.5  # [kN]: the middle's ± 0.04 kN band fills a real share of the axis
    notes = [t.get_text() for t in fig.axes[0].texts]
    assert any("leaves the axes" in n and "9%" in n for n in notes), notes  # 16 s of 180 s
    # a band of one width everywhere stays on the axes, without a note
    fig = figures.unbalance(fusion.assign(unbalance_force_std=20.0), 23_663.0)
    assert len(fig.axes[0].texts) == 0


def test_histogram_axis_shows_the_region_that_matters():
    """A tail to +400 % (the default's) squeezed 0-20 % into 8 % of the axis; now the claim's region has a third."""
    rng = np.random.default_rng(5)
    g = np.exp(rng.normal(np.log(0.04), 1.6, 1000))
    samples = pd.DataFrame({"gain": g, "share": g / (1 + g), "ratio": np.full(g.size, 0.2)})
    summary = {"median": float(np.median(g)), "p05": float(np.percentile(g, 5)), "p95": float(np.percentile(g, 95))}
    assert summary["p95"] > 0.5  # the 95 % point lies beyond 2.5 times the claim's high end
    fig = figures.gain_distribution(samples, summary, 0.019, None, (0.16, 0.20))
    ax = fig.axes[0]
    lo, hi = ax.get_xlim()
    assert (20 - lo) / (hi - lo) >= 1 / 3
    labels = ax.get_legend_handles_labels()[1]
    assert any(lab.startswith("95 % at ") and "beyond the axis" in lab for lab in labels), labels
