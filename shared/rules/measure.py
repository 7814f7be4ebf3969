"""How a violation is measured, and the unit a weight then has.

A feature ``phi[e, i]`` is the part of edge ``e`` that violates constraint ``i``: in seconds
spent violating (``time``, thesis 7.4, 9.1), metres (``length``) or as 1 per violating edge
(``count``, thesis 4.2.1). A weight is seconds of travel per unit of its feature, so with
``time`` it reads "seconds of detour the site accepts per second of violation".
"""

from __future__ import annotations

from typing import Literal, get_args

FeatureMode = Literal["count", "time", "length"]
MODES: tuple[FeatureMode, ...] = get_args(FeatureMode)
DEFAULT_MODE: FeatureMode = "time"
UNITS: dict[str, str] = {
    "count": "s per violating edge",
    "time": "s per s of violation",
    "length": "s per m of violation",
}
