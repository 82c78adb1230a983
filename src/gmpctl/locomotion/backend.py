"""The physics behind the locomotion task, as a small interface.

The task (observations, rewards, resets; :mod:`gmpctl.locomotion.env`) talks to physics
only through :class:`PhysicsBackend`: reset some simulations to given states, set the
actuator controls (PD target angles), advance ``n`` substeps, read the state. Any engine
that fills these arrays can run the same task unchanged (a GPU backend, e.g. MuJoCo Warp,
implements the same methods on device arrays).

:class:`MujocoBatchBackend` is the CPU implementation: ``mujoco.batch.Batch`` steps all
simulations of one model on a thread pool (bit-identical to a plain loop at any thread
count) with live numpy views of the state; per-simulation model fields carry the domain
randomisation.
"""

from __future__ import annotations

import os
from typing import Protocol

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


class PhysicsBackend(Protocol):
    """What the locomotion task needs from a physics engine (arrays are ``(nsim, ...)``)."""

    nsim: int

    def reset(self, ids: IntArray, qpos: FloatArray, qvel: FloatArray) -> None:
        """Set the state of simulations ``ids`` and recompute their kinematics."""

    def set_ctrl(self, ctrl: FloatArray) -> None:
        """Actuator controls of every simulation, held over the next :meth:`step`."""

    def step(self, substeps: int) -> None:
        """Advance every simulation by ``substeps`` physics steps."""

    def qpos(self) -> FloatArray:
        """Generalised positions."""

    def qvel(self) -> FloatArray:
        """Generalised velocities."""

    def xpos(self) -> FloatArray:
        """Body positions, world frame."""

    def xmat(self) -> FloatArray:
        """Body orientations as row-major 3x3 matrices, ``(nsim, nbody, 9)``."""

    def actuator_force(self) -> FloatArray:
        """Actuator forces (joint torques of the PD servos) of the last substep."""

    def sensordata(self) -> FloatArray:
        """Sensor readings (contact sensors of :mod:`gmpctl.locomotion.scene`)."""


def default_threads() -> int:
    """Worker threads for physics: the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


class MujocoBatchBackend:
    """``mujoco.batch.Batch`` over ``nsim`` copies of ``model``."""

    def __init__(self, model: object, nsim: int, nthread: int | None = None) -> None:
        import mujoco
        import mujoco.batch

        self.model = model
        self.nsim = nsim
        self.nthread = nthread or default_threads()
        self.batch = mujoco.batch.Batch(model, nsim, nthread=self.nthread, persistent=True)
        self._qpos = self.batch.bind("qpos")
        self._qvel = self.batch.bind("qvel")
        self._ctrl = self.batch.bind("ctrl")
        self._stage_vel = int(mujoco.mjtStage.mjSTAGE_VEL)
        self._xpos = self.batch.bind("xpos")
        self._xmat = self.batch.bind("xmat")
        self._force = self.batch.bind("actuator_force")
        self._sensordata = self.batch.bind("sensordata")

    def reset(self, ids: IntArray, qpos: FloatArray, qvel: FloatArray) -> None:
        if len(ids) == 0:
            return
        self.batch.reset(ids, stage=0)
        self._qpos[ids] = qpos
        self._qvel[ids] = qvel
        self.batch.forward(ids, stage=self._stage_vel)

    def set_ctrl(self, ctrl: FloatArray) -> None:
        self._ctrl[:] = ctrl

    def step(self, substeps: int) -> None:
        self.batch.step(nstep=substeps, stage=self._stage_vel)
        errors = [s for s in range(self.nsim) if self.batch.error(s)]
        if errors:
            raise RuntimeError(
                f"physics failed in simulation {errors[0]}: {self.batch.error(errors[0])}"
            )

    def qpos(self) -> FloatArray:
        return np.asarray(self._qpos)

    def qvel(self) -> FloatArray:
        return np.asarray(self._qvel)

    def xpos(self) -> FloatArray:
        return np.asarray(self._xpos)

    def xmat(self) -> FloatArray:
        return np.asarray(self._xmat)

    def actuator_force(self) -> FloatArray:
        return np.asarray(self._force)

    def sensordata(self) -> FloatArray:
        return np.asarray(self._sensordata)

    def expand(self, field: str) -> FloatArray:
        """Per-simulation values of a model field (domain randomisation)."""
        return np.asarray(self.batch.expand(field))
