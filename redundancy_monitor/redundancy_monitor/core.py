"""Pure core of the two-channel redundancy monitor (numpy + numba, no ROS).

One numba kernel implements everything (pairing, check, window, state machine, estimators); the
per-sample API (:meth:`Monitor.push`, :meth:`Monitor.tick`, :meth:`Monitor.reset`) and the batch API
(:meth:`Monitor.process`) both call it, so the node, the offline CLI and the benchmark share exactly one
state machine.  Times are integer nanoseconds (header stamps); angles are radians.  The kernels read named
records: :data:`MONITOR_PARAMS` (derived from :class:`MonitorParams` by ``SpecRecord``) and
:data:`MONITOR_STATE` (the whole state, viewed from one flat int64 buffer).

Definitions (see README.md for the full transition table)
---------------------------------------------------------
* **pair**: samples of channel A and B are matched by stamp, not arrival order: a and b pair when b is
  the nearest not-yet-used B sample to a, a is the nearest A sample to b (one-sample look-ahead), and
  ``|t_a - t_b| <= pair_tolerance``.  The pair time is ``max(t_a, t_b)``.  Unmatched samples are counted.
* **warning**: ONE pair whose ``|a - b|`` exceeds ``Δth`` on roll or on pitch (counted once per pair).
* **window**: a warning at ``t_w`` is in the window at time ``t`` while ``t - t_w < warning_window``.
* **FAULT** when a new warning makes the window count ``> max_warnings`` (110 -> no, 111 -> yes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from imu_driver.common.plausibility import Plausibility
from imu_driver.common import slot_records as _slot_records_module
from imu_driver.common.numba_cache import purge_if_changed
from imu_driver.common.slot_records import SpecRecord, packed_record, record_buffer, record_view

from . import params as _params_module
from .params import MonitorParams

__all__ = [
    "Monitor",
    "MonitorParams",
    "STATE_NAMES",
    "REASON_NAMES",
    "EVENT_DTYPE",
    "OK",
    "WARN",
    "FAULT",
    "ERROR",
    "STALE",
    "LEVEL_OK",
    "LEVEL_WARN",
    "LEVEL_ERROR",
    "LEVEL_STALE",
    "STATE_LEVEL",
    "CH_A",
    "CH_B",
    "EV_WARN",
    "EV_CLEAR",
    "EV_FAULT",
    "EV_RESOLVED",
    "EV_ERROR",
    "EV_STALE",
    "EV_RECOVERED",
    "EV_RESET",
    "EV_CH_STALE",
    "EV_CH_FRESH",
    "EV_TIME_JUMP",
    "MSG_FAULT",
    "MSG_ERROR",
    "MSG_RESOLVED",
    "merge_channels",
]

# ---- states, levels, event reasons -------------------------------------------------------------------
OK, WARN, FAULT, ERROR, STALE = 0, 1, 2, 3, 4
STATE_NAMES = ("OK", "WARN", "FAULT", "ERROR", "STALE")
# diagnostic_msgs/DiagnosticStatus levels (same byte values; no ROS import here)
LEVEL_OK, LEVEL_WARN, LEVEL_ERROR, LEVEL_STALE = 0, 1, 2, 3
STATE_LEVEL = {OK: LEVEL_OK, WARN: LEVEL_WARN, FAULT: LEVEL_ERROR, ERROR: LEVEL_ERROR, STALE: LEVEL_STALE}
CH_A, CH_B = 0, 1
CH_NAMES = ("A", "B")

EV_WARN, EV_CLEAR, EV_FAULT, EV_RESOLVED, EV_ERROR = 1, 2, 3, 4, 5
EV_STALE, EV_RECOVERED, EV_RESET, EV_CH_STALE, EV_CH_FRESH = 6, 7, 8, 9, 10
EV_TIME_JUMP = 11
REASON_NAMES = {
    EV_WARN: "warning",
    EV_CLEAR: "warning cleared",
    EV_FAULT: "data delay suspected",
    EV_RESOLVED: "data delay resolved",
    EV_ERROR: "physical fault: check power supply, reset the inclinometer",
    EV_STALE: "channel stale",
    EV_RECOVERED: "channel data returned",
    EV_RESET: "ERROR latch reset",
    EV_CH_STALE: "channel timed out",
    EV_CH_FRESH: "channel fresh again",
    EV_TIME_JUMP: "stamps jumped back: time re-based",
}
MSG_FAULT = "data delay suspected"
MSG_RESOLVED = "data delay resolved"
MSG_ERROR = "physical fault: check power supply, reset the inclinometer"

EVENT_DTYPE = np.dtype(
    [("t_ns", np.int64), ("reason", np.int64), ("from_state", np.int64), ("to_state", np.int64), ("channel", np.int64)]
)

# ---- kernel records ----------------------------------------------------------------------------------
QCAP = 512  # pending samples per channel (10 s at 50 Hz)
RCAP = 1 << 17  # warning times in the window (> 600 s x 200 Hz)
DQCAP = 1 << 17  # sliding-max deque per axis
NO_STOP = np.iinfo(np.int64).max
EV_HEADROOM = 16  # events one sample can emit at most (stale x2, state, fresh, recovered, warn, fault...)
LP_TAU_S = 0.1  # low-pass of the delay estimator's signals
HOUR_NS = 3_600_000_000_000

#: The kernels' parameter record, derived from :class:`MonitorParams` (``p.pair_tolerance_ns``,
#: ``p.delta_threshold_rad``, ``p.max_warnings``, ``p.delay_time_constant_s``, ... and ``p.lp_tau_s``).
PARAMS = SpecRecord(MonitorParams, constants={"lp_tau_s": LP_TAU_S})
MONITOR_PARAMS = PARAMS.dtype

_I8, _F8 = np.int64, np.float64
#: The whole kernel state as one record (viewed from a flat int64 buffer); ``[c]`` fields are per channel
#: (0 = A, 1 = B), ``[ax]`` per axis (0 = roll, 1 = pitch).
MONITOR_STATE = packed_record(
    [
        ("state", _I8),
        ("last_reason", _I8),  # current state; reason of the latest transition
        ("stop", _I8),  # why _k_process returned: 0 end, 1 escalation, 2 stop time, 3 event buffer full
        ("n_ev", _I8),
        ("n_out", _I8),
        ("ev_drop", _I8),
        ("out_drop", _I8),  # per call: events, pairs released; dropped
        # pending samples per channel (ring buffers q_t / q_v)
        ("q_h", _I8, (2,)),
        ("q_n", _I8, (2,)),
        # warning times in the window (ring) and the sliding max of |a-b| per axis (monotonic deque)
        ("r_h", _I8),
        ("r_n", _I8),
        ("dq_h", _I8, (2,)),
        ("dq_n", _I8, (2,)),
        # counters
        ("n_warn", _I8),
        ("n_fault", _I8),
        ("n_error", _I8),
        ("n_stale", _I8),
        ("n_resolved", _I8),
        ("n_reset", _I8),
        ("n_pairs", _I8),
        ("n_jump", _I8),
        ("unpaired", _I8, (2,)),
        ("bad", _I8, (2,)),
        ("ooo", _I8, (2,)),
        ("gaps", _I8, (2,)),
        # per hour: this hour's and the last hour's warnings / faults / errors
        ("hour", _I8),
        ("hw", _I8),
        ("hf", _I8),
        ("he", _I8),
        ("phw", _I8),
        ("phf", _I8),
        ("phe", _I8),
        # channels: seen, stale, last stamp, re-anchor after the other channel's time jump
        ("have", _I8, (2,)),
        ("stale", _I8, (2,)),
        ("t_last", _I8, (2,)),
        ("reb", _I8, (2,)),
        # clock and state-machine times [ns]
        ("started", _I8),
        ("t_start", _I8),
        ("t_now", _I8),
        ("t_since", _I8),
        ("t_lastwarn", _I8),
        ("t_rest_end", _I8),
        ("re_n", _I8),
        ("re_bad", _I8),
        ("have_pair", _I8),
        ("t_prev_pair", _I8),
        ("have_vote", _I8),
        ("t_vote", _I8),
        # float state: last |b-a| (signed), last vote, per-channel period EMA, estimators, re-evaluation max, jump
        ("dx", _F8),
        ("dy", _F8),
        ("vx", _F8),
        ("vy", _F8),
        ("per", _F8, (2,)),
        ("off", _F8),
        ("num", _F8),
        ("den", _F8),
        ("lpx", _F8),
        ("lpy", _F8),
        ("lpdx", _F8),
        ("lpdy", _F8),
        ("re_max", _F8),
        ("jump", _F8),
        # buffers
        ("q_t", _I8, (2, QCAP)),
        ("q_v", _F8, (2, QCAP, 2)),
        ("ring", _I8, (RCAP,)),
        ("dq_t", _I8, (2, DQCAP)),
        ("dq_v", _F8, (2, DQCAP)),
    ]
)


# ======================================================================================================
# kernel (p: MONITOR_PARAMS record, s: MONITOR_STATE record; ev_*/out_*: the caller's output buffers)
# ======================================================================================================
@njit(cache=True)
def _emit(s, ev_t, ev_i, t, reason, frm, to, ch):
    n = s.n_ev
    if n < ev_t.shape[0]:
        ev_t[n] = t
        ev_i[n, 0] = reason
        ev_i[n, 1] = frm
        ev_i[n, 2] = to
        ev_i[n, 3] = ch
        s.n_ev = n + 1
    else:
        s.ev_drop += 1


@njit(cache=True)
def _set_state(s, ev_t, ev_i, t, new, reason, ch):
    old = s.state
    s.state = new
    s.t_since = t
    s.last_reason = reason
    _emit(s, ev_t, ev_i, t, reason, old, new, ch)


@njit(cache=True)
def _hour(s, t):
    idx = (t - s.t_start) // HOUR_NS
    if idx > s.hour:
        if idx == s.hour + 1:
            s.phw = s.hw
            s.phf = s.hf
            s.phe = s.he
        else:
            s.phw = 0
            s.phf = 0
            s.phe = 0
        s.hw = 0
        s.hf = 0
        s.he = 0
        s.hour = idx


@njit(cache=True)
def _evict(t, p, s):
    win = p.warning_window_ns
    while s.r_n > 0 and t - s.ring[s.r_h] >= win:
        s.r_h = (s.r_h + 1) % RCAP
        s.r_n -= 1
    for ax in range(2):
        while s.dq_n[ax] > 0 and t - s.dq_t[ax, s.dq_h[ax]] >= win:
            s.dq_h[ax] = (s.dq_h[ax] + 1) % DQCAP
            s.dq_n[ax] -= 1


@njit(cache=True)
def _dq_push(ax, t, v, s):
    while s.dq_n[ax] > 0 and s.dq_v[ax, (s.dq_h[ax] + s.dq_n[ax] - 1) % DQCAP] <= v:
        s.dq_n[ax] -= 1
    if s.dq_n[ax] == DQCAP:
        s.dq_h[ax] = (s.dq_h[ax] + 1) % DQCAP
        s.dq_n[ax] -= 1
    k = (s.dq_h[ax] + s.dq_n[ax]) % DQCAP
    s.dq_t[ax, k] = t
    s.dq_v[ax, k] = v
    s.dq_n[ax] += 1


@njit(cache=True)
def _pair(ta, ax_, ay_, tb, bx, by, p, s, ev_t, ev_i, out_t, out_f):
    tp = ta if ta > tb else tb
    s.n_pairs += 1
    dx = bx - ax_
    dy = by - ay_
    s.dx = dx
    s.dy = dy
    adx = abs(dx)
    ady = abs(dy)
    _evict(tp, p, s)
    _dq_push(0, tp, adx, s)
    _dq_push(1, tp, ady, s)
    # ---- estimators: stamp offset and content delay (b(t) ~ s(t - tau)  =>  b - a ~ -tau * ds/dt)
    sx = 0.5 * (ax_ + bx)
    sy = 0.5 * (ay_ + by)
    stale_s = p.stale_timeout_ns * 1e-9
    if s.have_pair == 1:
        dt = (tp - s.t_prev_pair) * 1e-9
        if dt > 0.0 and dt < stale_s:
            al = dt / (p.lp_tau_s + dt)
            be = dt / (p.delay_time_constant_s + dt)
            nlx = s.lpx + al * (sx - s.lpx)
            nly = s.lpy + al * (sy - s.lpy)
            s.lpdx += al * (dx - s.lpdx)
            s.lpdy += al * (dy - s.lpdy)
            dsx = (nlx - s.lpx) / dt
            dsy = (nly - s.lpy) / dt
            s.num += be * ((s.lpdx * dsx + s.lpdy * dsy) - s.num)
            s.den += be * ((dsx * dsx + dsy * dsy) - s.den)
            s.off += be * ((tb - ta) * 1e-9 - s.off)
            s.lpx = nlx
            s.lpy = nly
        elif dt >= stale_s:
            s.lpx = sx
            s.lpy = sy
            s.lpdx = dx
            s.lpdy = dy
    else:
        s.lpx = sx
        s.lpy = sy
        s.lpdx = dx
        s.lpdy = dy
        s.off = (tb - ta) * 1e-9
    s.have_pair = 1
    s.t_prev_pair = tp
    # ---- check
    dth = p.delta_threshold_rad
    warn = 1 if (adx > dth or ady > dth) else 0
    st = s.state
    if warn == 1:
        s.n_warn += 1
        s.hw += 1
        if s.r_n == RCAP:
            s.r_h = (s.r_h + 1) % RCAP
            s.r_n -= 1
        s.ring[(s.r_h + s.r_n) % RCAP] = tp
        s.r_n += 1
        s.t_lastwarn = tp
        if st == OK:
            _set_state(s, ev_t, ev_i, tp, WARN, EV_WARN, -1)
            st = WARN
        if (st == OK or st == WARN) and s.r_n > p.max_warnings:
            _set_state(s, ev_t, ev_i, tp, FAULT, EV_FAULT, -1)
            st = FAULT
            s.n_fault += 1
            s.hf += 1
            s.t_rest_end = tp + p.rest_duration_ns
            s.re_n = 0
            s.re_bad = 0
            s.re_max = 0.0
    if st == FAULT and tp >= s.t_rest_end - p.reeval_window_ns and tp < s.t_rest_end:
        s.re_n += 1
        s.re_bad += warn
        m = adx if adx > ady else ady
        if m > s.re_max:
            s.re_max = m
    if st == OK or st == WARN:
        s.vx = 0.5 * (ax_ + bx)
        s.vy = 0.5 * (ay_ + by)
        s.t_vote = tp
        s.have_vote = 1
    n = s.n_out
    if n < out_t.shape[0]:
        out_t[n] = tp
        out_f[n, 0] = ax_
        out_f[n, 1] = ay_
        out_f[n, 2] = bx
        out_f[n, 3] = by
        out_f[n, 4] = st
        out_f[n, 5] = warn
        s.n_out = n + 1
    elif out_t.shape[0] > 0:
        s.out_drop += 1


@njit(cache=True)
def _qpop(c, s):
    s.q_h[c] = (s.q_h[c] + 1) % QCAP
    s.q_n[c] -= 1


@njit(cache=True)
def _match(flush, p, s, ev_t, ev_i, out_t, out_f):
    tol = p.pair_tolerance_ns
    while s.q_n[0] > 0 and s.q_n[1] > 0:
        ha = s.q_h[0]
        hb = s.q_h[1]
        ta = s.q_t[0, ha]
        tb = s.q_t[1, hb]
        if ta <= tb:
            d = tb - ta
            if d > tol:
                _qpop(0, s)
                s.unpaired[0] += 1
                continue
            if s.q_n[0] >= 2:
                ta2 = s.q_t[0, (ha + 1) % QCAP]
                if abs(ta2 - tb) < d:
                    _qpop(0, s)
                    s.unpaired[0] += 1
                    continue
            elif not flush:
                break
        else:
            d = ta - tb
            if d > tol:
                _qpop(1, s)
                s.unpaired[1] += 1
                continue
            if s.q_n[1] >= 2:
                tb2 = s.q_t[1, (hb + 1) % QCAP]
                if abs(tb2 - ta) < d:
                    _qpop(1, s)
                    s.unpaired[1] += 1
                    continue
            elif not flush:
                break
        _pair(
            ta, s.q_v[0, ha, 0], s.q_v[0, ha, 1], tb, s.q_v[1, hb, 0], s.q_v[1, hb, 1], p, s, ev_t, ev_i, out_t, out_f
        )
        _qpop(0, s)
        _qpop(1, s)


@njit(cache=True)
def _tick(now, p, s, ev_t, ev_i, out_t, out_f):
    if s.started == 0:
        s.started = 1
        s.t_start = now
        s.t_now = now
        s.t_since = now
        s.hour = 0
    if now > s.t_now:
        s.t_now = now
    now = s.t_now
    _hour(s, now)
    _evict(now, p, s)
    flush = False
    for c in range(2):
        last = s.t_last[c] if s.have[c] == 1 else s.t_start
        if s.stale[c] == 0 and now - last > p.stale_timeout_ns:
            s.stale[c] = 1
            _emit(s, ev_t, ev_i, now, EV_CH_STALE, s.state, s.state, c)
            flush = True
    if flush:
        _match(True, p, s, ev_t, ev_i, out_t, out_f)
    st = s.state
    if (s.stale[0] == 1 or s.stale[1] == 1) and (st == OK or st == WARN):
        ch = 0 if s.stale[0] == 1 else 1
        _set_state(s, ev_t, ev_i, now, STALE, EV_STALE, ch)
        s.n_stale += 1
        st = STALE
    if st == FAULT and now >= s.t_rest_end:
        good = s.re_n > 0 and s.re_bad == 0 and s.stale[0] == 0 and s.stale[1] == 0
        if good:
            _set_state(s, ev_t, ev_i, now, OK, EV_RESOLVED, -1)
            s.n_resolved += 1
            s.r_n = 0
        else:
            _set_state(s, ev_t, ev_i, now, ERROR, EV_ERROR, -1)
            s.n_error += 1
            s.he += 1
        st = s.state
    if st == WARN and now - s.t_lastwarn > p.warn_hold_ns:
        _set_state(s, ev_t, ev_i, now, OK, EV_CLEAR, -1)


@njit(cache=True)
def _rebase(c, t, p, s, ev_t, ev_i, out_t, out_f):
    """Channel ``c`` jumped back to ``t``: pending samples are paired or dropped (unpaired), every stored time
    moves by ``t - now`` (the warning window, the rest, the WARN hold and the per-hour counters continue where
    they were), the estimators restart, and the other channel's next sample re-anchors."""
    _match(True, p, s, ev_t, ev_i, out_t, out_f)
    for k in range(2):
        s.unpaired[k] += s.q_n[k]
        s.q_n[k] = 0
    d = t - s.t_now
    s.jump = -d * 1e-9
    for k in range(2):
        s.t_last[k] += d
    s.t_since += d
    s.t_lastwarn += d
    s.t_rest_end += d
    s.t_start += d
    s.t_prev_pair += d
    s.t_vote += d
    for j in range(s.r_n):
        s.ring[(s.r_h + j) % RCAP] += d
    for ax in range(2):
        for j in range(s.dq_n[ax]):
            s.dq_t[ax, (s.dq_h[ax] + j) % DQCAP] += d
    s.t_now = t
    s.have_pair = 0
    s.n_jump += 1
    o = 1 - c
    if s.have[o] == 1:
        s.reb[o] = 1
    _emit(s, ev_t, ev_i, t, EV_TIME_JUMP, s.state, s.state, c)


