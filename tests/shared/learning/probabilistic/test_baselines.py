"""Volume removal (Sadigh et al. 2017) and information gain (Biyik et al. 2019) by hand on the toy.

Candidates (costs) F0 = [1, 0], F1 = [0, 1], F2 = [.4, .4] (tests/shared/learning/probabilistic/toy.py)
and three posterior samples a = [.2, .8], b = [.8, .2], e = [.5, .5]. For a pair (i, j) the scaled
cost gaps z = beta (c_i - c_j) are, with beta = 1:

    (F0, F1): a -.6, b +.6, e 0        (F0, F2): a -.2, b +.4, e +.1        (F1, F2): a +.4, b -.2, e +.1

Sadigh's objective is min(mean(1 - min(1, exp(-z))), mean(1 - min(1, exp(z)))): answering
"i" removes 1 - e^-z from the samples with z > 0, answering "j" 1 - e^z from those with z < 0.
"""

import numpy as np
import pytest

from shared.learning.probabilistic import baselines
from tests.shared.learning.probabilistic.toy import F

S = np.array([[0.2, 0.8], [0.8, 0.2], [0.5, 0.5]])
PAIRS = baselines.all_pairs(3)


def test_pairs_are_every_unordered_pair_once() -> None:
    assert PAIRS.tolist() == [[0, 1], [0, 2], [1, 2]]
    assert baselines.pairs_with(1, 3).tolist() == [[1, 0], [1, 2]]


def test_volume_removal_is_sadighs_objective_by_hand() -> None:
    # (F0, F1): "F0" removes (1 - e^-.6) / 3 (sample b), "F1" the same (sample a): min = (1 - e^-.6) / 3
    # (F0, F2): "F0" removes (1 - e^-.4 + 1 - e^-.1) / 3, "F2" (1 - e^-.2) / 3: the min is the latter
    # (F1, F2): "F1" removes (1 - e^-.4 + 1 - e^-.1) / 3 (a and e), "F2" (1 - e^-.2) / 3 (b)
    expected = [(1 - np.exp(-0.6)) / 3, (1 - np.exp(-0.2)) / 3, (1 - np.exp(-0.2)) / 3]
    assert baselines.volume_removal(S, F, PAIRS, 1.0) == pytest.approx(expected, abs=1e-6)
    # beta scales every gap: beta = 2 doubles them
    doubled = [(1 - np.exp(-1.2)) / 3, (1 - np.exp(-0.4)) / 3, (1 - np.exp(-0.4)) / 3]
    assert baselines.volume_removal(S, F, PAIRS, 2.0) == pytest.approx(doubled, abs=1e-6)


def test_volume_removal_gives_a_near_identical_pair_almost_nothing() -> None:
    """The logistic variant scored such a pair 1/2, its maximum; Sadigh's removes ~|z| either way."""
    f = np.vstack([F, F[2] + 1e-6])
    score = baselines.volume_removal(S, f, np.array([[2, 3], [0, 1]]), 1.0)
    assert score[0] < 1e-6 < score[1]


def test_information_gain_by_hand() -> None:
    """One sample: no gain; two samples that disagree on (F0, F1): H(1/2) - H(p) with p = 1 / (1 + e^-1.2)."""
    f = F[:2]
    one = np.array([[0.2, 0.8]])
    assert baselines.information_gain(one, f, PAIRS[:1], 2.0) == pytest.approx([0.0], abs=1e-6)
    p = 1 / (1 + np.exp(-1.2))
    hp = -(p * np.log2(p) + (1 - p) * np.log2(1 - p))
    assert baselines.information_gain(S[:2], f, PAIRS[:1], 2.0) == pytest.approx([1.0 - hp], abs=1e-5)
