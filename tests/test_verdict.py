"""The claim verdict: P(G >= claim) from the samples and one word, by the rules of feedmix.verdict."""

import numpy as np
import pytest

from feedmix.verdict import WORDS, claim_verdict

CLAIM = (0.16, 0.20)


@pytest.mark.parametrize("lo, hi, word", [
    (0.19, 0.24, "above"),       # the fleet's +21.5 % (19.0-24.4): the whole interval above 16 %
    (0.001, 0.10, "below"),
    (0.001, 1.10, "undecided"),  # the model's +0.1 % to +110 %: from under 8 % to over 40 %
    (0.10, 0.30, "overlaps"),
    (0.09, 0.45, "overlaps"),    # reaches past 40 % but not below 8 %: narrow enough at the low end
    (0.05, 0.45, "undecided"),   # below 8 % and beyond 40 %
])
def test_words(lo, hi, word):
    # 10001 evenly spaced samples: the 5 % and 95 % points lie 5 % of the range inside the ends
    g = np.linspace(lo - (hi - lo) / 18, hi + (hi - lo) / 18, 10001)
    v = claim_verdict(g, CLAIM)
    assert v.word == word and v.word in WORDS
    assert v.p05 == pytest.approx(lo, abs=1e-3) and v.p95 == pytest.approx(hi, abs=1e-3)


def test_probability_is_the_share_of_samples_at_or_above_the_claim_and_nan_is_left_out():
    g = np.array([0.10, 0.16, 0.20, 0.30, np.nan])
    v = claim_verdict(g, CLAIM)
    assert v.p_at_least == 0.75 and v.n == 4 and v.threshold == 0.16


def test_no_samples_is_undecided():
    v = claim_verdict([np.nan, np.nan], CLAIM)
    assert v.word == "undecided" and np.isnan(v.p_at_least) and v.n == 0
