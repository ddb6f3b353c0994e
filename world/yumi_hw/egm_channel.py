"""One arm's EGM channel: the ``abb_robot_client`` EGM client (protobuf over UDP) in our units and joint order.

The controller opens the conversation: its EGM device sends ``EgmRobot`` feedback (6 robot axes + axis 7 as the
first external joint, degrees) to our port at the EGM rate, and we answer each with an ``EgmSensor`` joint command
to the address it came from. :class:`Feedback` and :meth:`EgmChannel.send` speak physical order and radians.
"""

from __future__ import annotations

import logging
import select
import socket
import time
from dataclasses import dataclass

import numpy as np

from world.yumi_hw._optional import import_abb_robot_client
from world.yumi_hw.errors import EgmError
from world.yumi_hw.joints import abb_deg_to_phys, phys_to_abb_deg

log = logging.getLogger(__name__)
EGM, _ = import_abb_robot_client()


@dataclass(frozen=True)
class Feedback:
    """One ``EgmRobot`` message, converted. q_rad: (7,) physical order."""

    q_rad: np.ndarray
    tm_ms: int  # controller clock of the message (EgmHeader.tm)
    seqno: int
    motors_on: bool
    rapid_running: bool
    received_s: float  # our monotonic clock


class _BoundEGM(EGM):
    """The package's client, listening on a chosen local address instead of all interfaces."""

    def __init__(self, host: str, port: int):  # noqa: D107 -- mirrors EGM.__init__ (abb-robot-client 0.4.0)
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.socket.bind((host, port))
        self.send_sequence_number = 0
        self.egm_addr = None
        self.count = 0


class EgmChannel:
    """EGM for one arm. ``open()`` binds the UDP port; nothing is sent before feedback has arrived."""

    def __init__(self, arm: str, host: str, port: int, send_speed_ref: bool = True):
        self.arm, self.host, self.port, self.send_speed_ref = arm, host, port, send_speed_ref
        self._egm: _BoundEGM | None = None
        self.last: Feedback | None = None
        self.sent = 0

    def open(self) -> None:
        try:
            self._egm = _BoundEGM(self.host, self.port)
        except OSError as e:
            raise EgmError(self.arm, f"cannot listen on UDP {self.host}:{self.port}: {e.strerror}") from None
        self.port = self._egm.socket.getsockname()[1]

    def close(self) -> None:
        if self._egm is not None:
            self._egm.close()
            self._egm = None

    @property
    def socket(self) -> socket.socket:
        if self._egm is None:
            raise EgmError(self.arm, "channel is not open")
        return self._egm.socket

    def drain(self) -> Feedback | None:
        """Read every queued message without waiting; keep and return the newest (None if none was queued)."""
        newest = None
        for _ in range(10000):  # bounded: a socket buffer never holds more
            ok, state = self._egm.receive_from_robot(timeout=0)
            if not ok:
                break
            newest = self._convert(state)
        if newest is not None:
            self.last = newest
        return newest

    def _convert(self, state) -> Feedback | None:
        if state.joint_angles is None:
            return None
        joints = np.asarray(state.joint_angles, dtype=float)
        if len(joints) >= 7:  # some systems report axis 7 among the robot joints
            robax, axis7 = joints[:6], joints[6]
        elif len(joints) == 6 and state.external_axes is not None and len(state.external_axes) >= 1:
            robax, axis7 = joints, float(state.external_axes[0])
        else:
            raise EgmError(self.arm, f"feedback has {len(joints)} joints and no external axis; axis 7 is missing")
        hdr = state.robot_message.header
        return Feedback(abb_deg_to_phys(robax, axis7), int(hdr.tm), int(hdr.seqno), bool(state.motors_on),
                        bool(state.rapid_running), time.monotonic())

    def send(self, q_rad: np.ndarray, qd_rad_s: np.ndarray | None = None) -> bool:
        """Command one arm (physical order, rad and rad/s). False if no feedback has told us where to send."""
        robax, ext = phys_to_abb_deg(q_rad)
        speed = ext_speed = None
        if qd_rad_s is not None and self.send_speed_ref:
            speed, ext_speed = phys_to_abb_deg(qd_rad_s)
        ok = self._egm.send_to_robot(robax, speed_ref=speed, external_joints=ext, external_joints_speed=ext_speed)
        self.sent += int(ok)
        return ok


def wait_readable(channels: list[EgmChannel], timeout_s: float) -> list[EgmChannel]:
    """The channels with queued feedback, waiting at most ``timeout_s``."""
    if timeout_s < 0:
        return []
    socks = {ch.socket: ch for ch in channels}
    ready, _, _ = select.select(list(socks), [], [], timeout_s)
    return [socks[s] for s in ready]
