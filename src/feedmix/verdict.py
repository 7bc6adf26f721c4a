"""The claim verdict: how likely the gain reaches the paper's claim, and one word for it.

The evidence for G is a set of samples (the Monte Carlo of the model, or the fleet's samples of the
wear law); the verdict on a claim "G >= threshold" is the share of samples that reach it and a word:

``above``      the 5-95 % interval lies at or above the threshold (P >= 95 %)
``below``      the interval lies below it (P <= 5 %)
``undecided``  the interval reaches from under half the claim's low end to over twice its high
               end: the evidence spans a factor of more than five and says nothing either way
``overlaps``   otherwise: the interval holds the threshold and the evidence is narrow enough
               to weigh (P says how much)

Examples
--------
>>> import numpy as np
>>> v = claim_verdict(np.linspace(0.19, 0.24, 101), (0.16, 0.20))
>>> v.word, round(v.p_at_least, 2)
('above', 1.0)
>>> claim_verdict(np.linspace(0.001, 1.1, 101), (0.16, 0.20)).word
'undecided'
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Words of the verdict, in the order of the module docstring.
WORDS = ("above", "below", "undecided", "overlaps")


@dataclass(frozen=True)
class Verdict:
    """The claim verdict on a set of gain samples.

    Attributes
    ----------
    p_at_least : float
        Share of the samples with G >= the claim's low end [-] (NaN without samples).
    word : str
        One of :data:`WORDS` (module docstring); "undecided" without samples.
    median, p05, p95 : float
        The samples' median and 5-95 % interval [-].
    threshold : float
        The claim's low end [-].
    n : int
        Samples with a result.
    """

    p_at_least: float
    word: str
    median: float
    p05: float
    p95: float
    threshold: float
    n: int


def claim_verdict(gains, claim) -> Verdict:
    """The verdict on ``G >= claim[0]`` from gain samples [-] (NaN samples, those without a result, left out)."""
    g = np.asarray(gains, dtype=float)
    g = g[np.isfinite(g)]
    lo_claim, hi_claim = float(claim[0]), float(claim[1])
    if g.size == 0:
        nan = float("nan")
        return Verdict(nan, "undecided", nan, nan, nan, lo_claim, 0)
    p05, med, p95 = (float(x) for x in np.percentile(g, [5, 50, 95]))
    p = float(np.mean(g >= lo_claim))
    if p05 >= lo_claim:
        word = "above"
    elif p95 < lo_claim:
        word = "below"
    elif p05 < lo_claim / 2 and p95 > 2 * hi_claim:
        word = "undecided"
    else:
        word = "overlaps"
    return Verdict(p, word, med, p05, p95, lo_claim, int(g.size))
