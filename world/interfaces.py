"""The world behind interfaces: a robot, a camera and (simulation only) ground truth.

Every backend (PyBullet simulation, the real YuMi, the mock) implements these. Nothing connects, loads a simulator
or touches hardware in ``__init__``; ``connect()`` does. Everything above ``world/`` talks only to these classes.
"""

from __future__ import annotations

import abc

import numpy as np

from world.types import ExecutionResult, JointTrajectory, Observation


class Robot(abc.ABC):
    """A dual-arm robot with two parallel grippers.

    Contract:
    - ``execute`` runs a *limit-checked* :class:`JointTrajectory` (``traj.is_checked``) for both arms and blocks until it
      ends or fails; an unchecked trajectory is refused with ``ExecutionResult(ok=False, reason="refused")`` and nothing
      moves. The trajectory must start within 1e-3 rad of ``joint_positions()``.
    - ``set_gripper(arm, closed, all_layers=False)`` closes or opens one gripper and blocks until it has settled;
      ``all_layers``: the grasp means to take every layer of a garment lying folded flat (a fold's or a move's
      grasp under a folded edge), not only the top one (a simulator's grasp model reads it; hardware ignores it).
    - ``holding(arm)`` tells whether that gripper holds something (cloth) now.
    - ``tension()`` is the pull in newtons between the two grippers along the hand-hand axis while both hold the cloth
      (0.0 otherwise); the fling's stretch phase reads it.
    - ``now()`` is robot time in seconds (the simulator's clock in simulation). All metrics use it.
    - ``wait(duration_s)`` lets robot time pass with the arms still (cloth settles in simulation).
    """

    control_dt_s: float = 1.0 / 250.0

    @abc.abstractmethod
    def connect(self) -> None: ...

    @abc.abstractmethod
    def disconnect(self) -> None: ...

    @abc.abstractmethod
    def joint_positions(self) -> np.ndarray:  # (14,) rad
        ...

    @abc.abstractmethod
    def execute(self, traj: JointTrajectory, *, stop_on_tension_n: float | None = None) -> ExecutionResult:
        """Run ``traj``. With ``stop_on_tension_n``, stop early (at rest) once ``tension()`` exceeds it."""

    @abc.abstractmethod
    def set_gripper(self, arm: str, closed: bool, all_layers: bool = False) -> bool:
        """Close/open; returns ``holding(arm)`` afterwards. ``all_layers``: see the class docstring."""

    @abc.abstractmethod
    def holding(self, arm: str) -> bool: ...

    @abc.abstractmethod
    def tension(self) -> float: ...

    @abc.abstractmethod
    def now(self) -> float: ...

    @abc.abstractmethod
    def wait(self, duration_s: float) -> None: ...


class Camera(abc.ABC):
    """An overhead RGB-D camera that yields :class:`Observation` in the 256x192 network view."""

    @abc.abstractmethod
    def connect(self) -> None: ...

    @abc.abstractmethod
    def capture(self) -> Observation: ...


class GroundTruth(abc.ABC):
    """Simulation-only truth, for the oracle annotator and for evaluation. Never used by a policy."""

    @abc.abstractmethod
    def node_positions(self) -> np.ndarray:  # (N, 3) world, metres
        ...

    @abc.abstractmethod
    def flat_node_positions(self) -> np.ndarray:  # (N, 3) the flat reference layout on the table
        ...

    @abc.abstractmethod
    def keypoints(self) -> dict[str, np.ndarray]:  # name -> (3,) current world position
        ...

    @abc.abstractmethod
    def triangles(self) -> np.ndarray:  # (F, 3) int node indices
        ...


class World(abc.ABC):
    """A backend bundle: robot + camera (+ ground truth in simulation) + scene reset."""

    robot: Robot
    camera: Camera
    ground_truth: GroundTruth | None = None

    @abc.abstractmethod
    def connect(self) -> None: ...

    @abc.abstractmethod
    def close(self) -> None: ...

    def reset_scene(self, seed: int) -> None:
        """Bring the garment into a new random (crumpled) state; same seed, same state. Hardware: not supported."""
        raise NotImplementedError(f"{type(self).__name__} cannot reset the scene by itself")
