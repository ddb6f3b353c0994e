"""Home from a posture measured after a one-side fold, with the real motion layer."""

import numpy as np
import pytest

pytest.importorskip("placo")

from skills import SkillContext  # noqa: E402
from skills.home import Home, HomeAction  # noqa: E402
from skills.testing import FakeRobot  # noqa: E402
from world.types import HOME_Q  # noqa: E402

# towel seed 1, 2026-12-15: the right arm crossed to y = +0.27 m; the straight joint path home swings its TCP down
# to z = 0.0349 m (< 0.035, refused), both arms together and one at a time
AFTER_FOLD_Q = np.array([-0.6065, -1.422, 0.9369, 0.8455, 1.8461, 1.183, 0.9295,
                         2.8435, -1.3638, -1.5231, -0.4468, -2.5007, 1.7963, 1.8036])


def test_home_lifts_high_first_when_the_joint_path_would_touch_the_table():
    from skills.planning import make_motion_backend

    plan = Home().plan(HomeAction(), SkillContext(robot=FakeRobot(), motion=make_motion_backend()),
                       q_start=AFTER_FOLD_Q)
    assert plan.notes["lifted_first"][1] == pytest.approx(0.25)
    moves = [s for s in plan.steps if hasattr(s, "traj")]
    assert np.allclose(moves[-1].traj.q[-1], HOME_Q, atol=1e-6)
    assert all(s.traj.is_checked for s in plan.steps if hasattr(s, "traj"))


# towel seed 2, 2026-12-15: the arms crossed (left TCP at y = -0.12 m, right at +0.05 m); every straight joint path
# home, with both arms or one after the other, and after lifting, collides the arms
CROSSED_Q = np.array([-2.9359, -0.4498, 2.7474, -0.135, 1.3361, 1.0412, 0.1402,
                      1.8562, -1.3312, -1.3839, 0.8425, -2.281, 1.9662, 0.2359])


def test_home_uncrosses_the_arms_with_a_sidestep_first():
    from skills.planning import make_motion_backend

    plan = Home().plan(HomeAction(), SkillContext(robot=FakeRobot(), motion=make_motion_backend()),
                       q_start=CROSSED_Q)
    arm, dy, _ = plan.notes["sidestep_first"]
    assert arm == "right" and dy == pytest.approx(0.15)
    moves = [s for s in plan.steps if hasattr(s, "traj")]
    assert np.allclose(moves[-1].traj.q[-1], HOME_Q, atol=1e-6) and all(s.traj.is_checked for s in moves)


# towel seed 3, 2026-12-15 (fourth session): arms crossed, links 5 l and 4 r 10 mm apart; no straight path leaves it
TANGLED_Q = np.array([-0.0358, 0.0435, -0.019, 0.8986, 1.748, 0.8302, -3.2441,
                      2.6077, -0.3407, -2.3757, 0.1311, -1.4468, 1.0925, 2.2523])


@pytest.mark.slow
def test_home_from_tangled_arms_takes_a_sampled_joint_path():
    from skills.errors import SkillFailure
    from skills.home import HomeParams
    from skills.planning import make_motion_backend

    ctx = SkillContext(robot=FakeRobot(), motion=make_motion_backend())
    with pytest.raises(SkillFailure):
        Home(HomeParams(plan_around=False)).plan(HomeAction(), ctx, q_start=TANGLED_Q)
    plan = Home().plan(HomeAction(), ctx, q_start=TANGLED_Q)
    moves = [s for s in plan.steps if hasattr(s, "traj")]
    assert moves[-1].label == "home (joint path around)"
    assert np.allclose(moves[-1].traj.q[-1], HOME_Q, atol=1e-6) and all(s.traj.is_checked for s in moves)


def test_a_backend_without_paths_around_refuses_them_clearly():
    from skills.errors import SkillFailure
    from skills.planning import PlanBuilder

    b = PlanBuilder("home", object(), np.asarray(HOME_Q))
    with pytest.raises(SkillFailure, match="no joint paths around"):
        b.joint_around("home", np.zeros(14), None)
