"""The control panel's folders, each a section that joins the panel's frame.

- :mod:`.channel`: delay, jitter, loss, the architecture and passivity.
- :mod:`.replay`: the last 10 s of hand input replayed through the other mode.
- :mod:`.transparency`: the impedance the operator feels, live.
"""
