"""The compiled validator pass against the one source of the ESCM formulas.

:func:`robot._fast.joint_pass` compiles the functions of :mod:`robot.escm.kernels` into
its loop, and :meth:`robot.escm.HipESCM.from_trig` /
:meth:`robot.escm.KneeESCM.from_trig` call the same functions with numpy arrays: fed
the pass's own cosines and sines, the two agree bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot._arrays import readonly
from robot._fast import N_OUT, OUT, joint_pass
from robot.devices import get_device
from robot.escm import HipESCM, KneeESCM


def _escm_vector(h: HipESCM, k: KneeESCM) -> np.ndarray:
    return np.array([1.0, math.cos(h.beta1_rad), math.sin(h.beta1_rad), h.a1_m, h.b1_m, h.r1_m,
                     k.a2_m, k.b2_m, k.c2_m, math.cos(k.beta2_rad), math.sin(k.beta2_rad),
                     k.lead_screw_m])


@pytest.mark.parametrize("design", ["orthosis-2014", "random"])
def test_the_compiled_escm_rows_are_the_kernels_bit_for_bit(design):
    rng = np.random.default_rng(3)
    if design == "random":
        h = HipESCM(0.17, 0.15, 0.19, math.radians(140.0))
        k = KneeESCM(0.1, 0.08, math.radians(70.0), 0.09, 0.42, 0.26)
    else:
        dev = get_device(design)
        h, k = HipESCM.from_device(dev), KneeESCM.from_device(dev)
    n = 4000
    l1, l2 = 0.42, 0.4
    r = rng.uniform(0.1, 0.8, n)
    th = rng.uniform(-math.pi, 0.5, n)
    p = np.column_stack([r * np.cos(th), r * np.sin(th)])
    v = rng.normal(0.0, 0.3, (n, 2))
    a = rng.normal(0.0, 1.0, (n, 2))
    out = np.empty((N_OUT, n))
    reach = np.empty(n, dtype=np.bool_)
    joint_pass(readonly(p), readonly(v), readonly(a), l1, l2, 0.6, readonly(np.zeros(15)),
               readonly(_escm_vector(h, k)), out, reach, 0, n)
    row = dict(zip(OUT, out, strict=True))
    assert reach.all()
    hs, hl = h.from_trig(row["c1"], row["s1"])
    ks, kl, d2 = k.from_trig(row["ck"], row["sk"])
    for name, want in (("hip_screw", hs), ("hip_lever", hl), ("knee_screw", ks),
                       ("knee_lever", kl), ("knee_d2", d2)):
        assert row[name].tobytes() == want.tobytes(), name
