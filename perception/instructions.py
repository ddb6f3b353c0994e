"""Fold instructions: a template mask plus alternative ordered folding lines.

Two file formats are read:

* the authors' JSON (``{"instructions": [{"folding-lines": [[[x1, y1], [x2, y2]], ...], "grasp-points": ...}]}``,
  full-frame template pixels; the template is the sibling ``<stem>-template.png``), and
* our YAML (docs/perception.md has the schema; an example lives in tests/data/instructions/)::

    name: shirt                       # optional, defaults to the file stem
    template:
      mask: shirt-template.png        # PNG path relative to this file; garment pixels > 127
      frame: full                     # full (1032x772 camera frame) | net (256x192 network view)
      # or, for a simulated garment:  garment: tshirt   (world.garments model, rendered flat in the net view)
    units: px                         # px (template pixels) | normalized (0..1 of the template width / height)
                                      # | garment_m (metres in the garment frame: x right, y to the collar;
                                      #   only with template.garment)
    alternatives:                     # one is chosen after registration: first line closest to the robot
      - name: left-sleeve-first       # optional
        lines:                        # folded in this order
          - [[380, 757], [380, 57]]   # start -> end; the part LEFT of the travel direction (on screen) folds over
          - {start: [629, 57], end: [629, 757]}
          - start: [107, 394]         # a line may carry its own fold settings (the same fields as ``params``
            end: [907, 394]           #   below), over the instruction's for this line only
            params: {long_fold_edge_picks: [0.15, 0.85]}
        grasp_points: [[417, 394], [592, 394]]   # optional
    params:                           # optional: how to fold this garment, fields of
      move_before_fold: false         #   skills.instruction_fold.InstructionFoldParams (``fold:`` nested: the fold
      fold: {approach_height_step_m: 0.0}   # primitive's FoldParams); checked by the skills, which know them

Every mistake raises :class:`InstructionError` naming the file, the key (with its YAML line) and what is valid.
"""

from __future__ import annotations

import json
from dataclasses import replace
from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np
import yaml

from perception.camera import full_to_net_affine
from perception.errors import InstructionError
from perception.segmentation import segmentation_from_mask
from perception.types import Alternative, FoldLine, Instruction
from world.types import NET_H, NET_W, PHOXI_FULL

FRAMES = {"full": (PHOXI_FULL.width, PHOXI_FULL.height), "net": (NET_W, NET_H)}
UNITS = ("px", "normalized", "garment_m")
TOP_KEYS = {"name", "template", "units", "alternatives", "params"}
REPO_ROOT = Path(__file__).resolve().parents[1]
SEARCH_DIRS = (REPO_ROOT / "trees" / "instructions", REPO_ROOT / "tests" / "data" / "speedfolding")


def _lines_of(node, prefix: str = "") -> dict[str, int]:
    """Key path -> 1-based YAML line, from the composed node tree."""
    out = {prefix or "<root>": node.start_mark.line + 1}
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            out.update(_lines_of(v, f"{prefix}.{k.value}" if prefix else str(k.value)))
    elif isinstance(node, yaml.SequenceNode):
        for i, v in enumerate(node.value):
            out.update(_lines_of(v, f"{prefix}[{i}]"))
    return out


class _Ctx:
    def __init__(self, path: Path, lines: dict[str, int] | None = None):
        self.path, self.lines = path, lines or {}

    def error(self, key: str, problem: str, valid: str = "") -> InstructionError:
        where = f"{self.path}:{self.lines[key]}" if key in self.lines else str(self.path)
        return InstructionError(where, key, problem, valid)


def _point(ctx: _Ctx, key: str, v) -> tuple[float, float]:
    ok = isinstance(v, (list, tuple)) and len(v) == 2 and all(
        isinstance(c, (int, float)) and not isinstance(c, bool) and np.isfinite(c) for c in v)
    if not ok:
        raise ctx.error(key, f"expected a point [x, y] of two numbers, got {v!r}")
    return float(v[0]), float(v[1])


def _line(ctx: _Ctx, key: str, v, allow_params: bool = False) -> FoldLine:
    if isinstance(v, dict):
        allowed = {"start", "end"} | ({"params"} if allow_params else set())
        extra = set(v) - allowed
        if extra or not {"start", "end"} <= set(v):
            raise ctx.error(key, f"a line mapping needs 'start' and 'end'{' (and optionally params)' * allow_params}"
                                 f", got keys {sorted(v)}", ", ".join(sorted(allowed)))
        a, b = _point(ctx, f"{key}.start", v["start"]), _point(ctx, f"{key}.end", v["end"])
    elif isinstance(v, (list, tuple)) and len(v) == 2:
        a, b = _point(ctx, f"{key}[0]", v[0]), _point(ctx, f"{key}[1]", v[1])
    else:
        raise ctx.error(key, f"expected a line [[x1, y1], [x2, y2]] or {{start: .., end: ..}}, got {v!r}")
    if np.hypot(b[0] - a[0], b[1] - a[1]) < 1e-9:
        raise ctx.error(key, "start and end are the same point; a folding line needs a direction")
    return FoldLine(a, b)


