"""``capturability regions --footholds FILE --constrain next|all``: the stepping stones on the command line.

Expected values: with ``--constrain next`` every region is the unconstrained one (printed by the same command
without ``--footholds``) intersected with the stones, by shapely; with ``--constrain all`` the certified inner
regions lie inside the next-step ones and inside their outer regions, and the members equal the library's
:class:`StoneCaptureRegions`; bad files give one line naming ``--footholds``.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon, shape

import capturability as cap

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_cli_hardening import assert_one_line_error  # noqa: E402
from test_cli_hardening import run as _run  # noqa: E402

STATE = ["--com", "0", "0", "--com-velocity", "1.2", "0.1"]
STONES = [[(0.25, -0.3), (0.55, -0.3), (0.55, 0.1), (0.25, 0.1)], [(0.7, -0.1), (1.0, -0.1), (1.0, 0.3), (0.7, 0.3)],
          [(0.35, 0.2), (0.6, 0.2), (0.6, 0.45), (0.35, 0.45)]]


def _collection(stones: list[list[tuple[float, float]]]) -> dict[str, Any]:
    return {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"i": i}, "geometry": {"type": "Polygon", "coordinates": [[*s, s[0]]]}}
        for i, s in enumerate(stones)] + [{"type": "Feature", "properties": {}, "geometry": None}]}


@pytest.fixture
def stones_file(tmp_path: Path) -> Path:
    p = tmp_path / "stones.geojson"
    p.write_text(json.dumps(_collection(STONES)))
    return p


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict[str, Any]:
    code, out, err = _run(capsys, "regions", *STATE, "--json", *argv)
    assert code == 0, err
    return json.loads(out)  # type: ignore[no-any-return]


def _geoms(fc: dict[str, Any]) -> list[Any]:
    return [Polygon() if f["geometry"] is None else shape(f["geometry"]) for f in fc["features"]]


def test_next_step_regions_are_the_free_ones_on_the_stones(capsys: pytest.CaptureFixture[str], stones_file: Path) -> None:
    free = _json(capsys)
    held = _json(capsys, "--footholds", str(stones_file))
    assert held["constrain"] == free["constrain"] == "next"
    union = shapely.union_all([Polygon(s) for s in STONES])
    chord = 1e-4 * cap.presets.anthropomorphic().l_max
    for f_free, f_held, g_free, g_held in zip(free["features"], held["features"], _geoms(free), _geoms(held), strict=True):
        want = g_free.intersection(union)
        # the margin is the exact area; the polygons are inscribed (chord tolerance), as without the stones
        assert abs(f_held["properties"]["margin"] - want.area) <= 2 * chord * (want.length + union.length) + 1e-12
        assert g_held.symmetric_difference(want).area <= 2 * chord * (want.length + union.length) + 1e-12
        assert f_held["properties"]["margin"] <= f_free["properties"]["margin"] + 1e-12
    assert held["capturable"] and held["steps_to_capture"] == 1


def test_every_step_regions_lie_in_the_next_step_ones_and_equal_the_library(capsys: pytest.CaptureFixture[str],
                                                                           stones_file: Path) -> None:
    nxt = _json(capsys, "--footholds", str(stones_file), "--n-max", "3")
    every = _json(capsys, "--footholds", str(stones_file), "--constrain", "all", "--n-max", "3")
    assert every["constrain"] == "all" and every["inf_depth"] >= 3 and every["inf_bound"] >= 0.0
    model = cap.presets.anthropomorphic()
    state = cap.State(com=(0.0, 0.0), com_velocity=(1.2, 0.1))
    lib = model.capture_regions(state, n_max=3, footholds=[Polygon(s) for s in STONES], constrain="all")
    tol = 1e-9
    for f_all, f_next, g_all, g_next, n in zip(every["features"], nxt["features"], _geoms(every), _geoms(nxt),
                                               lib.n_values, strict=True):
        p = f_all["properties"]
        assert p["margin"] == pytest.approx(lib.margin(n), abs=1e-12)
        assert p["outer_margin"] == pytest.approx(lib.outer_margin(n), abs=1e-12)
        assert p["margin"] <= p["outer_margin"] + tol
        assert p["margin"] <= f_next["properties"]["margin"] + 1e-6  # every step on a stone: fewer footholds
        # the inner regions lie in the true next-step regions, whose display polygons are inscribed (chord tolerance)
        assert g_all.difference(g_next.buffer(3e-4 * model.l_max)).area <= 1e-12
    assert every["capturable"] == (every["steps_to_capture"] is not None or every["margins"]["inf"] > 0)
    assert every["steps_to_capture"] == lib.steps_to_capture


def test_capturable_beyond_n_max_with_every_step_on_a_stone(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """A row of stones 0.5 m apart ahead of a 1.4 m/s state: no one-step plan (the 1-step region is empty), but the
    ∞ level holds footholds (plans of more steps, every one on a stone). So steps_to_capture is null and capturable
    is true, not "not capturable"; the library says the same."""
    row = [[(0.25 + 0.5 * i, -0.1), (0.45 + 0.5 * i, -0.1), (0.45 + 0.5 * i, 0.1), (0.25 + 0.5 * i, 0.1)] for i in range(4)]
    p = tmp_path / "row.geojson"
    p.write_text(json.dumps(_collection(row)))
    argv = ["--com", "0", "0", "--com-velocity", "1.4", "0", "--footholds", str(p), "--constrain", "all", "--n-max", "1"]
    code, out, err = _run(capsys, "regions", *argv, "--json")
    assert code == 0, err
    fc = json.loads(out)
    model = cap.presets.anthropomorphic()
    lib = model.capture_regions(cap.State(com=(0.0, 0.0), com_velocity=(1.4, 0.0)), n_max=1,
                                footholds=[Polygon(s) for s in row], constrain="all")
    assert lib.steps_to_capture is None and lib[1].is_empty and lib.margin(math.inf) > 0.01
    assert fc["features"][0]["geometry"] is None and fc["margins"]["inf"] == pytest.approx(lib.margin(math.inf), abs=1e-12)
    assert fc["steps_to_capture"] is None and fc["capturable"] is True
    code, out, err = _run(capsys, "regions", *argv)
    assert code == 0 and f"more than 1 (at most {lib.inf_depth}), every step on a stone" in out


def test_text_output_and_png_show_the_stones(capsys: pytest.CaptureFixture[str], stones_file: Path, tmp_path: Path) -> None:
    png = tmp_path / "r.png"
    code, out, err = _run(capsys, "regions", *STATE, "--footholds", str(stones_file), "--constrain", "all", "--png", str(png))
    assert code == 0, err
    assert "3 foothold polygon(s), every step on them" in out and "outer margin" in out
    import matplotlib.image

    img = matplotlib.image.imread(png)[..., :3]
    tan = np.all(np.abs(img - np.array([0xE3, 0xD5, 0xB8]) / 255.0) < 0.02, axis=-1)
    assert tan.sum() > 2000  # the stones' fill is drawn (a stone of 0.3 x 0.4 m is thousands of pixels)


@pytest.mark.parametrize("content, word", [
    ("{not json", "not valid JSON"),
    ('{"type": "Point", "coordinates": [0, 0]}', "is a Point"),
    ('{"type": "FeatureCollection", "features": []}', "holds no Polygon"),
    ('{"type": "FeatureCollection"}', 'no list "features"'),
    ('[1, 2]', "not a GeoJSON object"),
    ('{"type": "Polygon", "coordinates": "abc"}', "not a valid GeoJSON Polygon"),
    ('{"type": "Polygon", "coordinates": [[[0, 0], [1, 1], [1, 0], [0, 1], [0, 0]]]}', "not a valid polygon"),
    ('{"type": "Polygon", "coordinates": [[[0, 0], [NaN, 0], [1, 1], [0, 0]]]}', "NaN"),
    ('{"type": "Polygon", "coordinates": [[[0, 0], [1e12, 0], [1, 1], [0, 0]]]}', "COORD_MAX"),
    ('{"type": "Polygon", "coordinates": [[[0, 0], [Infinity, 0], [1, 1], [0, 0]]]}', "Infinity"),
    ('{"type": "Polygon", "coordinates": [[[0, 0], [1e300, 0], [1, 1], [0, 0]]]}', "COORD_MAX"),
    ('{"type": "GeometryCollection", "geometries": [' * 6 + ']}' * 6, "nested deeper"),
])
def test_bad_footholds_files_are_refused_in_one_line(capsys: pytest.CaptureFixture[str], tmp_path: Path, content: str,
                                                    word: str) -> None:
    p = tmp_path / "bad.geojson"
    p.write_text(content)
    code, out, err = _run(capsys, "regions", *STATE, "--footholds", str(p))
    assert_one_line_error(code, out, err, "regions", word)
    assert "footholds" in err


def test_footholds_file_errors_and_limits(capsys: pytest.CaptureFixture[str], tmp_path: Path, stones_file: Path) -> None:
    code, out, err = _run(capsys, "regions", *STATE, "--footholds", str(tmp_path / "missing.geojson"))
    assert_one_line_error(code, out, err, "regions", "--footholds")
    assert "cannot read it" in err
    binary = tmp_path / "bin.geojson"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    code, out, err = _run(capsys, "regions", *STATE, "--footholds", str(binary))
    assert_one_line_error(code, out, err, "regions", "not UTF-8")
    big = tmp_path / "big.geojson"
    big.write_text(" " * 5_000_001)
    code, out, err = _run(capsys, "regions", *STATE, "--footholds", str(big))
    assert_one_line_error(code, out, err, "regions", "larger than")
    code, out, err = _run(capsys, "regions", *STATE, "--constrain", "all")
    assert_one_line_error(code, out, err, "regions", "--footholds")
    code, out, err = _run(capsys, "regions", *STATE, "--footholds", str(stones_file), "--constrain", "all", "--n-max", "9")
    assert_one_line_error(code, out, err, "regions", "--n-max")
    tiny = tmp_path / "tiny.geojson"  # a stone of 1e-300 m: a finite answer (zero margins) for the next step, refused
    # for every step (the stones must have an area)
    tiny.write_text('{"type": "Polygon", "coordinates": [[[0, 0], [1e-300, 0], [1e-300, 1e-300], [0, 1e-300], [0, 0]]]}')
    code, out, err = _run(capsys, "regions", *STATE, "--footholds", str(tiny), "--json")
    assert code == 0 and all(m == 0.0 for m in json.loads(out)["margins"].values()), err
    code, out, err = _run(capsys, "regions", *STATE, "--footholds", str(tiny), "--constrain", "all")
    assert_one_line_error(code, out, err, "regions", f"--footholds {tiny}: stones[0] is empty or has zero area")
    code, out, err = _run(capsys, "regions", *STATE, "--constrain", "every")
    assert code == 2 and "--constrain" in err and "Traceback" not in err
