"""Field-log scenario: nominal 7 x 3 h without escalation, fault injection with documented latencies,
the day-5 power-supply instability, closed loop == replay of the rendered log."""

import math

import numpy as np
import pytest

from redundancy_monitor.core import (
    CH_B,
    ERROR,
    EV_CH_FRESH,
    EV_CH_STALE,
    EV_CLEAR,
    EV_ERROR,
    EV_FAULT,
    EV_RECOVERED,
    EV_RESOLVED,
    EV_STALE,
    EV_WARN,
    FAULT,
    MSG_ERROR,
    MSG_FAULT,
    MSG_RESOLVED,
    OK,
    REASON_NAMES,
    STALE,
    STATE_LEVEL,
    LEVEL_ERROR,
    LEVEL_STALE,
    WARN,
)
from redundancy_monitor.fieldlog import (
    CHANNEL_ERROR_BOUND_DEG,
    DAY_DURATION_S,
    N_DAYS,
    POWER_FAULT_DAY,
    RATE_HZ,
    Fault,
    Scenario,
    build_log,
    day_counts,
    day_scenario,
    run_closed_loop,
    run_stream,
)

S = 1_000_000_000
DTH = math.radians(0.40)
PAIR_LATENCY_NS = 2 * 20_000_000 + 1_000_000  # a pair is decided one sample after it: <= 2 periods (+jitter)


def first(ev, reason):
    e = ev[ev["reason"] == reason]
    assert len(e), f"no {REASON_NAMES[reason]!r} event"
    return e[0]


def t_s(e, sc):
    return (int(e["t_ns"]) - sc.start_ns) / S


def scenario(*faults, seed=11, duration=600.0):
    return Scenario(duration_s=duration, seed=seed, start_ns=0, faults=tuple(faults), name="test")


# ---- nominal 7 x 3 h --------------------------------------------------------------------------------------
@pytest.mark.slow
def test_nominal_seven_days_no_escalation_and_plain_warnings_explained():
    totals = []
    bound = math.radians(CHANNEL_ERROR_BOUND_DEG)
    for day in range(1, N_DAYS + 1):
        sc = day_scenario(day, power_fault=False)
        r = run_closed_loop(sc)
        n_per_channel = DAY_DURATION_S * RATE_HZ
        assert abs(len(r.log.t_ns[0]) - n_per_channel) <= 1 and abs(len(r.log.t_ns[1]) - n_per_channel) <= 30
        c = day_counts(r.events)
        assert c["faults"] == 0 and c["errors"] == 0 and c["stale"] == 0, (day, c)
        assert r.rests == []
        # both channels within the +-0.2 deg error budget at their own stamps
        for ch in (0, 1):
            assert np.abs(r.log.channel_error(ch)).max() <= bound
        p = r.pairs
        w = p.warn
        nw = int(w.sum())
        assert nw == r.monitor.counters()["warnings_total"]
        # the most warnings ever inside a 10-minute window stays far below the 111 that trips
        wt = p.t_ns[w]
        maxwin = int((np.arange(len(wt)) - np.searchsorted(wt, wt - 600 * S, side="left") + 1).max()) if nw else 0
        assert maxwin <= 110
        if nw:
            # what produces them: the two channels sample up to half a period apart (independent clocks,
            # 25 ppm drift); during the fastest boom motions the arm moves between the two stamps.  Each
            # channel's own error is within 0.2 deg, so |a-b| - (motion between the stamps) <= 0.40 deg.
            tv_a, _ = r.log.truth((_stamps(r.log, 0, p.t_ns[w]) - sc.start_ns) * 1e-9)
            tv_b, _ = r.log.truth((_stamps(r.log, 1, p.t_ns[w]) - sc.start_ns) * 1e-9)
            motion = np.abs(tv_b - tv_a).max(axis=1)
            excess = np.abs(p.delta[w]).max(axis=1) - motion
            assert np.all(excess <= DTH + 1e-12)
            assert np.all(motion > 0.0)
            off = np.abs(_stamps(r.log, 1, p.t_ns[w]) - _stamps(r.log, 0, p.t_ns[w]))
            assert np.median(off) > 5_000_000  # mostly near half a period apart
        totals.append((day, nw, maxwin))
    print("nominal plain warnings per day (day, warnings, max in a 10-min window):", totals)


def _stamps(log, c, pair_t):
    """Stamp of channel c's sample in each pair: the latest stamp <= pair time."""
    t = log.t_ns[c]
    i = np.searchsorted(t, pair_t, side="right") - 1
    # the pair time is max(ta, tb); the channel's sample is the nearest one at or before it
    return t[i]


