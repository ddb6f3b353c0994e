"""The calibrated "Sufficiently Smoothed" decision: threshold rule, checkpoint round trip, policies obey it."""

import json

import numpy as np
import pytest
import torch

from models.action import PRIMITIVES, Primitive
from models.baselines import MaxValueMapPolicy, OnlyFlingsPolicy
from models.calibrate import choose_threshold, rates, rollout_points
from models.checkpoint import load_checkpoint, save_checkpoint, set_policy_config
from models.config import get_config
from models.errors import ConfigError
from models.network import BiMaMaNet
from models.policy import DONE_INDEX, BiMaMaPolicy, choose_with_done_threshold

torch.set_num_threads(1)
H, W = 64, 96


def _probs(done: float, fling_share: float = 0.7) -> np.ndarray:
    p = np.zeros(len(PRIMITIVES))
    p[DONE_INDEX] = done
    rest = 1.0 - done
    p[PRIMITIVES.index(Primitive.FLING)] = rest * fling_share
    p[PRIMITIVES.index(Primitive.PICK_AND_PLACE)] = rest * (1 - fling_share)
    return p


def test_threshold_rule_needs_p_done_and_falls_back_to_the_best_other():
    p = _probs(0.8, fling_share=0.3)  # done is the argmax
    assert choose_with_done_threshold(p, None) == Primitive.DONE
    assert choose_with_done_threshold(p, 0.8) == Primitive.DONE
    assert choose_with_done_threshold(p, 0.9) == Primitive.PICK_AND_PLACE  # 0.14 > 0.06
    assert choose_with_done_threshold(_probs(0.1), None) == Primitive.FLING
    assert choose_with_done_threshold(_probs(0.1), 0.05) == Primitive.DONE  # a low threshold can add "done"


def test_choose_threshold_bounds_false_done_on_held_out_states():
    rng = np.random.default_rng(0)
    neg = rng.uniform(0.0, 0.95, 200)  # not smoothed, some look done to the head
    pos = rng.uniform(0.9, 1.0, 30)
    p, y = np.concatenate([neg, pos]), np.concatenate([np.zeros(200, bool), np.ones(30, bool)])
    for fd in (0.0, 0.02, 0.1):
        t = choose_threshold(p, y, fd)
        assert 0.5 <= t <= 1.0 and np.mean(neg >= t) <= fd + 1e-9
    assert choose_threshold(p, y, 0.0) > neg.max()
    # nothing not-smoothed above 0.5: the threshold stays at 0.5 (only ever removes argmax "done" decisions)
    assert choose_threshold(np.array([0.1, 0.2, 0.99]), np.array([False, False, True]), 0.0) == 0.5
    probs = np.stack([_probs(x, 0.5) for x in (0.3, 0.7, 0.95)])
    r = rates(probs, np.array([False, False, True]), 0.9)
    assert r == {"n_smoothed": 1, "n_not": 2, "recall": 1.0, "false_done": 0.0}
    assert rates(probs, np.array([False, False, True]), None)["false_done"] == 0.5


def test_rollout_points_read_every_state(tmp_path):
    f = tmp_path / "r.jsonl"
    rows = [{"policy": "bimama", "probs": [_probs(0.2).tolist(), _probs(0.9).tolist()], "smooth": [0.3, 0.95, 0.9]},
            {"policy": "heuristic_exec", "smooth": [0.1]}]
    f.write_text("\n".join(json.dumps(r) for r in rows) + "\n")
    p, y = rollout_points([f])
    assert p.shape == (2, 5) and y.tolist() == [False, True]


@pytest.fixture(scope="module")
def ckpt(tmp_path_factory):
    torch.manual_seed(0)
    net = BiMaMaNet(get_config("cpu", image_height=H, image_width=W)).eval()
    path = tmp_path_factory.mktemp("cal") / "c.pt"
    save_checkpoint(path, net)
    return path


def test_threshold_round_trips_through_the_checkpoint_and_steers_every_network_policy(ckpt):
    net, info = load_checkpoint(ckpt)
    assert net.policy_config == {} and "policy" not in info
    assert BiMaMaPolicy(net).done_threshold is None  # uncalibrated: the plain argmax
    set_policy_config(ckpt, {"done_threshold": 0.97, "calibration": {"rule": "test"}})
    net, info = load_checkpoint(ckpt)
    assert info["policy"]["done_threshold"] == 0.97
    assert BiMaMaPolicy(net).done_threshold == 0.97
    assert OnlyFlingsPolicy(net).done_threshold == 0.97 and MaxValueMapPolicy(net).done_threshold == 0.97
    assert BiMaMaPolicy(net, done_threshold=None).done_threshold is None
    assert BiMaMaPolicy(net, done_threshold=0.6).done_threshold == 0.6
    with pytest.raises(ConfigError, match="done_threshold"):
        BiMaMaPolicy(net, done_threshold="argmaxx")
    with pytest.raises(ConfigError, match="done_threshold"):
        BiMaMaPolicy(net, done_threshold=1.5)
    # the head says done (0.8, its argmax): below the threshold the policy acts with the best other primitive
    image = np.random.default_rng(1).random((2, H, W)).astype(np.float32)
    for cls, t, want in ((BiMaMaPolicy, 0.9, Primitive.PICK_AND_PLACE), (BiMaMaPolicy, 0.7, Primitive.DONE),
                         (OnlyFlingsPolicy, 0.9, Primitive.FLING), (MaxValueMapPolicy, 0.9, Primitive.PICK_AND_PLACE),
                         (MaxValueMapPolicy, None, Primitive.DONE)):
        pol = cls(net, done_threshold=t)
        encode = pol.runner.encode
        pol.runner.encode = lambda x, encode=encode: (encode(x)[0], _probs(0.8, fling_share=0.3)[None])
        prop = pol.propose(image)
        assert prop.primitive == want, (cls.__name__, t)
        assert want == Primitive.DONE or prop.n_candidates > 0
    # saving the weights again (training, fine-tuning) drops the calibration: it held for the old weights only
    save_checkpoint(ckpt, net)
    assert "policy" not in load_checkpoint(ckpt)[1]
