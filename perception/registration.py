"""Template registration: a particle-swarm optimiser over a 2D affine transform, maximising IoU with the mask.

The paper says "a particle-swarm optimizer computes an affine transformation"; the authors' code only did a greedy
random search over translation + rotation (facts 5.2). Here:

* the affine (in network pixels) is x = c_mask + t + R(rot) @ [[e^a, k], [0, e^b]] @ (q - c_template), with q the
  template point in the network view, R clockwise on screen, e^a / e^b scales and k a shear (det > 0 always, so
  the template is never mirrored);
* the score is a soft IoU: an anti-aliased template canvas is warped into the view (one cv2.warpAffine per particle,
  bilinear, so the score varies smoothly with sub-pixel motion) and compared with the mask; only the part of the
  template inside the view counts, so a garment cut by the image edge is not penalised for what cannot be seen;
* stage 1 sweeps 36 rotations, each at the area-matched scale, the nominal scale and with the moment-matched
  affine (re-centred on what is in view when the garment is cut by the image edge) at quarter resolution; stage 2
  runs one PSO sub-swarm per best candidate at half resolution, stage 2b one swarm around the winner, stage 3
  polishes at full resolution. Seeded; about 950 warps.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import cv2
import numpy as np

from perception.types import Alternative, Instruction, Registration, Segmentation

LO = np.array([-60.0, -60.0, -np.inf, np.log(0.6), np.log(0.6), -0.3])  # tx, ty (px), rot, log sx, log sy, shear
HI = np.array([60.0, 60.0, np.inf, np.log(1.6), np.log(1.6), 0.3])


@dataclass(frozen=True)
class RegisterParams:
    seed: int = 0
    n_rotations: int = 36  # stage 1 sweep
    n_seeds: int = 4  # best sweep candidates the swarm starts from
    particles: int = 24
    iterations: int = 16
    local_particles: int = 12  # stage 2b: one swarm around the winning basin
    local_iterations: int = 10
    sweep_scale: float = 0.25  # stage 1 runs at a quarter of the network resolution
    coarse_scale: float = 0.5  # stage 2 at half
    refine_particles: int = 10
    refine_iterations: int = 8
    fine_scale: float = 1.0
    affine: bool = True  # False: similarity only (scale shared, no shear)
    patience: int = 0  # stages 2b/3 stop after this many iterations without an IoU gain of 1e-4 (0 = never)


@dataclass(frozen=True, eq=False)
class _Canvas:
    image: np.ndarray  # uint8 (h, w): the template at ``scale`` x network resolution, anti-aliased
    scale: float  # canvas px per net px
    origin: np.ndarray  # (2,) net coordinates of canvas pixel (0, 0)
    centroid: np.ndarray  # (2,) template centroid in net coordinates (nominal placement)
    area: float  # template area in net px^2
    cov: np.ndarray  # (2, 2) second moments of the template in net coordinates


@lru_cache(maxsize=32)
def _canvas(instruction: Instruction, scale: float) -> _Canvas:
    T = instruction.T_net_template
    L = T[:2, :2]
    src = instruction.template.astype(np.uint8)
    m = cv2.moments(src, binaryImage=True)
    c = np.array([m["m10"], m["m01"]]) / m["m00"]
    cov_t = np.array([[m["mu20"], m["mu11"]], [m["mu11"], m["mu02"]]]) / m["m00"]
    x, y, w, h = cv2.boundingRect(src)
    corners = np.array([[x, y], [x + w, y], [x, y + h], [x + w, y + h]], float) @ L.T + T[:2, 2]
    lo = np.floor(corners.min(axis=0)) - 4
    size = np.ceil((corners.max(axis=0) + 4 - lo) * scale).astype(int)
    S = np.array([[scale, 0, -lo[0] * scale], [0, scale, -lo[1] * scale], [0, 0, 1.0]]) @ T
    k = max(int(0.5 / (abs(np.linalg.det(S[:2, :2])) ** 0.5)), 1)  # blur ~ half the shrink factor (anti-aliasing)
    src = src * np.uint8(255)
    if k > 1:
        src = cv2.blur(src, (k, k))
    img = cv2.warpAffine(src, S[:2], (int(size[0]), int(size[1])), flags=cv2.INTER_LINEAR)
    area = m["m00"] * abs(np.linalg.det(L))
    return _Canvas(img, scale, lo, L @ c + T[:2, 2], float(area), L @ cov_t @ L.T)


def _sqrtm(C: np.ndarray, inverse: bool = False) -> np.ndarray:
    w, V = np.linalg.eigh(C)
    w = np.maximum(w, 1e-9) ** (-0.5 if inverse else 0.5)
    return (V * w) @ V.T


def params_from_linear(L: np.ndarray) -> np.ndarray:
    """(rot, log sx, log sy, shear) with L = R(rot) @ [[sx, k], [0, sy]] (QR with a positive diagonal)."""
    Q, U = np.linalg.qr(L)
    D = np.diag(np.sign(np.diag(U)))
    Q, U = Q @ D, D @ U
    rot = np.arctan2(Q[1, 0], Q[0, 0])
    return np.array([rot, np.log(max(U[0, 0], 1e-9)), np.log(max(U[1, 1], 1e-9)), U[0, 1] / U[1, 1]])


def affine_matrices(params: np.ndarray, c_t: np.ndarray, c_m: np.ndarray) -> np.ndarray:
    """(P, 6) parameters -> (P, 3, 3) affines in network pixels (template-net -> current)."""
    tx, ty, rot, a, b, k = params.T
    c, s = np.cos(rot), np.sin(rot)
    sx, sy = np.exp(a), np.exp(b)
    L = np.empty((len(params), 2, 2))
    L[:, 0, 0], L[:, 0, 1] = c * sx, c * k - s * sy
    L[:, 1, 0], L[:, 1, 1] = s * sx, s * k + c * sy
    A = np.zeros((len(params), 3, 3))
    A[:, :2, :2] = L
    A[:, :2, 2] = c_m + np.c_[tx, ty] - L @ c_t
    A[:, 2, 2] = 1.0
    return A


class _Scorer:
    """Soft IoU of the warped template canvas with the mask, one cv2.warpAffine per particle."""

    def __init__(self, canvas: _Canvas, mask: np.ndarray, scale: float):
        self.canvas, self.scale = canvas, scale
        h, w = mask.shape
        self.size = (int(round(w * scale)), int(round(h * scale)))
        small = cv2.resize(mask.astype(np.uint8) * 255, self.size, interpolation=cv2.INTER_AREA)
        self.mask = (small > 127).astype(np.uint8)
        self.mask_count = float(np.count_nonzero(self.mask))
        self.mask_area = self.mask_count * 255.0
        # canvas px -> net: q = c / canvas.scale + origin; net -> output px: x * scale
        self.C = np.array([[1 / canvas.scale, 0, canvas.origin[0]], [0, 1 / canvas.scale, canvas.origin[1]],
                           [0, 0, 1.0]])
        self.S = np.diag([scale, scale, 1.0])
        self.n = 0

    def centre_in_view(self, A: np.ndarray, c_m: np.ndarray, rounds: int = 2) -> np.ndarray:
        """Translations (P, 2) that put the centroid of each warped template's IN-VIEW part on the mask centroid
        (a garment cut by the image edge has its visible centroid away from its true one)."""
        shift = np.zeros((len(A), 2))
        for i, a in enumerate(A):
            a = a.copy()
            for _ in range(rounds):
                w = cv2.warpAffine(self.canvas.image, (self.S @ a @ self.C)[:2], self.size, flags=cv2.INTER_LINEAR)
                m = cv2.moments(w)
                if m["m00"] <= 0:
                    break
                d = c_m - np.array([m["m10"], m["m01"]]) / m["m00"] / self.scale
                a[:2, 2] += d
                shift[i] += d
            self.n += rounds
        return shift

    def __call__(self, A: np.ndarray) -> np.ndarray:
        out = np.empty(len(A))
        W = np.einsum("ij,pjk,kl->pil", self.S, A, self.C)[:, :2]
        for i in range(len(A)):
            w = cv2.warpAffine(self.canvas.image, W[i], self.size, flags=cv2.INTER_LINEAR)
            inter = cv2.mean(w, mask=self.mask)[0] * self.mask_count
            area = cv2.sumElems(w)[0]
            out[i] = inter / max(self.mask_area + area - inter, 1e-9)
        self.n += len(A)
        return out


def _clip(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, LO, HI)
    x[:, 2] = np.mod(x[:, 2] + np.pi, 2 * np.pi) - np.pi
    return x


def _pso(x: np.ndarray, f, iters: int, rng: np.random.Generator, vmax: np.ndarray, tie,
         groups: np.ndarray | None = None, patience: int = 0, tol: float = 1e-4) -> tuple[np.ndarray, float]:
    """PSO (inertia 0.72, c1 = c2 = 1.49) maximising ``f``; the rotation difference wraps. ``groups`` (P,) splits
    the swarm into sub-swarms that each follow their own best (one per starting basin), so one early leader cannot
    pull every particle into its basin."""
    groups = np.zeros(len(x), int) if groups is None else groups
    v = rng.uniform(-1, 1, x.shape) * vmax * 0.5
    x = tie(_clip(x))
    fx = f(x)
    pbest, pval = x.copy(), fx.copy()

    def leaders() -> np.ndarray:
        lead = np.empty(len(x), int)
        for g in np.unique(groups):
            idx = np.nonzero(groups == g)[0]
            lead[idx] = idx[np.argmax(pval[idx])]
        return lead

    lead = leaders()
    best, stale = pval.max(), 0
    for _ in range(iters):
        r1, r2 = rng.random(x.shape), rng.random(x.shape)
        gv = pbest[lead] - x
        gv[:, 2] = np.mod(gv[:, 2] + np.pi, 2 * np.pi) - np.pi
        pv = pbest - x
        pv[:, 2] = np.mod(pv[:, 2] + np.pi, 2 * np.pi) - np.pi
        v = np.clip(0.72 * v + 1.49 * r1 * pv + 1.49 * r2 * gv, -vmax, vmax)
        x = tie(_clip(x + v))
        fx = f(x)
        better = fx > pval
        pbest[better], pval[better] = x[better], fx[better]
        lead = leaders()
        if patience:  # stop once the best score has not risen by ``tol`` for ``patience`` iterations
            stale = stale + 1 if pval.max() < best + tol else 0
            best = max(best, pval.max())
            if stale >= patience:
                break
    g = int(np.argmax(pval))
    return pbest[g], float(pval[g])


def register(seg: Segmentation, instruction: Instruction, params: RegisterParams = RegisterParams()) -> Registration:
    """Register ``instruction``'s template to the mask ``seg`` (network view). Returns the template-pixel -> net
    affine and its IoU (0 with the nominal placement when the mask is empty)."""
    if seg.empty:
        return Registration(instruction.T_net_template.copy(), 0.0, (), 0)
    rng = np.random.default_rng(params.seed)
    c_m = np.asarray(seg.centroid)
    coarse = _Scorer(_canvas(instruction, params.coarse_scale), seg.mask, params.coarse_scale)
    sweeper = _Scorer(_canvas(instruction, params.sweep_scale), seg.mask, params.sweep_scale)
    c_t = coarse.canvas.centroid
    tie = (lambda x: x) if params.affine else _similarity
    f_coarse = lambda x: coarse(affine_matrices(x, c_t, c_m))  # noqa: E731

    # Stage 1: rotation sweep, each rotation at the area-matched scale and with the affine that matches the mask's
    # second moments (exact for an affine warp of a fully visible garment), and at the template's own scale.
    s0 = np.clip(0.5 * np.log(seg.area_px / coarse.canvas.area), LO[3], HI[3])
    rots = np.linspace(-np.pi, np.pi, params.n_rotations, endpoint=False)
    iso = np.zeros((len(rots), 6))
    iso[:, 2], iso[:, 3], iso[:, 4] = rots, s0, s0
    ys, xs = np.nonzero(seg.mask[::2, ::2])
    Cm = np.cov(np.c_[xs, ys].T * 2.0) if len(xs) > 3 else np.eye(2)
    Lm, Lt = _sqrtm(Cm), _sqrtm(coarse.canvas.cov, inverse=True)
    mom = np.zeros((len(rots), 6))
    for i, r in enumerate(rots):
        c, s_ = np.cos(r), np.sin(r)
        mom[i, 2:] = params_from_linear(Lm @ np.array([[c, -s_], [s_, c]]) @ Lt)
    nominal = iso.copy()
    nominal[:, 3:5] = 0.0  # the template's own size: right when a cut-off or folded garment shrinks the mask area
    sweep = tie(_clip(np.vstack([iso, mom, nominal])))
    if seg.bbox[0] <= 0 or seg.bbox[1] <= 0 or seg.bbox[0] + seg.bbox[2] >= seg.mask.shape[1] or \
            seg.bbox[1] + seg.bbox[3] >= seg.mask.shape[0]:  # cut by the image edge: re-centre what is in view
        sweep[:, :2] = sweeper.centre_in_view(affine_matrices(sweep, c_t, c_m), c_m)
        sweep = _clip(sweep)
    order = np.argsort(-sweeper(affine_matrices(sweep, c_t, c_m)))
    seeds = _diverse(sweep[order], params.n_seeds)

    # Stage 2: PSO from the best sweep candidates.
    x0 = seeds[np.arange(params.particles) % len(seeds)].copy()
    x0[len(seeds):] += rng.normal(0, 1, (params.particles - len(seeds), 6)) * np.array(
        [3.0, 3.0, 0.1, 0.05, 0.05, 0.04])
    vmax = np.array([3.0, 3.0, 0.12, 0.05, 0.05, 0.04])
    best, _ = _pso(x0, f_coarse, params.iterations, rng, vmax, tie, np.arange(params.particles) % len(seeds))
    # Stage 2b: one swarm around the winning basin.
    xb = best + rng.normal(0, 1, (params.local_particles, 6)) * np.array([2.0, 2.0, 0.04, 0.03, 0.03, 0.03])
    xb[0] = best
    best, _ = _pso(xb, f_coarse, params.local_iterations, rng, vmax * 0.5, tie, patience=params.patience)

    # Stage 3: polish at full resolution.
    fine = _Scorer(_canvas(instruction, params.fine_scale), seg.mask, params.fine_scale)
    f_fine = lambda x: fine(affine_matrices(x, c_t, c_m))  # noqa: E731
    x1 = best + rng.normal(0, 1, (params.refine_particles, 6)) * np.array([0.7, 0.7, 0.01, 0.01, 0.01, 0.01])
    x1[0] = best
    best, _ = _pso(x1, f_fine, params.refine_iterations, rng, vmax * 0.2, tie, patience=params.patience)

    A = affine_matrices(best[None], c_t, c_m)[0]
    transform = A @ instruction.T_net_template
    return Registration(transform, warped_iou(seg.mask, instruction, transform), tuple(map(float, best)),
                        sweeper.n + coarse.n + fine.n)


def _diverse(cands: np.ndarray, n: int, min_rot: float = 0.5) -> np.ndarray:
    """The first ``n`` candidates (best first) whose rotations differ by more than ``min_rot`` rad."""
    out = []
    for c in cands:
        if all(abs(np.angle(np.exp(1j * (c[2] - o[2])))) > min_rot for o in out):
            out.append(c)
            if len(out) == n:
                break
    return np.array(out)


def _similarity(x: np.ndarray) -> np.ndarray:
    x = x.copy()
    x[:, 4] = x[:, 3]
    x[:, 5] = 0.0
    return x


def warp_template(instruction: Instruction, transform: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """The template pushed through ``transform`` (template px -> net px) into a bool image of ``shape``."""
    out = cv2.warpAffine(instruction.template.astype(np.uint8), transform[:2], (shape[1], shape[0]),
                         flags=cv2.INTER_NEAREST)
    return out.astype(bool)


def warped_iou(mask: np.ndarray, instruction: Instruction, transform: np.ndarray) -> float:
    """Exact IoU (in view) of the warped template with ``mask``."""
    w = warp_template(instruction, transform, mask.shape)
    union = np.count_nonzero(w | mask)
    return float(np.count_nonzero(w & mask) / union) if union else 0.0


def transform_alternative(alt: Alternative, transform: np.ndarray) -> Alternative:
    """Lines and grasp points of an alternative in network pixels."""
    gp = None
    if alt.grasp_points is not None:
        gp = tuple(tuple(map(float, p)) for p in np.asarray(alt.grasp_points) @ transform[:2, :2].T + transform[:2, 2])
    return replace(alt, lines=tuple(ln.transformed(transform) for ln in alt.lines), grasp_points=gp)


def choose_alternative(instruction: Instruction, reg: Registration, tie_px: float = 2.0) -> tuple[int, Alternative]:
    """The alternative whose FIRST line is closest to the robot (largest v_start + v_end after the transform; the
    robot is at the bottom of the image). Alternatives within ``tie_px`` of the best count as tied and the first in
    file order wins (the reference used exact ties, so sub-pixel registration noise decided between the shirt's
    two alternatives). Returns (index, alternative in network pixels)."""
    alts = [transform_alternative(a, reg.transform) for a in instruction.alternatives]
    keys = np.array([a.lines[0].start[1] + a.lines[0].end[1] for a in alts])
    i = int(np.nonzero(keys >= keys.max() - tie_px)[0][0])
    return i, alts[i]


@lru_cache(maxsize=16)
def prefolded(instruction: Instruction, alternative: int, n_lines: int) -> Instruction:
    """``instruction`` as it stands after its alternative ``alternative``'s first ``n_lines`` lines were folded:
    the template folded ideally along them (``perception.folding.apply_fold``, in the template's own frame) and that
    alternative alone, with its remaining lines (and their own settings). For a garment a primitive has already
    folded in part (a fling-to-fold lands a t-shirt with one side folded over), registration then matches what the
    camera sees. Cached per instruction object (``load_instruction`` returns one per file)."""
    from perception.folding import apply_fold

    alts = instruction.alternatives
    if not 0 <= alternative < len(alts):
        raise ValueError(f"instruction {instruction.name!r} has alternatives 0..{len(alts) - 1}, not {alternative}")
    alt = alts[alternative]
    if not 0 <= n_lines < len(alt.lines):
        raise ValueError(f"instruction {instruction.name!r}, alternative {alternative}: prefold 0..{len(alt.lines) - 1}"
                         f" of its {len(alt.lines)} lines (one must remain), not {n_lines}")
    template = np.asarray(instruction.template, bool)
    for ln in alt.lines[:n_lines]:
        template = apply_fold(template, ln)
    rest = replace(alt, lines=alt.lines[n_lines:], line_params=alt.line_params[n_lines:],
                   line_param_lines=alt.line_param_lines[n_lines:])
    name = f"{instruction.name}[{alt.name or alternative}, {n_lines} folded]"
    return replace(instruction, name=name, template=template, alternatives=(rest,))


def register_prefolded(seg: Segmentation, instruction: Instruction, n_lines: int,
                       params: RegisterParams = RegisterParams()) -> tuple[int, Instruction, Registration]:
    """Register, for each alternative, the template folded along its first ``n_lines`` lines (:func:`prefolded`)
    and keep the best match (highest IoU; the first on ties): which alternative's first folds the garment shows
    decides how it goes on (a t-shirt whose left side is folded over goes on with the right side). Returns (the
    alternative's index in ``instruction``, the prefolded instruction, its registration)."""
    best = None
    for i in range(len(instruction.alternatives)):
        inst = prefolded(instruction, i, n_lines)
        reg = register(seg, inst, params)
        if best is None or reg.iou > best[2].iou:
            best = (i, inst, reg)
    return best
