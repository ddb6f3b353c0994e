"""The fold settings of an instruction fold: :class:`InstructionFoldParams` (how the skills' loop and the trees run an
instruction's lines: the moves before them, the reach bands, where a long fold holds its edge, the fold primitive's
own ``FoldParams``), its range check, and ``instruction_params``: the defaults, then an instruction file's own
``params``, then a user's overrides. Re-exported by ``skills.instruction_fold``, which runs them."""

from __future__ import annotations

from dataclasses import dataclass, replace

from skills.fold import FoldParams
from skills.pixels import LONG_FOLD_REACH_BOX_M


@dataclass(frozen=True)
class InstructionFoldParams:
    move_before_fold: bool = True  # the reference's should_move_for_folding check before every line
    move_target_full_px: tuple[float, float] = (1032 / 2 + 90, 772 / 2 - 30)  # reference x_offset = -30 for folds
    # picks of the move no lower in the image than this full-frame row (the reference's 2-second fold uses
    # margin_bottom = 260, i.e. row 512; its instruction fold 682): a hem grasp at x ~ 0.2 m dragged toward the
    # robot is out of our IK's reach
    move_margin_bottom_full_px: float = 772 - 260
    shift_on_unreachable: bool = True
    shift_step_m: float = 0.05  # one corrective move when no fold candidate plans
    far_pick_x_m: float = 0.52  # a pick beyond this x: shift toward the robot ...
    near_place_x_m: float = 0.24  # ... else a place nearer than this: shift away
    min_place_x_m: float | None = 0.24  # places nearer than this are moved away (see clamp_places)
    # after a single-arm fold (the other pick out of reach of both arms together), fold what is left on the fold
    # side of the line from a fresh image, up to this many times, while more than this share of the part is left
    rest_passes: int = 2
    rest_area_ratio: float = 0.25
    # before the first line: turn the garment about its centre to where it is shallowest in world x, when it lies
    # deeper in x than our arms' fold reach band (skills.pixels.FOLD_REACH_BOX_M, 0.35 m) and the turn
    # makes it at least ``turn_min_gain_m`` shallower (a smoothed towel lying along x: 0.50 -> 0.30 m); the hands
    # hold the axis the turn lays along y, ``turn_grasp_ratio`` of the garment's length along it from its middle
    # (measured on the flat towel turned 90 deg: 0.36 of 0.50 m -> coverage 0.99 / 0.92 for the two senses, 0.28 ->
    # 0.98; benchmarks/turn.py)
    turn_before_fold: bool = True
    turn_min_gain_m: float = 0.05
    turn_grasp_ratio: float = 0.33
    turn_centre_x_m: float | None = 0.40  # the turn also brings the centre to this x (None: stays), by <= 0.1 m
    # The garment's centre is brought to this world y before the first line (None: it stays): by the turn when it
    # turns, else by a y-only move (plan_y_move) when it lies more than centre_y_tolerance_m off; by <= 0.1 m.
    # Measured from flat (benchmarks/flat_fold.py, the towel 6-12 cm off the middle): a centre that far off puts one
    # gate fold's picks out of reach; centred at 0.0 the fold rule passes 11/12 vs 4/12 (lying along x, turned
    # first) and 3/12 vs 1/12 (lying across). But in towel episodes (experiments/centring.yaml, seeds 0-29) 1/30 with
    # it vs 4/30 without: off by default, as the side move (docs/evaluation.md, eighth session).
    centre_y_m: float | None = None
    centre_y_tolerance_m: float = 0.03
    # side_move_before_fold: a side fold (both picks on one side of the body: the towel's gate folds, picks at
    # |y| ~ 0.2-0.27 m) is first moved sideways (y only, by at most side_fold_max_shift_m) until its nearer pick lies
    # at side_fold_cross_y_m. Measured from flat (benchmarks/flat_fold.py, towel, 12 poses): the fold rule passes
    # 4/12 with it vs 0/12 without (highest node median 5.6 vs 6.4 cm; IoU median 0.69 vs 0.74), +13.7 s robot time
    # per towel; but in towel episodes (experiments/side_move.yaml and the bench, seeds 0-29) 2/30 with it and 2/30
    # without, +9-17 s: off by default (docs/evaluation.md, seventh session). The tree's switch is its param
    # side_move_before_fold; side_fold_cross_y_m = None turns the rule off everywhere.
    side_move_before_fold: bool = False
    side_fold_cross_y_m: float | None = 0.15
    side_fold_max_shift_m: float = 0.12
    # A long fold (its line within long_fold_max_angle_deg of world y, so each hand carries its pick along x on its
    # own side of the body: the t-shirt's third line, the towel's half fold) that does not fit the side folds' band
    # (0.22-0.57 m) where it lies plans inside skills.pixels.LONG_FOLD_REACH_BOX_M (x 0.15-0.60 m); the 0.50 m
    # shirt's half fits neither. One that does not fit the long band either is first moved along x (at most
    # long_fold_max_shift_m): to where it fits, or its line to long_fold_line_x_m, the band's middle, when it fits
    # nowhere, if that is more than long_fold_line_tolerance_m away (moving before the first line instead, while the
    # garment still lay flat, measured the same on the flat t-shirt). None: no move. long_fold_reach_only_unfit /
    # long_fold_move_only_unfit = False give every long fold the long band / the move to long_fold_line_x_m.
    # Measured (docs/evaluation.md, twelfth session): both False fold more flat towels (benchmarks/flat_fold.py, 12
    # poses: 9/12 vs 7/12, turned first 12/12) but fewer in episodes (6/30 vs 8/30, seeds 30-59; 7.9 vs 11.2 FPH,
    # the move costing ~5 s). The tree's PlanLongFoldMove runs the same rule.
    long_fold_reach: bool = True
    # The long band's x extent (m; its y extent is LONG_FOLD_REACH_BOX_M's). Measured (sixteenth session, Fold.plan,
    # two hands pushing in toward the robot, places at x 0.14-0.20 m): whole folds plan from x 0.64 m when the hands
    # are >= 16 cm apart (|y| 0.08-0.10 m), from 0.60 m only at 14 cm (|y| 0.07), not from 0.65 m; the default keeps
    # the band every pair of picks reaches. (0.15, 0.64) with edge picks (0.15, 0.85), the line at 0.40 m, no move
    # before folding and flat fold heights: the flat t-shirt 1/12 (IoU median 0.73), but the towel's saved
    # hand-overs 11/23 against 14/23 (docs/evaluation.md, sixteenth session): a comparison knob, not shipped.
    long_fold_band_x_m: tuple[float, float] = LONG_FOLD_REACH_BOX_M[0]
    long_fold_max_angle_deg: float = 30.0
    long_fold_line_x_m: float | None = 0.375
    long_fold_move_only_unfit: bool = True
    long_fold_reach_only_unfit: bool = True
    long_fold_line_tolerance_m: float = 0.02
    long_fold_max_shift_m: float = 0.10
    # Corner snapping (perception.folding.FoldParams.snap_px) for a long fold: off, measured on the flat t-shirt's
    # third line: snapping moved one pick onto the shoulder corner, 3-6 cm further than the other and outside the
    # band, and the fold sheared.
    long_fold_snap_px: float = 0.0
    # Where a long fold holds its far edge: fractions of the garment's width on the line, each pick held just inside
    # the edge where that lies beyond reach (perception.folding.FoldParams.edge_picks); () = the largest
    # quadrilateral. Off, measured on the flat t-shirt (benchmarks/flat_fold.py, 12 poses, 0/12 every way): (0.1,
    # 0.9) brings the worst keypoint median from 22.4 to 13.1 cm but the IoU median from 0.63 to 0.59, (0.03, 0.97)
    # 17.2 cm / 0.56; our side folds leave the shirt's strip 13-16 cm wide where two hands need >= 14 cm apart.
    long_fold_edge_picks: tuple = ()
    fold: FoldParams = FoldParams()
    # Lines with settings of their own (an instruction file's ``{start, end, params}`` line): entries
    # (alternative, line index, the line's settings frozen); ``for_line`` applies them. Set by
    # ``instruction_params`` from the file, never by hand or a flag.
    line_settings: tuple = ()

    def for_line(self, alternative: int, index: int) -> "InstructionFoldParams":
        """The settings line ``index`` of ``alternative`` folds with: these, with that line's own on top (none left
        in the result's ``line_settings``)."""
        from skills.params import with_overrides

        flat = replace(self, line_settings=())
        for a, i, items in self.line_settings:
            if (a, i) == (alternative, index):
                return with_overrides(flat, _thaw(items), f"line {index}.params")
        return flat

    def validate(self) -> "InstructionFoldParams":
        """Raises skills.params.BadParamsError naming the first field out of its range (what a settings file or a
        flag could get wrong without its kind being wrong: a reversed band, a fraction beyond 1)."""
        from skills.params import BadParamsError

        def pair(key, lo, hi, allow_empty=False):
            v = getattr(self, key)
            if allow_empty and len(v) == 0:
                return
            ok = len(v) == 2 and all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in v)
            if not ok or not (lo <= v[0] < v[1] <= hi):
                raise BadParamsError(key, f"takes [lo, hi] with {lo} <= lo < hi <= {hi}"
                                          f"{' (or [] for none)' if allow_empty else ''}, got {list(v)!r}")

        pair("long_fold_band_x_m", 0.0, 1.0)
        pair("long_fold_edge_picks", 0.0, 1.0, allow_empty=True)
        ranges = {"turn_grasp_ratio": (0.05, 0.5), "rest_area_ratio": (0.0, 1.0), "long_fold_max_angle_deg": (0, 90),
                  "long_fold_line_tolerance_m": (0.0, 0.2), "long_fold_max_shift_m": (0.0, 0.3),
                  "side_fold_max_shift_m": (0.0, 0.3), "shift_step_m": (0.0, 0.2), "centre_y_tolerance_m": (0.0, 0.2)}
        for key, (lo, hi) in ranges.items():
            v = getattr(self, key)
            if not lo <= v <= hi:
                raise BadParamsError(key, f"takes a number in [{lo}, {hi}], got {v!r}")
        if not isinstance(self.rest_passes, int) or not 0 <= self.rest_passes <= 5:
            raise BadParamsError("rest_passes", f"takes an integer in [0, 5], got {self.rest_passes!r}")
        return self


