"""Typed parameters of the PyBullet backend. Defaults are the values the benchmarks and episodes use."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from world.errors import InvalidParameterError


@dataclass(frozen=True)
class SimParams:
    """Simulation settings (pybullet_cloth.md §1, §3, §4, §8 give the measured reasons)."""

    dt_s: float | None = None  # physics step; None = 1/500 (1/1000 with self_collision): 1/240 explodes >= 375 nodes
    self_collision: bool = False  # folded layers rest on each other; costs ~2.5x and needs dt 1/1000 in piles
    collision_margin_m: float = 0.005  # rest height above the mattress = margin; folded-layer gap ~2x margin
    grasp_radius_m: float = 0.03  # nodes within this distance of the TCP are anchored (3-4 nodes at 2.5 cm spacing)
    single_layer_factor: float = 1.5  # keep nodes within factor*radius of the seed in the *rest* shape (one layer)
    # ... unless the grasp asks for every layer (Robot.set_gripper all_layers: a fold's, a move's) and the grasped
    # nodes lie in a flat stack (height spread below this): then every layer between the fingers (a folded
    # garment's second fold must carry both layers of the first); 0 = always one layer
    stack_grasp_height_m: float = 0.02
    gripper_actuation_s: float = 0.3  # robot time to close/open a gripper (reference: sleep 0.3 s, close, ...)
    freeze_at_rest: bool = True  # skip physics while the cloth rests and nothing holds it (the big speed-up)
    rest_mean_speed_mps: float = 0.01  # rest: mean node speed below this ...
    rest_max_speed_mps: float = 0.10  # ... and max node speed below this ...
    rest_checks: int = 3  # ... for this many consecutive checks at 60 Hz
    settle_timeout_s: float = 4.0  # longest settle after a drop (robot time)
    max_strain: float = 3.0  # watchdog: edge strain L/L0 - 1 above this = exploded
    max_extent_m: float = 2.0  # watchdog: |coordinate| above this = exploded
    reset_drop_height_m: tuple[float, float] = (0.40, 0.45)  # reference gen_random_scene release height
    reset_lift_s: float = 0.8  # time to lift the grasped point to the release pose
    reset_hold_s: float = 0.3  # hang still before the drop
    reset_sweep_m: float = 0.2  # horizontal swing before letting go (the reference sweeps the pile after the drop)
    reset_sweep_s: float = 0.4  # swing duration; the release speed is 2 * sweep / duration
    reset_random_pose: bool = True  # random flat yaw/shift before the reset grasp (still seeded)

    @property
    def physics_dt_s(self) -> float:
        if self.dt_s is not None:
            return self.dt_s
        return 1.0 / 1000.0 if self.self_collision else 1.0 / 500.0

    def validate(self) -> "SimParams":
        ranges = {
            "collision_margin_m": (0.001, 0.02), "grasp_radius_m": (0.005, 0.08), "single_layer_factor": (1.0, 5.0),
            "stack_grasp_height_m": (0.0, 0.1),
            "gripper_actuation_s": (0.0, 2.0), "rest_mean_speed_mps": (1e-4, 0.1), "rest_max_speed_mps": (1e-3, 1.0),
            "settle_timeout_s": (0.1, 30.0), "max_strain": (0.5, 100.0), "max_extent_m": (0.5, 10.0),
            "reset_lift_s": (0.1, 5.0), "reset_hold_s": (0.0, 5.0),
            "reset_sweep_m": (0.0, 0.5), "reset_sweep_s": (0.05, 3.0),
        }
        for key, (lo, hi) in ranges.items():
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and lo <= v <= hi):
                raise InvalidParameterError(f"sim.{key}", v, f"a number in [{lo}, {hi}]")
        if self.dt_s is not None and not (isinstance(self.dt_s, (int, float)) and 1e-4 <= self.dt_s <= 1 / 400):
            raise InvalidParameterError("sim.dt_s", self.dt_s, "None or a step in [1e-4, 1/400] s (1/240 explodes)")
        h = self.reset_drop_height_m
        ok = isinstance(h, (tuple, list)) and len(h) == 2 and all(isinstance(v, (int, float)) for v in h)
        if not ok or not (0.1 <= h[0] <= h[1] <= 0.6):
            raise InvalidParameterError("sim.reset_drop_height_m", self.reset_drop_height_m, "0.1 <= lo <= hi <= 0.6")
        for key in ("self_collision", "freeze_at_rest", "reset_random_pose"):
            if not isinstance(getattr(self, key), bool):
                raise InvalidParameterError(f"sim.{key}", getattr(self, key), "True or False")
        if not isinstance(self.rest_checks, int) or not 1 <= self.rest_checks <= 20:
            raise InvalidParameterError("sim.rest_checks", self.rest_checks, "an int in [1, 20]")
        return self

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))
