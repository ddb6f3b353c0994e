"""Leaves for folding: register the fold instruction on the mask, plan the next fold line, track progress."""

from __future__ import annotations

import numpy as np
from py_trees.common import Status
from py_trees.ports import NoDataAvailable

from executive.leaves.observe import _NeedsPerception
from executive.nodes import Leaf, leaf, port
from executive.ports import PRIMITIVES, ActionLike, SkillResult
from world.types import Observation


@leaf
class RegisterInstruction(_NeedsPerception):
    """Register the garment's fold instruction (template + folding lines) onto the current mask."""

    INPUT_PORTS = {"observation": port(Observation, "current frame"), "mask": port(np.ndarray, "garment mask"),
                   "instruction": port(str, "instruction name; '' = the episode's garment", default=""),
                   "prefolded": port(int, "lines already folded by a primitive (a fling-to-fold folds the first): "
                                          "the template folded along them is registered, the rest are folded",
                                     default=0)}
    OUTPUT_PORTS = {"registration": port(object, "the registered instruction (has .fold_lines)"),
                    "fold_index": port(int, "index of the next line to fold (0)")}

    def step(self) -> Status:
        name = self.inp("instruction") or self.ctx.garment
        prefolded = int(self.inp("prefolded"))
        if prefolded < 0:
            return self.fail(f"prefolded must be >= 0 lines, got {prefolded}")
        args = (self.inp("mask"), self.inp("observation"), name)
        try:
            reg = self.ctx.perception.register_instruction(*args, prefolded=prefolded) if prefolded else \
                self.ctx.perception.register_instruction(*args)
        except ValueError as e:  # more lines prefolded than the instruction has (a one-line instruction)
            if not prefolded:
                raise
            return self.fail(str(e))
        self.ctx.metrics.begin_folding()  # moves from here on belong to the fold, not to smoothing
        self.out("registration", reg)
        self.out("fold_index", 0)
        self.feedback_message = f"instruction {name!r}: {len(reg.fold_lines)} lines" + (
            f" (after {prefolded} folded by the primitive)" if prefolded else "")
        return Status.SUCCESS


@leaf
class CountPrefoldedLines(Leaf):
    """How many lines of the instruction a primitive has already folded: ``lines`` when the last skill result is a
    successful run of one of ``primitives`` (a fling-to-fold lands a t-shirt with its first side folded), else 0
    (nothing ran yet, or smoothing ended otherwise). Always SUCCESS; feeds RegisterInstruction's ``prefolded``."""

    PORT_CHOICES = {"primitives": PRIMITIVES}
    INPUT_PORTS = {"result": port(SkillResult, "the last skill result", required=False),
                   "primitives": port(str, "comma-separated primitives that fold lines", default="fling_to_fold"),
                   "lines": port(int, "lines such a primitive folds", default=1)}
    OUTPUT_PORTS = {"prefolded": port(int, "lines already folded")}

    def step(self) -> Status:
        prims = {p.strip() for p in str(self.inp("primitives")).split(",") if p.strip()}
        res = self.inp("result") if self.has_input("result") else None
        n = int(self.inp("lines")) if res is not None and res.status == "ok" and res.primitive in prims else 0
        self.out("prefolded", n)
        self.feedback_message = (f"{n} line(s) folded by {res.primitive}" if n else
                                 "no line folded yet" + (f" (last primitive {res.primitive})" if res else ""))
        return Status.SUCCESS


@leaf
class AllLinesFolded(Leaf):
    """SUCCESS when every line of the registered instruction has been folded."""

    INPUT_PORTS = {"registration": port(object, "registered instruction"),
                   "fold_index": port(int, "next line index")}
    OUTPUT_PORTS: dict = {}

    def step(self) -> Status:
        n, i = len(self.inp("registration").fold_lines), self.inp("fold_index")
        if i >= n:
            self.ctx.metrics.folded = True
            self.feedback_message = f"all {n} lines folded"
            return Status.SUCCESS
        return self.fail(f"line {i + 1}/{n} still to fold")


