"""The leg's 3D side view frames the whole machine on any canvas: a pinhole camera at the
view's position, looking along +y with the preset's vertical field of view, sees the
bench, the stand and the leg's reach (app.viewer.leg.SIDE_VIEW_SPAN_X) across the canvas."""

from __future__ import annotations

import math

import pytest

from app.viewer.leg import SIDE_VIEW, SIDE_VIEW_SPAN_X, side_view_for


def _across(position, look_at, width_px, height_px, x):
    """Where the point (x, 0, z) of the leg's plane lands across the canvas, -1..1 at its
    edges, for a camera at ``position`` looking at ``look_at`` (both at the same z, y < 0)."""
    assert position[0] == look_at[0] and position[2] == look_at[2] and position[1] < 0 == look_at[1]
    half_w = -position[1] * math.tan(math.radians(SIDE_VIEW["fov_deg"]) / 2) * width_px / height_px
    return (x - position[0]) / half_w


@pytest.mark.parametrize("size", [(1400, 516), (1200, 700), (636, 580), (396, 516), (355, 400), (300, 600)])
def test_the_side_view_shows_the_whole_machine_across_the_canvas(size):
    position, look_at = side_view_for(*size)
    for x in SIDE_VIEW_SPAN_X:
        assert abs(_across(position, look_at, *size, x)) <= 1.0, (size, position)
    # never nearer than the preset (the machine would be cut above and below)
    assert -position[1] >= -SIDE_VIEW["position"][1] - 1e-12


def test_a_wide_canvas_keeps_the_preset_and_a_narrow_one_steps_back_only_as_far_as_needed():
    assert side_view_for(1400, 516) == (SIDE_VIEW["position"], SIDE_VIEW["look_at"])
    assert side_view_for(0, 0) == (SIDE_VIEW["position"], SIDE_VIEW["look_at"])
    position, look_at = side_view_for(396, 516)
    edge = max(abs(_across(position, look_at, 396, 516, x)) for x in SIDE_VIEW_SPAN_X)
    assert 0.85 < edge <= 1.0  # the span with its tenth to spare: 1 / 1.1 of the canvas