# Settings that act before the first line (the turn, the centring): an instruction's ``params`` may set them, a line's
# own may not.
BEFORE_FIRST_LINE = ("turn_before_fold", "turn_min_gain_m", "turn_grasp_ratio", "turn_centre_x_m", "centre_y_m",
                     "centre_y_tolerance_m")


class _FrozenMap(tuple):
    """A settings mapping as a tuple of (key, value) pairs (hashable: the params dataclass stays frozen)."""


def _freeze(v):
    if isinstance(v, dict):
        return _FrozenMap((k, _freeze(x)) for k, x in v.items())
    return tuple(_freeze(x) for x in v) if isinstance(v, list) else v


def _thaw(items: _FrozenMap) -> dict:
    return {k: _thaw(v) if isinstance(v, _FrozenMap) else v for k, v in items}


def _file_error(instruction, key: str, problem: str, lines: dict, prefix: str):
    """InstructionError at the YAML line of ``key`` (relative to ``prefix``, e.g. 'params'), or of the mapping."""
    from perception.errors import InstructionError

    sub = key.split(".", 1)[1] if key.startswith(f"{prefix}.") else key
    line = lines.get(sub) or lines.get(sub.split(".")[0]) or lines.get("<params>")
    where = f"{instruction.source}:{line}" if line else instruction.source
    return InstructionError(where, key if key.startswith(f"{prefix}.") else f"{prefix}.{sub}", problem)