@leaf
class PlanFoldLine(_NeedsPerception):
    """Plan the bimanual fold of the next line (perception's folding heuristic) as an action."""

    INPUT_PORTS = {"registration": port(object, "registered instruction"),
                   "fold_index": port(int, "line to fold"),
                   "observation": port(Observation, "current frame"), "mask": port(np.ndarray, "garment mask")}
    OUTPUT_PORTS = {"action": port(ActionLike, "the fold action")}

    def step(self) -> Status:
        reg, i = self.inp("registration"), self.inp("fold_index")
        if i >= len(reg.fold_lines):
            return self.fail(f"no line {i}: the instruction has {len(reg.fold_lines)}")
        action = self.ctx.perception.fold_action(reg, i, self.inp("mask"), self.inp("observation"))
        self.out("action", action)
        self.recorder.log_action(action, "fold")
        self.feedback_message = f"fold line {i + 1}/{len(reg.fold_lines)} planned"
        return Status.SUCCESS


@leaf
class AdvanceFoldLine(Leaf):
    """Mark the current line folded: fold_index += 1."""

    INPUT_PORTS = {"fold_index": port(int, "line just folded")}
    OUTPUT_PORTS = {"next_index": port(int, "the next line (wire to the same key)")}

    def step(self) -> Status:
        try:
            i = self.inp("fold_index")
        except NoDataAvailable:
            return self.fail("no fold_index: register an instruction first")
        self.out("next_index", i + 1)
        self.feedback_message = f"line {i + 1} folded"
        return Status.SUCCESS


@leaf
class GarmentTooFarForFolding(_NeedsPerception):
    """SUCCESS when the garment touches the far edge of the view (the reference's should_move_for_folding: bbox
    top above 80 full-frame rows and centroid above 0.65 of the frame): a fold's far picks would be out of reach."""

    INPUT_PORTS = {"observation": port(Observation, "current frame"), "mask": port(np.ndarray, "garment mask")}
    OUTPUT_PORTS: dict = {}

    def step(self) -> Status:
        if self.ctx.perception.too_far_for_folding(self.inp("mask"), self.inp("observation")):
            self.feedback_message = "garment too far for folding: move it toward the robot"
            return Status.SUCCESS
        return self.fail("garment within reach for folding")


@leaf
class PlanMoveForFolding(_NeedsPerception):
    """Plan the move before a fold line: drag the garment toward the robot along x only (the reference's fold move
    target); the action's details carry the image shift the fold lines must follow. FAILURE when the registered
    instruction, or the line's own settings, turns it off (``params.move_before_fold: false``: the t-shirt's)."""

    INPUT_PORTS = {"observation": port(Observation, "current frame"), "mask": port(np.ndarray, "garment mask"),
                   "registration": port(object, "registered instruction (its fold settings)", required=False),
                   "fold_index": port(int, "next line (its own settings)", required=False)}
    OUTPUT_PORTS = {"action": port(ActionLike, "the planned move action")}

    def step(self) -> Status:
        index = self.inp("fold_index") if self.has_input("fold_index") else None
        return _planned_move(self, "move for folding", lambda p: p.move_for_folding_action(
            self.inp("mask"), self.inp("observation"), _registration(self), index))


