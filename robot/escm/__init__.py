"""The hip and knee eccentric slider-crank (ESCM) lead-screw mechanisms of seed 000.

:mod:`robot.escm.kernels` holds the scalar formulas, written once: the numpy methods of
:mod:`robot.mechanism` and the compiled validator pass (:mod:`robot._fast`) both call them.
"""
