"""Stage 6, `gmpctl play`: replay and rendering.

Public face (what other packages may import from it; loaded on first use,
:mod:`gmpctl.core.face`): ``write_video``, ``played``, ``PlayRequest``, ``Played``,
``check_request``, ``plot_tracking``, ``check_display``, ``run_viewer``,
``PlaySettings``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gmpctl.core.face import face

_FACE = {
    "write_video": "video",
    "played": "playable",
    "PlayRequest": "playable",
    "PlaySettings": "settings",
    "Played": "playable",
    "check_request": "playable",
    "plot_tracking": "tracking_plot",
    "check_display": "viewer",
    "run_viewer": "viewer",
}
__all__ = [
    "PlayRequest",
    "PlaySettings",
    "Played",
    "check_display",
    "check_request",
    "played",
    "plot_tracking",
    "run_viewer",
    "write_video",
]
__getattr__ = face(__name__, _FACE)

if TYPE_CHECKING:
    from gmpctl.play.playable import Played, PlayRequest, check_request, played
    from gmpctl.play.settings import PlaySettings
    from gmpctl.play.tracking_plot import plot_tracking
    from gmpctl.play.video import write_video
    from gmpctl.play.viewer import check_display, run_viewer