@njit(cache=True)
def _ingest(c, t, x, y, p, s, ev_t, ev_i, out_t, out_f):
    if not (math.isfinite(x) and math.isfinite(y)):
        s.bad[c] += 1
        return
    rebased = False
    if s.reb[c] == 1:
        # the other channel jumped back and re-based the clock: this channel's first sample after it
        # re-anchors (it may be at, or a little before, the re-based time of its last sample)
        s.reb[c] = 0
        if t < s.t_now - p.stale_timeout_ns:
            _rebase(c, t, p, s, ev_t, ev_i, out_t, out_f)
        rebased = True
    elif s.have[c] == 1 and t <= s.t_last[c]:
        if s.t_last[c] - t > p.stale_timeout_ns:
            # a time jump back (bag loop, bench restart, clock reset): re-base instead of dropping every
            # sample until the stamps pass the old maximum
            _rebase(c, t, p, s, ev_t, ev_i, out_t, out_f)
            rebased = True
        else:
            s.ooo[c] += 1
            return
    _tick(t, p, s, ev_t, ev_i, out_t, out_f)
    if s.have[c] == 1 and not rebased:
        dt = t - s.t_last[c]
        if dt > p.stale_timeout_ns:
            s.gaps[c] += 1
        else:
            dts = dt * 1e-9
            if s.per[c] <= 0.0:
                s.per[c] = dts
            else:
                be = dts / (p.delay_time_constant_s + dts)
                s.per[c] += be * (dts - s.per[c])
    s.t_last[c] = t
    s.have[c] = 1
    if s.stale[c] == 1:
        s.stale[c] = 0
        _emit(s, ev_t, ev_i, t, EV_CH_FRESH, s.state, s.state, c)
        if s.state == STALE and s.stale[0] == 0 and s.stale[1] == 0:
            _set_state(s, ev_t, ev_i, t, OK, EV_RECOVERED, c)
    if s.q_n[c] == QCAP:
        _qpop(c, s)
        s.unpaired[c] += 1
    k = (s.q_h[c] + s.q_n[c]) % QCAP
    s.q_t[c, k] = t
    s.q_v[c, k, 0] = x
    s.q_v[c, k, 1] = y
    s.q_n[c] += 1
    _match(False, p, s, ev_t, ev_i, out_t, out_f)


