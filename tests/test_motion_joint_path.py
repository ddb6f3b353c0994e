"""RRT-Connect joint paths (skills.motion.joint_path) on a toy problem, and around the arms' self-collisions."""

import numpy as np
import pytest

from skills.motion.joint_path import NoPath, PathParams, densify, edge_samples, rrt_connect

LIMITS = np.array([[-1.0, 1.0], [-1.0, 1.0]])


def wall(Q):
    """Valid outside the wall x in [-0.1, 0.1] for y < 0.6 (the only way round is over the top)."""
    Q = np.atleast_2d(Q)
    return ~((np.abs(Q[:, 0]) <= 0.1) & (Q[:, 1] < 0.6))


def test_a_path_goes_round_the_wall_and_every_edge_is_valid():
    a, b = np.array([-0.5, -0.5]), np.array([0.5, -0.5])
    path = rrt_connect(a, b, LIMITS, wall, PathParams(step_rad=0.2, edge_step_rad=0.01, seed=3))
    assert np.allclose(path[0], a) and np.allclose(path[-1], b)
    dense = densify(path, 0.01)
    assert wall(dense).all()
    assert dense[:, 1].max() >= 0.6  # it went over the top
    again = rrt_connect(a, b, LIMITS, wall, PathParams(step_rad=0.2, edge_step_rad=0.01, seed=3))
    assert np.array_equal(np.vstack(path), np.vstack(again))  # seeded: the same path


def test_a_free_straight_line_is_returned_as_is_and_blocked_ends_are_refused():
    a, b = np.array([-0.5, 0.8]), np.array([0.5, 0.8])
    assert len(rrt_connect(a, b, LIMITS, wall)) == 2
    with pytest.raises(NoPath, match="start"):
        rrt_connect(np.array([0.0, 0.0]), b, LIMITS, wall)
    closed = lambda Q: np.atleast_2d(Q)[:, 0] < 0.0  # noqa: E731  (the goal side is unreachable)
    with pytest.raises(NoPath, match="goal"):
        rrt_connect(np.array([-0.5, 0.0]), np.array([0.5, 0.0]), LIMITS, closed)


def test_edge_samples_respect_the_step():
    s = edge_samples(np.zeros(3), np.array([1.0, -0.5, 0.2]), 0.1)
    assert np.allclose(s[-1], [1.0, -0.5, 0.2]) and np.abs(np.diff(np.vstack([np.zeros(3), s]), axis=0)).max() <= 0.1 + 1e-9


# towel seed 3, 2026-12-15 (fourth session): after the right quarter's one-arm fold the arms stand crossed, links 5 l
# and 4 r 10 mm apart; every straight joint path home and every straight TCP lift or sidestep out of it is refused
TANGLED_Q = np.array([-0.0358, 0.0435, -0.019, 0.8986, 1.748, 0.8302, -3.2441,
                      2.6077, -0.3407, -2.3757, 0.1311, -1.4468, 1.0925, 2.2523])


def test_home_from_tangled_arms_by_a_path_around():
    pytest.importorskip("placo")
    from skills.motion import planner_for
    from skills.motion.errors import PlanRefused
    from world.types import HOME_Q

    mp = planner_for()
    with pytest.raises(PlanRefused, match="collision"):
        mp.plan_joint(np.asarray(HOME_Q), TANGLED_Q)
    traj = mp.plan_joint_around(np.asarray(HOME_Q), TANGLED_Q, label="home around")
    assert traj.is_checked  # timed and through the same limit check as every trajectory
    assert np.allclose(traj.q[0], TANGLED_Q) and np.allclose(traj.q[-1], HOME_Q, atol=1e-6)
    assert mp.collisions.min_distance(traj.q[::5])[0].min() >= 0.005
