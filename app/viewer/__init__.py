"""The 3D views and the player that animates them.

* :mod:`app.viewer.base`: what every view shares: one lazily started ``viser.ViserServer``
  on loopback (its port guarded by the proxy's secret), the GUI panel's language and
  layout, the rigs' node bookkeeping.
* :mod:`app.viewer.leg`: the leg orthosis (seed 000 Fig. 1) and the patient's leg.
* :mod:`app.viewer.ankle`: the 2R1T ankle trainer (seed 003).
* :mod:`app.viewer.player`: the player: a motion played through a time law on its own
  paced thread, every change of rate a checked ramp (the state machine; no HTTP).
* :mod:`app.viewer.proxy`: viser's page, assets and websocket through the console's origin.

The controls of a player as routes are :mod:`app.playback_controls`; starting a playback
is :mod:`app.services.playback`.  Nothing is imported here: ``import app.viewer.player``
needs neither viser nor FastAPI.
"""
