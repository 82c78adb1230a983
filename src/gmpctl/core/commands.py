"""Velocity commands ``c = (vx, vy, yaw rate)``: random resampling for training and
piecewise-constant schedules for play and figures.

Units: vx, vy in m/s in the heading frame (:mod:`gmpctl.core.heading`), yaw rate in rad/s.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import torch
from pydantic import BaseModel, ConfigDict, Field

from gmpctl.core.errors import InputError

#: Command components, in order.
COMPONENTS = ("vx", "vy", "yaw")


class CommandConfig(BaseModel):
    """How training commands are drawn (ranges default to the robot profile's)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    vx: tuple[float, float] = Field(default=(0.0, 1.5), description="Forward range, m/s.")
    vy: tuple[float, float] = Field(default=(-0.3, 0.3), description="Lateral range, m/s.")
    yaw: tuple[float, float] = Field(default=(-0.3, 0.3), description="Yaw-rate range, rad/s.")
    resample_s: tuple[float, float] = Field(
        default=(2.0, 6.0), description="A new command is drawn after a uniform time in this range."
    )
    p_stand: float = Field(
        default=0.15, ge=0, le=1, description="Probability that a drawn command is zero."
    )
    p_forward_only: float = Field(
        default=0.4, ge=0, le=1, description="Probability that vy and yaw are zeroed."
    )

    @classmethod
    def from_profile(cls, profile: str, **overrides: object) -> CommandConfig:
        """The profile's command ranges, with ``overrides``."""
        from gmpctl.core.robot_profile import load_robot_profile

        ranges = load_robot_profile(profile).commands
        base = {
            "vx": tuple(ranges.lin_vel_x),
            "vy": tuple(ranges.lin_vel_y),
            "yaw": tuple(ranges.ang_vel_yaw),
        }
        return cls.model_validate({**base, **overrides})

    @property
    def low(self) -> torch.Tensor:
        """``(3,)`` lower bounds."""
        return torch.tensor([self.vx[0], self.vy[0], self.yaw[0]])

    @property
    def high(self) -> torch.Tensor:
        """``(3,)`` upper bounds."""
        return torch.tensor([self.vx[1], self.vy[1], self.yaw[1]])

    @property
    def scale(self) -> torch.Tensor:
        """``(3,)`` half-width of each range (at least 0.1), to normalise commands."""
        return ((self.high - self.low) / 2).clamp(min=0.1)


def sample_commands(config: CommandConfig, n: int, generator: torch.Generator) -> torch.Tensor:
    """``(n, 3)`` commands uniform in the ranges; some zeroed (standing) or forward-only."""
    u = torch.rand(n, 3, generator=generator)
    cmd = config.low + u * (config.high - config.low)
    coins = torch.rand(n, 2, generator=generator)
    cmd[coins[:, 1] < config.p_forward_only, 1:] = 0.0
    cmd[coins[:, 0] < config.p_stand] = 0.0
    return cmd


def sample_intervals(
    config: CommandConfig, n: int, fps: float, generator: torch.Generator
) -> torch.Tensor:
    """``(n,)`` frames until the next command change."""
    lo, hi = config.resample_s
    seconds = lo + torch.rand(n, generator=generator) * (hi - lo)
    return (seconds * fps).round().clamp(min=1).long()


def parse_command(text: str, what: str = "--command") -> tuple[float, float, float]:
    """``"vx,vy,yaw"`` (one to three numbers; missing ones are 0)."""
    parts = [p for p in text.replace(" ", "").split(",") if p]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if not 1 <= len(values) <= 3 or not all(v == v and abs(v) < 1e3 for v in values):
        raise InputError(f"{what} {text!r}: expected vx[,vy[,yaw]] in m/s and rad/s, e.g. 1.0,0,0")
    values += [0.0] * (3 - len(values))
    return values[0], values[1], values[2]


def parse_schedule(text: str) -> list[tuple[float, tuple[float, float, float]]]:
    """``"0:0,0,0; 2:1.0,0,0; 6:1,0,0.3"``: (start time s, command) pairs, times ascending
    and the first at 0."""
    items: list[tuple[float, tuple[float, float, float]]] = []
    for chunk in (c.strip() for c in text.split(";")):
        if not chunk:
            continue
        at, sep, command = chunk.partition(":")
        try:
            start = float(at)
        except ValueError:
            start = float("nan")
        if not sep or start != start or start < 0:
            raise InputError(
                f"--schedule item {chunk!r}: expected TIME:vx,vy,yaw with TIME >= 0 in s"
            )
        items.append((start, parse_command(command, f"--schedule item {chunk!r}:")))
    if not items or items[0][0] != 0.0:
        raise InputError(f"--schedule {text!r}: expected items TIME:vx,vy,yaw, the first at time 0")
    times = [t for t, _ in items]
    if any(b <= a for a, b in itertools.pairwise(times)):
        raise InputError(f"--schedule {text!r}: times must increase ({times})")
    return items


def schedule_frames(
    schedule: Sequence[tuple[float, tuple[float, float, float]]], n_frames: int, fps: float
) -> torch.Tensor:
    """``(n_frames, 3)`` piecewise-constant commands of a schedule."""
    out = torch.zeros(n_frames, 3)
    for start, command in schedule:
        out[round(start * fps) :] = torch.tensor(command)
    return out


#: The schedule of the README's tracking figure: stand, start, speed up, turn, stop.
DEMO_SCHEDULE: tuple[tuple[float, tuple[float, float, float]], ...] = (
    (0.0, (0.0, 0.0, 0.0)),
    (2.0, (0.5, 0.0, 0.0)),
    (6.0, (1.2, 0.0, 0.0)),
    (10.0, (1.0, 0.0, 0.3)),
    (14.0, (0.0, 0.0, 0.0)),
)
DEMO_SECONDS = 18.0
