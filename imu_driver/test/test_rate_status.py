"""FrequencyStatus (diagnostic_updater semantics): met / too low / too high / no events, windowed, tolerance."""

import pytest

from imu_driver.common.rate import ERROR, OK, WARN, FrequencyStatus


def _drive(fs, counter, rate_hz, seconds, t0=0.0, period=1.0):
    out = None
    t = t0
    for _ in range(int(seconds / period)):
        t += period
        counter[0] += int(round(rate_hz * period))
        out = fs.run(t)
    return out, t


def test_levels_follow_diagnostic_updater():
    c = [0]
    fs = FrequencyStatus("imu rate", lambda: c[0], min_hz=119.0, max_hz=119.0, tolerance=0.1, window=5)
    assert fs.run(0.0)[:2] == (OK, "waiting for the first message")
    (lv, msg, kv), t = _drive(fs, c, 119.0, 6)
    assert (lv, msg) == (OK, "Desired frequency met") and kv["Actual frequency (Hz)"] == pytest.approx(119.0)
    assert kv["Minimum acceptable frequency (Hz)"] == pytest.approx(107.1)
    (lv, msg, _), t = _drive(fs, c, 100.0, 6, t)  # 100 < 119·0.9
    assert (lv, msg) == (WARN, "Frequency too low.")
    (lv, msg, _), t = _drive(fs, c, 140.0, 6, t)  # 140 > 119·1.1
    assert (lv, msg) == (WARN, "Frequency too high.")
    (lv, msg, _), t = _drive(fs, c, 125.0, 6, t)  # within tolerance
    assert lv == OK
    (lv, msg, kv), t = _drive(fs, c, 0.0, 6, t)  # stopped: the whole window without events
    assert (lv, msg) == (ERROR, "No events recorded.") and kv["Events in window"] == 0
    (lv, _, _), t = _drive(fs, c, 119.0, 6, t)  # recovers once the window holds the new rate
    assert lv == OK


def test_window_reacts_within_its_length_and_bad_settings_are_refused():
    c = [0]
    fs = FrequencyStatus("x", lambda: c[0], min_hz=50.0, max_hz=50.0, window=3)
    _, t = _drive(fs, c, 50.0, 5)
    (lv, _, _), t = _drive(fs, c, 20.0, 1, t)  # one slow period of a 3-sample window: mean 35 Hz
    assert lv == WARN
    with pytest.raises(ValueError):
        FrequencyStatus("bad", lambda: 0, min_hz=10.0, max_hz=5.0)
    with pytest.raises(ValueError):
        FrequencyStatus("bad", lambda: 0, min_hz=10.0, window=1)


def test_time_before_the_first_message_is_not_a_low_rate():
    """A node started before its source (and, on sim time, before its first /clock): the window starts at the first
    sample that has seen a message, so the first rate is over the periods since then, not over the wait; without a
    quiet start the wait still counts, as in diagnostic_updater."""
    c = [0]
    fs = FrequencyStatus("imu rate", lambda: c[0], min_hz=50.0, max_hz=50.0, window=5)
    assert fs.run(0.0)[:2] == (OK, "waiting for the first message")  # no /clock yet: node time 0
    for t in (1.0, 2.0, 3.0):  # the source has not started
        assert fs.run(t)[:2] == (OK, "waiting for the first message")
    c[0] = 25  # it started at t = 3.5
    assert fs.run(4.0)[:2] == (OK, "Collecting")
    c[0] += 50
    lv, msg, kv = fs.run(5.0)
    assert (lv, msg) == (OK, "Desired frequency met") and kv["Actual frequency (Hz)"] == pytest.approx(50.0)
    loud = FrequencyStatus("x", lambda: c2[0], min_hz=50.0, max_hz=50.0, window=5, quiet_until_first=False)
    c2 = [0]
    for t in (1.0, 2.0, 3.0):
        loud.run(t)
    c2[0] = 25
    assert loud.run(4.0)[:2] == (WARN, "Frequency too low.")  # 25 events over 3 s
    # a source that later stops is still an ERROR once the window holds no event
    for t in (6.0, 7.0, 8.0, 9.0, 10.0):
        lv, msg, _ = fs.run(t)
    assert (lv, msg) == (ERROR, "No events recorded.")
