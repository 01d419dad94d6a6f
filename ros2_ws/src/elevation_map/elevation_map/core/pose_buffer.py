"""A short history of stamped poses, interpolated at a sensor's stamp (numpy only)."""

from __future__ import annotations

import bisect
import enum

import numpy as np


class PoseLookup(enum.Enum):
    """Outcome of PoseBuffer.lookup."""

    OK = "ok"
    EMPTY = "no pose received yet"
    TOO_OLD = "older than the pose buffer"
    TOO_NEW = "newer than the newest pose"


def slerp(q0_xyzw: np.ndarray, q1_xyzw: np.ndarray, a: float) -> np.ndarray:
    """Spherical linear interpolation between unit quaternions (xyzw), a in [0, 1].

    q(a) = (sin((1 - a) theta) q0 + sin(a theta) q1) / sin(theta), cos(theta) = <q0, q1>, after
    flipping q1 into q0's hemisphere (q and -q are one rotation); normalised lerp when theta ~ 0.
    """
    q0 = np.asarray(q0_xyzw, dtype=float)
    q1 = np.asarray(q1_xyzw, dtype=float)
    dot = float(np.dot(q0, q1))
    if dot < 0.0:
        q1, dot = -q1, -dot
    if dot > 0.9995:
        q = q0 + a * (q1 - q0)
    else:
        theta = np.arccos(dot)
        q = (np.sin((1.0 - a) * theta) * q0 + np.sin(a * theta) * q1) / np.sin(theta)
    return q / np.linalg.norm(q)


class PoseBuffer:
    """Poses (p (3,) [m], q (4,) xyzw) by stamp [s], kept for duration_s behind the newest.

    lookup(t) interpolates between the two poses around t: position linearly, orientation by slerp.
    A stamp up to max_hold_s newer than the newest pose gets the newest pose (zero-order hold).
    """

    def __init__(self, duration_s: float = 2.0, max_hold_s: float = 0.0):
        if not duration_s > 0.0:
            raise ValueError(f"PoseBuffer.duration_s: must be > 0, got {duration_s!r}")
        if not max_hold_s >= 0.0:
            raise ValueError(f"PoseBuffer.max_hold_s: must be >= 0, got {max_hold_s!r}")
        self.duration_s = float(duration_s)
        self.max_hold_s = float(max_hold_s)
        self._t: list[float] = []
        self._p: list[np.ndarray] = []
        self._q: list[np.ndarray] = []

    def __len__(self) -> int:
        return len(self._t)

    @property
    def newest_s(self) -> float | None:
        return self._t[-1] if self._t else None

    @property
    def oldest_s(self) -> float | None:
        return self._t[0] if self._t else None

    def clear(self) -> None:
        self._t.clear()
        self._p.clear()
        self._q.clear()

    def add(self, stamp_s: float, p: np.ndarray, q_xyzw: np.ndarray) -> bool:
        """Append a pose. Returns False (and stores nothing) when stamp_s is older than the newest
        pose or the pose is not finite: the caller decides (time going back means a reset)."""
        p = np.asarray(p, dtype=float).reshape(3)
        q = np.asarray(q_xyzw, dtype=float).reshape(4)
        norm = float(np.linalg.norm(q))
        if not (np.isfinite(stamp_s) and np.isfinite(p).all() and np.isfinite(q).all() and norm > 1e-9):
            return False
        if self._t and stamp_s < self._t[-1]:
            return False
        if self._t and stamp_s == self._t[-1]:  # same stamp: the later message wins
            self._p[-1], self._q[-1] = p, q / norm
            return True
        self._t.append(float(stamp_s))
        self._p.append(p)
        self._q.append(q / norm)
        # Drop what fell out of the window, keeping one pose older than it for interpolation.
        cut = bisect.bisect_left(self._t, stamp_s - self.duration_s) - 1
        if cut > 64:  # amortised: trim in chunks
            del self._t[:cut], self._p[:cut], self._q[:cut]
        return True

    def lookup(self, stamp_s: float) -> tuple[PoseLookup, np.ndarray | None, np.ndarray | None]:
        """(status, p (3,), q (4,) xyzw) at stamp_s; p and q are None unless status is OK."""
        if not self._t:
            return PoseLookup.EMPTY, None, None
        newest = self._t[-1]
        if stamp_s > newest:
            if stamp_s - newest <= self.max_hold_s:
                return PoseLookup.OK, self._p[-1].copy(), self._q[-1].copy()
            return PoseLookup.TOO_NEW, None, None
        if stamp_s < max(self._t[0], newest - self.duration_s):
            return PoseLookup.TOO_OLD, None, None
        i = bisect.bisect_left(self._t, stamp_s)
        if self._t[i] == stamp_s:
            return PoseLookup.OK, self._p[i].copy(), self._q[i].copy()
        t0, t1 = self._t[i - 1], self._t[i]
        a = (stamp_s - t0) / (t1 - t0)
        p = self._p[i - 1] + a * (self._p[i] - self._p[i - 1])
        return PoseLookup.OK, p, slerp(self._q[i - 1], self._q[i], a)