@njit(cache=True)
def _k_process(ch, t, x, y, i0, i1, stop_escalation, stop_t, reset_out, pbuf, sbuf, ev_t, ev_i, out_t, out_f):
    p = pbuf.view(MONITOR_PARAMS)[0]
    s = sbuf.view(MONITOR_STATE)[0]
    s.n_ev = 0
    if reset_out:
        s.n_out = 0
    i = i0
    s.stop = 0
    while i < i1:
        if t[i] >= stop_t:
            s.stop = 2
            return i
        if s.n_ev > ev_t.shape[0] - EV_HEADROOM:
            s.stop = 3
            return i
        nf = s.n_fault
        ne = s.n_error
        _ingest(ch[i], t[i], x[i], y[i], p, s, ev_t, ev_i, out_t, out_f)
        i += 1
        if stop_escalation and (s.n_fault != nf or s.n_error != ne):
            s.stop = 1
            return i
    return i


@njit(cache=True)
def _k_push(c, t, x, y, pbuf, sbuf, ev_t, ev_i, out_t, out_f):
    """One sample (the per-sample path of :func:`_k_process`)."""
    s = sbuf.view(MONITOR_STATE)[0]
    s.n_ev = 0
    s.n_out = 0
    _ingest(c, t, x, y, pbuf.view(MONITOR_PARAMS)[0], s, ev_t, ev_i, out_t, out_f)


