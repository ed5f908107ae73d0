"""bench.side_by_side pairs the figures two runs print by their line and place."""

from bench.side_by_side import _ratio, figures

OLD = """
Validation, one circle
kind     p50 ms  p90 ms
-------  ------  ------
circle   12.5    20.0
line     3.0     4.5
summary: 2 kinds, 1,234 samples
"""
NEW = OLD.replace("12.5", "11.0").replace("1,234", "1,235")


def test_the_same_line_and_place_pair_and_only_numbers_move():
    a, b = figures("m", OLD), figures("m", NEW)
    assert set(a) == set(b)
    circle = [k for k in a if k[2] == "circle # #"]
    assert sorted(a[k] for k in circle) == [12.5, 20.0]
    moved = {k: (a[k], b[k]) for k in a if a[k] != b[k]}
    assert sorted(moved.values()) == [(12.5, 11.0), (1234.0, 1235.0)]
    # the last line without a figure (a title or a header) names what follows; "p50" is a word
    assert {k[1] for k in a} == {"kind p50 ms p90 ms"}


def test_lines_of_the_same_shape_are_told_apart_by_their_order():
    text = "t\ncurve 1  5.0\ncurve 2  7.0\n"
    f = figures("m", text, lines := {})
    assert f[("m", "t", "curve # #", 0, 1)] == 5.0
    assert f[("m", "t", "curve # #", 1, 1)] == 7.0
    assert lines[("m", "t", "curve # #", 1)] == "curve 2 7.0"


def test_ratio_is_new_over_old_and_none_when_it_means_nothing():
    assert _ratio(2.0, 3.0) == 1.5
    assert _ratio(0.0, 0.0) == 1.0
    assert _ratio(0.0, 1.0) is None
    assert _ratio(-1.0, 1.0) is None


def test_a_servers_banner_is_no_figure():
    assert figures("m", "Rehab Console on http://127.0.0.1:57331/ (docs)\nt\nx 1.5\n") == {
        ("m", "t", "x #", 0, 0): 1.5}
