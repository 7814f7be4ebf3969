"""``prefleet demo``: build a site, apply its rules, plan tasks obeying and ignoring them."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from services.cli.plot import render_site
from shared.errors import InvalidInput
from shared.lattice import LatticeConfig, build_lattice
from shared.planning import InProcessPlanner
from shared.planning.metrics import entropy_ratio, task_time_ratio
from shared.rules.features import feature_matrix
from shared.sites.depot import depot_site
from shared.sites.files import site_from_files
from shared.sites.site import Site
from shared.sites.warehouse import WarehouseConfig, generate_warehouse


def add_parser(sub: Any, help_text: str) -> None:
    p = sub.add_parser("demo", help=help_text)
    p.add_argument("--site", choices=("warehouse", "depot"), default="warehouse")
    p.add_argument("--map", type=Path, help="plan on this map instead: ROS map_server .yaml or MovingAI .map")
    p.add_argument("--spec", type=Path, help="GeoJSON traffic rules for --map")
    p.add_argument("--resolution", type=float, default=1.0, help="metres per cell of a MovingAI map")
    p.add_argument("--seed", type=int, default=7, help="warehouse generator seed")
    p.add_argument("--tasks", type=_positive_int, default=6, help="number of tasks to plan")
    p.add_argument("--out", type=Path, default=Path("out"), help="folder for the plot")
    p.set_defaults(run=run)


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from exc
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected at least 1, got {value}")
    return value


def load_site(args: argparse.Namespace, lattice: LatticeConfig) -> Site:
    name, seed, n_tasks = args.site, args.seed, args.tasks
    if args.map is not None:
        return site_from_files(
            args.map, spec_path=args.spec, n_tasks=n_tasks, seed=seed, resolution=args.resolution, lattice=lattice
        )
    if args.spec is not None:
        raise InvalidInput("--spec", "--map together with --spec (the bundled sites carry their own rules)")
    if name == "depot":
        return depot_site(n_tasks=n_tasks, seed=seed)
    return generate_warehouse(WarehouseConfig(seed=seed, n_tasks=n_tasks))


def run(args: argparse.Namespace) -> int:
    config = LatticeConfig()
    site = load_site(args, config)
    grid, spec = site.grid, site.spec
    graph = build_lattice(grid, config)
    t0 = time.perf_counter()
    features = feature_matrix(graph, spec)
    feat_s = time.perf_counter() - t0
    planner = InProcessPlanner(graph, features)
    print(
        f"site {grid.name}: {grid.width_m:.1f} x {grid.height_m:.1f} m at {grid.resolution} m/cell, "
        f"{len(spec.rules)} rules -> {features.dim} constraints, {len(grid.points_of_interest)} points of interest"
    )
    print(
        f"lattice: {graph.n_states:,} states, {graph.n_edges:,} edges, built in {graph.build_seconds:.2f} s "
        f"({graph.nbytes / 2**20:.1f} MiB); rules mapped to edges in {feat_s:.2f} s"
    )
    w0 = features.initial_weights()
    free = np.zeros(features.dim)
    t0 = time.perf_counter()
    obey, ignore = planner.plan_batch(site.tasks, np.vstack([w0, free]))
    plan_ms = (time.perf_counter() - t0) * 1000 / (2 * len(site.tasks))
    penalty = features.signs > 0
    print(f"\n{'task':<26}{'obey rules':>12}{'broken':>8}{'ignore rules':>15}{'broken':>8}")
    for a, b in zip(obey, ignore, strict=True):
        print(
            f"{a.task_id:<26}{a.travel_time:>10.1f} s{int((a.phi[penalty] > 0).sum()):>8}"
            f"{b.travel_time:>13.1f} s{int((b.phi[penalty] > 0).sum()):>8}"
        )
    print(
        f"\nmean plan time {plan_ms:.1f} ms; task time ratio {task_time_ratio(planner, site.tasks, w0):.3f}, "
        f"entropy ratio {entropy_ratio(planner, w0):.3f} (thesis 5.2.4, rules at their initial weights)"
    )
    colours = ["#1f77b4", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"]
    shown = [(f"{r.task_id} ({r.travel_time:.0f} s)", r, colours[k % len(colours)]) for k, r in enumerate(obey[:4])]
    out = render_site(
        args.out / f"demo-{grid.name if args.map else args.site}.png",
        grid=grid,
        spec=spec,
        graph=graph,
        paths=shown,
        title=f"{grid.name}: paths obeying every rule (w0)",
    )
    print(f"plot: {out}")
    return 0
