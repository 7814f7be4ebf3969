"""The strategies a session can use, with their parameters: the one list.

``GET /strategies`` serves it and the session service validates against it;
:func:`shared.learning.strategies.make_strategy` builds the per-session strategy object.
"""

from __future__ import annotations

from dataclasses import dataclass

from shared.contracts.learner import ParamInfo, StrategyInfo
from shared.errors import InvalidInput
from shared.learning import defaults

BUDGET = ParamInfo(
    name="budget",
    kind="integer",
    default=defaults.BUDGET,
    minimum=1,
    maximum=10_000,
    description="K: queries at most; a doubtful answer to the last is asked again until two agree (at most twice more)",
)
SEED = ParamInfo(
    name="seed", kind="integer", default=defaults.SEED, minimum=0, maximum=2**32 - 1, description="random seed"
)
POLICY = ParamInfo(
    name="policy",
    kind="choice",
    default=defaults.POLICY,
    choices=list(defaults.POLICIES),
    description="ruleSearch (one rule soft at a time, then minSearch), minSearch (Algorithm 3) or vertexSearch"
    " (Algorithm 2)",
)
SUBSET = ParamInfo(
    name="subset",
    kind="integer",
    default=defaults.SUBSET,
    minimum=1,
    maximum=1000,
    description="|L'|: tasks considered per query (Algorithm 4)",
)
EPS = ParamInfo(
    name="eps",
    kind="number",
    default=defaults.EPS_S,
    minimum=0.0,
    maximum=60.0,
    description="seconds a preferred path must save over the other (eq. 4.5)",
)
P_HAT = ParamInfo(
    name="p_hat",
    kind="number",
    default=defaults.P_HAT,
    minimum=0.5,
    maximum=1.0,
    description="the operator's assumed accuracy, in (0.5, 1] (eqs. 6.2, 7.6)",
)

PUBLISH = ParamInfo(
    name="publish",
    kind="choice",
    default=defaults.PUBLISH,
    choices=list(defaults.PUBLISH_POLICIES),
    description="when an approved path reaches robots: confirmed (a doubtful answer is asked again first),"
    " at once, or on accept",
)
CELL_M = ParamInfo(
    name="cell_m",
    kind="number",
    default=defaults.CELL_M,
    minimum=0.05,
    maximum=20.0,
    description="side of a cost-map cell in metres (thesis 9.1)",
)
LAMBDA = ParamInfo(
    name="lam",
    kind="number",
    default=defaults.LAMBDA,
    minimum=0.0,
    maximum=0.99,
    description="lambda of eq. 9.12: how far a correction's lesson spreads to neighbouring cells",
)

STRATEGIES: tuple[StrategyInfo, ...] = (
    StrategyInfo(
        name="deterministic",
        label="deterministic feasible set",
        thesis="chapters 4-5",
        params=[POLICY, SUBSET, EPS, PUBLISH, BUDGET, SEED],
    ),
    StrategyInfo(
        name="merr", label="MERR: equivalence regions", thesis="chapter 6", params=[P_HAT, PUBLISH, BUDGET, SEED]
    ),
    StrategyInfo(
        name="regret", label="max regret, pre-sampled", thesis="chapter 7", params=[P_HAT, PUBLISH, BUDGET, SEED]
    ),
    StrategyInfo(
        name="regret-incremental", label="max regret, sample-free", thesis="10.3", params=[P_HAT, PUBLISH, BUDGET, SEED]
    ),
    StrategyInfo(
        name="mvr", label="max volume removal", thesis="6.3 (Sadigh et al. 2017)", params=[PUBLISH, BUDGET, SEED]
    ),
    StrategyInfo(
        name="entropy", label="max information gain", thesis="7.4 (Biyik et al. 2019)", params=[PUBLISH, BUDGET, SEED]
    ),
    StrategyInfo(
        name="random", label="random feasible weights", thesis="baseline", params=[EPS, PUBLISH, BUDGET, SEED]
    ),
    StrategyInfo(
        name="corrections",
        label="learning from corrections, no specification needed",
        thesis="chapter 9 (Algorithm 7)",
        params=[CELL_M, LAMBDA, PUBLISH, BUDGET, SEED],
        query_kind="single",
    ),
)
NAMES = tuple(s.name for s in STRATEGIES)
RULE_LEARNERS = tuple(s.name for s in STRATEGIES if s.query_kind == "pair")
"""The strategies that learn the rules' weights from choices between two paths."""


@dataclass(frozen=True)
class Choice:
    """A validated strategy choice: its stored name (``deterministic:<policy>``) and parameters."""

    name: str
    budget: int
    seed: int
    subset: int
    eps: float
    p_hat: float
    publish: str
    cell_m: float | None = None  # the corrections strategy only
    lam: float = defaults.LAMBDA


def info(name: str) -> StrategyInfo:
    for s in STRATEGIES:
        if s.name == name:
            return s
    raise InvalidInput("strategy", "one of " + ", ".join(NAMES), name)


def _check(p: ParamInfo, value: float | int | str | None) -> float | int | str:
    if value is None:
        assert p.default is not None
        return p.default
    if p.kind == "choice":
        if value not in p.choices:
            raise InvalidInput(p.name, "one of " + ", ".join(p.choices), value)
        return value
    if isinstance(value, str) or (p.kind == "integer" and not isinstance(value, int)):
        raise InvalidInput(p.name, "an integer" if p.kind == "integer" else "a number", value)
    lo, hi = p.minimum, p.maximum
    open_low = p.name == "p_hat"  # an accuracy of 0.5 is a coin flip: it teaches nothing
    if (lo is not None and (value <= lo if open_low else value < lo)) or (hi is not None and value > hi):
        low = f"({lo:g}" if open_low else f"[{lo:g}"
        raise InvalidInput(p.name, f"{p.description}: a value in {low}, {hi:g}]", value)
    return value


def choose(
    strategy: str,
    *,
    policy: str | None = None,
    budget: int | None = None,
    seed: int | None = None,
    subset: int | None = None,
    eps: float | None = None,
    p_hat: float | None = None,
    publish: str | None = None,
    cell_m: float | None = None,
    lam: float | None = None,
) -> Choice:
    """Validate a strategy and its parameters; unset ones take their defaults, foreign ones are refused."""
    s = info(strategy)
    given = {
        "policy": policy,
        "budget": budget,
        "seed": seed,
        "subset": subset,
        "eps": eps,
        "p_hat": p_hat,
        "publish": publish,
        "cell_m": cell_m,
        "lam": lam,
    }
    own = {p.name: p for p in s.params}
    for name, value in given.items():
        if value is not None and name not in own:
            raise InvalidInput(name, f"no {name} for strategy {strategy} (its parameters: {', '.join(own)})", value)
    v = {name: _check(p, given[name]) for name, p in own.items()}
    full = f"deterministic:{v['policy']}" if strategy == "deterministic" else strategy
    return Choice(
        name=full,
        budget=int(v["budget"]),
        seed=int(v["seed"]),
        subset=int(v.get("subset", defaults.SUBSET)),
        eps=float(v.get("eps", defaults.EPS_S)),
        p_hat=float(v.get("p_hat", defaults.P_HAT)),
        publish=str(v["publish"]),
        cell_m=float(v["cell_m"]) if "cell_m" in v else None,
        lam=float(v.get("lam", defaults.LAMBDA)),
    )
