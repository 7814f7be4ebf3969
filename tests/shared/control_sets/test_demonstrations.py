"""Demonstrations: features from poses, CSV files, the user model (eq. 8.9) and the estimate (eq. 8.11)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import shared.control_sets.demonstrations as dm
from shared.control_sets.demonstrations import (
    SimulatedDriver,
    demonstration_from_poses,
    estimate_weights,
    features_from_poses,
    parse_demonstration_csv,
    path_poses,
    posterior_mean,
    read_demonstration_csv,
    write_demonstration_csv,
)
from shared.control_sets.lattice import LatticeBuilder
from shared.control_sets.learning import full_lattice, plan_style, style_planner
from shared.control_sets.trajectories import TrajectoryLibrary
from shared.errors import FormatError, InvalidInput
from shared.maps.grid import OccupancyGrid
from shared.planning import Pose, Task
from shared.planning.accuracy import weight_error


@pytest.fixture(scope="module")
def small_open(small_library: TrajectoryLibrary) -> LatticeBuilder:
    """8 m x 8 m without obstacles."""
    return LatticeBuilder(OccupancyGrid(np.zeros((16, 16), dtype=np.int8), 0.5), small_library)


def _tasks(n: int, seed: int) -> list[Task]:
    rng = np.random.default_rng(seed)
    out: list[Task] = []
    while len(out) < n:
        x0, y0, x1, y1 = (int(v) for v in rng.integers(0, 8, 4))
        if abs(x0 - x1) + abs(y0 - y1) >= 5:
            out.append(
                Task(
                    f"t{len(out)}",
                    Pose(x0 + 0.5, y0 + 0.5, int(rng.integers(8)), int(rng.integers(2))),
                    Pose(x1 + 0.5, y1 + 0.5),
                )
            )
    return out


def _optimal(builder: LatticeBuilder, tasks: list[Task], w: np.ndarray) -> np.ndarray:
    lat = full_lattice(builder, w)
    planner = style_planner(lat)
    return np.stack([lat.features[plan_style(planner, lat, t, w)].sum(axis=0) for t in tasks])


@pytest.mark.parametrize("w", [[1.0, 0.1, 0.1], [0.1, 1.0, 1.0]])
def test_features_from_sampled_poses_match_the_trajectories(small_open: LatticeBuilder, w: list[float]) -> None:
    lat = full_lattice(small_open, w)
    task = Task("t", Pose(0.5, 0.5, 1, 1), Pose(7.5, 3.5))
    planner = style_planner(lat)
    edges = plan_style(planner, lat, task, w)
    poses = path_poses(lat, edges, lat.graph.state_xy(planner.resolve_start(task)[:1])[0], per_edge=64)
    assert poses[0, 1:3].tolist() == [0.5, 0.5] and np.allclose(poses[-1, 1:3], [7.5, 3.5])
    analytic = lat.features[edges].sum(axis=0)
    assert np.allclose(features_from_poses(poses, small_open.library), analytic, rtol=0.02, atol=0.02)


def test_a_demonstration_round_trips_through_csv(tmp_path: Path, small_open: LatticeBuilder) -> None:
    lat = full_lattice(small_open, [0.5, 0.5, 0.5])
    task = Task("t", Pose(1.5, 6.5, 0, 1), Pose(6.5, 1.5))
    planner = style_planner(lat)
    edges = plan_style(planner, lat, task, [0.5, 0.5, 0.5])
    demo = demonstration_from_poses(path_poses(lat, edges, [1.5, 6.5]), small_open.library)
    assert (demo.start.heading, demo.start.speed) == (0, 1)
    write_demonstration_csv(tmp_path / "d.csv", demo)
    back = read_demonstration_csv(tmp_path / "d.csv", small_open.library)
    assert np.allclose(back.features, demo.features, rtol=1e-4, atol=1e-4)
    assert (back.goal.x, back.goal.y) == pytest.approx((6.5, 1.5), abs=1e-4)


@pytest.mark.parametrize(
    ("text", "where"),
    [
        ("a,b\n", "line 1"),
        ("t,x,y,heading,speed\n0,0,0,0,1\n1,1,zero,0,1\n", "line 3"),
        ("t,x,y,heading,speed\n0,0,0,0,1\n0,1,0,0,1\n", "line 3"),  # t not after line 2's
        ("t,x,y,heading,speed\n0,0,0,0,1\n", "file"),  # one pose is no drive
        ("t,x,y,heading,speed\n0,0,0,0,1\n\n1,1,0,0,1\n2,9,0,0,1\n", "line 5"),  # 8 m in 1 s at 1 m/s
        ("t,x,y,heading,speed\n0,0,0,0,3.6\n1,1,0,0,3.6\n2,2,0,0,3.6\n", "speed"),  # km/h
        ("t,x,y,heading,speed\n0,0,0,90,1\n1,0,1,90,1\n2,0,2,90,1\n", "line 2"),  # degrees
        ("t,x,y,heading,speed\n0,0,0,0,0.5\n1,0.5,0,0,0.5\n", "goal"),  # ends within one lattice step
    ],
)
def test_a_bad_csv_names_its_line_or_field(
    tmp_path: Path, small_library: TrajectoryLibrary, text: str, where: str
) -> None:
    (tmp_path / "d.csv").write_text(text)
    with pytest.raises(FormatError) as err:
        read_demonstration_csv(tmp_path / "d.csv", small_library)
    assert err.value.location == where


def test_a_csv_as_spreadsheets_and_editors_save_it_is_read(small_library: TrajectoryLibrary) -> None:
    rows = "".join(f"{t},{t},0,0,1\n" for t in range(4))
    plain = parse_demonstration_csv("t,x,y,heading,speed\n" + rows, "d.csv")
    saved = "\ufeff t, x, y, heading, speed\r\n\r\n" + rows.replace("\n", "\r\n") + "\r\n\n"  # BOM, CRLF, blank lines
    assert parse_demonstration_csv(saved, "d.csv").tolist() == plain.tolist()
    with pytest.raises(FormatError) as err:
        parse_demonstration_csv("\n\nt;x;y;heading;speed\n" + rows, "d.csv")
    assert err.value.location == "line 3"  # the header's own line
    quoted = parse_demonstration_csv('t,x,y,heading,speed\n"0",0,0,0,1\n1,1,0,0,1\n', "d.csv")
    assert quoted.tolist() == [[0, 0, 0, 0, 1], [1, 1, 0, 0, 1]]


def test_a_long_recording_is_read_by_numpy_and_a_bad_block_alone_a_row_at_a_time(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    n = 30_000
    rows = [f'"{t / 10:.1f}","{t / 10:.1f}","0","0","1"' for t in range(n)]  # every field quoted, as some tools write
    one_by_one: list[int] = []
    read = dm._rows

    def rows_in_python(block: list[tuple[int, str]], name: str) -> np.ndarray:
        one_by_one.append(len(block))
        return read(block, name)

    monkeypatch.setattr(dm, "_rows", rows_in_python)
    poses = parse_demonstration_csv("t,x,y,heading,speed\n" + "\n".join(rows), "d.csv")
    assert poses.shape == (n, 5) and poses[-1].tolist() == [(n - 1) / 10, (n - 1) / 10, 0, 0, 1]
    assert one_by_one == []  # quoted numbers are numbers: no row was read in Python
    rows[n - 2] = "1,2,x,0,1"
    with pytest.raises(FormatError) as err:
        parse_demonstration_csv("t,x,y,heading,speed\n" + "\n".join(rows), "d.csv")
    assert err.value.location == f"line {n}" and len(one_by_one) == 1 and one_by_one[0] <= n // 3  # its block alone


def test_the_posterior_weights_samples_by_their_likelihood() -> None:
    samples = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    predicted = np.array([[[0.0, 0.0, 0.0]], [[1.0, 0.0, 0.0]]])  # (N=2, D=1, 3)
    est = posterior_mean(samples, predicted, np.array([[0.25, 0.0, 0.0]]), sigma_hat=0.5)
    ratio = np.exp(-0.5 * (0.25**2 - 0.75**2) / 0.25)  # L_1 / L_2
    assert est.posterior == pytest.approx([ratio / (1 + ratio), 1 / (1 + ratio)])
    assert est.weights == pytest.approx(est.posterior @ samples)
    # one demonstration: eq. 8.10 as printed and the joint posterior agree
    avg = posterior_mean(samples, predicted, np.array([[0.25, 0.0, 0.0]]), 0.5, "average")
    assert avg.weights == pytest.approx(est.weights)
    with pytest.raises(InvalidInput, match="pooling"):
        posterior_mean(samples, predicted, np.array([[0.25, 0.0, 0.0]]), 0.5, "median")  # type: ignore[arg-type]


def test_w_hat_converges_to_the_users_weights_as_demonstrations_grow(small_open: LatticeBuilder) -> None:
    tasks = _tasks(8, seed=1)
    samples = np.random.default_rng(2).uniform(0.0, 1.0, (100, 3))
    predicted = np.stack([_optimal(small_open, tasks, w) for w in samples])
    for weights in ((0.3, 0.8, 0.4), (1.0, 0.1, 0.1)):
        user = SimulatedDriver("u", weights, sigma=0.1)
        optimum = _optimal(small_open, tasks, np.asarray(weights))
        errors: dict[int, list[float]] = {1: [], 8: []}
        spread: dict[int, list[float]] = {1: [], 8: []}
        for seed in range(4):
            rng = np.random.default_rng(100 + seed)
            demos = [user.demonstrate(optimum[i], t.start, t.goal, np.zeros((0, 5)), rng) for i, t in enumerate(tasks)]
            observed = np.stack([d.features for d in demos])
            for n, errs in errors.items():
                est = posterior_mean(samples, predicted[:, :n], observed[:n], sigma_hat=0.1)
                errs.append(weight_error(est.weights, np.asarray(weights)))
                spread[n].append(est.effective_samples)
        assert np.mean(errors[8]) < 0.5 * np.mean(errors[1])
        assert np.mean(errors[8]) < 0.01
        assert np.mean(spread[8]) < np.mean(spread[1])  # the posterior concentrates


def test_estimate_weights_asks_the_planner_for_every_prior_sample(small_open: LatticeBuilder) -> None:
    tasks = _tasks(2, seed=3)
    user = SimulatedDriver("u", (0.2, 0.9, 0.5))
    optimum = _optimal(small_open, tasks, np.asarray(user.weights))
    rng = np.random.default_rng(0)
    demos = [user.demonstrate(optimum[i], t.start, t.goal, np.zeros((0, 5)), rng) for i, t in enumerate(tasks)]
    asked: list[np.ndarray] = []

    def oracle(w: np.ndarray) -> np.ndarray:
        asked.append(w)
        return _optimal(small_open, tasks, w)

    est = estimate_weights(demos, oracle, samples=7, sigma_hat=0.05, rng=np.random.default_rng(4))
    assert len(asked) == 7 and np.allclose(np.stack(asked), est.samples)
    assert bool(((est.samples >= 0) & (est.samples <= 1)).all())
    assert est.posterior.sum() == pytest.approx(1.0) and 1.0 <= est.effective_samples <= 7.0
    with pytest.raises(InvalidInput, match="demonstrations"):
        estimate_weights([], oracle, samples=3, sigma_hat=0.05, rng=rng)


def test_a_long_recording_keeps_500_of_its_poses_and_the_features_of_all(small_library: TrajectoryLibrary) -> None:
    t = np.linspace(0.0, 10.0, 20_001)  # 2 kHz for 10 s: a 20,001-row recording
    speed = 0.5 + 0.05 * np.sin(t)
    x = 1.0 + np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(t))])
    poses = np.column_stack([t, x, np.full_like(t, 2.0), np.zeros_like(t), speed])
    demo = demonstration_from_poses(poses, small_library)
    assert len(demo.poses) == 500 and demo.poses[0].tolist() == poses[0].tolist()
    assert demo.poses[-1].tolist() == poses[-1].tolist() and bool((np.diff(demo.poses[:, 0]) > 0).all())
    assert demo.features.tolist() == features_from_poses(poses, small_library).tolist()  # from every row
    assert len(json.dumps(demo.to_dict())) < 60_000  # 2 MB before: a style of 50 such drives could not be PUT back
    short = demonstration_from_poses(poses[::100], small_library)
    assert short.poses.tolist() == poses[::100].tolist()  # 201 rows: all kept
