"""The one owner of gmpctl's frame, unit and ordering conventions.

Every module that stores or exchanges poses imports these names instead of
restating them. Changing one here is a schema change (bump the schema versions
of manifests and motion logs).
"""

from __future__ import annotations

#: World frame: z up, x forward, y left (right-handed), as in the GMP paper.
WORLD_FRAME = "z-up, x-forward, y-left (right-handed)"

#: Quaternion component order everywhere in gmpctl (MuJoCo's order, scalar first).
QUAT_ORDER = "wxyz"

#: Units: SI throughout.
LENGTH_UNIT = "m"
ANGLE_UNIT = "rad"
TIME_UNIT = "s"

#: Base velocities in motion logs are expressed in the world frame; motion
#: features (the prior's input) re-express them in the heading frame.
BASE_VELOCITY_FRAME = "world"

#: The rate every stage works at unless a profile says otherwise (the paper's 50 Hz).
DEFAULT_FPS = 50.0

#: ``--profile``'s default robot; stages never assume it (each takes its robot from its
#: input's lineage). Here, not in ``robot_profile``, so the CLI reads it without loading
#: the profile models at start-up.
DEFAULT_PROFILE = "unitree_g1"

#: Gravity along world z.
GRAVITY = 9.81
