"""Candidate files and pools: validation names the array, equivalent rows collapse, pools grow."""

from pathlib import Path

import numpy as np
import pytest

from shared.errors import FormatError, InvalidInput
from shared.learning.probabilistic.candidates import Pool, load_candidates, save_candidates
from tests.shared.learning.probabilistic.toy import F, W, toy_pool


def test_a_file_round_trips_and_equivalent_rows_collapse(tmp_path: Path) -> None:
    path = tmp_path / "c.npz"
    save_candidates(path, np.vstack([F, F[0]]), np.vstack([W[[0, 2, 4]], W[1]]), upper=np.full(2, 2.0))
    c = load_candidates(path)
    assert c.features.tolist() == F.tolist()
    assert c.weights is not None and c.weights.tolist() == W[[0, 2, 4]].tolist()
    assert c.lower.tolist() == [0.0, 0.0] and c.upper.tolist() == [2.0, 2.0]
    pool = c.pool(np.random.default_rng(0), samples=10)
    assert pool.weights.shape == (13, 2) and pool.opt[:3].tolist() == [0, 1, 2]


@pytest.mark.parametrize(
    ("arrays", "field"),
    [
        ({"feature": F}, "features"),
        ({"features": F[0]}, "features"),
        ({"features": np.array([[1.0, np.nan], [0.0, 1.0]])}, "features"),
        ({"features": F, "weights": W}, "weights"),
        ({"features": F, "lower": np.ones(3)}, "lower"),
        ({"features": F, "lower": np.ones(2), "upper": np.zeros(2)}, "lower"),
    ],
)
def test_bad_files_name_the_array(tmp_path: Path, arrays: dict[str, np.ndarray], field: str) -> None:
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)  # type: ignore[arg-type]
    with pytest.raises(InvalidInput) as err:
        load_candidates(path)
    assert err.value.field == field


def test_a_file_that_is_no_archive_is_a_format_error(tmp_path: Path) -> None:
    path = tmp_path / "x.npz"
    path.write_text("features")
    with pytest.raises(FormatError):
        load_candidates(path)


def test_pools_add_only_new_candidates_and_find_them() -> None:
    pool = toy_pool().extended(np.array([[1.0, 0.0], [0.2, 0.2]]), np.array([[0.3, 0.3]]))
    assert pool.n == 4 and pool.weights.shape == (7, 2)
    assert pool.index_of(np.array([0.2, 0.2])) == 3 and pool.opt[-1] == 3
    with pytest.raises(InvalidInput):
        pool.index_of(np.array([9.0, 9.0]))
    with pytest.raises(InvalidInput, match="features"):
        Pool.build(F[:1], W, np.zeros(2), np.ones(2))


def test_near_duplicates_collapse_at_a_scale_aware_tolerance(tmp_path: Path) -> None:
    """Rows within 1e-3 of each feature's range are one candidate, whatever the features' unit."""
    rng = np.random.default_rng(3)
    f = rng.uniform(-1.0, 1.0, (40, 3))
    near = f[:5] + 1e-5 * rng.standard_normal((5, 3))  # 1e-5 against a range of about 2
    apart = f[5:8] + 0.05
    for unit in (1.0, 1000.0):
        path = tmp_path / f"near-{unit}.npz"
        save_candidates(path, unit * np.vstack([f, near, apart]))
        assert load_candidates(path).features.shape[0] == 43
        assert load_candidates(path, tolerance=0.0).features.shape[0] == 48
    pool = Pool.build(np.vstack([f, near]), rng.uniform(0, 1, (10, 3)), np.zeros(3), np.ones(3))
    assert pool.equivalent[0, 40] and not pool.equivalent[0, 1] and pool.index_of(near[2]) in (2, 42)


def test_a_reward_file_is_negated_into_costs_and_keeps_its_sense(tmp_path: Path) -> None:
    path = tmp_path / "r.npz"
    rewards = np.array([[0.5, -0.2], [-1.0, 0.3], [0.1, 0.1]])
    np.savez(path, feature_set=rewards, sense=np.array("reward"), prior=np.array("sphere"))
    c = load_candidates(path)
    assert c.sense == "reward" and c.features.tolist() == (-rewards).tolist()
    assert c.prior.kind == "sphere" and np.allclose(
        np.linalg.norm(c.pool(np.random.default_rng(0), 5).weights, axis=1), 1
    )
    assert load_candidates(path, sense="cost").features.tolist() == rewards.tolist()
    np.savez(path, features=rewards, sense=np.array("utility"))
    with pytest.raises(InvalidInput, match="sense"):
        load_candidates(path)


def test_a_weight_outside_the_prior_is_refused_with_its_index(tmp_path: Path) -> None:
    path = tmp_path / "w.npz"
    w = np.array([[0.1, 0.9], [0.9, 0.1], [0.5, -0.5]])  # row 2 leaves the default box [0, 1]^2
    save_candidates(path, F, w)
    with pytest.raises(InvalidInput) as err:
        load_candidates(path)
    assert err.value.field == "weights[2]" and "prior" in err.value.expected
    assert load_candidates(path, prior="ball").weights is not None  # |w| <= 1 holds for all three
    with pytest.raises(InvalidInput, match=r"weights\[0\]"):
        Pool.build(F, np.array([[2.0, 0.0]]), np.zeros(2), np.ones(2))