# ---- fault injection ------------------------------------------------------------------------------------
def test_bias_step_gives_fault_then_error_within_latency():
    sc = scenario(Fault("bias", CH_B, 120.0, math.inf, 1.0))
    r = run_closed_loop(sc, operator_reset_s=None)
    ev = r.events
    w, f, e = first(ev, EV_WARN), first(ev, EV_FAULT), first(ev, EV_ERROR)
    assert 0 <= int(w["t_ns"]) - 120 * S <= PAIR_LATENCY_NS  # first pair after the step
    # FAULT at the 111th warning pair: 110 periods after the first
    assert int(f["t_ns"]) - int(w["t_ns"]) == pytest.approx(110 * 0.02 * S, abs=0.002 * S)
    assert int(e["t_ns"]) - int(f["t_ns"]) == pytest.approx(45 * S, abs=0.021 * S)  # end of the rest
    assert r.monitor.state == ERROR and r.monitor.message() == MSG_ERROR
    assert STATE_LEVEL[FAULT] == LEVEL_ERROR == STATE_LEVEL[ERROR]
    assert len(r.rests) == 1 and r.rests[0][0] == pytest.approx(t_s(f, sc), abs=0.021)
    assert (ev["reason"] == EV_RESOLVED).sum() == 0


def test_frozen_channel_detected_when_the_arm_moves_then_error():
    sc = scenario(Fault("frozen", CH_B, 120.0))
    log = build_log(sc)
    r = run_closed_loop(log, operator_reset_s=None)
    # the arm angle at the freeze vs later: the first warning comes once the arm moved > Δth away
    tt = np.arange(120.0, 200.0, 0.02)
    tv, _ = log.truth(tt, r.rests)
    tv0, _ = log.truth(np.array([120.0]))
    moved = np.abs(tv - tv0).max(axis=1)
    t_move = tt[np.argmax(moved > 2 * DTH)]  # moved beyond 0.8 deg: must warn by then
    w = first(r.events, EV_WARN)
    assert 120.0 <= t_s(w, sc) <= t_move + 0.05
    f = first(r.events, EV_FAULT)
    assert t_s(f, sc) - t_s(w, sc) < 10.0
    e = first(r.events, EV_ERROR)
    assert t_s(e, sc) - t_s(f, sc) == pytest.approx(45.0, abs=0.021)
    assert r.monitor.state == ERROR


def test_noise_burst_long_faults_and_resolves_short_only_warns():
    sc = scenario(Fault("noise", CH_B, 120.0, 130.0, 1.0))
    r = run_closed_loop(sc, operator_reset_s=None)
    w, f, ok = first(r.events, EV_WARN), first(r.events, EV_FAULT), first(r.events, EV_RESOLVED)
    assert t_s(w, sc) - 120.0 <= 0.2
    assert t_s(f, sc) - 120.0 <= 5.0
    assert t_s(ok, sc) - t_s(f, sc) == pytest.approx(45.0, abs=0.021)
    assert REASON_NAMES[EV_RESOLVED] == MSG_RESOLVED and REASON_NAMES[EV_FAULT] == MSG_FAULT
    assert (r.events["reason"] == EV_ERROR).sum() == 0
    # a 1 s burst: about 50 warnings, below the 111 that trip -> WARN, then OK
    sc = scenario(Fault("noise", CH_B, 120.0, 121.0, 1.0))
    r = run_closed_loop(sc, operator_reset_s=None)
    c = r.monitor.counters()
    assert 10 < c["warnings_total"] <= 110 and c["faults_total"] == 0
    tr = [(int(e["from_state"]), int(e["to_state"])) for e in r.events if e["reason"] in (EV_WARN, EV_CLEAR)]
    assert tr[0] == (OK, WARN) and tr[-1] == (WARN, OK)


def test_dropouts_give_stale_and_recover():
    sc = scenario(Fault("dropout", CH_B, 120.0, 122.0), Fault("dropout", CH_B, 300.0, 300.3))
    log = build_log(sc)
    r = run_closed_loop(log, operator_reset_s=None)
    st = r.events[r.events["reason"] == EV_STALE]
    assert len(st) == 1  # the 0.3 s dropout is below the 0.5 s timeout
    last_b = log.t_ns[1][log.t_ns[1] < 120 * S][-1]
    lat = int(st["t_ns"][0]) - int(last_b)
    assert 0.5 * S < lat <= 0.5 * S + PAIR_LATENCY_NS  # timeout + one sample of channel A
    assert STATE_LEVEL[STALE] == LEVEL_STALE and st["channel"][0] == CH_B
    rec = first(r.events, EV_RECOVERED)
    assert int(rec["t_ns"]) == log.t_ns[1][log.t_ns[1] >= 122 * S][0]  # first returned sample
    assert r.monitor.counters()["faults_total"] == 0


def test_200ms_delay_gives_data_delay_and_recovers_after_rest():
    sc = scenario(Fault("delay", CH_B, 120.0, math.inf, 0.2))
    r = run_closed_loop(sc, operator_reset_s=None)
    ev = r.events
    f = first(ev, EV_FAULT)
    assert t_s(f, sc) > 120.0
    ok = first(ev, EV_RESOLVED)
    assert t_s(ok, sc) - t_s(f, sc) == pytest.approx(45.0, abs=0.021)
    # during the rest the arm holds, a delayed copy of a still arm agrees -> 'data delay resolved', no ERROR
    assert (ev["reason"] == EV_ERROR).sum() == 0
    assert (ev["reason"] == EV_RESOLVED).sum() == (ev["reason"] == EV_FAULT).sum() - (r.monitor.state == FAULT)
    # the measured content delay of B behind A
    assert r.monitor.content_delay_s == pytest.approx(0.2, abs=0.04)
    # delay measured with the same data but no delay: ~0
    r0 = run_closed_loop(scenario(), operator_reset_s=None)
    assert abs(r0.monitor.content_delay_s) < 0.02


