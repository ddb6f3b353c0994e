"""The default policy until a trained BiMaMa checkpoint ships: image-only heuristic smoothing.

``models.heuristic.HeuristicSmoothingPolicy`` (towel, other garments) or, for the t-shirts,
``models.heuristic_template.TemplateSmoothingPolicy`` chooses the primitive and its first candidates; this adapter
adds the garment's flat area and template, the per-garment done threshold, the motion layer's reachability masks,
next-best fling candidates along other axes of the mask (the tree tries them when IK or the collision check rejects
one), a recentre move for a t-shirt cut by the view, and a switch of primitive when two looks in a row show that
the last action changed nothing. No ground truth is used (docs/executive.md, "Default heuristic policy in
simulation").
"""

from __future__ import annotations

import logging
import math
from dataclasses import replace
from typing import Any

import numpy as np

from executive.adapters.policy import ModelPolicy, model_reach
from executive.ports import SMOOTHED, Action

log = logging.getLogger(__name__)
# Sufficiently Smoothed at this coverage. models.heuristic uses 0.85 (real cloth); in our PyBullet world flings land
# less spread (no aerodynamic drag): the towel's coverage after a fling is 0.35-0.6, so 0.85 would never end
# smoothing. Raise it with --policy-param done_coverage=0.85 for the real robot.
DONE_COVERAGE = 0.60
# Per garment (measured, docs/executive.md "Default heuristic policy in simulation"); others use DONE_COVERAGE.
# The towel's corner flings land it at 0.83-0.96 (8 of 12 seeds within H; the plain heuristic reached 0.8 in 1 of 12).
# Since the eleventh session the towel is smoothed on to 0.92: of the towels handed to the fold below 0.92 none passed
# the fold rule (0 of 21 over two 30-trial runs), at 0.92-0.98 a quarter, at >= 0.98 two thirds; over seeds 0-29 the
# cell read 9/30 and 12.2 FPH at 0.92, 7/30 and 10.2 FPH at 0.80, 6/30 at 0.96 (more towels ran out of the horizon;
# experiments/corner_flings.yaml, docs/evaluation.md).
DONE_COVERAGE_BY_GARMENT: dict[str, float] = {"tshirt": 0.70, "tshirt_unseen": 0.70, "towel": 0.92}
# Between the corner flings (below 0.8) and done, the towel's pick-and-places are the template's unfolds first
# (corner_unfolds): 10/30 and 13.4 FPH against 9/30 and 12.2 FPH with the plain pull only (seeds 0-29, within the
# runs' noise; on, as for the t-shirt, because it lays back what the image shows missing and did not cost folds).
CUT_PX = 20  # a mask touching an image edge along more than this many px is cut off by the view: recentre it
STALE_IOU = 0.97  # a look whose mask matches the previous one this well: the last action changed nothing
STALE_LOOKS = 2  # after this many such looks in a row, ask for the other primitive (one repeat may still work)
# Garments smoothed with the template-guided policy (models.heuristic_template: the template's two top points, a
# shirt's shoulders, as the first fling grasp, unfold pick-and-places); others (the towel) use the plain heuristic.
TEMPLATE_GARMENTS = frozenset({"tshirt", "tshirt_unseen"})
FLING_BELOW = 0.5  # plain heuristic: fling below this coverage
FLING_BELOW_TEMPLATE = 0.65  # template policy: its shoulder flings keep improving a half-spread shirt
FLING_AXES_DEG = (0, 30, -30, 60, -60, 90)  # fling axes tried, relative to the mask's principal axis
# Rectangular garments: flings start at the two ends of a straight mask side as long as a side of the flat template
# (models.heuristic_corners); a corner fling spreads a half-smoothed towel where the plain one does not.
CORNER_GARMENTS = frozenset({"towel"})
CENTRE_TOL_PX = 10  # a garment this close to the flat template's centroid is not moved to bring corners into reach


