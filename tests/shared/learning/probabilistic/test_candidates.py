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
