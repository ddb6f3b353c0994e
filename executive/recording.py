"""Recording an episode to rerun: a :class:`Recorder` leaves log to, and a tick handler for the tree's status.

Two timelines: ``tick`` (sequence) and ``robot_time`` (duration, the world's clock). Entities:

- ``bt/tick`` (TextLog: nodes that ran and changed status/feedback), ``bt/tree`` (TextDocument, the tree with
  statuses, when it changes), ``bt/blackboard`` (TextLog: changed entries)
- ``world/camera`` (Pinhole + Transform3D), ``world/camera/gray`` (JPEG), ``world/camera/depth`` (PNG depth),
  ``world/camera/mask`` (SegmentationImage), ``world/camera/poses`` (Points2D, chosen poses)
- ``policy/value_map`` (JPEG of the mean value map), ``world/poses`` (Arrows3D, chosen world poses)
- ``world/trajectories/<primitive>`` (LineStrips3D of planned TCP paths, or joint series when no FK is known)
- ``robot`` (URDF) + ``robot/joint_transforms/<joint>``, ``world/cloth`` (Mesh3D, simulation only)
- ``metrics/*`` (Scalars), ``events`` (TextLog)

Robot and cloth state are logged at most every ``state_period_s`` of robot time, to keep an episode small.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from executive.optional import import_rerun

log = logging.getLogger(__name__)
URDF_PATH = Path(__file__).resolve().parent.parent / "world" / "yumi" / "yumi.urdf"


class Recorder:
    """The no-op recorder; :class:`RerunRecorder` overrides every method."""

    def bind(self, ctx) -> None:
        self.ctx = ctx

    def set_tick(self, tick: int, robot_time_s: float) -> None: ...

    def log_observation(self, obs) -> None: ...

    def log_mask(self, mask) -> None: ...

    def log_action(self, action, label: str) -> None: ...

    def log_skill(self, primitive: str, result) -> None: ...

    def log_scalar(self, name: str, value: float) -> None: ...

    def log_event(self, event: str, **values) -> None: ...

    def log_tree(self, tree, snapshot) -> None: ...

    def log_state(self) -> None: ...

    def close(self) -> None: ...


class RerunRecorder(Recorder):
    def __init__(self, path: str, state_period_s: float = 0.25, jpeg_quality: int = 80):
        self.rr = rr = import_rerun(path)
        self.path, self.state_period_s, self.jpeg_quality = str(path), state_period_s, jpeg_quality
        self.rec = rr.RecordingStream("speedfolding")
        self.rec.save(self.path)
        self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self.urdf = None
        self.last_status: dict = {}
        self.last_tree_text = ""
        self.last_bb: dict = {}
        self.last_state_s = -1e9
        self.camera_logged = False
        self.cloth_faces_logged = False
        self.ctx = None

    # ---- time ---------------------------------------------------------------------------------------------------
    def set_tick(self, tick: int, robot_time_s: float) -> None:
        self.rec.set_time("tick", sequence=int(tick))
        self.rec.set_time("robot_time", duration=float(robot_time_s))

    # ---- leaves -------------------------------------------------------------------------------------------------
    def log_observation(self, obs) -> None:
        import cv2

        rr = self.rr
        K = obs.intrinsics
        if not self.camera_logged:
            self.rec.log("world/camera", rr.Pinhole(focal_length=[K.fx, K.fy], principal_point=[K.cx, K.cy],
                                                    width=K.width, height=K.height), static=True)
            self.camera_logged = True
        T = np.asarray(obs.T_world_camera)
        self.rec.log("world/camera", rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]))
        ok, jpg = cv2.imencode(".jpg", np.ascontiguousarray(obs.gray), [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
        if ok:
            self.rec.log("world/camera/gray", rr.EncodedImage(contents=jpg.tobytes(), media_type="image/jpeg"))
        depth_mm = np.clip(np.nan_to_num(obs.depth_m) * 1000.0, 0, 65535).astype(np.uint16)
        ok, png = cv2.imencode(".png", depth_mm)
        if ok:
            self.rec.log("world/camera/depth", rr.EncodedDepthImage(png.tobytes(), media_type="image/png",
                                                                    meter=1000.0))

    def log_mask(self, mask) -> None:
        self.rec.log("world/camera/mask", self.rr.SegmentationImage(np.asarray(mask, dtype=np.uint8)))

    def log_action(self, action, label: str) -> None:
        import cv2

        rr = self.rr
        prim = str(getattr(action.primitive, "value", action.primitive))
        source = (getattr(action, "details", None) or {}).get("source", "")
        self.rec.log("events", rr.TextLog(f"{label}: {prim} score {float(action.score):.3f}"
                                          + (f" ({source})" if source else "")))
        px = [p for p in (getattr(action, "pixel_poses", None) or (getattr(action, "pose1", None),
                                                                    getattr(action, "pose2", None))) if p is not None]
        if px:
            uv = np.array([[float(p[0]), float(p[1])] for p in px])
            self.rec.log("world/camera/poses", rr.Points2D(uv, radii=3.0, labels=[f"{prim} {i + 1}" for i in
                                                                                  range(len(uv))]))
        world = [p for p in (getattr(action, "pose_1", None), getattr(action, "pose_2", None)) if p is not None]
        if world:
            from world.types import MATTRESS_TOP_Z_M

            xyy = [(p.x, p.y, p.yaw) if hasattr(p, "yaw") else tuple(p[:3]) for p in world]
            o = np.array([[x, y, MATTRESS_TOP_Z_M] for x, y, _ in xyy], dtype=float)
            v = np.array([[0.05 * np.cos(a), 0.05 * np.sin(a), 0.0] for _, _, a in xyy])
            self.rec.log("world/poses", rr.Arrows3D(origins=o, vectors=v, labels=[prim] * len(o)))
        maps = getattr(action, "value_maps", None)
        if maps is not None:
            m = np.asarray(maps, dtype=np.float32)  # (H, W), (R, H, W) or (2, R, H, W): pose-1 | pose-2 maps
            if m.ndim == 4:
                m = np.concatenate([x.mean(axis=0) for x in m], axis=1)
            while m.ndim > 2:
                m = m.mean(axis=0)
            m = (255 * (m - m.min()) / max(float(np.ptp(m)), 1e-9)).astype(np.uint8)
            ok, jpg = cv2.imencode(".jpg", cv2.applyColorMap(m, cv2.COLORMAP_JET))
            if ok:
                self.rec.log("policy/value_map", rr.EncodedImage(contents=jpg.tobytes(), media_type="image/jpeg"))

    def log_skill(self, primitive: str, result) -> None:
        rr = self.rr
        self.rec.log("events", rr.TextLog(f"{primitive}: {result.status} {result.reason}".strip(),
                                          level=rr.TextLogLevel.INFO if result.ok else rr.TextLogLevel.WARN))
        self.rec.log(f"metrics/skill_time_s/{primitive}", rr.Scalars(result.robot_time_s))
        strips = []
        fk = getattr(getattr(self.ctx, "motion", None), "fk", None)
        for traj in result.trajectories:
            arr = np.asarray(getattr(traj, "q", traj), dtype=float)
            if arr.ndim == 2 and arr.shape[1] == 3:
                strips.append(arr)
            elif arr.ndim == 2 and arr.shape[1] == 14 and fk is not None:
                for arm in ("left", "right"):
                    strips.append(np.array([fk(q)[arm][:3, 3] for q in arr[:: max(1, len(arr) // 50)]]))
            elif arr.ndim == 2 and arr.shape[1] == 14:
                t = np.asarray(traj.t_s, dtype=float) + (self.ctx.now() if self.ctx else 0.0)
                self.rec.send_columns(f"world/trajectories/{primitive}/q",
                                      indexes=[rr.TimeColumn("robot_time", duration=t)],
                                      columns=rr.Scalars.columns(scalars=arr))
        if strips:
            self.rec.log(f"world/trajectories/{primitive}", rr.LineStrips3D(strips, radii=0.003))

    def log_scalar(self, name: str, value: float) -> None:
        self.rec.log(name, self.rr.Scalars(float(value)))

    def log_event(self, event: str, **values) -> None:
        extra = " ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}" for k, v in values.items()
                         if v is not None)
        self.rec.log("events", self.rr.TextLog(f"{event} {extra}".strip()))

    # ---- tick handler -------------------------------------------------------------------------------------------
    def log_tree(self, tree, snapshot) -> None:
        """Per tick: nodes that ran with status + feedback (only when changed), the blackboard's changes."""
        import py_trees

        rr = self.rr
        now = {}
        for node in tree.root.iterate():
            if node.id in snapshot.visited:
                now[node.name] = (node.status.value, node.feedback_message)
        changed = {k: v for k, v in now.items() if self.last_status.get(k) != v}
        if changed:
            self.rec.log("bt/tick", rr.TextLog("; ".join(f"{k}: {s}" + (f" ({f})" if f else "")
                                                         for k, (s, f) in changed.items())))
            self.rec.log("bt/status", rr.AnyValues(root_status=tree.root.status.value, visited=len(now),
                                                   tip=(tree.tip().name if tree.tip() else "")))
            text = py_trees.display.unicode_tree(tree.root, show_status=True)
            if text != self.last_tree_text:
                self.rec.log("bt/tree", rr.TextDocument(text))
                self.last_tree_text = text
        self.last_status = now
        bb = py_trees.blackboard.Blackboard.storage
        lines = []
        for k, v in bb.items():
            if self.last_bb.get(k, _MISSING) is not v:
                lines.append(f"{k} = {_short(v)}")
        self.last_bb = dict(bb)
        if lines:
            self.rec.log("bt/blackboard", rr.TextLog("\n".join(lines)))
        self.log_state()

    def log_state(self) -> None:
        """Robot joints (URDF transforms) and cloth mesh, at most every state_period_s of robot time."""
        ctx = self.ctx
        if ctx is None:
            return
        t = ctx.now()
        if t - self.last_state_s < self.state_period_s:
            return
        self.last_state_s = t
        rr = self.rr
        try:
            q = np.asarray(ctx.world.robot.joint_positions(), dtype=float)
        except Exception:  # a backend without joint state (or busy hardware): skip this sample
            q = None
        if q is not None:
            if self.urdf is None and URDF_PATH.is_file():
                self.urdf = rr.urdf.UrdfTree.from_file_path(str(URDF_PATH), entity_path_prefix="robot")
                self.urdf.log_urdf_to_recording(self.rec)
            if self.urdf is not None:
                from world.types import JOINT_NAMES

                for name, angle in zip(JOINT_NAMES, q):
                    j = self.urdf.get_joint_by_name(name)
                    if j is not None:
                        self.rec.log(f"robot/joint_transforms/{name}", j.compute_transform(float(angle)))
            self.rec.log("robot/q", rr.Scalars(q))
        gt = getattr(ctx.world, "ground_truth", None)
        if gt is not None:
            try:
                xyz = np.asarray(gt.node_positions(), dtype=np.float32)
                if not self.cloth_faces_logged:
                    self.faces = np.asarray(gt.triangles(), dtype=np.uint32)
                    self.cloth_faces_logged = True
                self.rec.log("world/cloth", rr.Mesh3D(vertex_positions=xyz, triangle_indices=self.faces,
                                                      albedo_factor=[0.3, 0.5, 0.9]))
            except Exception as e:
                log.debug("cloth not logged: %s", e)

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()


_MISSING = object()


def _short(v) -> str:
    if isinstance(v, np.ndarray):
        return f"array{v.shape} {v.dtype}"
    if isinstance(v, float):
        return f"{v:.4g}"
    s = repr(v)
    return s if len(s) < 120 else s[:117] + "..."
