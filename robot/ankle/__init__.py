"""The 2R1T parallel ankle mechanism of seed 003 (Jia, Che, Liu, Xiong, Huang), as a device:

* :mod:`.design`: the six design ratios (eq. 23-24) and the published values;
* :mod:`.kinematics`: geometry, inverse and forward kinematics, the generalized Jacobian;
* :mod:`.transmission`: the transmission indices and the mean index (eq. 15-22, 25);
* :mod:`.exercises`: ankle exercises in (theta, psi) and the patient's range of motion;
* :mod:`.validation`: an exercise checked at every sample and instant (ROM, inverse
  kinematics, k, plate speed and acceleration, the lift);
* :mod:`.lift`: the lift r along an exercise;
* :mod:`.motion`: an exercise as a joint motion for the player.

The design studies (Fig. 7's sensitivity, the optimisation of eq. 26) are in
:mod:`robot.design.ankle`.  The names of the first three are re-exported here.
"""

from .design import *  # noqa: F403
from .design import __all__ as _design_all
from .kinematics import *  # noqa: F403
from .kinematics import __all__ as _kinematics_all
from .transmission import *  # noqa: F403
from .transmission import __all__ as _transmission_all

__all__ = [*_design_all, *_kinematics_all, *_transmission_all]