@leaf
class PlanTurnForFolding(_NeedsPerception):
    """Plan the turn before folding: when the garment lies deeper in x than our arms' fold reach band and turning
    it about its centre would make it shallower (a towel lying along x), a two-arm move that lays its long axis
    across the robot (and brings its centre to x 0.40 m); with ``centre`` also to y = 0, and when no turn is needed
    but the centre lies more than 3 cm off y = 0, the y-only move that centres it (``InstructionFolder.plan_centring``).
    FAILURE (with the reason) when neither is needed."""

    INPUT_PORTS = {"observation": port(Observation, "current frame"), "mask": port(np.ndarray, "garment mask"),
                   "enabled": port(bool, "false: never turn (FAILURE, the garment is folded as it lies)", default=True),
                   "centre": port(bool, "true: also bring the centre to y = 0 (a y-only move when no turn is needed)",
                                  default=False),
                   "instruction": port(str, "whose fold settings ('' = the episode's garment's instruction)",
                                       default="")}
    OUTPUT_PORTS = {"action": port(ActionLike, "the planned turning move")}

    def step(self) -> Status:
        if not self.inp("enabled"):
            return self.fail("no turn: turning before folding is off (turn_before_fold: false)")
        try:
            action = self.ctx.perception.turn_for_folding_action(self.inp("mask"), self.inp("observation"),
                                                                 centre=self.inp("centre"),
                                                                 instruction=self.inp("instruction"))
        except ValueError as e:
            return self.fail(str(e))
        self.ctx.metrics.begin_folding()  # the turn prepares the fold: not a smoothing action
        self.out("action", action)
        self.recorder.log_action(action, "move")
        turn, (_, dy) = action.details["turn_rad"], action.details["shift_xy"]
        self.feedback_message = (f"turn by {np.degrees(turn):.0f} deg planned" if turn else
                                 f"centring move by {100 * dy:+.1f} cm in y planned")
        return Status.SUCCESS


@leaf
class PlanSideMoveForFold(_NeedsPerception):
    """Before a side fold (both picks of the line on one side of the body, the towel's gate folds): plan the y-only
    move that brings the garment toward the middle (skills.fold_actions.side_fold_shift_m); FAILURE saying why
    when none is needed. The action's details carry the image shift the fold lines must follow."""

    INPUT_PORTS = {"observation": port(Observation, "current frame"), "mask": port(np.ndarray, "garment mask"),
                   "registration": port(object, "registered instruction"), "fold_index": port(int, "next line"),
                   "enabled": port(bool, "false: never move before a side fold (the trees' default)", default=True)}
    OUTPUT_PORTS = {"action": port(ActionLike, "the planned sideways move")}

    def step(self) -> Status:
        if not self.inp("enabled"):
            return self.fail("no side move: off (side_move_before_fold: false)")
        return _planned_move(self, "side move before the fold", lambda p: p.side_move_for_fold_action(
            self.inp("registration"), self.inp("fold_index"), self.inp("mask"), self.inp("observation")))


@leaf
class PlanLongFoldMove(_NeedsPerception):
    """Before a long fold (its line across the robot: the t-shirt's third line, the towel's half fold) that does not
    fit the arms' long reach band where it lies: plan the x-only move that brings it to where it fits, or its line to
    the band's middle when it fits nowhere (skills.instruction_fold.long_fold_shift_m); FAILURE saying why when none
    is needed. The action's details carry the image shift the fold lines must follow."""

    INPUT_PORTS = {"observation": port(Observation, "current frame"), "mask": port(np.ndarray, "garment mask"),
                   "registration": port(object, "registered instruction"), "fold_index": port(int, "next line"),
                   "enabled": port(bool, "false: never move before a long fold", default=True)}
    OUTPUT_PORTS = {"action": port(ActionLike, "the planned move along x")}

    def step(self) -> Status:
        if not self.inp("enabled"):
            return self.fail("no long-fold move: off (long_fold_move: false)")
        return _planned_move(self, "move before the long fold", lambda p: p.long_fold_move_action(
            self.inp("registration"), self.inp("fold_index"), self.inp("mask"), self.inp("observation")))


