"""Nav2 sites and site-chosen lattices through the front door: HTTP and the command line."""

from __future__ import annotations

import json
import subprocess
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from services.gateway.config import DEVELOPMENT_TOKENS
from shared.contracts import ops
from shared.contracts import store as st
from shared.sites.depot import DEPOT_DIR
from tests.integration.conftest import Fleet
from tests.shared.sites.nav2_files import depot_pixels, write_p2, write_p5, write_yaml

MANAGER = {"Authorization": f"Bearer {DEVELOPMENT_TOKENS['fleet-manager']}"}
VIEWER = {"Authorization": f"Bearer {DEVELOPMENT_TOKENS['viewer']}"}


def depot_files(*groups: str) -> list[tuple[str, tuple[str, bytes]]]:
    names = {
        "map": ("depot.yaml", "depot.pgm"),
        "keepout": ("depot_keepout.yaml", "depot_keepout.pgm"),
        "speed": ("depot_speed.yaml", "depot_speed.pgm"),
        "graph": ("depot_graph.geojson",),
    }
    return [(g, (n, (DEPOT_DIR / n).read_bytes())) for g in groups for n in names[g]]


def ok(r: httpx.Response, status: int = 200) -> Any:
    assert r.status_code == status, r.text
    return r.json()


def owner_files(folder: Path) -> list[tuple[str, tuple[str, bytes]]]:
    """The depot as a site owner's tools might write it: a plain PGM map, negated, whose YAML names
    its image by an absolute path; the keep-out mask cropped to its zones with its own origin; the
    speed mask in raw mode with its values in m/s (filter info: absolute, base 0, multiplier 0.015)."""
    folder.mkdir()
    write_p2(folder / "site.pgm", 255 - depot_pixels("depot.pgm"))
    write_yaml(folder / "site.yaml", str(folder / "site.pgm"), negate=1)
    write_p5(folder / "zones.pgm", depot_pixels("depot_keepout.pgm")[5:-40, 60:-20])
    write_yaml(folder / "zones.yaml", "zones.pgm", origin=[3.0, 2.0, 0.0])
    speed = depot_pixels("depot_speed.pgm")
    write_p5(folder / "slow.pgm", np.select([speed == 127, speed == 191], [50, 75], 0))
    write_yaml(folder / "slow.yaml", "slow.pgm", mode="raw")
    groups = {
        "map": ("site.yaml", "site.pgm"),
        "keepout": ("zones.yaml", "zones.pgm"),
        "speed": ("slow.yaml", "slow.pgm"),
    }
    return [(g, (n, (folder / n).read_bytes())) for g, names in groups.items() for n in names] + depot_files("graph")


