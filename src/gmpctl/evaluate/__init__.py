"""Stage 5, `gmpctl eval`: scores an evaluable artifact against its reference with the
metric library (:mod:`gmpctl.metrics`).

Public face (what other packages may import from it; loaded on first use,
:mod:`gmpctl.core.face`): ``ClipSelection``, ``EvalSettings``, ``PLOT_FILE``,
``Protocol``, ``REPORT_FILE``, ``run_eval``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gmpctl.core.face import face

_FACE = {
    "ClipSelection": "stage",
    "EvalSettings": "settings",
    "PLOT_FILE": "stage",
    "Protocol": "stage",
    "REPORT_FILE": "stage",
    "run_eval": "stage",
}
__all__ = [
    "PLOT_FILE",
    "REPORT_FILE",
    "ClipSelection",
    "EvalSettings",
    "Protocol",
    "run_eval",
]
__getattr__ = face(__name__, _FACE)

if TYPE_CHECKING:
    from gmpctl.evaluate.settings import EvalSettings
    from gmpctl.evaluate.stage import PLOT_FILE, REPORT_FILE, ClipSelection, Protocol, run_eval
