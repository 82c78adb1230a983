"""Human motion preprocessing: from a BVH file to the :class:`HumanMotion` the solver reads.

Steps (:func:`preprocess_clip`), all vectorised over frames:

1. parse the BVH, pick the skeleton profile (given or detected) and compute world
   positions of the semantic joints (z up, x forward, y left, metres); a leading
   reference frame (the T-pose the CMU Daz conversion puts first) is dropped;
2. resample to the target rate on the grid ``t = k / fps`` inside the clip's
   duration by linear interpolation of joint *positions* (only positions are kept,
   so no rotation interpolation is needed; a bone's chord shortens between source
   frames by under 1 mm on the sample clips at 60 and 120 fps);
3. turn the clip about z so that the pelvis initially faces +x (facing = left-right
   axis of hips and shoulders x up, averaged over the first ``heading_window_s``) and
   shift it so that the initial pelvis is at x = y = 0;
4. scale about the world origin by the robot/human leg-length ratio; once the floor
   is subtracted this is the same as scaling about the floor point below the initial
   pelvis, so the feet stay on the floor;
5. estimate the floor height per frame (a robust local-linear fit through the feet's
   sole heights during contact, so that slow drift is followed) and subtract it;
6. detect foot contacts from sole height and foot speed with hysteresis and minimum
   run lengths; 5 and 6 alternate ``floor.iterations`` times.

Heights, speeds and thresholds of steps 5-6 are in the scaled (robot-size) frame.
A foot's *sole height* is min over its contact joints (the robot profile's
``retarget.foot_contact.<side>.human``, e.g. toe and ankle) of the joint's height minus
its height above the sole when the foot is flat: ``floor.clearance`` for the lowest
joint plus the joint's median height above the lowest one during contact. Its *speed*
is that of its slowest contact joint, taking the smaller of the backward and forward
differences so that contact edges are not blurred. Contact starts where the sole is
below ``height_on`` and the foot slower than ``speed_on`` and lasts while they stay
below ``height_off`` / ``speed_off``; interior gaps shorter than ``min_flight_frames``
are filled, then contacts shorter than ``min_contact_frames`` are dropped.
"""

from gmpctl.retarget.preprocess.config import (
    MIRROR_SUFFIX,
    ContactConfig,
    FloorConfig,
    PreprocessConfig,
    Preprocessed,
)
from gmpctl.retarget.preprocess.contacts import clean_runs, detect_contacts, hysteresis, rest_speeds
from gmpctl.retarget.preprocess.floor import fit_floor, floor_and_contacts
from gmpctl.retarget.preprocess.frames import (
    initial_yaw,
    leg_length,
    resample,
    robot_leg_length,
    rotate_z,
)
from gmpctl.retarget.preprocess.mirror import mirror, source_foot_skate
from gmpctl.retarget.preprocess.pipeline import (
    load_human_motion,
    load_human_motions,
    preprocess_clip,
)

__all__ = [
    "MIRROR_SUFFIX",
    "ContactConfig",
    "FloorConfig",
    "PreprocessConfig",
    "Preprocessed",
    "clean_runs",
    "detect_contacts",
    "fit_floor",
    "floor_and_contacts",
    "hysteresis",
    "initial_yaw",
    "leg_length",
    "load_human_motion",
    "load_human_motions",
    "mirror",
    "preprocess_clip",
    "resample",
    "rest_speeds",
    "robot_leg_length",
    "rotate_z",
    "source_foot_skate",
]
