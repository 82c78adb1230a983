"""Stage 6, `gmpctl play`: replay and rendering.

Public face (what other packages may import from it; loaded on first use,
:mod:`gmpctl.core.face`): ``write_video``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gmpctl.core.face import face

_FACE = {
    "write_video": "video",
}
__all__ = [
    "write_video",
]
__getattr__ = face(__name__, _FACE)

if TYPE_CHECKING:
    from gmpctl.play.video import write_video