@leaf
class PlanShiftForFold(_NeedsPerception):
    """No fold candidate planned: plan a 5 cm x-only move of the garment, toward the robot when a pick is too far,
    away when a place is too near (the reference's fold move; FAILURE when neither applies)."""

    INPUT_PORTS = {"fold_action": port(ActionLike, "the fold that did not plan"),
                   "observation": port(Observation, "current frame"), "mask": port(np.ndarray, "garment mask"),
                   "registration": port(object, "registered instruction (its fold settings)", required=False)}
    OUTPUT_PORTS = {"action": port(ActionLike, "the planned move action")}

    def step(self) -> Status:
        return _planned_move(self, "shift for the fold", lambda p: p.shift_for_fold_action(
            self.inp("fold_action"), self.inp("mask"), self.inp("observation"), _registration(self)))


def _registration(leaf_: Leaf):
    """The leaf's optional ``registration`` input (None when not wired or not yet written)."""
    return leaf_.inp("registration") if leaf_.has_input("registration") else None


def _planned_move(leaf_: Leaf, what: str, plan) -> Status:
    """Output the move ``plan(perception)`` returns (FAILURE with its reason when perception finds none)."""
    try:
        action = plan(leaf_.ctx.perception)
    except ValueError as e:
        return leaf_.fail(str(e))
    leaf_.out("action", action)
    leaf_.recorder.log_action(action, "move")
    leaf_.feedback_message = f"{what} planned: shift {action.details['shift_px']} px"
    return Status.SUCCESS


@leaf
class ShiftFoldLines(Leaf):
    """After a move: the registered lines from ``fold_index`` on follow the garment by the move's image shift."""

    INPUT_PORTS = {"registration": port(object, "registered instruction"), "fold_index": port(int, "next line"),
                   "action": port(ActionLike, "the executed move (details['shift_px'])")}
    OUTPUT_PORTS = {"shifted": port(object, "the registration with the lines moved (wire to the same key)")}

    def step(self) -> Status:
        shift = (getattr(self.inp("action"), "details", None) or {}).get("shift_px")
        if shift is None:
            return self.fail("the action has no shift_px: not a move planned by PlanMoveForFolding")
        self.out("shifted", self.ctx.perception.shift_fold_lines(self.inp("registration"), self.inp("fold_index"),
                                                                 shift))
        self.feedback_message = f"lines moved by ({shift[0]:.1f}, {shift[1]:.1f}) px"
        return Status.SUCCESS


@leaf
class LineFolded(_NeedsPerception):
    """SUCCESS when at most ``max_left`` of the line's fold part (its area when first planned) is still on the fold
    side of the line; FAILURE otherwise (a one-arm fold left a corner behind: fold again from this image). Also
    FAILURE when the garment seen is smaller than ``min_mask_share`` of that fold part: a fold lays the part on the
    base, so less than that means the garment left the view or is still held, not that the line is done."""

    INPUT_PORTS = {"registration": port(object, "registered instruction"), "fold_index": port(int, "line folded"),
                   "observation": port(Observation, "frame after the fold"), "mask": port(np.ndarray, "garment mask"),
                   "max_left": port(float, "share of the fold part that may stay on its side", default=0.25),
                   "min_mask_share": port(float, "garment pixels needed, as a share of the fold part", default=0.5)}
    OUTPUT_PORTS: dict = {}

    def step(self) -> Status:
        reg, i = self.inp("registration"), self.inp("fold_index")
        first = reg.fold_area_px.get(i)
        mask = self.inp("mask")
        seen = int(np.count_nonzero(mask))
        if first is not None and seen < float(self.inp("min_mask_share")) * first:
            return self.fail(f"line {i + 1}: only {seen} garment px in view (its fold part had {first}): the garment "
                             "left the view or is still held")
        now = self.ctx.perception.fold_part_area(reg, i, mask, self.inp("observation"))
        if first is None or now <= float(self.inp("max_left")) * first:
            self.feedback_message = f"line {i + 1} folded ({now} of {first} px left)"
            return Status.SUCCESS
        return self.fail(f"line {i + 1}: {now} of {first} px still on the fold side")