@njit(cache=True)
def _k_tick(now, pbuf, sbuf, ev_t, ev_i, out_t, out_f):
    s = sbuf.view(MONITOR_STATE)[0]
    s.n_ev = 0
    s.n_out = 0
    _tick(now, pbuf.view(MONITOR_PARAMS)[0], s, ev_t, ev_i, out_t, out_f)


@njit(cache=True)
def _k_reset(now, pbuf, sbuf, ev_t, ev_i, out_t, out_f):
    s = sbuf.view(MONITOR_STATE)[0]
    s.n_ev = 0
    s.n_out = 0
    _tick(now, pbuf.view(MONITOR_PARAMS)[0], s, ev_t, ev_i, out_t, out_f)
    if s.state != ERROR:
        return 0
    s.r_n = 0
    s.n_reset += 1
    new = STALE if (s.stale[0] == 1 or s.stale[1] == 1) else OK
    _set_state(s, ev_t, ev_i, s.t_now, new, EV_RESET, -1)
    return 1


#: int64 slots of the per-call counts in the state buffer (derived from :data:`MONITOR_STATE`; the hot Python
#: paths read them without building a record)
_N_EV = MONITOR_STATE.fields["n_ev"][1] // 8
_N_OUT = MONITOR_STATE.fields["n_out"][1] // 8
_STOP = MONITOR_STATE.fields["stop"][1] // 8


