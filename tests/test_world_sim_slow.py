"""Longer simulation checks (``pytest -m slow``): reset statistics per garment, determinism across processes."""

import hashlib
import subprocess
import sys

import numpy as np
import pytest

from world.sim import make_sim_world
from world.types import MATTRESS_TOP_Z_M

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("garment", ["tshirt", "tshirt_unseen", "towel"])
def test_resets_are_stable_crumpled_and_in_view(garment):
    w = make_sim_world(garment)
    try:
        covs = []
        for seed in range(5):
            w.reset_scene(seed)
            X = w.ground_truth.node_positions()
            assert np.isfinite(X).all() and X[:, 2].min() > MATTRESS_TOP_Z_M - 0.005
            assert w.scene.frozen, f"seed {seed} did not settle"
            covs.append(w.coverage())
        assert all(0.2 <= c <= 0.8 for c in covs), covs
    finally:
        w.close()


_CHILD = """
import hashlib, numpy as np
from world.sim import make_sim_world
w = make_sim_world("tshirt"); w.reset_scene(11)
print(hashlib.sha1(np.ascontiguousarray(w.ground_truth.node_positions()).tobytes()).hexdigest())
"""


def test_reset_is_bit_identical_across_processes():
    w = make_sim_world("tshirt")
    try:
        w.reset_scene(11)
        here = hashlib.sha1(np.ascontiguousarray(w.ground_truth.node_positions()).tobytes()).hexdigest()
    finally:
        w.close()
    out = subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True, check=True).stdout
    assert here in out.split()
