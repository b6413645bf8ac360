"""Key-frame tracks with minimum-jerk transitions: the velocity profile of human reaching.

Between two keys where the motion stops, a value moves along the minimum-jerk curve
s(u) = 10u^3 - 15u^4 + 6u^5 (Flash and Hogan 1985): zero velocity and acceleration at both
keys, a bell-shaped speed in between. Two equal keys in a row make a hold.

Not every key is a stop: where a preparation flows into its stroke the hand passes through the
key without halting. Each key therefore gets a velocity: zero for keys marked `stop` (stroke
apexes), for the first and last key and, per dimension, wherever the motion reverses or holds;
otherwise the monotone (Fritsch-Butland, as in PCHIP) slope of its neighbours. Segments are
quintic Hermite curves with zero acceleration at the keys, which is exactly minimum jerk
between two stops.

Keys are strictly increasing in time; a track knows when it is next free, so the planner can fit
a gesture after the previous one.
"""

from __future__ import annotations

import numpy as np

MIN_KEY_GAP_S = 0.06


def minimum_jerk(u: np.ndarray) -> np.ndarray:
    """The minimum-jerk blend 0 -> 1 over u in [0, 1]."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


class KeyTrack:
    """A vector-valued track: keys (time_s, value), evaluated with minimum-jerk transitions."""

    def __init__(self, initial: np.ndarray) -> None:
        self.times_s: list[float] = [0.0]
        self.values: list[np.ndarray] = [np.asarray(initial, dtype=np.float64).copy()]
        self.stops: list[bool] = [True]

    @property
    def last_time_s(self) -> float:
        return self.times_s[-1]

    @property
    def last_value(self) -> np.ndarray:
        return self.values[-1]

    def free_from_s(self) -> float:
        """The earliest time a new key may take."""
        return self.times_s[-1] + MIN_KEY_GAP_S

    def add(self, time_s: float, value: np.ndarray, stop: bool = False) -> float:
        """Adds a key, moved later if it would come too soon after the last; returns its time.

        A `stop` key is reached with zero velocity (a stroke's apex).
        """
        time_s = max(float(time_s), self.free_from_s())
        self.times_s.append(time_s)
        self.values.append(np.asarray(value, dtype=np.float64).copy())
        self.stops.append(stop)
        return time_s

    def key_velocities(self) -> np.ndarray:
        """Velocity (keys, dims) at every key (see the module docstring)."""
        t = np.asarray(self.times_s)
        v = np.stack(self.values)
        out = np.zeros_like(v)
        for i in range(1, len(t) - 1):
            if self.stops[i]:
                continue
            h0, h1 = t[i] - t[i - 1], t[i + 1] - t[i]
            d0, d1 = (v[i] - v[i - 1]) / h0, (v[i + 1] - v[i]) / h1
            w0, w1 = 2 * h1 + h0, h1 + 2 * h0
            same = d0 * d1 > 0
            safe0 = np.where(same, d0, 1.0)
            safe1 = np.where(same, d1, 1.0)
            out[i] = np.where(same, (w0 + w1) / (w0 / safe0 + w1 / safe1), 0.0)
        return out

    def hold_until(self, time_s: float) -> float:
        """Keeps the last value until `time_s` (no-op if that is not later than the last key)."""
        if time_s > self.free_from_s():
            return self.add(time_s, self.last_value)
        return self.last_time_s

    def evaluate(self, times_s: np.ndarray) -> np.ndarray:
        """Values (len(times_s), dims) of the track."""
        keys_t = np.asarray(self.times_s)
        keys_v = np.stack(self.values)
        idx = np.clip(np.searchsorted(keys_t, times_s, side="right") - 1, 0, len(keys_t) - 1)
        nxt = np.minimum(idx + 1, len(keys_t) - 1)
        span = np.maximum(keys_t[nxt] - keys_t[idx], 1e-9)
        u = np.clip(np.where(nxt > idx, (times_s - keys_t[idx]) / span, 0.0), 0.0, 1.0)
        vel = self.key_velocities()
        u3 = u**3
        h_start = 1.0 - minimum_jerk(u)
        h_end = minimum_jerk(u)
        h_v0 = u - 6 * u3 + 8 * u3 * u - 3 * u3 * u * u
        h_v1 = -4 * u3 + 7 * u3 * u - 3 * u3 * u * u
        tspan = np.where(nxt > idx, span, 0.0)[:, None]
        return (
            keys_v[idx] * h_start[:, None]
            + keys_v[nxt] * h_end[:, None]
            + tspan * (vel[idx] * h_v0[:, None] + vel[nxt] * h_v1[:, None])
        )
