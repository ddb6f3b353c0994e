"""Inference policy: masked sampling, 45,000 cross pairs, selection, next-best candidates, baselines, bf16."""

import numpy as np
import pytest
import torch

from models.action import Primitive
from models.baselines import MaxValueMapPolicy, OnlyFlingsPolicy
from models.config import get_config
from models.network import BiMaMaNet
from models.policy import BiMaMaPolicy, Max, NetRunner, TopN, preprocess
from models.sampling import sample_without_replacement
from world.types import Observation, network_intrinsics

torch.set_num_threads(1)
H, W = 64, 96


@pytest.fixture(scope="module")
def net():
    torch.manual_seed(0)
    return BiMaMaNet(get_config("cpu", image_height=H, image_width=W)).eval()


@pytest.fixture
def image():
    return np.random.default_rng(1).random((2, H, W)).astype(np.float32)


def test_sampling_without_replacement_never_draws_zero_weights():
    rng = np.random.default_rng(0)
    w = rng.random((20, 8, 8))
    w[:, :, :4] = 0
    for _ in range(20):
        idx = sample_without_replacement(w, 150, rng)
        assert len(idx) == 150 and len(set(idx.tolist())) == 150
        assert np.all(w.reshape(-1)[idx] > 0)
    sparse = np.zeros((20, 8, 8))
    sparse[3, 2, 1] = sparse[5, 0, 0] = 0.1
    assert sorted(sample_without_replacement(sparse, 150, rng).tolist()) == [3 * 64 + 2 * 8 + 1, 5 * 64]
    assert len(sample_without_replacement(np.zeros(5), 3, rng)) == 0
    peaked = np.full(100_000, 1e-12)
    peaked[:3] = 1.0  # the inverse-CDF rounds find only the peaks; the exact fallback completes the draw
    idx = sample_without_replacement(peaked, 150, rng)
    assert len(set(idx.tolist())) == 150 and set(idx[:3].tolist()) == {0, 1, 2}


def test_sampling_matches_successive_sampling_probabilities():
    rng = np.random.default_rng(1)
    w = np.array([0.5, 0.3, 0.2, 0.0])
    counts = {}
    for _ in range(4000):
        key = tuple(sorted(sample_without_replacement(w, 2, rng).tolist()))
        counts[key] = counts.get(key, 0) + 1
    # P({0,1}) = .5*.3/.5 + .3*.5/.7, P({0,2}) = .5*.2/.5 + .2*.5/.8, P({1,2}) = the rest
    expected = {(0, 1): 0.3 + 0.15 / 0.7, (0, 2): 0.2 + 0.125}
    expected[(1, 2)] = 1 - sum(expected.values())
    assert set(counts) == set(expected)
    for key, p in expected.items():
        assert counts[key] / 4000 == pytest.approx(p, abs=0.03)


def test_sampling_prefers_high_weights():
    rng = np.random.default_rng(0)
    w = np.full(1000, 1e-3)
    w[:10] = 1.0
    hits = sum(int((sample_without_replacement(w, 10, rng) < 10).sum()) for _ in range(50))
    assert hits > 0.8 * 500


def test_pair_grid_equals_the_pair_head(net):
    for m in net.pair_head.modules():  # non-trivial BatchNorm statistics, so the folding is exercised
        if isinstance(m, torch.nn.BatchNorm1d):
            m.running_mean.normal_()
            m.running_var.uniform_(0.5, 2.0)
    da, db = torch.randn(7, 13), torch.randn(5, 13)
    with torch.inference_mode():
        ref = torch.sigmoid(net.pair_head(da.repeat_interleave(5, 0), db.repeat(7, 1)))
        torch.testing.assert_close(NetRunner(net, "fp32").pair_grid(da, db), ref, atol=1e-5, rtol=1e-5)
        assert float((NetRunner(net, "bf16").pair_grid(da, db) - ref).abs().max()) < 0.02
    net.to(memory_format=torch.contiguous_format)


