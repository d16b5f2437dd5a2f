"""FrequencyStatus-style rate checks (diagnostic_updater's ``FrequencyStatus``/``FrequencyStatusParam``,
ros/diagnostics ``diagnostic_updater/_update_functions.py``), pure: no rclpy import.

Every diagnostics period the check samples a message counter and the time (the node clock: sim time under
``use_sim_time``, so the rate is in the sensor's own time base); the rate is events / elapsed over the last
``window`` samples.  Levels and messages as diagnostic_updater: no event in the window -> ERROR "No events
recorded."; below ``min_hz·(1 − tolerance)`` -> WARN "Frequency too low."; above ``max_hz·(1 + tolerance)``
-> WARN "Frequency too high."; else OK "Desired frequency met".  Keys as diagnostic_updater's.  One deviation:
before the first message ever (``quiet_until_first``) the check is OK "waiting for the first message" (the
node's main status reports the missing input), so a node started before its source is not an ERROR; and the window
then starts at the first sample that has seen a message, so the time spent waiting for the source is not read as
a low rate ("Collecting" until a second sample).  A sample at time 0 or before (a node on sim time before its first
/clock; its ``clock`` status says so) is not taken into the window.
"""

from __future__ import annotations

from collections import deque
from typing import Callable

__all__ = ["FrequencyStatus", "OK", "WARN", "ERROR"]

OK, WARN, ERROR = 0, 1, 2


class FrequencyStatus:
    def __init__(
        self,
        name: str,
        count_fn: Callable[[], int],
        *,
        min_hz: float,
        max_hz: float | None = None,
        tolerance: float = 0.1,
        window: int = 5,
        quiet_until_first: bool = True,
    ):
        if not min_hz >= 0 or (max_hz is not None and max_hz < min_hz) or not 0 <= tolerance < 1 or window < 2:
            raise ValueError(
                f"{name}: bad rate check (min {min_hz}, max {max_hz}, tolerance {tolerance}, window {window})"
            )
        self.name = name
        self.count_fn = count_fn
        self.min_hz, self.max_hz, self.tolerance = float(min_hz), max_hz, float(tolerance)
        self.samples: deque = deque(maxlen=window)
        self.quiet_until_first = quiet_until_first

    def run(self, t_s: float) -> tuple[int, str, dict]:
        """Sample the counter at time ``t_s`` (s) and return ``(level, message, values)``."""
        count = int(self.count_fn())
        if self.quiet_until_first and not t_s > 0.0:
            kv = {"Events in window": 0, "Events since startup": count, "Duration of window (s)": 0.0}
            return OK, ("waiting for the first message" if count == 0 else "Collecting"), kv
        self.samples.append((t_s, count))
        if self.quiet_until_first:
            while len(self.samples) > 1 and self.samples[0][1] == 0:
                self.samples.popleft()  # the time before the first message is not part of the rate
        t0, c0 = self.samples[0]
        window = t_s - t0
        events = count - c0
        kv = {"Events in window": events, "Events since startup": count, "Duration of window (s)": window}
        if self.quiet_until_first and count == 0:  # the node's main status already says it waits for input
            return OK, "waiting for the first message", kv
        if len(self.samples) < 2 or window <= 0:
            return OK, "Collecting", kv
        freq = events / window
        kv["Actual frequency (Hz)"] = freq
        if self.max_hz is not None and self.max_hz == self.min_hz:
            kv["Target frequency (Hz)"] = self.min_hz
        if self.min_hz > 0:
            kv["Minimum acceptable frequency (Hz)"] = self.min_hz * (1 - self.tolerance)
        if self.max_hz is not None:
            kv["Maximum acceptable frequency (Hz)"] = self.max_hz * (1 + self.tolerance)
        if events == 0:
            return ERROR, "No events recorded.", kv
        if freq < self.min_hz * (1 - self.tolerance):
            return WARN, "Frequency too low.", kv
        if self.max_hz is not None and freq > self.max_hz * (1 + self.tolerance):
            return WARN, "Frequency too high.", kv
        return OK, "Desired frequency met", kv