def _without(settings: dict, overrides) -> dict:
    """``settings`` less every key ``overrides`` sets (``fold`` key by key): the user's explicit choice wins over a
    line's own settings too."""
    out = {}
    for k, v in settings.items():
        if k == "fold" and isinstance(v, dict) and isinstance(overrides.get("fold"), dict):
            rest = {q: x for q, x in v.items() if q not in overrides["fold"]}
            if rest:
                out[k] = rest
        elif k not in overrides:
            out[k] = v
    return out


def instruction_params(instruction, overrides=None, base: InstructionFoldParams = InstructionFoldParams(),
                       where: str = "override") -> InstructionFoldParams:
    """``base`` with the instruction file's fold settings (its ``params``: fields of InstructionFoldParams, ``fold``
    nested for FoldParams), then ``overrides`` (a mapping of the same, e.g. a command line's) on top: defaults <
    the garment's instruction < the user's explicit choice. Lines with settings of their own are carried in
    ``line_settings`` (``for_line``: defaults < the instruction < the line < the user's explicit choice). A bad
    setting in the file raises InstructionError naming the file, its line and the key; one in ``overrides`` raises
    skills.params.BadParamsError naming ``where``."""
    from skills.params import BadParamsError, with_overrides

    own = getattr(instruction, "params", None) or {}
    not_a_setting = "is not a setting: a line's own settings are its {start, end, params} in the lines"
    if "line_settings" in own:
        raise _file_error(instruction, "params.line_settings", not_a_setting,
                          getattr(instruction, "param_lines", None) or {}, "params")
    try:  # (instruction None: no file, the defaults)
        params = with_overrides(base, own, "params").validate()
    except BadParamsError as e:
        raise _file_error(instruction, e.key, e.problem, getattr(instruction, "param_lines", None) or {},
                          "params") from None
    entries = []
    for a, alt in enumerate(getattr(instruction, "alternatives", ()) or ()):
        for i, raw in enumerate(getattr(alt, "line_params", ()) or ()):
            if not raw:
                continue
            prefix = f"alternatives[{a}].lines[{i}].params"
            lines = alt.line_param_lines[i]
            for k in raw:
                if k == "line_settings":
                    raise _file_error(instruction, f"{prefix}.{k}", not_a_setting, lines, prefix)
                if k in BEFORE_FIRST_LINE:
                    raise _file_error(instruction, f"{prefix}.{k}", "acts before the first line, not per line: set "
                                      "it in the instruction's params", lines, prefix)
            try:
                with_overrides(params, raw, prefix).validate()
            except BadParamsError as e:
                raise _file_error(instruction, e.key, e.problem, lines, prefix) from None
            kept = _without(raw, overrides or {})
            if kept:
                entries.append((a, i, _freeze(kept)))
    params = replace(params, line_settings=tuple(entries))
    if not overrides:
        return params
    if "line_settings" in overrides:
        raise BadParamsError(f"{where}.line_settings", not_a_setting)
    out = with_overrides(params, overrides, where)
    try:
        out.validate()
        for a, i, _ in out.line_settings:
            out.for_line(a, i).validate()
    except BadParamsError as e:
        raise BadParamsError(f"{where}.{e.key}", e.problem) from None
    return out


def fold_skill_params(instruction, alternative: int | None = None, index: int | None = None) -> dict:
    """The fold primitive's settings an instruction asks for, as written (its ``params.fold``, then line ``index``
    of ``alternative``'s own ``params.fold`` on top): what a tree's fold action carries to the skill."""
    out = dict((getattr(instruction, "params", None) or {}).get("fold") or {})
    alts = getattr(instruction, "alternatives", ()) or ()
    if alternative is not None and index is not None and 0 <= alternative < len(alts):
        out.update(alts[alternative].params_of_line(index).get("fold") or {})
    return out
