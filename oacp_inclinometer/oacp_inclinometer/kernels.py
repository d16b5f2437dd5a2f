"""Numba kernels (the one implementation used by the per-sample and the batch paths).

Each kernel processes ``N >= 1`` samples and carries its state in a small float array, so calling it
once with N samples gives exactly the same numbers as calling it N times with one sample.
"""
from __future__ import annotations

from numba import njit

__all__ = ["lp_kernel", "oacp_kernel", "LP_STATE", "OACP_STATE"]

LP_STATE = 4      # [initialised, y_X, y_Y, y_Z]
OACP_STATE = 10   # [initialised, |X|prev, |Y|prev, window start, n in window, up_x, down_x, up_y, down_y, n_updates]


@njit(cache=True)
def lp_kernel(x, alpha, state, out):
    """``y = α·y_prev + (1 − α)·x`` per channel; the first sample initialises ``y``.

    x: (N, 3); alpha: (N,) per-sample α; state: (LP_STATE,); out: (N, 3).
    """
    for n in range(x.shape[0]):
        if state[0] == 0.0:
            for k in range(3):
                state[1 + k] = x[n, k]
            state[0] = 1.0
        else:
            a = alpha[n]
            for k in range(3):
                state[1 + k] = a * state[1 + k] + (1.0 - a) * x[n, k]
        for k in range(3):
            out[n, k] = state[1 + k]


@njit(cache=True)
def oacp_kernel(x, y, t, th, state, step, th_min, th_max, window, fraction, adaptive, signed,
                upd_roll, upd_pitch, th_out):
    """OACP gating on LP-filtered channels with the Table IV.1 threshold update.

    ΔX = ||X[n]| − |X[n−1]|| (``signed``: |X[n] − X[n−1]|), ΔY likewise.  Roll is recomputed when ΔY < ΔY_th, pitch when ΔX < ΔX_th
    (``upd_roll`` / ``upd_pitch`` flags; the first sample recomputes both).  Per axis and per window of
    ``window`` seconds, counter_up counts Δ > Δ_th and counter_down Δ < Δ_th (equality counts in neither);
    when the window closes, Δ_th += step if counter_up ≥ fraction·n and Δ_th −= step if counter_down ≥
    fraction·n (n = samples in the window, = ODR for 1 s), both rules applied -- so when both qualify the
    two steps cancel and Δ_th is unchanged -- then Δ_th is clipped to [th_min, th_max].

    th: (2,) current [ΔX_th, ΔY_th] in g (updated in place); th_out: (N, 2) threshold in force at each
    sample (before that sample's window update).
    """
    for n in range(x.shape[0]):
        ax = x[n] if signed else abs(x[n])
        ay = y[n] if signed else abs(y[n])
        th_out[n, 0] = th[0]
        th_out[n, 1] = th[1]
        if state[0] == 0.0:
            state[0] = 1.0
            state[1] = ax
            state[2] = ay
            state[3] = t[n]
            for k in range(4, 9):
                state[k] = 0.0
            upd_roll[n] = True
            upd_pitch[n] = True
            continue
        dx = abs(ax - state[1])
        dy = abs(ay - state[2])
        state[1] = ax
        state[2] = ay
        upd_roll[n] = dy < th[1]
        upd_pitch[n] = dx < th[0]
        state[4] += 1.0
        if dx > th[0]:
            state[5] += 1.0
        elif dx < th[0]:
            state[6] += 1.0
        if dy > th[1]:
            state[7] += 1.0
        elif dy < th[1]:
            state[8] += 1.0
        if t[n] - state[3] >= window - 1e-9:
            if adaptive:
                need = fraction * state[4]
                for k in range(2):
                    up = state[5 + 2 * k]
                    down = state[6 + 2 * k]
                    v = th[k]
                    if up >= need:
                        v += step
                    if down >= need:
                        v -= step
                    # clip to the bounds (snapping rounding residue of repeated ±step onto them)
                    if v < th_min + 1e-12:
                        v = th_min
                    if v > th_max - 1e-12:
                        v = th_max
                    if abs(v - th[k]) > 1e-12:
                        state[9] += 1.0
                        th[k] = v
            state[3] = t[n]
            for k in range(4, 9):
                state[k] = 0.0
