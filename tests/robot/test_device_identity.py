"""A leg holds its device's value, not only its id (issue 12, item 8): caches keyed on a
leg (the dynamics chain, the model) cannot hand out a device's old masses or limits after
its file is overwritten under the same id and the registry reloaded (the stale-cache bug:
``planar_chain`` kept the first thigh mass)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from robot.devices import PRESET_DIR, get_device, reload_devices, use_devices_dir
from robot.leg import make_leg
from robot.model import inverse_dynamics_hip_knee, planar_chain

LEG = dict(thigh_m=0.42, shank_m=0.33, hip_min_rad=math.radians(10), hip_max_rad=math.radians(70),
           knee_min_rad=math.radians(-110),
           knee_max_rad=math.radians(-10))


def _write(folder, thigh_mass_kg: float) -> None:
    raw = json.loads((PRESET_DIR / "llr-ro-2018.json").read_text(encoding="utf-8"))
    raw["id"] = "clinic-llr"
    raw["links"]["thigh_mass_kg"] = {"value": thigh_mass_kg, "assumed": True, "basis": "test"}
    (folder / "clinic-llr.json").write_text(json.dumps(raw), encoding="utf-8")


def _hip_torque(leg) -> float:
    q = np.array([[0.6, -0.8]])
    return float(inverse_dynamics_hip_knee(leg, q, np.zeros_like(q), np.zeros_like(q))[0, 0])


def test_an_overwritten_device_file_gives_its_new_masses_to_a_leg_made_after_the_reload(tmp_path):
    with use_devices_dir(tmp_path):
        try:
            _write(tmp_path, 4.0)
            reload_devices()
            before = make_leg(**LEG, device="clinic-llr")
            t_before = _hip_torque(before)
            _write(tmp_path, 40.0)
            reload_devices()
            after = make_leg(**LEG, device="clinic-llr")
            assert after.device.links["thigh_mass_kg"].value == 40.0
            assert after != before and after.device_id == before.device_id == "clinic-llr"
            assert planar_chain(after) != planar_chain(before)
            # 36 kg more thigh: the gravity torque at the hip grows by at least 36 kg * g *
            # (a lever of at least a tenth of the thigh at this pose)
            assert abs(_hip_torque(after) - t_before) > 36 * 9.81 * 0.042
            # the leg made before the change keeps the device it was made with
            assert before.device.links["thigh_mass_kg"].value == 4.0
            assert _hip_torque(before) == pytest.approx(t_before, rel=1e-12)
        finally:
            reload_devices()


def test_a_device_is_hashable_by_id_and_content_and_equal_devices_hash_alike():
    a = get_device("llr-ro-2018")
    reload_devices()
    b = get_device("llr-ro-2018")
    assert a is not b and a == b and hash(a) == hash(b)
    assert a != get_device("orthosis-2014")
    legs = {make_leg(**LEG, device=a), make_leg(**LEG, device=b)}
    assert len(legs) == 1
