"""One screen frame, and how the panel's sections join it.

The viewer's frame thread reads the runner's tap once a frame (app.live.tap) and hands
the panel a :class:`Frame`: the view those samples were published with and the main
run's new sample times and contact forces. The panel refreshes its own controls and
charts, then calls every registered :class:`Section` once: ``on_frame(frame)``. A
section that draws from the recording reads its own tap cursor there (at most once a
frame). ``sync(force)`` pulls changes made elsewhere into a section's controls when
the panel's are (after a refused value, a preset, a reset to defaults).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Frame:
    """``index``: the panel's frame count (1 the first; the live charts redraw on even
    ones); ``view``: the runner's view; ``t``, ``f_env``: the main run's samples new since
    the previous frame (None: the caller read none, a section then reads its own);
    ``behind``: the frame fell behind the runner by more than its read's bound."""

    index: int
    view: Any
    t: np.ndarray | None = None
    f_env: np.ndarray | None = None
    behind: bool = False


class Section:
    """A panel section (a folder or a tab built by its own module): the panel calls
    :meth:`on_frame` once a frame and :meth:`sync` with its own; both do nothing here."""

    def on_frame(self, frame: Frame) -> None:
        """Refresh what the section shows (the viewer's frame thread)."""

    def sync(self, force: bool = False) -> None:
        """Pull the runner's state into the section's controls."""


__all__ = ["Frame", "Section"]