# ======================================================================================================
# Python API
# ======================================================================================================
@dataclass
class Pairs:
    """Per-pair record of a batch run: stamps [ns], channel values [rad], state after the pair, warning flag."""

    t_ns: np.ndarray
    a: np.ndarray  # (n, 2) roll, pitch of channel A
    b: np.ndarray  # (n, 2) of channel B
    state: np.ndarray  # (n,) int8
    warn: np.ndarray  # (n,) bool

    @property
    def delta(self) -> np.ndarray:
        """Signed b - a, (n, 2) [rad]."""
        return self.b - self.a


# the kernels compile the records derived from the spec: recompile when the spec or the record builder changes
purge_if_changed(_k_process, [_slot_records_module.__file__, _params_module.__file__])


def merge_channels(ta, va, tb, vb):
    """Merge two channels into one stamp-ordered stream ``(ch, t_ns, x, y)`` (ties: A first).

    ``va``/``vb`` are ``(n, 2)`` roll/pitch arrays [rad].
    """
    ta = np.asarray(ta, dtype=np.int64)
    tb = np.asarray(tb, dtype=np.int64)
    t = np.concatenate([ta, tb])
    ch = np.concatenate([np.zeros(len(ta), np.int64), np.ones(len(tb), np.int64)])
    v = np.concatenate([np.asarray(va, float).reshape(-1, 2), np.asarray(vb, float).reshape(-1, 2)])
    order = np.lexsort((ch, t))
    return ch[order], t[order], np.ascontiguousarray(v[order, 0]), np.ascontiguousarray(v[order, 1])


