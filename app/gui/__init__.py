"""The viser GUI: the 3D scene, the control panel, the charts and the impact view.

Rule: presentation only. Physics rules come from :mod:`core` (never restated here);
samples come from the runner's tap, once per frame; no report writer is imported.

- :mod:`.viewer`: one client's scene and panel, refreshed at screen rate.
- :mod:`.scene`, :mod:`.panel`, :mod:`.charts`, :mod:`.impact`: what is drawn.
- :mod:`.sections`: the panel's folders (Channel, Replay, Transparency).
- :mod:`.inputs`, :mod:`.callbacks`, :mod:`.experiments`, :mod:`.downloads`: number inputs,
  the one wrapper of every control, guided experiments, the CSV export.
"""
