import pytest

from planshape import ConfigurationError, canonical, canonical_set


@pytest.mark.parametrize("form", ["robot-in(roomB)", "(robot-in roomB)", " Robot-In( roomb ) ", ("ROBOT-IN", "roomB"),
                                  ["robot-in", "RoomB"]])
def test_every_spelling_is_canonical(form):
    assert canonical(form) == "robot-in(roomb)"


def test_multi_and_zero_arguments():
    assert canonical("(next-to hallA hallB)") == "next-to(halla,hallb)"
    assert canonical("handempty") == "handempty()"
    assert canonical_set(["taken(flagA)", ("taken", "flaga")]) == {"taken(flaga)"}


@pytest.mark.parametrize("bad", ["", "a(b", 3, ("x", 1), "f(a,,b)"])
def test_bad_atoms(bad):
    with pytest.raises(ConfigurationError):
        canonical(bad)