class HeuristicPolicy(ModelPolicy):
    """The DEFAULT policy until a trained BiMaMa checkpoint ships: ``models.heuristic.HeuristicSmoothingPolicy``,
    image only (garment mask from the grey/depth frame, no ground truth).

    - coverage = mask area / the flat area of the episode's garment (its instruction template in
      ``trees/instructions/``, i.e. the garment model, not the simulator's state);
    - coverage >= ``done_coverage``: Sufficiently Smoothed;
    - coverage < ``fling_below``: fling at the two mask points farthest apart along the principal axis;
    - otherwise pick-and-place from the most folded-in side outwards;
    - t-shirts (``TEMPLATE_GARMENTS``): the template policy (shoulder flings, unfold pick-and-places) and the
      recentre move (``_recentre``);
    - every garment: ``_unstick``.
    Candidates are filtered by the motion layer's reachability masks; when that leaves none, the unfiltered
    candidate is returned (the skill then reports ``unreachable`` and the tree falls back to a move); when even that
    has none (a pick-and-place whose place lies outside the image), a fling.
    """

    def __init__(self, world: Any = None, garment: str = "", done_coverage: float | None = None,
                 fling_below: float | None = None, place_px: float = 30.0, inset_px: float = 4.0,
                 use_reachability: bool = True, use_template: bool = True, recentre: bool = True,
                 corner_flings: bool = True, corner_inset_px: float = 0.0, corner_unfolds: bool = True,
                 done_gap_px: float | None = None, unfold_kinds: list | tuple | None = None,
                 corner_fling_below: float = 0.92, corner_pair_edge_deg: float | None = None,
                 corner_short_edges_first: bool = True, done_max_raised: float | None = None,
                 fling_to_fold_min_iou: float = 0.6):
        super().__init__(None)
        for name, v in (("done_coverage", done_coverage), ("fling_below", fling_below),
                        ("corner_fling_below", corner_fling_below), ("done_max_raised", done_max_raised),
                        ("fling_to_fold_min_iou", fling_to_fold_min_iou)):
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 <= v <= 1.0):
                what = {"done_max_raised": "fraction", "fling_to_fold_min_iou": "template IoU"}.get(name, "coverage")
                raise ValueError(f"{name} must be a {what} in [0, 1], got {v!r}")
        for name, v in (("place_px", place_px), ("inset_px", inset_px), ("corner_inset_px", corner_inset_px)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or v < 0:
                raise ValueError(f"{name} must be a number of pixels >= 0, got {v!r}")
        for name, v in (("use_reachability", use_reachability), ("use_template", use_template),
                        ("recentre", recentre), ("corner_flings", corner_flings), ("corner_unfolds", corner_unfolds),
                        ("corner_short_edges_first", corner_short_edges_first)):
            if not isinstance(v, bool):
                raise ValueError(f"{name} must be true or false, got {v!r}")
        if done_gap_px is not None and (isinstance(done_gap_px, bool) or not isinstance(done_gap_px, (int, float))
                                        or done_gap_px <= 0):
            raise ValueError(f"done_gap_px must be a number of pixels > 0 (or null: no shape check), got {done_gap_px!r}")
        from models.heuristic_template import UNFOLD_KINDS, check_unfold_kinds

        # the unfolds' picks in the order tried (models.heuristic_template.UNFOLD_KINDS)
        self.unfold_kinds = check_unfold_kinds(UNFOLD_KINDS if unfold_kinds is None else unfold_kinds)
        # towel: a corner fling first, not a pull, below this coverage (its done coverage, 0.92, since the
        # fourteenth session; 0.8 before). Pulls of a spread towel (0.80-0.92) gain +0.014 coverage at the median;
        # flings there threw towels back to 0.5 while diagonals and long edges were flung as often as short edges,
        # but with short edges first (CornerFlingPolicy.short_edges_first) towels passed 10/30 (seeds 30-59) and
        # 11/30 (seeds 0-29) against 6/30 at 0.8 (docs/evaluation.md)
        self.corner_fling_below = corner_fling_below
        if corner_pair_edge_deg is not None and (isinstance(corner_pair_edge_deg, bool) or not isinstance(
                corner_pair_edge_deg, (int, float)) or not 0.0 < corner_pair_edge_deg < 90.0):
            raise ValueError(f"corner_pair_edge_deg must be an angle in (0, 90) degrees (or null: any two corners), "
                             f"got {corner_pair_edge_deg!r}")
        self.corner_pair_edge_deg = corner_pair_edge_deg  # towel: right-angle corners paired only along an edge
        self.corner_short_edges_first = corner_short_edges_first  # towel: a short edge's corner pairs flung first
        self.corner_flings, self.corner_inset_px, self.corner_unfolds = corner_flings, corner_inset_px, corner_unfolds
        self.done_gap_px = done_gap_px
        self.done_max_raised = done_max_raised  # towel: done also needs the mask lying flat by depth (None: off)
        # t-shirt, when the tree offers it: a fling-to-fold only where the rigidly placed template fits this well
        self.fling_to_fold_min_iou = fling_to_fold_min_iou
        self.garment, self.done_coverage, self.fling_below, self.place_px = garment, done_coverage, fling_below, place_px
        self.inset_px = inset_px
        self.use_reachability, self.use_template, self.recentre = use_reachability, use_template, recentre
        self._centre: tuple[float, float] | None = None  # the flat template's centroid in the view
        self._templated = False  # the garment uses the template policy (and the recentre move)
        self._cornered = False  # the garment uses corner flings (and the move that brings its corners into reach)
        self._flat: dict[str, float] = {}
        self._last: tuple[np.ndarray, str] | None = None  # previous look's mask and the primitive proposed on it
        self._stale = 0  # looks in a row whose mask matched the previous one

    @classmethod
    def from_world(cls, world: Any, **kw) -> "HeuristicPolicy":
        return cls(world, **kw)

    def bind(self, ctx) -> None:
        from models.heuristic import HeuristicParams, HeuristicSmoothingPolicy

        garment = ctx.garment or self.garment
        if garment not in self._flat:
            self._flat[garment] = _flat_area_px(garment, ctx)
        done = self.done_coverage if self.done_coverage is not None else \
            DONE_COVERAGE_BY_GARMENT.get(garment, DONE_COVERAGE)
        params = HeuristicParams(flat_area_px=self._flat[garment], done_coverage=done,
                                 fling_below=self._fling_below(FLING_BELOW),
                                 place_px=self.place_px, inset_px=self.inset_px)
        self.policy = HeuristicSmoothingPolicy(params)
        template = _template(garment)
        if template is not None:
            tv, tu = np.nonzero(template)
            # not beyond perception's "too far" centroid row, or the tree moves it straight back (seen, seed 2)
            from perception.checks import ACTION_CENTROID_V

            self._centre = (float(tu.mean()), max(float(tv.mean()), ACTION_CENTROID_V + 2.0))
        if template is not None and self.corner_flings and garment in CORNER_GARMENTS:
            from models.heuristic_corners import CornerFlingPolicy

            self.policy = CornerFlingPolicy(params, template, corner_inset_px=self.corner_inset_px,
                                            corner_fling_below=self.corner_fling_below, unfolds=self.corner_unfolds,
                                            done_gap_px=self.done_gap_px, unfold_kinds=self.unfold_kinds,
                                            pair_edge_deg=self.corner_pair_edge_deg,
                                            short_edges_first=self.corner_short_edges_first,
                                            done_max_raised=self.done_max_raised)
            self._cornered = True
        template = template if self.use_template and garment in TEMPLATE_GARMENTS else None
        self._templated = template is not None
        if template is not None:
            from models.heuristic_template import TemplateSmoothingPolicy

            self.policy = TemplateSmoothingPolicy(replace(params, fling_below=self._fling_below(FLING_BELOW_TEMPLATE)),
                                                  template, fling_template=True, unfold_kinds=self.unfold_kinds,
                                                  min_f2f_iou=self.fling_to_fold_min_iou)
        self._last, self._stale = None, 0
        if self.use_reachability and self.reach is None:
            self.reach = model_reach()  # None (logged) without masks for this calibration: all reachable
            self.use_reachability = self.reach is not None

    OFFERABLE = ("fling_to_fold",)  # primitives a tree may offer (AskPolicy's ``offer``)

    def act(self, observation, ctx, primitive: str | None = None, offer: tuple[str, ...] = ()):
        """``offer`` ('fling_to_fold'): the strategy lets the policy fling-to-fold; a t-shirt it would not call
        smoothed then gets one as soon as the template placed on its mask shows a sleeve and the bottom corner on
        its side spread apart (``TemplateSmoothingPolicy.propose_fling_to_fold``), before any other action."""
        if self.policy is None:
            self.bind(ctx)
        forced = primitive or self._unstick(observation)
        if forced is None and self._may_move():  # once: a second move in a row rarely gains, may strand the arms
            move = self._recentre(observation) if self._templated else \
                self._centre_for_corners(observation) if self._cornered else None
            if move is not None:
                return self._moving(observation, move)
        if forced is None and "fling_to_fold" in offer and self._templated:
            prop = self.policy.propose_fling_to_fold(observation, self.reach)
            if prop is not None:
                self._last = (self._mask(observation), "fling_to_fold")
                return self.to_action(prop, observation)
        primitive = forced
        # filtered by reachability; else unfiltered (the skill reports unreachable, the tree moves the garment);
        # else a fling: a pick-and-place whose place lies outside the image has no candidate at all, and failing
        # the same way on every look would use up the horizon without acting
        attempts = [(self.reach, primitive)] + ([(None, primitive)] if self.reach is not None else [])
        attempts += [(None, "fling")] if primitive != "fling" else []
        saved, error, action = self.reach, None, None
        try:
            for reach, prim in attempts:
                self.reach = reach
                try:
                    action = super().act(observation, ctx, prim)
                    break
                except ValueError as e:
                    error = e
        finally:
            self.reach = saved
        if action is None:
            raise error
        if action.primitive == SMOOTHED and self._cornered and self._may_move():
            move = self._centre_before_done(observation)
            if move is not None:
                return self._moving(observation, move)
        self._last = (self._mask(observation), str(action.primitive))
        if action.primitive != "fling":
            return action
        extra = self._fling_alternatives(observation, action)
        return Action(action.primitive, action.pose_1, action.pose_2, action.score, action.pixel_poses,
                      action.value_maps, tuple(action.alternatives) + tuple(extra), action.details)

    def _may_move(self) -> bool:
        return self.recentre and (self._last is None or self._last[1] != "move")

    def _moving(self, observation, move: Action) -> Action:
        self._last = (self._mask(observation), "move")
        return move

    def _fling_below(self, default: float) -> float:
        return default if self.fling_below is None else self.fling_below

    @staticmethod
    def _mask(observation) -> np.ndarray:
        from perception.segmentation import segment_observation

        return segment_observation(observation).mask

    def _unstick(self, observation) -> str | None:
        """The policy is deterministic: when the last action changed nothing (every candidate refused, a missed
        grasp), the same image would give the same refused action until the horizon. After ``STALE_LOOKS`` such
        looks in a row, ask for the other kind: a fling after anything else, a pick-and-place after a fling."""
        if self._last is None:
            return None
        mask, prev = self._last
        now = self._mask(observation)
        union = np.count_nonzero(mask | now)
        if union == 0 or np.count_nonzero(mask & now) / union < STALE_IOU:
            self._stale = 0
            return None
        self._stale += 1
        if self._stale < STALE_LOOKS:
            return None
        params = getattr(self.policy, "params", None)
        if params is not None and np.count_nonzero(now) >= params.done_coverage * params.flat_area_px:
            return None  # smoothed: let the policy say so
        log.info("heuristic: the last %s changed nothing; trying the other primitive", prev)
        return "pick_and_place" if prev == "fling" else "fling"

    def _recentre(self, observation) -> Action | None:
        """A move (the tree's move skill) that brings the garment's centroid to the flat template's, when the mask
        is cut off by an image edge and not yet smoothed: a fling lays the garment toward the robot, partly out of
        the view, where no pick-and-place can smooth it and the coverage cannot count it."""
        from perception.segmentation import coverage, segment_observation

        seg = segment_observation(observation)
        params = getattr(self.policy, "params", None)
        if seg.empty or params is None or self._centre is None:
            return None
        cov = coverage(seg, params.flat_area_px)
        if cov >= params.done_coverage or cov < params.fling_below:  # smoothed, or crumpled: fling first
            return None
        cut = _cut_px(seg.mask, observation)
        if cut <= CUT_PX:
            return None
        return self._move_to_centre(seg, observation, f"cut by the view ({cut} px)")

    def _centre_before_done(self, observation) -> Action | None:
        """A move to the flat template's centroid instead of Sufficiently Smoothed while the mask is cut by the view:
        a corner fling lays the towel spread but toward the robot, partly below the view, where neither the
        coverage nor the fold's registration sees all of it and its near quarter is out of the fold's reach."""
        from perception.segmentation import segment_observation

        seg = segment_observation(observation)
        cut = _cut_px(seg.mask, observation)
        if seg.empty or self._centre is None or cut <= CUT_PX:
            return None
        return self._move_to_centre(seg, observation, f"cut by the view ({cut} px) before Sufficiently Smoothed")

    def _centre_for_corners(self, observation) -> Action | None:
        """A move to the flat template's centroid when the mask shows corner pairs (models.heuristic_corners) but
        none the arms reach, and the garment is not yet smoothed: a corner fling after the move spreads it better
        than any fling or pick-and-place that reaches from where it lies."""
        from perception.segmentation import coverage, segment_observation

        seg = segment_observation(observation)
        params = getattr(self.policy, "params", None)
        if seg.empty or params is None or self._centre is None:
            return None
        cov = coverage(seg, params.flat_area_px)
        if cov >= min(params.done_coverage, self.policy.corner_fling_below):
            return None
        reachable, unreachable, _ = self.policy.corner_flings(seg, self.reach, obs=observation)
        if reachable or not unreachable or math.dist(seg.centroid, self._centre) < CENTRE_TOL_PX:
            return None
        return self._move_to_centre(seg, observation, f"{unreachable} corner pair(s) out of reach")

    def _move_to_centre(self, seg, observation, why: str) -> Action | None:
        from perception.heuristics import MoveParams, plan_move
        from skills.pixels import pose_from_pixel, xy_from_pixel

        plan = plan_move(seg, MoveParams(target=self._centre))
        if not plan.ok:
            return None
        (u1, v1), (u2, v2) = plan.picks[0], plan.picks[-1]
        p1 = pose_from_pixel(u1, v1, None, observation, theta=plan.angles[0])
        p2 = pose_from_pixel(u2, v2, None, observation, theta=plan.angles[-1])
        c = np.array(xy_from_pixel(*seg.centroid, observation))
        t = np.array(xy_from_pixel(*plan.extra["target"], observation))
        return Action("move", p1, p2, 0.5, pixel_poses=((u1, v1, 0), (u2, v2, 0)),
                      details={"shift_xy": tuple(map(float, t - c)), "why": why})

    def _fling_alternatives(self, observation, first: Action) -> list[Action]:
        """Flings at the two extreme mask points along axes turned from the principal axis (FLING_AXES_DEG),
        reachable ones first; pushes point to the centroid."""
        from models.heuristic import _pose
        from perception.segmentation import segment_observation
        from skills.pixels import pose_from_pixel_pose

        seg = segment_observation(observation)
        if seg.empty:
            return []
        v, u = np.nonzero(seg.mask)
        pts = np.stack([u, v], axis=1).astype(float)
        c = pts.mean(axis=0)
        _, vecs = np.linalg.eigh(np.cov((pts - c).T))
        base = math.atan2(vecs[1, 1], vecs[0, 1])
        out, seen = [], {tuple(map(tuple, first.pixel_poses or ()))}
        for deg in FLING_AXES_DEG:
            ang = base + math.radians(deg)
            axis, normal = np.array([math.cos(ang), math.sin(ang)]), np.array([-math.sin(ang), math.cos(ang)])
            t, off = (pts - c) @ axis, np.abs((pts - c) @ normal)
            ends = [np.flatnonzero(t <= t.min() + 2.0), np.flatnonzero(t >= t.max() - 2.0)]
            a, b = (pts[e[int(np.argmin(off[e]))]] for e in ends)
            p1, p2 = _pose(a, c - a, self.inset_px), _pose(b, c - b, self.inset_px)
            px = ((p1.u, p1.v, p1.h), (p2.u, p2.v, p2.h))
            if px in seen:
                continue
            seen.add(px)
            ok = self.reach is None or all(_reachable(self.reach, p, arm) for p, arm in
                                           zip((p1, p2), ("left", "right") if p1.u <= p2.u else ("right", "left")))
            out.append((not ok, len(out), Action("fling", pose_from_pixel_pose(p1, observation),
                                                 pose_from_pixel_pose(p2, observation), first.score * 0.9,
                                                 pixel_poses=px, details={"axis_deg": deg, "reachable": ok,
                                                                           "source": "turned_axis"})))
        return [a for _, _, a in sorted(out, key=lambda x: (x[0], x[1]))]


def _cut_px(m: np.ndarray, observation=None) -> int:
    """The longest run of mask pixels along one image edge, or along the robot's base in the view (a garment cut
    off by the view or lying against the robot: ``perception.segmentation.robot_footprint_edge``)."""
    runs = [int(m[-2:].any(axis=0).sum()), int(m[:2].any(axis=0).sum()), int(m[:, :2].any(axis=1).sum()),
            int(m[:, -2:].any(axis=1).sum())]
    if observation is not None:
        from perception.segmentation import robot_footprint_edge

        runs.append(int((m & robot_footprint_edge(observation)).any(axis=0).sum()))
    return max(runs)


def _flat_area_px(garment: str, ctx: Any = None) -> float:
    """The flat garment's area in network pixels: its instruction template, else the perception facade's."""
    from perception.errors import PerceptionError
    from perception.instructions import load_instruction

    try:
        return float(load_instruction(garment).flat_area_net_px)
    except PerceptionError:
        flat = getattr(getattr(ctx, "perception", None), "flat_area_px", None)
        if flat:
            return float(flat)
        raise ValueError(f"no flat area for garment {garment!r}: add trees/instructions/{garment}.yaml") from None


def _template(garment: str) -> np.ndarray | None:
    """The garment's flat template in the network view (its instruction file), or None."""
    from perception.errors import PerceptionError
    from perception.instructions import load_instruction

    try:
        return load_instruction(garment).template_net()
    except PerceptionError:
        return None


def _reachable(reach, p, arm: str) -> bool:
    from models.heuristic import _reachable as reachable

    return reachable(reach, p, arm)
