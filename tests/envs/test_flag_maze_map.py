import numpy as np
import pytest

from planshape.envs import ACTION_NAMES, FlagMap, MapError, builtin_map_names, load_map, parse_map
from planshape.envs.flag_maze import render_ansi
from planshape.errors import ConfigurationError, PlanshapeError
from planshape.resources import domains_path

# The picture of the issue (the spec); the renderer must reproduce it (trailing spaces aside).
SPEC_PICTURE = """\
    0 1 2 3 4 5 6 7 8 9 0 1 2 3 4 5 6 7
   +-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+
 0 |. . . . . A|. . . . . . .|. . . . .|
   + + + + + + + + + + + + + + + + + + +
 1 |. . . . . .|. . . . . . .|. . . . .|
   + + + + + + + + + + + + + + + + + + +
 2 |. . . . . .|. B . . . . .|. . . . .|
   + + + + + + +-+-+-+ + + + + + + + + +
 3 |. . . . . . . . .|. . . .|. . F . .|
   +-+-+-+-+ +-+ + + + + + + + + + + + +
 4 |. . . . . .|. . .|. . . .|. . . . .|
   + + + + + + + + + + + + + + + + + + +
 5 |. . . . S . . . . . . . .|. . . . .|
   + + + + + + + + + + + + + + + + + + +
 6 |. . . . . .|. . .|. . . .|. . . . .|
   +-+ +-+-+-+-+ + + + + + + + + + + + +
 7 |. . . . . .|. . .|. . . .|. . . . .|
   + + + + + + + + + + + + + + + + + + +
 8 |. . . D . .|. . .|. . . .|. . . . .|
   + + + + + + +-+ +-+-+-+-+-+ + + + + +
 9 |. . . . . .|. . . . . . .|. . . . .|
   + + + + + + + + + + + + + + + + + + +
10 |. . . . . .|. . . . . C .|. . . . .|
   + + + + + + + + + + + + + + + + + + +
11 |. G . . . .|. . . . . . . . . . . .|
   + + + + + + + + + + + + + + + + + + +
12 |. . . . . .|. . . . . . .|. . . . E|
   +-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+
"""

AREAS = {
    "roomA": [((0, 3), (0, 5))],
    "roomB": [((0, 2), (6, 12)), ((3, 8), (9, 12))],
    "hallB": [((3, 8), (6, 8))],
    "hallA": [((4, 6), (0, 5))],
    "roomD": [((7, 12), (0, 5))],
    "roomC": [((9, 12), (6, 12))],
    "roomE": [((0, 12), (13, 17))],
}


def test_builtin_maps():
    assert set(builtin_map_names()) >= {"correct", "plan-too-long", "merged-hall"}
    for name in builtin_map_names():
        assert isinstance(load_map(name), FlagMap)


def test_correct_map_matches_area_spec(correct_map):
    m = correct_map
    assert (m.rows, m.cols, m.n_cells) == (13, 18, 234)
    for area, blocks in AREAS.items():
        for (r0, r1), (c0, c1) in blocks:
            for r in range(r0, r1 + 1):
                for c in range(c0, c1 + 1):
                    assert m.area_at(r, c) == area, (r, c)
    assert m.start == (5, 4) and m.goal == (11, 1)
    assert {f.letter: f.position for f in m.flags} == {
        "A": (0, 5),
        "B": (2, 7),
        "C": (10, 11),
        "D": (8, 3),
        "E": (12, 17),
        "F": (3, 15),
    }
    assert m.flag_names == ("flaga", "flagb", "flagc", "flagd", "flage", "flagf")
    assert m.flag_labels == ("flagA", "flagB", "flagC", "flagD", "flagE", "flagF")
    assert set(m.area_names) == {a.lower() for a in AREAS}


def test_ansi_picture_matches_spec(correct_map):
    assert render_ansi(correct_map) == SPEC_PICTURE


def test_arrays(correct_map):
    m = correct_map
    assert m.next_cell.shape == (234, 8) and m.next_cell.dtype == np.int32
    assert m.flag_of_cell.shape == (234,) and (m.flag_of_cell >= 0).sum() == 6
    assert m.area_of_cell.max() == len(m.area_names) - 1
    assert m.flag_of_cell[m.cell(2, 7)] == 1
    with pytest.raises(ValueError):
        m.next_cell[0, 0] = 5  # read-only: one model of the map, nobody edits it


def move(m, pos, action):
    return m.position(m.next_cell[m.cell(*pos), ACTION_NAMES.index(action)])