def test_a_nav2_site_imported_over_http_plans_on_its_own_lattice(fleet: Fleet, tmp_path: Path) -> None:
    fleet.spec_store()
    fleet.planner("w1")
    c = httpx.Client(base_url=fleet.gateway(), timeout=180)
    lattice = {"kind": "lattice", "step_m": 0.25, "speeds_mps": [0, 0.5, 1.0], "footprint_radius_m": 0.25}
    lattice |= {"feature_samples": 4, "features": "time"}
    reply = ok(
        c.post(
            "/imports/nav2",
            files=depot_files("map", "keepout", "speed", "graph"),
            data={"spec_id": "depot", "two_way": "lanes", "lattice": json.dumps(lattice)},
            headers=MANAGER,
        ),
        201,
    )
    assert reply["spec"]["version"] == 1 and reply["spec"]["lattice"]["step_m"] == 0.25
    kinds = {f["properties"]["kind"] for f in reply["spec"]["geojson"]["features"]}
    assert kinds == {"avoid_zone", "speed_limit_zone", "one_way_road"}  # two-way routes as keep-right lanes
    pois = reply["map"]["points_of_interest"]
    assert len(pois) > 10 and all(p["kind"] == "route-node" for p in pois)
    table = ok(c.get("/specs/depot/versions/1/constraints", headers=VIEWER))
    assert table["lattice"]["features"] == "time" and table["constraints"][0]["unit"] == "s per s of violation"
    assert table["stats"]["states"] > 0
    plan = ok(
        c.post(
            "/plan",
            json={"spec_id": "depot", "tasks": [{"from": pois[0]["name"], "to": pois[-1]["name"]}]},
            headers=MANAGER,
        )
    )
    assert plan["paths"][0]["travel_time"] > 0
    # a second spec on the same map takes the map's lattice unless it names its own
    m = ok(c.get(f"/maps/{reply['map']['map_hash']}", headers=VIEWER))
    assert m["lattice"]["step_m"] == 0.25
    geo = {"type": "FeatureCollection", "features": []}
    plain = ok(
        c.post("/specs", json={"spec_id": "bare", "map_hash": m["map_hash"], "geojson": geo}, headers=MANAGER), 201
    )
    assert plain["lattice"] == reply["spec"]["lattice"]
    # the owner's own files of the same site: the same map (stored already) and the same rules
    owner = {"spec_id": "owner", "two_way": "lanes", "speed_type": "absolute", "speed_base": "0"}
    mine = ok(
        c.post(
            "/imports/nav2",
            files=owner_files(tmp_path / "owner"),
            data=owner | {"speed_multiplier": "0.015"},
            headers=MANAGER,
        ),
        201,
    )
    assert (mine["map"]["map_hash"], mine["map"]["created"]) == (reply["map"]["map_hash"], False)

    def rules(r: Any) -> Counter[tuple[str, Any]]:
        return Counter(
            (f["properties"]["kind"], f["properties"].get("max_speed")) for f in r["spec"]["geojson"]["features"]
        )

    assert mine["rules"] == reply["rules"] and rules(mine) == rules(reply)
    # a mask off the map is refused naming its field, and stores nothing
    far = [("keepout", ("far.yaml", b"image: zones.pgm\nresolution: 0.05\norigin: [100, 0, 0]\n"))]
    far += [("keepout", ("zones.pgm", (tmp_path / "owner" / "zones.pgm").read_bytes()))]
    r = c.post("/imports/nav2", files=depot_files("map") + far, data={"spec_id": "far"}, headers=MANAGER)
    assert r.status_code == 422 and r.json()["error"]["field"] == "keepout", r.text
    assert [s["spec_id"] for s in ok(c.get("/specs", headers=VIEWER))] == ["bare", "depot", "owner"]


# a route edge from node 0 to node 99, which the graph does not have
DANGLING = json.dumps(
    {
        "type": "FeatureCollection",
        "features": [
            {"type": "Feature", "properties": {"id": 0}, "geometry": {"type": "Point", "coordinates": [0.62, 12.88]}},
            {
                "type": "Feature",
                "properties": {"startid": 0, "endid": 99},
                "geometry": {"type": "LineString", "coordinates": [[0.62, 12.88], [0.58, 7.84]]},
            },
        ],
    }
).encode()