def test_all_cross_pairs_scored_and_max_order(net, image):
    prop = BiMaMaPolicy(net, seed=0).propose(image, primitive=Primitive.PICK_AND_PLACE)
    assert prop.n_candidates == 2 * 150 * 150
    acts = [next(prop) for _ in range(200)]
    scores = [a.score for a in acts]
    assert scores == sorted(scores, reverse=True)
    assert [a.rank for a in acts] == list(range(200))
    assert all(a.primitive == Primitive.PICK_AND_PLACE for a in acts)


def test_candidates_respect_reachability_masks(net, image):
    rng = np.random.default_rng(2)
    reach = np.zeros((2, 20, H, W), dtype=bool)
    reach[0, :, :, : W // 2] = rng.random((20, H, W // 2)) < 0.5  # left arm: image-left half, sparse
    reach[1, :, :, W // 2:] = True
    reach[1, 3] = False  # right arm cannot use rotation 3
    prop = BiMaMaPolicy(net, seed=0).propose(image, reach, primitive=Primitive.FLING)
    n = 0
    for a in prop:
        arm_of = {"left": 0, "right": 1}
        for pose, arm in zip((a.pose1, a.pose2), a.arms):
            assert reach[arm_of[arm], pose.h, pose.v, pose.u], (a, arm)
        n += 1
    assert n == prop.n_candidates == 45000


def test_masks_with_too_few_entries_and_empty_masks(net, image):
    reach = np.zeros((2, 20, H, W), dtype=bool)
    reach[0, 0, 10, 10:15] = True  # 5 left entries
    reach[1, 1, 20, 60:63] = True  # 3 right entries
    prop = BiMaMaPolicy(net, seed=0).propose(image, reach, primitive=Primitive.DRAG)
    assert prop.n_candidates == 5 * 3 * 2
    empty = BiMaMaPolicy(net).propose(image, np.zeros((2, 20, H, W), bool), primitive=Primitive.FLING)
    assert empty.n_candidates == 0 and list(empty) == []


def test_top_n_picks_among_the_best():
    scores = np.arange(100, dtype=float)
    order = list(TopN(n=5, seed=3).order(scores))
    assert order[0] in {95, 96, 97, 98, 99} and sorted(order) == list(range(100))
    assert list(Max().order(scores))[:3] == [99, 98, 97]


def test_done_and_observation_input(net):
    obs = Observation(gray=np.full((H, W), 100, np.uint8), depth_m=np.full((H, W), 1.0, np.float32),
                      intrinsics=network_intrinsics(), T_world_camera=np.eye(4), stamp_s=0.0)
    x = preprocess(obs)
    assert x.shape == (1, 2, H, W) and x[0, 1, 0, 0] == pytest.approx(0.625)
    prop = BiMaMaPolicy(net).propose(obs, primitive=Primitive.DONE)
    a = prop.best()
    assert a.primitive == Primitive.DONE and a.pose1 is None and 0 <= a.score <= 1
    assert prop.primitive_probs.shape == (5,) and prop.primitive_probs.sum() == pytest.approx(1, abs=1e-5)


def test_max_value_map_baseline_keeps_poses_apart(net, image):
    for prim, radius in ((Primitive.FLING, 32), (Primitive.PICK_AND_PLACE, 4)):
        prop = MaxValueMapPolicy(net, max_candidates=5).propose(image, primitive=prim)
        acts = list(prop)
        assert len(acts) == 5
        for a in acts:
            assert (a.pose1.u - a.pose2.u) ** 2 + (a.pose1.v - a.pose2.v) ** 2 > radius ** 2
        assert len({(a.pose1.u, a.pose1.v) for a in acts}) == 5  # next-best moves pose 1


def test_max_value_map_keeps_each_pose_inside_its_arms_reach(net, image):
    R = net.cfg.num_rotations
    reach = np.zeros((2, R, H, W), bool)
    reach[0, :, :, : W // 2] = True  # the left arm reaches the image's left half, the right arm its right half
    reach[1, :, :, W // 2:] = True
    reach[:, :, : H // 3] = False  # and neither the far third
    for prim in (Primitive.FLING, Primitive.PICK_AND_PLACE):
        acts = list(MaxValueMapPolicy(net, max_candidates=20).propose(image, reach, primitive=prim))
        assert len(acts) == 20 and [a.rank for a in acts] == list(range(20))
        for a in acts:
            for pose, arm in zip((a.pose1, a.pose2), a.arms):
                assert reach[("left", "right").index(arm), pose.h, pose.v, pose.u]
        assert all(x.score >= y.score for x, y in zip(acts, acts[1:]))  # best first over both assignments
        unmasked = list(MaxValueMapPolicy(net, max_candidates=20, use_reach=False).propose(image, reach,
                                                                                           primitive=prim))
        assert unmasked == list(MaxValueMapPolicy(net, max_candidates=20).propose(image, None, primitive=prim))
        assert any(p.v < H // 3 for a in unmasked for p in (a.pose1, a.pose2))  # the reference's ignores reach
    nothing = np.zeros((2, R, H, W), bool)
    assert list(MaxValueMapPolicy(net).propose(image, nothing, primitive=Primitive.FLING)) == []


def test_only_flings_never_chooses_other_learned_primitives(net, image):
    pol = OnlyFlingsPolicy(net, seed=0)
    for probs in np.eye(5):
        assert pol.choose_primitive(probs) in (Primitive.FLING, Primitive.DONE)
    assert pol.choose_primitive(np.eye(5)[4]) == Primitive.DONE


def test_bf16_agrees_with_fp32_on_random_weights(net, image):
    x = torch.from_numpy(image)[None]
    fp32, bf16 = NetRunner(net, "fp32"), NetRunner(net, "bf16")
    f32, p32 = fp32.encode(x)
    f16, p16 = bf16.encode(x)
    np.testing.assert_allclose(p16, p32, atol=0.05)
    m32 = torch.sigmoid(fp32.decode(f32, "fling")[0, :20])
    m16 = torch.sigmoid(bf16.decode(f16, "fling")[0, :20])
    assert float((m32 - m16).abs().max()) < 0.05
    net.to(memory_format=torch.contiguous_format)


@pytest.mark.slow
def test_compiled_agrees_with_eager(net, image):
    x = torch.from_numpy(image)[None]
    eager, comp = NetRunner(net, "fp32"), NetRunner(net, "fp32", compile=True)
    a = eager.decode(eager.encode(x)[0], "pick")
    b = comp.decode(comp.encode(x)[0], "pick")
    assert float((a - b).abs().max()) < 1e-3


def test_batchnorm_folding_is_exact(net, image):
    torch.manual_seed(3)
    for m in net.modules():
        if isinstance(m, torch.nn.BatchNorm2d):
            m.running_mean.normal_(0, 0.1)
            m.running_var.uniform_(0.5, 2.0)
            m.weight.data.uniform_(0.5, 1.5)
            m.bias.data.normal_(0, 0.1)
    x = torch.from_numpy(image)[None]
    runner = NetRunner(net, "fp32")
    assert not any(isinstance(m, torch.nn.BatchNorm2d) for m in runner.net.modules())
    with torch.inference_mode():
        logits, outs = net(x, ("place",))
    feats, probs = runner.encode(x)
    torch.testing.assert_close(runner.decode(feats, "place"), outs["place"], atol=1e-4, rtol=1e-4)
    np.testing.assert_allclose(probs, torch.softmax(logits, 1).numpy(), atol=1e-5)


def test_keep_maps_exposes_the_value_maps(net, image):
    prop = BiMaMaPolicy(net, seed=0, keep_maps=True, samples_per_map=5).propose(image, primitive=Primitive.FLING)
    m1, m2 = prop.info["value_maps"]
    assert m1.shape == (20, H, W) and m1 is m2 and 0 <= m1.min() and m1.max() <= 1