@pytest.mark.parametrize(
    ("pos", "action", "expected"),
    [
        # border
        ((0, 0), "N", (0, 0)),
        ((0, 0), "NW", (0, 0)),
        ((0, 0), "W", (0, 0)),
        ((12, 17), "SE", (12, 17)),
        ((12, 17), "E", (12, 17)),
        # free moves inside an area
        ((5, 4), "NE", (4, 5)),
        ((5, 4), "SW", (6, 3)),
        ((0, 0), "SE", (1, 1)),
        # doors, orthogonally
        ((6, 1), "S", (7, 1)),
        ((7, 1), "N", (6, 1)),
        ((3, 4), "S", (4, 4)),
        ((3, 5), "E", (3, 6)),
        ((5, 5), "E", (5, 6)),
        ((5, 8), "E", (5, 9)),
        ((8, 7), "S", (9, 7)),
        ((11, 12), "E", (11, 13)),
        # walls
        ((6, 2), "S", (6, 2)),
        ((4, 5), "E", (4, 5)),
        ((4, 12), "E", (4, 12)),
        ((2, 5), "E", (2, 5)),
        # no diagonal squeeze through a door
        ((6, 2), "SW", (6, 2)),
        ((6, 0), "SE", (6, 0)),
        ((6, 1), "SW", (6, 1)),
        ((6, 1), "SE", (6, 1)),
        ((4, 5), "SE", (4, 5)),
        ((6, 5), "NE", (6, 5)),
        ((4, 6), "SE", (5, 7)),  # inside hallB diagonals are free
        ((10, 12), "SE", (10, 12)),
        # no corner cutting round the end of a wall
        ((2, 5), "SE", (2, 5)),  # (2,5)-(2,6) is a wall, (3,5)-(3,6) the door
        ((4, 5), "NE", (4, 5)),
        ((3, 4), "SE", (3, 4)),  # (3,5)-(4,5) is a wall
        ((2, 8), "SE", (2, 8)),  # wall between hallB (3,8) and roomB (3,9)
        ((2, 9), "SW", (2, 9)),
    ],
)
def test_wall_and_diagonal_rules(correct_map, pos, action, expected):
    assert move(correct_map, pos, action) == expected


def test_variant_maps():
    ptl = load_map("plan-too-long")
    assert move(ptl, (4, 12), "E") == (4, 13)
    assert move(ptl, (4, 13), "W") == (4, 12)
    assert move(ptl, (3, 12), "SE") == (3, 12)
    merged = load_map("merged-hall")
    assert "hall" in merged.area_names and "halla" not in merged.area_names
    assert move(merged, (4, 5), "E") == (4, 6)
    assert move(merged, (4, 5), "SE") == (5, 6)
    assert move(merged, (3, 5), "SE") == (3, 5)  # (3,5)-(4,5) still a roomA wall


def test_area_adjacency(correct_map):
    pairs = {frozenset(p) for p in correct_map.area_adjacency()}
    assert pairs == {
        frozenset(p)
        for p in [
            ("halla", "hallb"),
            ("hallb", "roomc"),
            ("roomc", "roome"),
            ("hallb", "roomb"),
            ("hallb", "rooma"),
            ("rooma", "halla"),
            ("halla", "roomd"),
        ]
    }


def test_custom_map_file(tmp_path):
    text = domains_path("flag_maze/correct.map").read_text()
    path = tmp_path / "mine.map"
    path.write_text(text.replace("goal 11,1", "goal 12,0"))
    m = load_map(path)
    assert m.goal == (12, 0)
    assert load_map(str(path)).goal == (12, 0)


SMALL = """\
area a left
area b right
grid
aab
aab
end
door 0,1 0,2
flag A 1,0
start 0,0
goal 1,2
"""


def test_parse_small_map():
    m = parse_map(SMALL)
    assert (m.rows, m.cols) == (2, 3)
    assert m.flag_names == ("flaga",)
    assert move(m, (0, 1), "E") == (0, 2)
    assert move(m, (1, 1), "E") == (1, 1)


@pytest.mark.parametrize(
    ("text", "line", "fragment"),
    [
        (SMALL.replace("grid\n", "grid\nbogus row\n"), 4, "no spaces"),
        (SMALL.replace("aab\naab", "aab\naa"), 5, "has 2 cells"),
        (SMALL.replace("aab\naab", "aab\naxb"), 5, "not in the area legend"),
        (SMALL.replace("door 0,1 0,2", "door 0,0 0,2"), 7, "not orthogonally adjacent"),
        (SMALL.replace("door 0,1 0,2", "door 0,0 0,1"), 7, "same area"),
        (SMALL.replace("door 0,1 0,2", "door 0,1 0,9"), 7, "outside"),
        (SMALL.replace("flag A 1,0", "flag A 1;0"), 8, "row,col"),
        (SMALL.replace("start 0,0", "begin 0,0"), 9, "unknown directive"),
        (SMALL.replace("area b right", "area a right"), 2, "already defined"),
        (SMALL + "start 0,1\n", 11, "twice"),
        (SMALL.replace("end\n", ""), 6, "'end' line of the grid missing"),
    ],
)
def test_malformed_map_names_file_and_line(tmp_path, text, line, fragment):
    path = tmp_path / "bad.map"
    path.write_text(text)
    with pytest.raises(MapError) as info:
        load_map(path)
    assert info.value.line == line
    assert f"{path}:{line}" in str(info.value)
    assert fragment in str(info.value)
    assert isinstance(info.value, ConfigurationError) and isinstance(info.value, PlanshapeError)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        (SMALL.replace("goal 1,2\n", ""), "no 'goal'"),
        (SMALL.split("end")[0], "not closed"),
    ],
)
def test_malformed_map_without_line(text, fragment):
    with pytest.raises(MapError, match=fragment):
        parse_map(text, source="x.map")


def test_unknown_map_name():
    with pytest.raises(ConfigurationError, match="'nowhere'.*built-in maps: .*correct"):
        load_map("nowhere")
    with pytest.raises(ConfigurationError, match="does not exist"):
        load_map("/no/such/file.map")
