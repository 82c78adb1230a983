"""Stage 1, `gmpctl retarget`: human BVH motion capture to robot motion.

Public face (what other packages may import from it; loaded on first use,
:mod:`gmpctl.core.face`): ``check_profile``, ``RetargetConfig``, ``run_retarget``,
``scalar``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gmpctl.core.face import face

_FACE = {
    "check_profile": "profile_check",
    "RetargetConfig": "stage",
    "run_retarget": "stage",
    "scalar": "stage",
}
__all__ = [
    "RetargetConfig",
    "check_profile",
    "run_retarget",
    "scalar",
]
__getattr__ = face(__name__, _FACE)

if TYPE_CHECKING:
    from gmpctl.retarget.profile_check import check_profile
    from gmpctl.retarget.stage import RetargetConfig, run_retarget, scalar
