from pathlib import Path

import pytest

from services.cli import main


def test_demo_plans_and_writes_a_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--tasks", "2", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "lattice:" in out and "states" in out and "task time ratio" in out
    png = tmp_path / "demo-warehouse.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = [line for line in out.splitlines() if "->" in line.split(" ")[0]]
    assert len(rows) == 2


def test_demo_refuses_a_bad_task_count(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as err:
        main(["demo", "--tasks", "0"])
    assert err.value.code == 2
    assert "--tasks" in capsys.readouterr().err


def test_demo_on_a_users_own_map_and_rules(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rows = ["." * 20] * 10
    rows[5] = "." * 8 + "@" * 4 + "." * 8
    (tmp_path / "hall.map").write_text("type octile\nheight 10\nwidth 20\nmap\n" + "\n".join(rows) + "\n")
    (tmp_path / "rules.geojson").write_text(
        '{"type": "FeatureCollection", "features": [{"type": "Feature", "id": "slow",'
        ' "geometry": {"type": "Polygon", "coordinates": [[[0,0],[10,0],[10,5],[0,5],[0,0]]]},'
        ' "properties": {"kind": "speed_limit_zone", "max_speed": 0.5}}]}'
    )
    argv = [
        "demo",
        "--map",
        str(tmp_path / "hall.map"),
        "--spec",
        str(tmp_path / "rules.geojson"),
        "--resolution",
        "0.5",
        "--tasks",
        "3",
        "--out",
        str(tmp_path),
    ]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "1 rules -> 1 constraints" in out
    assert (tmp_path / "demo-hall.png").exists()


BAD_KIND = '{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {"kind": "x"}}]}'


@pytest.mark.parametrize(
    ("files", "message"),
    [
        ({"m.map": "type octile\nheight 1\nwidth 2\nmap\n.x\n"}, "m.map:line 5 column 2: expected one of"),
        ({"m.map": "type octile\nheight 2\nwidth 2\nmap\n..\n..\n", "r.geojson": "{oops"}, "r.geojson:line 1"),
        (
            {
                "m.map": "type octile\nheight 2\nwidth 2\nmap\n..\n..\n",
                "r.geojson": BAD_KIND,
            },
            "r.geojson:features[0].properties.kind",
        ),
        ({"m.txt": ""}, "expected a .yaml (ROS map_server) or .map (MovingAI) file"),
    ],
)
def test_bad_files_exit_2_with_a_message_naming_file_and_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], files: dict[str, str], message: str
) -> None:
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    map_file = next(n for n in files if n.startswith("m."))
    argv = ["demo", "--map", str(tmp_path / map_file), "--out", str(tmp_path)]
    if "r.geojson" in files:
        argv += ["--spec", str(tmp_path / "r.geojson")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("prefleet: error: ") and message in err
