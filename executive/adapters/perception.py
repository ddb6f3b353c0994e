"""The Perception facade the leaves call, over ``perception`` (segmentation, checks, heuristics, registration,
folding, 2-second fold) and the pixel->world conversion of ``skills.pixels``."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from executive.adapters.two_second import TWO_SECOND_X_M, two_second_insets, two_second_shift, x_of
from executive.ports import Action


@dataclass
class FacadeRegistration:
    instruction: Any  # perception.types.Instruction
    registration: Any  # perception.types.Registration
    alternative: int
    fold_lines: list = field(default_factory=list)  # perception.types.FoldLine in network pixels
    fold_area_px: dict = field(default_factory=dict)  # line index -> area of its fold part when first planned
    # registered folded along its first lines (``register_instruction(prefolded=...)``): the alternative of the
    # instruction as written whose first lines the garment showed folded; ``instruction`` is then the prefolded one
    # (its single alternative, 0, holds the remaining lines)
    prefolded_from: int | None = None


class PerceptionFacade:
    """``flat_area_px``: coverage denominator; default: the garment's flat layout (ground truth, projected once)
    or, without ground truth, the instruction template of the episode's garment."""

    def __init__(self, world: Any = None, flat_area_px: float | None = None, garment: str = "",
                 fold_overrides: dict | None = None):
        self.world, self.flat_area_px, self.garment = world, flat_area_px, garment
        # InstructionFoldParams fields set by the user (an experiment cell's fold_settings): over the instruction's
        self.fold_overrides = dict(fold_overrides or {})
        self._fixed_flat_area = flat_area_px
        self._seg_cache: tuple[int, Any] | None = None

    @classmethod
    def from_world(cls, world: Any, **kw) -> "PerceptionFacade":
        return cls(world, **kw)

    def bind(self, ctx) -> None:
        if ctx.garment and ctx.garment != self.garment:
            self.garment, self.flat_area_px = ctx.garment, self._fixed_flat_area

    # ---- segmentation -------------------------------------------------------------------------------------------
    def seg(self, obs):
        from perception.segmentation import segment_observation

        if self._seg_cache is None or self._seg_cache[0] != id(obs):
            self._seg_cache = (id(obs), segment_observation(obs))
        return self._seg_cache[1]

    def _seg_of(self, mask, obs):
        from perception.segmentation import segmentation_from_mask

        s = self.seg(obs)
        return s if np.array_equal(s.mask, mask) else segmentation_from_mask(np.asarray(mask, bool))

    def segment(self, obs) -> np.ndarray:
        return self.seg(obs).mask

    def _flat_area(self, obs) -> float:
        """The garment's instruction template (the garment model's flat mask) first; ground truth only for a
        garment without an instruction (sim/mock)."""
        if self.flat_area_px:
            return self.flat_area_px
        from perception.errors import PerceptionError
        from perception.instructions import load_instruction

        try:
            self.flat_area_px = float(load_instruction(self.garment).flat_area_net_px)
            return self.flat_area_px
        except PerceptionError:
            gt = getattr(self.world, "ground_truth", None)
            if gt is None:
                raise
        import cv2

        from perception.camera import world_to_pixel

        uv = world_to_pixel(gt.flat_node_positions(), obs.intrinsics, obs.T_world_camera)
        img = np.zeros(obs.gray.shape, np.uint8)
        for tri in np.asarray(gt.triangles()):
            cv2.fillConvexPoly(img, np.round(uv[tri]).astype(np.int32), 1)
        self.flat_area_px = float(img.sum())
        return self.flat_area_px

    def coverage(self, mask, obs) -> float:
        from perception.segmentation import coverage

        return coverage(np.asarray(mask, bool), self._flat_area(obs))

    def too_far(self, mask, obs) -> bool:
        from perception.checks import too_far_for_action

        return bool(too_far_for_action(self._seg_of(mask, obs)))

    # ---- actions ------------------------------------------------------------------------------------------------
    def move_closer_action(self, mask, obs) -> Action:
        from perception.heuristics import plan_move
        from skills.pixels import pose_from_pixel, xy_from_pixel

        seg = self._seg_of(mask, obs)
        plan = plan_move(seg)
        if not plan.ok:
            raise ValueError(f"no move plan: {plan.reason}")
        (u1, v1), (u2, v2) = plan.picks[0], plan.picks[-1]
        p1 = pose_from_pixel(u1, v1, None, obs, theta=plan.angles[0])
        p2 = pose_from_pixel(u2, v2, None, obs, theta=plan.angles[-1])
        c = np.array(xy_from_pixel(*seg.centroid, obs))
        t = np.array(xy_from_pixel(*plan.extra["target"], obs))
        return Action("move", p1, p2, 1.0, pixel_poses=(plan.picks[0], plan.picks[-1]),
                      details={"shift_xy": tuple(map(float, t - c))})

    def too_far_for_folding(self, mask, obs) -> bool:
        from perception.checks import too_far_for_folding

        return bool(too_far_for_folding(self._seg_of(mask, obs)))

    # ---- fold settings ----------------------------------------------------------------------------------------
    def fold_settings(self, registration: FacadeRegistration | None = None, instruction: str = "",
                      index: int | None = None):
        """The ``skills.instruction_fold.InstructionFoldParams`` a fold runs with: the defaults, the instruction
        file's own ``params`` (``instruction_params``) -- the registration's instruction, else ``instruction`` ('' =
        the garment's own; none when the garment has none: registering it will say so) -- with a registration and
        ``index``, line ``index``'s own settings (``for_line``), then ``fold_overrides``."""
        from perception.errors import InstructionError
        from skills.instruction_fold import InstructionFoldParams, instruction_params

        over = self.fold_overrides or None
        if registration is not None:
            settings = instruction_params(registration.instruction, over)
            return settings if index is None else settings.for_line(registration.alternative, index)
        try:
            inst = self.instruction(instruction)
        except InstructionError as e:
            if e.key != "<name>":
                raise
            return instruction_params(None, over)
        return instruction_params(inst, over)

    def move_for_folding_action(self, mask, obs, registration: FacadeRegistration | None = None,
                                index: int | None = None) -> Action:
        """The reference's move before fold line ``index``: x only (toward the robot), to its fold target (x_offset
        -30 full px), picks no lower than full-frame row 512 (skills.instruction_fold's parameters); ValueError when
        the instruction (or that line's own settings) turns it off (``params.move_before_fold: false``)."""
        from skills.instruction_fold import InstructionFolder

        folder = InstructionFolder(self.fold_settings(registration, index=index))
        if not folder.params.move_before_fold:
            name = registration.instruction.name if registration is not None else self.garment
            line = "" if index is None else f" for line {index}"
            raise ValueError(f"no move for folding: off{line} in instruction {name!r} (params.move_before_fold: "
                             "false)")
        return self._x_move(folder, mask, obs, folder.fold_move_target(), "no move plan for folding")

    def turn_for_folding_action(self, mask, obs, centre: bool = False, instruction: str = "") -> Action:
        """The turn before the first fold line that lays the garment's long axis across the robot, when it lies
        deeper in x than the fold reach band (``skills.instruction_fold.plan_turn``); with ``centre`` the turn also
        brings the centre to y = 0 (the instruction's ``params.centre_y_m`` when it sets one), else the y-only move
        that centres it (``InstructionFolder.plan_centring``, turn_rad 0); ValueError saying why neither, or that
        the ``instruction`` ('' = the garment's own) turns it off (``params.turn_before_fold: false``)."""
        from dataclasses import replace

        from skills.instruction_fold import InstructionFolder

        settings = self.fold_settings(instruction=instruction)
        if not settings.turn_before_fold:
            raise ValueError(f"no turn: off in instruction {instruction or self.garment!r} "
                             "(params.turn_before_fold: false)")
        centre_y = (0.0 if settings.centre_y_m is None else settings.centre_y_m) if centre else None
        params = replace(settings, centre_y_m=centre_y)
        turns, why = InstructionFolder(params).plan_before_fold(self._seg_of(mask, obs), obs)
        if not turns:
            raise ValueError(f"no turn needed: {why}")
        m = turns[0]  # the short way round; the other sense when that one cannot be planned
        return Action("move", m.pose_1, m.pose_2, 1.0, details={
            "shift_xy": m.shift_xy, "turn_rad": m.turn_rad, "centre_xy": m.centre_xy, "fallbacks": list(turns[1:])})

    def side_move_for_fold_action(self, registration: FacadeRegistration, index: int, mask, obs) -> Action:
        """Before a side fold (both picks of line ``index`` on one side of the body, beyond
        ``InstructionFoldParams.side_fold_cross_y_m``): the y-only move that brings them toward the middle; its
        details carry the planned image shift the lines follow. ValueError saying why none is needed."""
        from perception.camera import world_to_pixel
        from skills.fold_actions import side_fold_shift_m
        from skills.instruction_fold import InstructionFolder
        from skills.pixels import xy_from_pixel

        fold = self.fold_action(registration, index, mask, obs)
        if fold.primitive != "fold" or fold.pose_2 is None:
            raise ValueError("no side move: not a two-pick fold")
        folder = InstructionFolder(self.fold_settings(registration, index=index))
        y1, y2 = float(fold.pose_1.y), float(fold.pose_2.y)
        dy = side_fold_shift_m(y1, y2, folder.params)
        if dy == 0.0:
            raise ValueError(f"no side move: picks at y = {y1:.2f}, {y2:.2f} m (not both beyond "
                             f"{folder.params.side_fold_cross_y_m} m on one side)")
        seg = self._seg_of(mask, obs)
        m = folder.plan_y_move(seg, obs, dy)
        if m is None:
            raise ValueError("no side move plan: the mask is too thin to hold beside its centroid's column")
        c = np.array(xy_from_pixel(*seg.centroid, obs))
        P = world_to_pixel(np.array([[c[0], c[1], 0.04], [c[0], c[1] + dy, 0.04]]), obs.intrinsics, obs.T_world_camera)
        return Action("move", m.pose_1, m.pose_2, 1.0, details={"shift_xy": m.shift_xy,
                                                                 "shift_px": tuple(map(float, P[1] - P[0]))})

    def long_fold_move_action(self, registration: FacadeRegistration, index: int, mask, obs) -> Action:
        """Before a long fold (line ``index`` across the robot) that does not fit the long reach band where it lies:
        the x-only move ``InstructionFolder.long_fold_shift_m`` plans; its details carry the planned image shift the
        lines follow. ValueError saying why none is needed."""
        from skills.fold_reach import is_long_fold
        from skills.instruction_fold import InstructionFolder

        folder = InstructionFolder(self.fold_settings(registration, index=index))
        line = registration.fold_lines[index]
        if not is_long_fold(line, obs, folder.params.long_fold_max_angle_deg):
            raise ValueError(f"no long-fold move: line {index} does not run across the robot")
        seg = self._seg_of(mask, obs)
        dx = folder.long_fold_shift_m(line, seg, obs)
        if dx == 0.0:
            p = folder.params
            raise ValueError(f"no long-fold move: line {index}'s fold fits the long reach band, or its line lies "
                             f"within {p.long_fold_line_tolerance_m} m of x = {p.long_fold_line_x_m} m")
        return self._x_move(folder, mask, obs, folder.shift_target(seg, obs, dx), f"no {dx:+.2f} m long-fold move plan")

    def shift_for_fold_action(self, fold_action, mask, obs, registration: FacadeRegistration | None = None) -> Action:
        """No fold candidate planned: a 5 cm x-only move of the garment, toward the robot when a pick lies beyond
        x = 0.52 m, away when a place is nearer than 0.24 m (skills.instruction_fold's shift, with the
        registration's instruction's settings)."""
        from skills.fold import FoldAction
        from skills.instruction_fold import InstructionFolder

        index = (getattr(fold_action, "details", None) or {}).get("fold_index")
        folder = InstructionFolder(self.fold_settings(registration, index=index))
        if getattr(fold_action, "primitive", "fold") == "two_second_fold":
            dx = two_second_shift(fold_action)
            if dx == 0.0:
                xs = ", ".join(f"{x_of(q):.2f}" for q in (fold_action.pose_1, fold_action.pose_2))
                raise ValueError(f"no shift helps the 2-second fold: grasp and lay-down at x = {xs} m, band "
                                 f"{TWO_SECOND_X_M[0]:.2f}-{TWO_SECOND_X_M[1]:.2f} m (already in it, or wider)")
        else:
            dx = folder.shift_for(folder.clamp_places(FoldAction.from_generic(fold_action)))
        if dx == 0.0:
            raise ValueError("no shift helps: every pick within x <= 0.52 m and every place beyond 0.24 m")
        seg = self._seg_of(mask, obs)
        return self._x_move(folder, mask, obs, folder.shift_target(seg, obs, dx), f"no {dx:+.2f} m shift plan")

    def _x_move(self, folder, mask, obs, target, what: str) -> Action:
        seg = self._seg_of(mask, obs)
        m, shift, why = folder.plan_x_move(seg, obs, target)
        if m is None:
            raise ValueError(f"{what}: {why}")
        return Action("move", m.pose_1, m.pose_2, 1.0, details={"shift_xy": m.shift_xy, "shift_px": shift})

    @staticmethod
    def shift_fold_lines(registration: FacadeRegistration, index: int, shift_px) -> FacadeRegistration:
        """The lines from ``index`` on, moved by the garment's image shift (a move before folding)."""
        from perception.types import FoldLine

        du, dv = map(float, shift_px)
        lines = list(registration.fold_lines)
        lines[index:] = [FoldLine((ln.start[0] + du, ln.start[1] + dv), (ln.end[0] + du, ln.end[1] + dv))
                         for ln in lines[index:]]
        return FacadeRegistration(registration.instruction, registration.registration, registration.alternative,
                                  lines, dict(registration.fold_area_px))

    def fold_part_area(self, registration: FacadeRegistration, index: int, mask, obs) -> int:
        """Pixels of the garment still on the fold side of line ``index``."""
        from perception.folding import split_mask

        return int(split_mask(self._seg_of(mask, obs).mask, registration.fold_lines[index])[1].sum())

    def instruction(self, name: str = ""):
        """``name`` ('' = the garment's own), looked up as ``<name>-<garment>`` first (e.g. ``2s-tshirt`` for the
        simulated shirt before the authors' real-shirt ``2s``), then ``<name>``."""
        from perception.errors import InstructionError
        from perception.instructions import load_instruction

        if name and self.garment and name != self.garment:
            try:
                return load_instruction(f"{name}-{self.garment}")
            except InstructionError:
                pass
        return load_instruction(name or self.garment)

    def register_instruction(self, mask, obs, instruction: str, prefolded: int = 0) -> FacadeRegistration:
        """``prefolded`` > 0: the garment already shows the first ``prefolded`` lines folded (a fling-to-fold folds
        a t-shirt's first side); each alternative's template folded along them is registered and the best match
        goes on with its remaining lines (``perception.registration.register_prefolded``)."""
        from perception.registration import choose_alternative, register, register_prefolded, transform_alternative

        inst = self.instruction(instruction)
        seg = self._seg_of(mask, obs)
        if prefolded:
            src, inst, reg = register_prefolded(seg, inst, int(prefolded))
            alt = transform_alternative(inst.alternatives[0], reg.transform)
            return FacadeRegistration(inst, reg, 0, list(alt.lines), prefolded_from=src)
        reg = register(seg, inst)
        idx, alt = choose_alternative(inst, reg)
        if inst.name.startswith("2s") and len(inst.alternatives) > 1:
            idx, alt = self._two_second_side(inst, reg, seg, idx, alt)
        return FacadeRegistration(inst, reg, idx, list(alt.lines))

    @staticmethod
    def _two_second_side(inst, reg, seg, idx, alt):
        """The 2-second fold's LEFT arm grasps p1 (where the line enters the shirt): of the template's lines, take the
        one whose p1 lies furthest image-left (the robot's left, +y), so the left wrist never crosses the right."""
        from perception.registration import transform_alternative
        from perception.two_second import two_second_grasps

        best = None
        for i, a in enumerate(inst.alternatives):
            ta = transform_alternative(a, reg.transform)
            g = two_second_grasps(seg, ta.lines[0])
            if g.ok and (best is None or g.pick_left[0] < best[0]):
                best = (g.pick_left[0], i, ta)
        return (best[1], best[2]) if best is not None else (idx, alt)

    def fold_action(self, registration: FacadeRegistration, index: int, mask, obs) -> Action:
        from perception.folding import plan_fold
        from skills.pixels import pose_from_pixel

        seg = self._seg_of(mask, obs)
        line = registration.fold_lines[index]
        if registration.instruction.name.startswith("2s"):
            from perception.two_second import two_second_grasps

            g = two_second_grasps(seg, line)
            if not g.ok:
                raise ValueError(f"no 2-second-fold grasps: {g.reason}")
            px1, px2 = np.asarray(g.pick_left, float), np.asarray(g.regrasp_left, float)
            p1 = pose_from_pixel(*px1, None, obs, theta=g.angle)
            p2 = pose_from_pixel(*px2, None, obs, theta=g.angle)
            insets, details = two_second_insets(p1.xy, p2.xy), {}
            if insets and any(insets):  # inward along the line, in the image too (the depth read where they land)
                length = float(np.linalg.norm(p2.xy - p1.xy))
                px1, px2 = px1 + insets[0] / length * (px2 - px1), px2 + insets[1] / length * (px1 - px2)
                p1 = pose_from_pixel(*px1, None, obs, theta=g.angle)
                p2 = pose_from_pixel(*px2, None, obs, theta=g.angle)
                details["insets_m"] = tuple(round(x, 4) for x in insets)
            return Action("two_second_fold", p1, p2, 1.0, details=details,
                          pixel_poses=(tuple(map(float, px1)), tuple(map(float, px2))))
        from skills.fold import FoldAction
        from skills.fold_actions import fold_plan_params
        from skills.instruction_fold import InstructionFolder, fold_skill_params

        settings = self.fold_settings(registration, index=index)
        plan = plan_fold(seg, line, fold_plan_params(obs, line, settings, seg=seg))
        if not plan.ok:
            raise ValueError(f"no fold plan for line {index}: {plan.reason}")
        registration.fold_area_px.setdefault(index, int(plan.extra["fold_area_px"]))
        picks = [pose_from_pixel(u, v, None, obs, theta=a) for (u, v), a in zip(plan.picks, plan.angles)]
        places = [pose_from_pixel(u, v, None, obs, theta=a) for (u, v), a in zip(plan.places, plan.angles)]
        # places near the body move away, as in the skills' loop (InstructionFolder.clamp_places)
        folder = InstructionFolder(settings)
        c = folder.clamp_places(FoldAction(picks[0], places[0], *(picks[1:2] or [None]), *(places[1:2] or [None])))
        places = [c.place_1] + ([c.place_2] if len(places) > 1 else [])
        # the instruction's own fold-primitive settings (and this line's) travel with the action (SkillAdapter
        # applies them)
        fold_own = fold_skill_params(registration.instruction, registration.alternative, index)
        own = {"skill_params": dict(fold_own)} if fold_own else {}
        details = {"place_1": places[0], "fold_index": index, **own}
        if len(picks) > 1:
            details["place_2"] = places[1]
        return Action("fold", picks[0], picks[1] if len(picks) > 1 else None, 1.0, pixel_poses=tuple(plan.picks),
                      alternatives=self._single_arm_folds(plan, index, obs, folder, own) if len(picks) > 1 else (),
                      details=details)

    @staticmethod
    def _single_arm_folds(plan, index: int, obs, folder=None, own: dict | None = None) -> tuple:
        """Next-best candidates when the bimanual fold is unreachable (both picks on one side make one arm reach
        across the body): one arm at the fold part's edge point nearest the picks' middle, then at each pick
        alone (places near the body moved away, ``InstructionFolder.clamp_places``)."""
        from skills.fold import FoldAction
        from skills.instruction_fold import InstructionFolder
        from skills.pixels import pose_from_pixel

        (a1, a2), (q1, q2) = plan.angles[:2], plan.places[:2]
        options = [(plan.picks[0], q1, a1), (plan.picks[1], q2, a2)]
        if "single_pick" in plan.extra:
            options.insert(0, (plan.extra["single_pick"], plan.extra["single_place"], plan.extra["single_angle"]))
        out, folder = [], folder or InstructionFolder()
        for k, (pick, place, ang) in enumerate(options):
            one = folder.clamp_places(FoldAction(pose_from_pixel(*pick, None, obs, theta=ang),
                                                 pose_from_pixel(*place, None, obs, theta=ang)))
            out.append(Action("fold", one.pick_1, None, 0.5 - 0.1 * k, pixel_poses=(tuple(pick),),
                              details={"place_1": one.place_1, "fold_index": index, "single_arm": True,
                                       **(own or {})}))
        return tuple(out)