@pytest.mark.parametrize(
    ("files", "data", "field", "words"),
    [
        (depot_files("map")[:1], {}, "depot.yaml:image", "uploaded with it"),  # image not uploaded
        ([*depot_files("map"), ("graph", ("g.geojson", b"{nope"))], {}, "g.geojson:line 1 column 2", "valid JSON"),
        (depot_files("map"), {}, "keepout", "at least one rule"),
        (depot_files("map", "graph"), {"lattice": '{"step_m": -1}'}, "lattice.step_m", "> 0"),
        (
            depot_files("map", "graph"),
            {
                "lattice": '{"kind": "lattice", "step_m": 0.5, "speeds_mps": [1, 0],'
                ' "footprint_radius_m": 0.3, "feature_samples": 4}'
            },
            "speeds_mps",
            "ascending",
        ),
        (depot_files("map", "graph"), {"two_way": "both"}, "two_way", "road"),
        ([*depot_files("map"), ("graph", ("g.geojson", DANGLING))], {}, "features[1].properties.endid", "route node"),
        # the keep-out mask sent as the speed mask: no speed limit, so no silent import without speed rules
        (
            [*depot_files("map", "graph"), *[("speed", f[1]) for f in depot_files("keepout")]],
            {},
            "speed",
            "a Nav2 SpeedFilter mask",
        ),
    ],
)
def test_bad_imports_name_the_file_or_field_and_store_nothing(
    fleet: Fleet, files: list[Any], data: dict[str, str], field: str, words: str
) -> None:
    fleet.spec_store()
    c = httpx.Client(base_url=fleet.gateway(), timeout=120)
    r = c.post("/imports/nav2", files=files, data={"spec_id": "depot", **data}, headers=MANAGER)
    assert r.status_code == 422, r.text
    err = r.json()["error"]
    assert err["field"] == field and words in err["message"], err
    assert "/tmp" not in r.text and "prefleet-upload" not in r.text
    assert ok(c.get("/specs", headers=VIEWER)) == []


def test_an_import_under_a_taken_id_is_refused_before_its_map_is_stored(fleet: Fleet) -> None:
    fleet.spec_store()
    c = httpx.Client(base_url=fleet.gateway(), timeout=120)
    ok(c.post("/imports/nav2", files=depot_files("map", "graph"), data={"spec_id": "depot"}, headers=MANAGER), 201)
    # another map (the keep-out mask read as a map) under the same id
    other = [("map", f[1]) for f in depot_files("keepout")] + depot_files("graph")
    r = c.post("/imports/nav2", files=other, data={"spec_id": "depot"}, headers=MANAGER)
    assert r.status_code == 409 and r.json()["error"]["message"] == "spec 'depot' already exists", r.text
    assert [s["spec_id"] for s in ok(c.get("/specs", headers=VIEWER))] == ["depot"]
    fresh = ok(c.post("/imports/nav2", files=other, data={"spec_id": "depot-2"}, headers=MANAGER), 201)
    assert fresh["map"]["created"] is True  # the refused import had not stored it
    # the stored depot imported again on another lattice: the new spec takes it, the stored map keeps its own
    first = ok(c.get("/specs/depot", headers=VIEWER))
    step = first["lattice"]["step_m"] * 2
    lattice = json.dumps({**first["lattice"], "step_m": step})
    again = c.post(
        "/imports/nav2",
        files=depot_files("map", "graph"),
        data={"spec_id": "depot-3", "lattice": lattice},
        headers=MANAGER,
    )
    body = ok(again, 201)
    assert (body["map"]["created"], body["map"]["lattice"], body["spec"]["lattice"]["step_m"]) == (
        False,
        first["lattice"],
        step,
    )


def test_the_command_line_imports_a_nav2_site_into_the_fleet(fleet: Fleet) -> None:
    fleet.spec_store()
    argv = fleet.bus_args("admin")  # the command logs in like any client of the secured bus
    d = DEPOT_DIR
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "services.cli",
            "import",
            "nav2",
            "--map",
            str(d / "depot.yaml"),
            "--speed",
            str(d / "depot_speed.yaml"),
            "--graph",
            str(d / "depot_graph.geojson"),
            "--spec-id",
            "yard",
            "--step",
            "1.0",
            "--features",
            "length",
            *argv,
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert run.returncode == 0, run.stderr
    assert "created spec yard version 1" in run.stdout
    v = fleet.call()(ops.SPEC_GET, st.SpecGet(spec_id="yard"))
    assert v.lattice.step_m == 1.0 and v.lattice.features == "length" and v.author == "prefleet import via admin"
    bad = subprocess.run(
        [sys.executable, "-m", "services.cli", "import", "nav2", "--map", str(d / "depot.yaml"), "--step", "0", *argv],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert bad.returncode == 2 and "lattice.step_m: expected a number > 0" in bad.stderr
