#!/usr/bin/env python3
"""Driver benchmark: the real driver code against the register-level emulators, in emulated time.

For the LSM9DS1 (I2C, FIFO) at 119 Hz and at its maximum ODR 952 Hz, and the LIS2DW12 (SPI, FIFO) at 50 Hz and
at 1600 Hz, over ``--minutes`` of emulated time (default 10) with a host loop polling every ``--poll-ms`` (±40 %
uniform) and a read-time jitter (exponential, mean ``--jitter-us``), it prints:

* driver CPU per sample (process time of ``poll()`` minus the time spent inside the emulated bus, i.e. the
  cost the robot pays for the driver itself) and the emulator's own cost per sample;
* samples lost (goal 0): emulator-generated samples never delivered, and the driver's lost counter;
* stamp error against the emulator's true sample times, p50 / p99 of |error| after the first 30 s, and the
  same for the naive stamp (host read time of the newest sample, the peer in the same run) with their ratio;
* the chip clock error the sample clock tracked (the emulated oscillator runs ``--ppm`` off nominal).

    .venv/bin/python benchmarks/bench_drivers.py --minutes 10
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import _results


class _TimedBus:
    """Wraps an emulated bus; accumulates the time spent inside it (the emulator's share)."""

    def __init__(self, bus, method):
        self.bus, self.method, self.t = bus, method, 0.0

    def __getattr__(self, name):
        f = getattr(self.bus, name)
        if name not in ("i2c_rdwr", "write_byte_data", "xfer2"):
            return f

        def timed(*a, **k):
            t0 = time.process_time()
            try:
                return f(*a, **k)
            finally:
                self.t += time.process_time() - t0

        return timed


def run(chip: str, odr: float, minutes: float, poll_ms: float, jitter_us: float, ppm: float, seed: int = 1):
    from imu_driver.hw.driver import Lis2dw12Driver, Lsm9ds1Driver
    from imu_driver.hw.emulator import Lis2dw12Emulator, Lsm9ds1Emulator
    from imu_driver.hw.transport import I2CTransport, SpiTransport
    from imu_driver.sim.sensor import ErrorParams, ImuSimulator, Lis2dw12Params, Lsm9ds1Params

    class Source:  # a static chip: the simulator at rest (cheap, so the emulator cost stays small)
        def __init__(self, sim):
            self.sim = sim
            self.q, self.om = np.array([1.0, 0, 0, 0]), np.zeros(3)

        def imu(self, t):
            s = self.sim.imu_sample(int(t), self.q, self.om, 25.0)
            return dict(
                gyr=None if s.raw_gyr is None else s.raw_gyr.tolist(), acc=s.raw_acc.tolist(), temp=int(s.raw_temp)
            )

        def mag(self, t):
            return self.sim.mag_sample(int(t), self.q, 25.0).raw.tolist()

    rng = np.random.default_rng(seed)
    jit = {"v": 0}
    if chip == "lsm9ds1":
        p = Lsm9ds1Params(odr_hz=odr, gyro_full_scale_dps=2000 if odr > 500 else 245)
        emu = Lsm9ds1Emulator(
            Source(ImuSimulator(chip, p, ErrorParams(seed=seed))), odr_error_ppm=ppm, phase_ns=1_234_567
        )
        bus = _TimedBus(emu.smbus(), "i2c_rdwr")
        d = Lsm9ds1Driver(I2CTransport(bus), p, clock=lambda: emu.now_ns + jit["v"])
        gen = emu.ag
    else:
        p = Lis2dw12Params(odr_hz=odr)
        emu = Lis2dw12Emulator(
            Source(ImuSimulator(chip, p, ErrorParams(seed=seed))), odr_error_ppm=ppm, phase_ns=1_234_567
        )
        bus = _TimedBus(emu.spidev(), "xfer2")
        d = Lis2dw12Driver(SpiTransport(bus), p, clock=lambda: emu.now_ns + jit["v"])
        gen = emu.chip
    d.probe()
    d.configure()
    t_end = int(minutes * 60e9)
    t = 0
    stamps, naive = [], []
    cpu = 0.0
    bus.t = 0.0
    emu_gen = 0.0
    while t < t_end:
        t += int(poll_ms * 1e6 * rng.uniform(0.6, 1.4))
        g0 = time.process_time()
        emu.advance(t)  # the chip's own work (sample generation), not the driver's
        emu_gen += time.process_time() - g0
        jit["v"] = int(rng.exponential(jitter_us * 1e3))
        c0 = time.process_time()
        r = d.poll()
        cpu += time.process_time() - c0
        if len(r.t_ns):
            stamps.append(r.t_ns)
            naive.append(np.full(len(r.t_ns), t + jit["v"]))
    est = np.concatenate(stamps)
    nv = np.concatenate(naive)
    true = np.array(gen.true_stamps[: len(est)], dtype=np.int64)
    keep = true > 30e9
    err = np.abs(est - true)[keep] * 1e-6
    nerr = np.abs(nv - true)[keep] * 1e-6
    n = len(est)
    return dict(
        chip=chip,
        odr=odr,
        samples=n,
        generated=gen.generated,
        lost=gen.generated - n,
        driver_lost=d.counts["lost"],
        overruns=d.counts["overruns"],
        driver_us=(cpu - bus.t) / n * 1e6,
        emulator_us=(bus.t + emu_gen) / n * 1e6,
        p50=np.percentile(err, 50),
        p99=np.percentile(err, 99),
        naive_p50=np.percentile(nerr, 50),
        naive_p99=np.percentile(nerr, 99),
        ppm=d.stamps.rate_error_ppm,
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0, help="emulated minutes per case")
    ap.add_argument("--poll-ms", type=float, default=10.0, help="mean host poll period (ms)")
    ap.add_argument("--jitter-us", type=float, default=500.0, help="mean read-time jitter (us, exponential)")
    ap.add_argument("--ppm", type=float, default=-2500.0, help="emulated chip oscillator error (ppm)")
    ap.add_argument(
        "--cases", default="lsm9ds1:119,lsm9ds1:952,lis2dw12:50,lis2dw12:1600", help="comma-separated chip:ODR cases"
    )
    _results.add_options(ap)
    a = ap.parse_args(argv)
    _results.apply_smoke(a, minutes=0.6, cases='lsm9ds1:119')
    cases = [(c.split(":")[0], float(c.split(":")[1])) for c in a.cases.split(",")]
    print(
        f"# driver benchmark: {a.minutes:g} emulated min per case, polls every {a.poll_ms:g} ms +-40 %, "
        f"read jitter exp(mean {a.jitter_us:g} us), chip clock {a.ppm:+g} ppm"
    )
    print(
        "| chip | ODR Hz | samples | lost | driver CPU us/sample | emulator us/sample | stamp err p50 / p99 ms "
        "| naive p50 / p99 ms | naive/filter p50 | tracked ppm |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    figures = {}
    for chip, odr in cases:
        w = time.monotonic()
        r = run(chip, odr, a.minutes, a.poll_ms, a.jitter_us, a.ppm)
        print(
            f"| {chip} | {odr:g} | {r['samples']} | {r['lost']} (driver: {r['driver_lost']}, overruns "
            f"{r['overruns']}) | {r['driver_us']:.1f} | {r['emulator_us']:.1f} | {r['p50']:.3f} / {r['p99']:.3f} "
            f"| {r['naive_p50']:.3f} / {r['naive_p99']:.3f} | {r['naive_p50'] / r['p50']:.1f} | {r['ppm']:+.0f} |",
            flush=True,
        )
        _ = time.monotonic() - w
        figures[f"{chip}:{odr:g}"] = {k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in r.items()}
    _results.write(a, "bench_drivers", figures, minutes=a.minutes, poll_ms=a.poll_ms, jitter_us=a.jitter_us, ppm=a.ppm)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
