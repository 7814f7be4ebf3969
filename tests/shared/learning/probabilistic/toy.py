"""Three candidates in two weights, every region known by hand::

F0 = [1, 0]  (cost w1)        optimal for a = [.1, .9], b = [.2, .8]
F1 = [0, 1]  (cost w2)        optimal for c = [.9, .1], d = [.8, .2]
F2 = [.4, .4] (cost .4(w1+w2)) optimal for e = [.5, .5], f = [.45, .55]
"""

import numpy as np

from shared.learning.probabilistic.candidates import Pool

F = np.array([[1.0, 0.0], [0.0, 1.0], [0.4, 0.4]])
W = np.array([[0.1, 0.9], [0.2, 0.8], [0.9, 0.1], [0.8, 0.2], [0.5, 0.5], [0.45, 0.55]])


def toy_pool() -> Pool:
    return Pool.build(F, W, np.zeros(2), np.ones(2))
