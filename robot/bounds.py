"""The work bounds of one request, in one place (the REST schemas import these numbers).

A request can only ask for bounded work and a bounded answer:

=============================  ===========  ==============================================
name                           value        what it bounds
=============================  ===========  ==============================================
``MAX_CHECK_POINTS``           4 000 000    internal check points of one continuous-time
                                            validation (before refinement; a request over
                                            it is refused, naming the bound)
``MAX_REFINE_POINTS``          2 000 000    extra check points refinement may add
``CHECK_CHUNK``                65 536       check points held at once (memory: ~25 MB)
``MAX_FASTEST_CHECK_POINTS``   400 000      check points of one candidate of a fastest
                                            search (it validates some 20 candidates)
``MAX_RETURNED_SAMPLES``       100 001      samples returned by one validation (more are
                                            decimated: the spacing grows, never the count)
``MIN_SAMPLE_HZ``              1            requested sample rate (density of the returned
``MAX_SAMPLE_HZ``              1000         samples only, never of the checks)
``MIN_TIME_S``                 0.1          shortest period / duration a request may give
``MIN_RAMP_S``                 0.001        shortest phase ramp but none (0): a shorter one
                                            is no ramp a device can follow, and its
                                            jerk bound (1 / ramp_s^2) overflows
``MAX_TIME_S``                 3600         longest period / duration
``MAX_CYCLES``                 1000         laps, out-and-backs or passes
``MAX_WAYPOINTS``              10 000       waypoints of a drawn curve
``MAX_GIVEN_SAMPLES``          200 000      points of a ``samples`` trajectory
``ANKLE_MAX_SAMPLES``          50 000       samples of an ankle exercise (given or made;
                                            each carries the mechanism's state)
``MAX_HEAVY_REQUESTS``         2            heavy computations at once per server (the
                                            cores here; more wait their turn in the
                                            threadpool, so health and Stop keep the GIL)
=============================  ===========  ==============================================

Memory budget of a server: at most 1 GB RSS with four of the heaviest allowed requests
sent at once (measured by ``tests/app/test_bounds.py`` against a real
server process and by ``python -m bench bounds``).
"""

from __future__ import annotations

__all__ = ["MAX_CHECK_POINTS", "MAX_REFINE_POINTS", "MAX_FASTEST_CHECK_POINTS", "CHECK_CHUNK",
           "MAX_RETURNED_SAMPLES",
           "MIN_SAMPLE_HZ", "MAX_SAMPLE_HZ", "MIN_TIME_S", "MIN_RAMP_S", "MAX_TIME_S", "MAX_CYCLES",
           "MIN_SPEED", "MAX_SPEED", "MAX_COORD_M", "MAX_RADIUS_M",
           "MAX_WAYPOINTS", "MAX_GIVEN_SAMPLES", "ANKLE_MAX_SAMPLES", "MAX_HEAVY_REQUESTS",
           "MEMORY_BUDGET_BYTES"]

MAX_CHECK_POINTS = 4_000_000
MAX_REFINE_POINTS = 2_000_000
MAX_FASTEST_CHECK_POINTS = 400_000
CHECK_CHUNK = 65_536
MAX_RETURNED_SAMPLES = 100_001
MIN_SAMPLE_HZ = 1.0
MAX_SAMPLE_HZ = 1000.0
MIN_TIME_S = 0.1
MIN_RAMP_S = 0.001
MAX_TIME_S = 3600.0
MAX_CYCLES = 1000
#: largest |x| or |y| of any point of a trajectory, metres (far beyond any leg, far from
#: overflow), and the largest circle radius (an exercise, not a coordinate)
MAX_COORD_M = 10.0
MAX_RADIUS_M = 2.0
#: playback and run speed factors (a 20 s round takes 200 s at the slowest, 2 s at the
#: fastest); below the minimum a played duration would overflow to infinity
MIN_SPEED = 0.1
MAX_SPEED = 10.0
MAX_WAYPOINTS = 10_000
MAX_GIVEN_SAMPLES = 200_000
ANKLE_MAX_SAMPLES = 50_000
MAX_HEAVY_REQUESTS = 2
MEMORY_BUDGET_BYTES = 1_000_000_000