def test_persistent_brownout_gives_error():
    sc = scenario(Fault("brownout", CH_B, 120.0, math.inf, 30.0))
    r = run_closed_loop(sc, operator_reset_s=None)
    f, e = first(r.events, EV_FAULT), first(r.events, EV_ERROR)
    assert t_s(f, sc) - 120.0 < 60.0  # documented latency: < 60 s at 30 dips/min
    assert t_s(e, sc) - t_s(f, sc) == pytest.approx(45.0, abs=0.021)
    assert (r.events["reason"] == EV_RESOLVED).sum() == 0
    assert r.monitor.state == ERROR and r.monitor.message().startswith(MSG_ERROR)
    c = r.monitor.counters()
    assert c["gaps_b"] > 0 and c["unpaired_a"] > 0  # the brown-out also dropped samples


def test_operator_reset_then_fault_again():
    sc = scenario(Fault("bias", CH_B, 120.0, math.inf, 1.0))
    r = run_closed_loop(sc, operator_reset_s=60.0)
    tr = [(int(e["from_state"]), int(e["to_state"])) for e in r.events if e["reason"] not in (EV_CH_STALE, EV_CH_FRESH)]
    assert tr[:5] == [(OK, WARN), (WARN, FAULT), (FAULT, ERROR), (ERROR, OK), (OK, WARN)]
    assert len(r.resets) >= 2 and r.monitor.counters()["errors_total"] >= 2


# ---- day 5 and replay -----------------------------------------------------------------------------------
@pytest.mark.slow
def test_day5_power_instability_detected_and_replay_reproduces_events():
    sc = day_scenario(POWER_FAULT_DAY)
    r = run_closed_loop(sc, record_pairs=False)
    c = day_counts(r.events)
    assert c["faults"] >= 1 and c["errors"] >= 1
    esc = r.events[np.isin(r.events["reason"], (EV_FAULT, EV_ERROR))]
    ts = (esc["t_ns"] - sc.start_ns) / S
    assert ts.min() >= 55 * 60 and ts.max() <= 125 * 60 + 45  # only during the instability (+ rest)
    first_err = first(r.events, EV_ERROR)
    assert r.monitor.counters()["gaps_b"] > 0
    # the rendered log (with the rests the operator took) replayed open-loop gives the same events
    stream = r.log.render(r.rests)
    ev2, _, resets2, _ = run_stream(stream, record_pairs=False)
    np.testing.assert_array_equal(r.events, ev2)
    assert resets2 == r.resets
    assert int(first_err["t_ns"]) in ev2["t_ns"]


def test_incremental_render_equals_full_render():
    sc = scenario(Fault("frozen", CH_B, 100.0, 200.0), Fault("delay", 0, 50.0, 400.0, 0.1), duration=500.0)
    log = build_log(sc)
    log.render([])
    rests = [(150.0, 195.0)]
    _, _, x1, y1 = log.render(rests, since_s=150.0)
    rests.append((300.0, 345.0))
    _, _, x1, y1 = log.render(rests, since_s=300.0)
    x1, y1 = x1.copy(), y1.copy()
    _, _, x2, y2 = log.render(rests)
    np.testing.assert_array_equal(x1, x2)
    np.testing.assert_array_equal(y1, y2)
    # the truth is still during a rest and continues afterwards
    tv, dv = log.truth(np.array([160.0, 170.0]), rests)
    np.testing.assert_array_equal(tv[0], tv[1])
    assert np.all(dv == 0.0)


def test_generator_is_deterministic_and_bounded():
    from dataclasses import replace

    short = lambda d: replace(day_scenario(d), duration_s=3600.0)  # noqa: E731
    a = build_log(short(2))
    b = build_log(short(2))
    np.testing.assert_array_equal(a.t_ns[1], b.t_ns[1])
    np.testing.assert_array_equal(a.render()[2], b.render()[2])
    c = build_log(short(3))
    assert not np.array_equal(c.render()[2][:1000], a.render()[2][:1000])
    # realistic digging: pitch spans tens of degrees, peak boom rate 10-40 deg/s, small roll
    tt = np.arange(0.0, 3600.0, 0.02)
    tv, dv = a.truth(tt)
    assert np.degrees(np.ptp(tv[:, 1])) > 40.0 and 10.0 < np.degrees(np.abs(dv[:, 1]).max()) < 40.0
    assert np.degrees(np.abs(tv[:, 0]).max()) < 5.0
    with pytest.raises(ValueError):
        day_scenario(8)
    with pytest.raises(ValueError):
        Fault("melt")