class Monitor:
    """Two-channel comparison and fault state machine.

    Per-sample::

        m = Monitor(MonitorParams())
        pairs, events = m.push(CH_A, t_ns, roll, pitch)   # any arrival order between channels
        events = m.tick(now_ns)                           # time-based transitions (stale, rest end, hold)
        ok, events = m.reset(now_ns)                      # clear the ERROR latch

    Batch (same kernel)::

        events, pairs, stop = m.process(ch, t_ns, x, y)
    """

    def __init__(self, params: MonitorParams | None = None):
        self.params = params or MonitorParams()
        self._sbuf = record_buffer(MONITOR_STATE)  # the whole kernel state (one record)
        self.s = record_view(self._sbuf, MONITOR_STATE)  # ... as named fields (Python side, same memory)
        self.s.state = OK
        # physical plausibility (imu_driver.common.plausibility): |roll|, |pitch| <= 180°, per channel counts
        self.plaus = Plausibility()
        self.implausible = [0, 0]
        self._implausible_batch = [0, 0]  # the part of `implausible` that the kernel also counted as non-finite
        self._pbuf = record_buffer(MONITOR_PARAMS)
        self.set_params(self.params)
        # small buffers for the per-sample path
        self._ev_t = np.zeros(64, np.int64)
        self._ev_i = np.zeros((64, 4), np.int64)
        self._out_t = np.zeros(QCAP + 4, np.int64)
        self._out_f = np.zeros((QCAP + 4, 6), np.float64)
        self._e_t0 = np.zeros(0, np.int64)
        self._e_f0 = np.zeros((0, 6), np.float64)

    # ---- configuration ------------------------------------------------------------------------------
    def set_params(self, params: MonitorParams) -> None:
        """Apply new thresholds at run time (state, window and counters are kept)."""
        self.params = params
        PARAMS.pack(params, self._pbuf)

    @property
    def p(self):
        """The kernels' parameter record (:data:`MONITOR_PARAMS`, named fields)."""
        return PARAMS.view(self._pbuf)

    def copy(self) -> "Monitor":
        m = Monitor(self.params)
        m._sbuf[...] = self._sbuf
        m.implausible, m._implausible_batch = list(self.implausible), list(self._implausible_batch)
        return m

    # ---- per-sample ---------------------------------------------------------------------------------
    def push(self, channel: int, t_ns: int, roll: float, pitch: float):
        """Feed one sample; returns ``(pairs, events)`` released by it (pairs as a :class:`Pairs`).
        An implausible (|angle| > 180°, NaN counts as non-finite) sample is counted and dropped."""
        if math.isfinite(roll) and math.isfinite(pitch) and not self.plaus.inclination_ok(roll, pitch):
            self.implausible[int(channel)] += 1
            self._sbuf[_N_EV] = 0
            self._sbuf[_N_OUT] = 0
            return self._pairs(self._out_t, self._out_f), self._events(self._ev_t, self._ev_i)
        _k_push(
            int(channel),
            int(t_ns),
            float(roll),
            float(pitch),
            self._pbuf,
            self._sbuf,
            self._ev_t,
            self._ev_i,
            self._out_t,
            self._out_f,
        )
        return self._pairs(self._out_t, self._out_f), self._events(self._ev_t, self._ev_i)

    def tick(self, now_ns: int) -> np.ndarray:
        """Advance the monitor clock (stale timeouts, end of rest, WARN hold); returns the events."""
        _k_tick(int(now_ns), self._pbuf, self._sbuf, self._ev_t, self._ev_i, self._out_t, self._out_f)
        return self._events(self._ev_t, self._ev_i)

    def tick_pairs(self, now_ns: int):
        """Like :meth:`tick` but also returns pairs released by a stale flush: ``(pairs, events)``."""
        _k_tick(int(now_ns), self._pbuf, self._sbuf, self._ev_t, self._ev_i, self._out_t, self._out_f)
        return self._pairs(self._out_t, self._out_f), self._events(self._ev_t, self._ev_i)

    def reset(self, now_ns: int):
        """Clear the ERROR latch (-> OK, or STALE when a channel is stale).  Returns ``(done, events)``."""
        done = _k_reset(int(now_ns), self._pbuf, self._sbuf, self._ev_t, self._ev_i, self._out_t, self._out_f)
        return bool(done), self._events(self._ev_t, self._ev_i)

    # ---- batch --------------------------------------------------------------------------------------
    def process(
        self,
        ch,
        t_ns,
        x,
        y,
        *,
        start: int = 0,
        stop_on_escalation: bool = False,
        stop_t_ns: int | None = None,
        record_pairs: bool = True,
    ):
        """Feed a merged stream (arrival order) from index ``start``.

        Returns ``(events, pairs, stop_index)``; it stops early after the sample that entered FAULT or ERROR
        when ``stop_on_escalation``, or before the first sample with ``t >= stop_t_ns``.
        """
        ch = np.ascontiguousarray(ch, dtype=np.int64)
        t_ns = np.ascontiguousarray(t_ns, dtype=np.int64)
        x = np.ascontiguousarray(x, dtype=np.float64)
        y = np.ascontiguousarray(y, dtype=np.float64)
        n = len(t_ns)
        if not (len(ch) == len(x) == len(y) == n):
            raise ValueError("ch, t_ns, x and y must have the same length")
        finite = np.isfinite(x[start:]) & np.isfinite(y[start:])
        bad = finite & ~self.plaus.mask_inclination(np.where(finite, x[start:], 0.0), np.where(finite, y[start:], 0.0))
        if bad.any():
            # implausible rows are dropped by the kernel's non-finite path; counted separately here
            x = x.copy()
            x[start:][bad] = np.nan
            for c in (0, 1):
                k = int(np.count_nonzero(bad & (ch[start:] == c)))
                self.implausible[c] += k
                self._implausible_batch[c] += k
        cap = min(n - start, 1 << 20) // 4 + 1024
        ev_t = np.empty(cap, np.int64)
        ev_i = np.empty((cap, 4), np.int64)
        if record_pairs:
            out_t = np.empty(n - start + 8, np.int64)
            out_f = np.empty((n - start + 8, 6), np.float64)
        else:
            out_t, out_f = self._e_t0, self._e_f0
        stop_t = NO_STOP if stop_t_ns is None else int(stop_t_ns)
        parts = []
        i = int(start)
        first = True
        while True:
            i = _k_process(
                ch,
                t_ns,
                x,
                y,
                i,
                n,
                bool(stop_on_escalation),
                stop_t,
                first,
                self._pbuf,
                self._sbuf,
                ev_t,
                ev_i,
                out_t,
                out_f,
            )
            first = False
            parts.append(self._events(ev_t, ev_i))
            if self._sbuf[_STOP] != 3:  # not just a full event buffer: done
                break
        events = parts[0] if len(parts) == 1 else np.concatenate(parts)
        return events, (self._pairs(out_t, out_f) if record_pairs else None), int(i)

    # ---- results ------------------------------------------------------------------------------------
    def _events(self, ev_t, ev_i) -> np.ndarray:
        n = int(self._sbuf[_N_EV])
        e = np.zeros(n, EVENT_DTYPE)
        e["t_ns"] = ev_t[:n]
        e["reason"] = ev_i[:n, 0]
        e["from_state"] = ev_i[:n, 1]
        e["to_state"] = ev_i[:n, 2]
        e["channel"] = ev_i[:n, 3]
        return e

    def _pairs(self, out_t, out_f) -> Pairs:
        n = int(self._sbuf[_N_OUT])
        return Pairs(
            out_t[:n].copy(),
            out_f[:n, 0:2].copy(),
            out_f[:n, 2:4].copy(),
            out_f[:n, 4].astype(np.int8),
            out_f[:n, 5] > 0.5,
        )

    # ---- live status --------------------------------------------------------------------------------
    @property
    def state(self) -> int:
        return int(self.s.state)

    @property
    def state_name(self) -> str:
        return STATE_NAMES[self.state]

    @property
    def level(self) -> int:
        return STATE_LEVEL[self.state]

    @property
    def rest_requested(self) -> bool:
        return self.state == FAULT

    @property
    def now_ns(self) -> int:
        return int(self.s.t_now)

    def rest_remaining_s(self, now_ns: int | None = None) -> float:
        if self.state != FAULT:
            return 0.0
        now = self.now_ns if now_ns is None else max(int(now_ns), self.now_ns)
        return max(0.0, (int(self.s.t_rest_end) - now) * 1e-9)

    def time_in_state_s(self, now_ns: int | None = None) -> float:
        now = self.now_ns if now_ns is None else max(int(now_ns), self.now_ns)
        return max(0.0, (now - int(self.s.t_since)) * 1e-9)

    @property
    def warnings_in_window(self) -> int:
        return int(self.s.r_n)

    @property
    def delta_now(self) -> tuple[float, float]:
        """|b - a| of the last pair (roll, pitch) [rad]."""
        return abs(float(self.s.dx)), abs(float(self.s.dy))

    @property
    def delta_max_window(self) -> tuple[float, float]:
        """max |b - a| over the pairs in the sliding window (roll, pitch) [rad]."""
        s = self.s
        return tuple(float(s.dq_v[ax, s.dq_h[ax]]) if s.dq_n[ax] > 0 else 0.0 for ax in range(2))

    def rate_hz(self, channel: int) -> float:
        p = float(self.s.per[channel])
        return 1.0 / p if p > 0 else 0.0

    @property
    def last_time_jump_s(self) -> float:
        """Size of the latest jump back of the stamps that re-based the monitor's time [s] (0 before any)."""
        return float(self.s.jump)

    @property
    def stamp_offset_s(self) -> float:
        """EMA of t_b - t_a of the pairs [s]."""
        return float(self.s.off)

    @property
    def content_delay_s(self) -> float | None:
        """Least-squares lag of channel B's content behind A's [s] (None while the arm is (nearly) still)."""
        den = float(self.s.den)
        if not den >= math.radians(0.5) ** 2:  # also NaN-safe
            return None
        d = -float(self.s.num) / den
        return d if math.isfinite(d) else None

    def last_vote(self):
        """``(t_ns, roll, pitch)`` of the last voted (OK/WARN) pair, or None."""
        if not self.s.have_vote:
            return None
        return int(self.s.t_vote), float(self.s.vx), float(self.s.vy)

    def channel_stale(self, channel: int) -> bool:
        return bool(self.s.stale[channel])

    def counters(self) -> dict:
        s = self.s
        hours = max((int(s.t_now) - int(s.t_start)) / HOUR_NS, 1.0 / 60.0) if s.started else 1.0 / 60
        return {
            "warnings_total": int(s.n_warn),
            "faults_total": int(s.n_fault),
            "errors_total": int(s.n_error),
            "stale_total": int(s.n_stale),
            "resolved_total": int(s.n_resolved),
            "resets_total": int(s.n_reset),
            "hours": hours,
            "warnings_per_hour": float(s.n_warn / hours),
            "faults_per_hour": float(s.n_fault / hours),
            "errors_per_hour": float(s.n_error / hours),
            "warnings_this_hour": int(s.hw),
            "faults_this_hour": int(s.hf),
            "errors_this_hour": int(s.he),
            "warnings_last_hour": int(s.phw),
            "faults_last_hour": int(s.phf),
            "errors_last_hour": int(s.phe),
            "pairs": int(s.n_pairs),
            "unpaired_a": int(s.unpaired[0]),
            "unpaired_b": int(s.unpaired[1]),
            "rejected_nonfinite_a": int(s.bad[0]) - self._implausible_batch[0],
            "rejected_nonfinite_b": int(s.bad[1]) - self._implausible_batch[1],
            "rejected_implausible_a": self.implausible[0],
            "rejected_implausible_b": self.implausible[1],
            "rejected_out_of_order_a": int(s.ooo[0]),
            "rejected_out_of_order_b": int(s.ooo[1]),
            "gaps_a": int(s.gaps[0]),
            "gaps_b": int(s.gaps[1]),
            "time_jumps": int(s.n_jump),
        }

    def message(self, now_ns: int | None = None) -> str:
        p = self.params
        s = self.state
        stale = [n for c, n in enumerate(CH_NAMES) if self.channel_stale(c)]
        stale_txt = f"; channel {'+'.join(stale)} stale (no data > {p.stale_timeout_s:g} s)" if stale else ""
        if s == OK:
            last = int(self.s.last_reason)
            tail = f"; {MSG_RESOLVED}" if last == EV_RESOLVED else ("; ERROR latch reset" if last == EV_RESET else "")
            return f"channels agree (|a-b| <= {p.delta_threshold_deg:g} deg){tail}"
        if s == WARN:
            return (
                f"channels disagree: |a-b| > {p.delta_threshold_deg:g} deg "
                f"({self.warnings_in_window}/{p.max_warnings} warnings in {p.warning_window_s:g} s)"
            )
        if s == FAULT:
            return (
                f"{MSG_FAULT}: {p.rest_duration_s:g} s rest requested "
                f"({self.rest_remaining_s(now_ns):.1f} s left){stale_txt}"
            )
        if s == ERROR:
            return MSG_ERROR + stale_txt
        return f"channel {'+'.join(stale) or '?'} stale: no data for > {p.stale_timeout_s:g} s"

    def status_values(self, now_ns: int | None = None) -> dict:
        """Key-values for diagnostics (angles in degrees)."""
        dn = self.delta_now
        dm = self.delta_max_window
        c = self.counters()
        d = self.content_delay_s
        return {
            "state": self.state_name,
            "time_in_state_s": self.time_in_state_s(now_ns),
            "last_transition": REASON_NAMES.get(int(self.s.last_reason), "none"),
            "delta_roll_deg": math.degrees(dn[0]),
            "delta_pitch_deg": math.degrees(dn[1]),
            "delta_roll_max_window_deg": math.degrees(dm[0]),
            "delta_pitch_max_window_deg": math.degrees(dm[1]),
            "delta_threshold_deg": self.params.delta_threshold_deg,
            "warnings_in_window": self.warnings_in_window,
            "max_warnings": self.params.max_warnings,
            "rest_requested": self.rest_requested,
            "rest_remaining_s": self.rest_remaining_s(now_ns),
            "rate_a_hz": self.rate_hz(CH_A),
            "rate_b_hz": self.rate_hz(CH_B),
            "stale_a": self.channel_stale(CH_A),
            "stale_b": self.channel_stale(CH_B),
            "stamp_offset_b_minus_a_s": self.stamp_offset_s,
            "content_delay_b_vs_a_s": "n/a (arm still)" if d is None else d,
            **c,
        }
