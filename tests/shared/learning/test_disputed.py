"""An outvoted answer's note names the rules it actually disagrees on, not every rule its paths differ in.

Six penalties in [0, 30] s. Query 1 compares a path breaking all six (4 s) with one obeying them
(10 s); its answer "b" (w_1 + ... + w_6 <= 6 s) is outvoted by queries 2 and 3 ("a": the sum is at
least 6 s). Queries 4..7 pinned w_3..w_6 at 1 s each, so the vote moves only w_1 and w_2: with
"b" counting they are at most 2 s, without it either can reach 30 s.
"""

from __future__ import annotations

import numpy as np

from shared.contracts.common import ConstraintInfo
from shared.learning.disputed import disputed
from shared.learning.feedback import HalfSpaces, choice_rows
from shared.learning.session import Candidate, SessionConfig, SessionState
from shared.planning.task import PlanResult, Pose, Task
from shared.sessions.views import notes

D = 6


def path(t: float, phi: list[float]) -> Candidate:
    empty = np.zeros(0, dtype=np.int64)
    result = PlanResult("t", empty, empty, empty, np.zeros(1), t, np.array(phi), t)
    return Candidate(np.zeros(D), result)


def session(extra: int = 0) -> tuple[SessionState, list[ConstraintInfo]]:
    """The session of the module docstring with ``extra`` further rules its paths break (not pinned)."""
    d = D + extra
    every = path(4.0, [1.0] * d)
    none = path(10.0, [0.0] * d)
    answered: list[tuple[int, Candidate, Candidate, str]] = [(0, none, every, c) for c in "baa"]
    for i in range(2, D):  # about the same: breaking rule i alone is worth exactly 1 s
        answered.append((0, path(1.0, [0.0] * d), path(0.0, [float(j == i) for j in range(d)]), "same"))
    rows = [choice_rows(a.result, b.result, c, 1e-3) for _, a, b, c in answered]
    tags = [it for it, h in enumerate(rows, start=1) for _ in h.b]
    cfg = SessionConfig(
        "s",
        "spec",
        1,
        "0" * 64,
        (Task("t", Pose(0, 0), Pose(1, 0)),),
        {},
        "deterministic",
        10,
        0,
        np.zeros(d),
        np.full(d, 30.0),
    )
    state = SessionState(
        cfg,
        (none,),
        HalfSpaces(np.vstack([h.a for h in rows]), np.concatenate([h.b for h in rows])),
        answers=len(answered),
        row_answer=tuple(tags),
        answered=tuple(answered),
        overruled=(1,),
        initial=(none,),
    )
    table = [
        ConstraintInfo(
            index=i,
            rule_id=f"r{i + 1}",
            rule_name=f"Zone {i + 1}",
            label=f"r{i + 1}/enter",
            kind="enter",
            sign=1,
            lower=0.0,
            upper=30.0,
            initial=30.0,
            unit="s per violating edge",
        )
        for i in range(d)
    ]
    return state, table


def test_the_outvoted_answer_disagrees_only_on_the_rules_it_moves() -> None:
    state, table = session()
    assert disputed(state, 1) == [0, 1]
    [note] = notes(state, table, [])
    assert note == (
        "The answer 'b' to iteration 1 was outvoted when the same paths were shown again; it and the answers"
        " that outvoted it disagree about Zone 1, Zone 2."
    )


def test_a_note_names_a_handful_of_rules_and_counts_the_rest() -> None:
    state, table = session(extra=6)  # 8 rules the vote moves (w_1, w_2, w_7..w_12), 4 it does not
    moved = disputed(state, 1)
    assert sorted(moved) == [0, 1, *range(6, 12)]
    [note] = notes(state, table, [])
    assert note.endswith(" and 4 more.") and note.count("Zone") == 4
    assert not any(f"Zone {i}," in note or f"Zone {i} " in note for i in (3, 4, 5, 6))  # pinned: not disputed
