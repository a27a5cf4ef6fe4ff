"""yanksim app: the product around core, in five parts and one composition root.

- :mod:`app.live`: the real-time engine (the runner thread, the tap, the workers).
- :mod:`app.gui`: the viser GUI (scene, panel and its sections, charts, impact view).
- :mod:`app.web`: the web edge (FastAPI routers, the guards of both ports, the feel feed).
- :mod:`app.cli`: the ``yanksim`` command.
- :mod:`app.reports`: offline outputs (``yanksim reproduce``, figures, ``yanksim bench``).
- :mod:`app.server`: wires runner, viser and FastAPI into one process.

Depends on :mod:`core`; core never imports from here. live <- gui, web <- server;
reports and cli stand apart (docs/DESIGN.md, checked by tests/test_layout.py).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("yanksim")  # the one version string: pyproject.toml's
except PackageNotFoundError:  # running from a tree that was never installed
    __version__ = "0+unknown"