def _read_template(ctx: _Ctx, key: str, png: Path, frame: str) -> np.ndarray:
    img = cv2.imread(str(png), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise ctx.error(key, f"template image {png} is missing or not an image")
    if (img.shape[1], img.shape[0]) != FRAMES[frame]:
        w, h = FRAMES[frame]
        raise ctx.error(key, f"template {png.name} is {img.shape[1]}x{img.shape[0]} but frame {frame!r} is {w}x{h}")
    seg = segmentation_from_mask(img > 127)
    if seg.empty:
        raise ctx.error(key, f"template {png.name} has no garment pixels (> 127)")
    return seg.mask


def _alternatives(ctx: _Ctx, raw, scale: tuple[float, float], line_key: str, grasp_key: str,
                  prefix: str, own_params: bool = False) -> tuple[Alternative, ...]:
    if not isinstance(raw, list) or not raw:
        raise ctx.error(prefix, "expected a non-empty list of alternatives")
    alts = []
    sx, sy = scale
    for i, a in enumerate(raw):
        k = f"{prefix}[{i}]"
        if not isinstance(a, dict):
            raise ctx.error(k, f"expected a mapping with '{line_key}', got {type(a).__name__}")
        valid = {line_key, grasp_key, "name"}
        if set(a) - valid:
            raise ctx.error(k, f"unknown keys {sorted(set(a) - valid)}", ", ".join(sorted(valid)))
        if line_key not in a or not isinstance(a[line_key], list) or not a[line_key]:
            raise ctx.error(f"{k}.{line_key}" if line_key in a else k, f"needs a non-empty list '{line_key}'")
        lines, own, own_lines = [], [], []
        for j, ln in enumerate(a[line_key]):
            lk = f"{k}.{line_key}[{j}]"
            fl = _line(ctx, lk, ln, allow_params=own_params)
            lines.append(FoldLine((fl.start[0] * sx, fl.start[1] * sy), (fl.end[0] * sx, fl.end[1] * sy)))
            lp = ln.get("params", {}) if isinstance(ln, dict) else {}
            if lp is None:
                lp = {}
            if not isinstance(lp, dict):
                raise ctx.error(f"{lk}.params", f"expected a mapping of fold settings, got {lp!r}")
            own.append(lp)
            pre = f"{lk}.params"
            own_lines.append({"<params>": ctx.lines.get(pre), **{q[len(pre) + 1:]: n for q, n in ctx.lines.items()
                                                                 if q.startswith(pre + ".")}} if lp else {})
        gp = a.get(grasp_key)
        grasp = None
        if gp is not None:
            if not isinstance(gp, list):
                raise ctx.error(f"{k}.{grasp_key}", f"expected a list of points or null, got {gp!r}")
            grasp = tuple((p[0] * sx, p[1] * sy) for p in
                          (_point(ctx, f"{k}.{grasp_key}[{m}]", q) for m, q in enumerate(gp)))
        has_own = any(own)
        alts.append(Alternative(tuple(lines), grasp, str(a.get("name", f"alternative {i}")),
                                tuple(own) if has_own else (), tuple(own_lines) if has_own else ()))
    return tuple(alts)


def load_json_instruction(path: str | Path, template_path: str | Path | None = None) -> Instruction:
    """The authors' format (facts 5.1): full-frame template pixels; template = ``<stem>-template.png``."""
    path = Path(path)
    ctx = _Ctx(path)
    try:
        raw = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ctx.error("<root>", f"cannot read JSON: {e}") from e
    if not isinstance(raw, dict) or "instructions" not in raw:
        raise ctx.error("instructions", "missing top-level key 'instructions'")
    png = Path(template_path) if template_path else path.with_name(f"{path.stem}-template.png")
    template = _read_template(ctx, "template", png, "full")
    alts = _alternatives(ctx, raw["instructions"], (1.0, 1.0), "folding-lines", "grasp-points", "instructions")
    return Instruction(path.stem, template, alts, full_to_net_affine(), str(path))


def load_yaml_instruction(path: str | Path) -> Instruction:
    """Our YAML format (module docstring)."""
    path = Path(path)
    try:
        text = path.read_text()
        node = yaml.compose(text)
        raw = yaml.safe_load(text)
    except (OSError, yaml.YAMLError) as e:
        raise InstructionError(path, "<root>", f"cannot read YAML: {e}") from e
    ctx = _Ctx(path, _lines_of(node) if node is not None else {})
    if not isinstance(raw, dict):
        raise ctx.error("<root>", "expected a mapping", ", ".join(sorted(TOP_KEYS)))
    if set(raw) - TOP_KEYS:
        bad = sorted(set(raw) - TOP_KEYS)[0]
        raise ctx.error(bad, "unknown key", ", ".join(sorted(TOP_KEYS)))
    for k in ("template", "alternatives"):
        if k not in raw:
            raise ctx.error("<root>", f"missing key '{k}'", ", ".join(sorted(TOP_KEYS)))
    t = raw["template"]
    keys = {"mask", "frame", "garment"}
    if not isinstance(t, dict) or len({"mask", "garment"} & set(t)) != 1:
        raise ctx.error("template", "expected a mapping with exactly one of 'mask' (PNG path) or 'garment' "
                                    "(simulated garment name), and 'frame'", "mask, garment, frame")
    if set(t) - keys:
        raise ctx.error(f"template.{sorted(set(t) - keys)[0]}", "unknown key", ", ".join(sorted(keys)))
    frame = t.get("frame", "net" if "garment" in t else "full")
    if frame not in FRAMES:
        raise ctx.error("template.frame", f"unknown frame {frame!r}", ", ".join(FRAMES))
    units = raw.get("units", "px")
    if units not in UNITS:
        raise ctx.error("units", f"unknown units {units!r}", ", ".join(UNITS))
    to_px = None
    if "garment" in t:
        if frame != "net":
            raise ctx.error("template.frame", f"a garment template is rendered in the network view, not {frame!r}",
                            "net")
        template, to_px = _garment_template(ctx, str(t["garment"]))
    else:
        if units == "garment_m":
            raise ctx.error("units", "garment_m needs template.garment", "px, normalized")
        template = _read_template(ctx, "template.mask", (path.parent / str(t["mask"])).resolve(), frame)
    w, h = FRAMES[frame]
    scale = (float(w), float(h)) if units == "normalized" else (1.0, 1.0)
    alts = _alternatives(ctx, raw["alternatives"], scale, "lines", "grasp_points", "alternatives", own_params=True)
    if units == "garment_m":
        alts = tuple(_map_alternative(a, to_px) for a in alts)
    T = full_to_net_affine() if frame == "full" else np.eye(3)
    params = raw.get("params", {}) or {}
    if not isinstance(params, dict):
        raise ctx.error("params", f"expected a mapping of fold settings, got {params!r}")
    lines = {k[len("params."):]: n for k, n in ctx.lines.items() if k.startswith("params.")}
    return Instruction(str(raw.get("name", path.stem)), template, alts, T, str(path), params,
                       {"<params>": ctx.lines.get("params"), **lines})


def _garment_template(ctx: _Ctx, name: str):
    """The flat mask of a simulated garment (world.garments) in the network view at its default pose, and the
    garment-frame metres -> network pixel mapping."""
    from perception.camera import world_to_pixel
    from world.errors import UnknownNameError
    from world.garments import FlatPose, garment_names, get_garment
    from world.types import PHOXI_T_WORLD_CAMERA, network_intrinsics

    try:
        model = get_garment(name)
    except UnknownNameError:
        raise ctx.error("template.garment", f"unknown garment {name!r}", ", ".join(garment_names())) from None
    K, pose = network_intrinsics(), FlatPose()
    mask = segmentation_from_mask(model.template_mask(K, PHOXI_T_WORLD_CAMERA, pose)).mask

    def to_px(xy):
        return world_to_pixel(pose.to_world(np.atleast_2d(np.asarray(xy, float))), K, PHOXI_T_WORLD_CAMERA)

    return mask, to_px


def _map_alternative(alt: Alternative, to_px) -> Alternative:
    lines = []
    for ln in alt.lines:
        a, b = to_px([ln.start, ln.end])
        lines.append(FoldLine((float(a[0]), float(a[1])), (float(b[0]), float(b[1]))))
    gp = None if alt.grasp_points is None else tuple((float(p[0]), float(p[1])) for p in to_px(alt.grasp_points))
    return replace(alt, lines=tuple(lines), grasp_points=gp)


@lru_cache(maxsize=32)
def _load_cached(path: str, mtime_ns: int) -> Instruction:
    p = Path(path)
    return load_yaml_instruction(p) if p.suffix in (".yaml", ".yml") else load_json_instruction(p)


def load_instruction(name_or_path: str | Path, search_dirs=SEARCH_DIRS) -> Instruction:
    """Load by path (.json / .yaml / .yml) or by bare name, looked up as ``<dir>/<name>.yaml`` then ``.json``.
    Results are cached per file and modification time, so the registration's template caches stay warm (treat the
    returned arrays as read-only)."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml", ".json"):
        if not p.exists():
            return load_yaml_instruction(p) if p.suffix != ".json" else load_json_instruction(p)  # raises clearly
        return _load_cached(str(p.resolve()), p.stat().st_mtime_ns)
    tried = []
    for d in search_dirs:
        for ext in (".yaml", ".yml", ".json"):
            cand = Path(d) / f"{name_or_path}{ext}"
            tried.append(str(cand))
            if cand.exists():
                return load_instruction(cand)
    names = sorted({f.stem for d in search_dirs if Path(d).is_dir() for f in Path(d).iterdir()
                    if f.suffix in (".yaml", ".yml", ".json")})
    raise InstructionError(name_or_path, "<name>", "no such instruction", ", ".join(names) or "(none found)")
