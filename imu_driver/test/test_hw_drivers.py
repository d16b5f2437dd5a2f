"""Driver cores against the register-level emulators: configuration registers, decoding at every full scale,
torn-read protection, timestamps with injected jitter, and every injected fault."""

import errno

import numpy as np
import pytest

from imu_driver.hw import lis2dw12_regs as LR
from imu_driver.hw import lsm9ds1_regs as R
from imu_driver.hw.driver import ConfigMismatch, DeviceError, Lis2dw12Driver, Lsm9ds1Driver
from imu_driver.hw.emulator import Lis2dw12Emulator, Lsm9ds1Emulator, SimSource
from imu_driver.hw.transport import BusError, I2CTransport, SpiTransport
from imu_driver.sim.sensor import (
    DPS,
    GRAVITY,
    ErrorParams,
    ImuSimulator,
    LIS2DW12,
    LSM9DS1,
    Lis2dw12Params,
    Lsm9ds1Params,
)


def _static_source(chip, params, errors=None, seconds=65.0, q=(1.0, 0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0)):
    sim = ImuSimulator(chip, params, errors or ErrorParams(seed=3))
    t = np.arange(0, int(seconds * 1e9), 1_000_000, dtype=np.int64)
    return SimSource.from_arrays(sim, t, np.tile(q, (len(t), 1)), np.tile(omega, (len(t), 1)))


def _lsm(params=None, errors=None, fifo=True, clock=None, **emu_kw):
    params = params or Lsm9ds1Params()
    emu = Lsm9ds1Emulator(_static_source("lsm9ds1", params, errors), **emu_kw)
    d = Lsm9ds1Driver(I2CTransport(emu.smbus(), "emu"), params, fifo=fifo, clock=clock or (lambda: emu.now_ns))
    return emu, d


def _lis(params=None, errors=None, fifo=True, **emu_kw):
    params = params or Lis2dw12Params()
    emu = Lis2dw12Emulator(_static_source("lis2dw12", params, errors), **emu_kw)
    d = Lis2dw12Driver(SpiTransport(emu.spidev(), "emu"), params, fifo=fifo, clock=lambda: emu.now_ns)
    return emu, d


def _run(emu, d, t_end_ns, step_ns=10_000_000, t0=0):
    out = []
    for t in range(t0 + step_ns, t_end_ns + 1, step_ns):
        emu.advance(t)
        out.append(d.poll())
    return out


def test_configuration_registers_lsm9ds1():
    emu, d = _lsm(Lsm9ds1Params(odr_hz=119.0, gyro_full_scale_dps=245, acc_full_scale_g=2))
    d.probe()
    d.configure()
    ag, m = emu.ag.regs, emu.m.regs
    assert ag[R.CTRL_REG1_G] == 0b011_00_000  # ODR_G 119 Hz, FS_G 245 dps
    assert ag[R.CTRL_REG6_XL] == 0b011_00_000  # FS_XL +-2 g
    assert ag[R.CTRL_REG8] == 0x44  # BDU | IF_ADD_INC
    assert ag[R.CTRL_REG9] == 0x02 and ag[R.FIFO_CTRL] >> 5 == 0b110  # FIFO on, continuous
    assert m[R.CTRL_REG1_M] == 0b0_11_111_00  # OM ultra-high, DO 80 Hz
    assert m[R.CTRL_REG2_M] == 0x00 and m[R.CTRL_REG3_M] == 0x00 and m[R.CTRL_REG4_M] == 0x0C
    assert m[R.CTRL_REG5_M] == 0x40
    assert emu.ag.odr() == 119.0 and emu.m.odr() == 80.0
    emu2, d2 = _lsm(Lsm9ds1Params(gyro_full_scale_dps=2000, acc_full_scale_g=16, odr_hz=952.0, mag_full_scale_gauss=16))
    d2.configure()
    assert emu2.ag.regs[R.CTRL_REG1_G] == 0b110_11_000 and emu2.ag.regs[R.CTRL_REG6_XL] == 0b110_01_000
    assert (emu2.m.regs[R.CTRL_REG2_M] >> 5) == 0b11


def test_configuration_registers_lis2dw12_and_readback_mismatch():
    emu, d = _lis(Lis2dw12Params(odr_hz=50.0, acc_full_scale_g=2))
    d.probe()
    d.configure()
    r = emu.chip.regs
    assert r[LR.CTRL1] == 0b0100_01_00 and r[LR.CTRL2] == 0x0C and r[LR.CTRL6] == 0x00
    assert r[LR.FIFO_CTRL] >> 5 == 0b110
    # a register that does not keep its value is a clear error
    emu.chip.READ_ONLY = emu.chip.READ_ONLY + (LR.CTRL6,)
    d2 = Lis2dw12Driver(SpiTransport(emu.spidev()), Lis2dw12Params(acc_full_scale_g=8), clock=lambda: emu.now_ns)
    with pytest.raises(ConfigMismatch, match="0x25"):
        d2.configure()


@pytest.mark.parametrize("fs", sorted(LSM9DS1.acc_fs))
def test_lsm9ds1_decoding_at_every_accel_scale(fs):
    gfs = {2: 245, 4: 500, 8: 2000, 16: 2000}[fs]  # every gyro and magnetometer full scale too
    mfs = {2: 4, 4: 8, 8: 12, 16: 16}[fs]
    # tilted 30 deg about x, turning 20 deg/s about z: both scales see non-trivial values
    q = (np.cos(np.pi / 12), np.sin(np.pi / 12), 0.0, 0.0)
    p = Lsm9ds1Params(acc_full_scale_g=fs, gyro_full_scale_dps=gfs, mag_full_scale_gauss=mfs)
    emu = Lsm9ds1Emulator(
        SimSource.from_arrays(
            ImuSimulator("lsm9ds1", p, ErrorParams(seed=1)),
            np.arange(0, 3_000_000_000, 1_000_000),
            np.tile(q, (3000, 1)),
            np.tile([0.0, 0.0, 20 * DPS], (3000, 1)),
        )
    )
    d = Lsm9ds1Driver(I2CTransport(emu.smbus()), p, clock=lambda: emu.now_ns)
    d.configure()
    res = _run(emu, d, 2_000_000_000)
    acc = np.vstack([r.acc for r in res])
    gyr = np.vstack([r.gyr for r in res])
    want = GRAVITY * np.array([0.0, np.sin(np.pi / 6), np.cos(np.pi / 6)])
    tol = 4 * 0.012 / np.sqrt(len(acc)) + LSM9DS1.acc_fs[fs] * 9.80665e-3
    np.testing.assert_allclose(acc.mean(axis=0), want, atol=tol)
    np.testing.assert_allclose(gyr.mean(axis=0), [0, 0, 20 * DPS], atol=LSM9DS1.gyro_fs[gfs] * 1e-3 * DPS + 1e-3)
    mag = np.vstack([r.mag for r in res])
    np.testing.assert_allclose(np.linalg.norm(mag, axis=1).mean(), 49.9e-6, atol=1e-6)
    assert (emu.m.regs[R.CTRL_REG2_M] >> 5) == R.FS_M_CODES[mfs]
    temps = [r.temperature for r in res if r.temperature is not None]
    assert abs(np.mean(temps) - 25.0) < 0.2


@pytest.mark.parametrize("fs", sorted(LIS2DW12.acc_fs))
def test_lis2dw12_decoding_at_every_scale_and_negative_values(fs):
    q = (0.0, 1.0, 0.0, 0.0)  # upside down: z = -1 g (two's complement, 14 bit)
    p = Lis2dw12Params(acc_full_scale_g=fs)
    emu = Lis2dw12Emulator(
        SimSource.from_arrays(
            ImuSimulator("lis2dw12", p, ErrorParams(seed=2)),
            np.arange(0, 3_000_000_000, 1_000_000),
            np.tile(q, (3000, 1)),
            np.zeros((3000, 3)),
        )
    )
    d = Lis2dw12Driver(SpiTransport(emu.spidev()), p, clock=lambda: emu.now_ns)
    d.configure()
    acc = np.vstack([r.acc for r in _run(emu, d, 2_000_000_000)])
    assert len(acc) == 101  # t = 0, 20 ms, ..., 2 s
    np.testing.assert_allclose(acc.mean(axis=0), [0, 0, -GRAVITY], atol=0.01 + LIS2DW12.acc_fs[fs] * 9.8e-3)


def _counting_source(n_axes=3):
    """Counts that change both bytes every sample: sample k has every axis = 257 * k (mod 2^15)."""

    class S:
        def imu(self, t_ns):
            k = int(round(t_ns * 119e-9))
            v = (257 * k) % 32000
            return dict(gyr=[v] * 3, acc=[v] * 3, temp=0)

        def mag(self, t_ns):
            return [0, 0, 0]

    return S()


def test_torn_reads_without_bdu_never_with_bdu():
    valid = {(257 * k) % 32000 for k in range(2000)}

    def run(bdu: bool, fifo: bool):
        emu = Lsm9ds1Emulator(_counting_source(), byte_ns=400_000)  # a slow bus: samples land mid-read
        tr = I2CTransport(emu.smbus())
        d = Lsm9ds1Driver(
            tr, fifo=fifo, clock=lambda: emu.now_ns, stuck_samples=0, max_gyro_step_dps=1e9, max_acc_step_g=1e9
        )
        d.configure()
        if not bdu:
            tr.write(0x6B, R.CTRL_REG8, R.CTRL_REG8_IF_ADD_INC)
        seen = []
        for t in range(5_000_000, 3_000_000_000, 5_000_000):
            emu.advance(t)
            raw = tr.read(0x6B, R.OUT_X_L_XL, 6)
            seen += list(np.frombuffer(raw, "<i2"))
        return np.array(seen)

    torn = run(bdu=False, fifo=False)
    assert np.any(~np.isin(torn, list(valid)))  # without BDU the emulator tears (LSB/MSB mixed)
    assert np.all(np.isin(run(bdu=True, fifo=False), list(valid)))
    assert np.all(np.isin(run(bdu=True, fifo=True), list(valid)))


@pytest.mark.slow
def test_fifo_loses_nothing_at_119hz_and_952hz_with_slow_polls():
    for odr, poll_ms in ((119.0, 100), (952.0, 25)):
        emu, d = _lsm(Lsm9ds1Params(odr_hz=odr, gyro_full_scale_dps=2000, acc_full_scale_g=4))
        d.configure()
        res = _run(emu, d, 5_000_000_000, step_ns=poll_ms * 1_000_000)
        n = sum(len(r.t_ns) for r in res)
        assert n == emu.ag.generated and d.counts["lost"] == 0 and d.counts["overruns"] == 0
        assert n >= odr * 4.9


@pytest.mark.slow
def test_timestamps_track_the_chip_clock_under_jitter():
    rng = np.random.default_rng(7)
    state = {"jit": 0}
    # chip oscillator 0.3 % slow; host loop jitter: exponential, mean 0.5 ms, added after the FIFO read
    emu, d = _lsm(clock=lambda: emu.now_ns + state["jit"], odr_error_ppm=-3000.0, phase_ns=3_300_000)
    d.configure()
    stamps, t = [], 0
    while t < 40e9:
        t += int(10e6 * rng.uniform(0.6, 1.4))
        emu.advance(t)
        state["jit"] = int(rng.exponential(0.5e6))
        stamps.append(d.poll().t_ns)
    est = np.concatenate(stamps)
    true = np.array(emu.ag.true_stamps[: len(est)])
    assert len(est) == len(true) > 4700
    err = (est - true)[len(est) // 4 :] * 1e-6  # ms, after the first 10 s
    assert np.percentile(np.abs(err), 50) < 0.5 and np.percentile(np.abs(err), 99) < 1.5
    assert abs(d.stamps.rate_error_ppm - (-3000.0)) < 100
    assert np.all(np.diff(est) > 0)


def test_faults_are_detected():
    emu, d = _lsm()
    d.probe()
    d.configure()
    _run(emu, d, 200_000_000)
    # NACK
    emu.faults.nack_count = 1
    with pytest.raises(BusError) as e:
        d.poll()
    assert e.value.errno == errno.EREMOTEIO
    emu.faults.nack_count_errno, emu.faults.nack_count = errno.ETIMEDOUT, 1
    with pytest.raises(OSError) as e:
        d.poll()
    assert e.value.errno == errno.ETIMEDOUT
    emu.faults.nack_errno = 0
    # WHO_AM_I mismatch
    emu.faults.who_am_i = 0x69
    with pytest.raises(DeviceError, match="0x69"):
        d.probe()
    emu.faults.who_am_i = None
    # disconnected bus
    for b in (0x00, 0xFF):
        emu.faults.stuck_byte = b
        with pytest.raises(DeviceError, match="disconnected"):
            d.probe()
    emu.faults.stuck_byte = 0xFF
    with pytest.raises(DeviceError):
        d.poll()
    emu.faults.stuck_byte = None
    # data-ready stuck: frozen data
    emu.faults.drdy_stuck = True
    with pytest.raises(DeviceError, match="frozen"):
        _run(emu, d, 1_200_000_000, t0=200_000_000)
    emu.faults.drdy_stuck = False
    # data-ready never comes: no samples (the node turns this into a reconnect after no_data_timeout_s)
    emu.faults.drdy_never = True
    assert sum(len(r.t_ns) for r in _run(emu, d, 1_700_000_000, t0=1_200_000_000)) == 0
    emu.faults.drdy_never = False
    # FIFO overrun: stop reading for 1 s (32 levels = 0.27 s at 119 Hz)
    d.configure()
    _run(emu, d, 2_000_000_000, t0=1_700_000_000)
    emu.advance(3_000_000_000)
    r = d.poll()
    assert r.overrun == 1 and 80 <= r.lost <= 95
    # bit flip in the accelerometer X MSB: rejected
    emu.faults.bitflip_reg, emu.faults.bitflip_mask, emu.faults.bitflip_count = R.OUT_X_L_XL + 1, 0x80, 1
    emu.faults.bitflip_chip = "ag"
    res = _run(emu, d, 3_500_000_000, t0=3_000_000_000)
    assert sum(r.rejected for r in res) == 1
    assert np.all(np.abs(np.vstack([r.acc for r in res])[:, 0]) < 0.5)
    # ... and in a magnetometer data register
    emu.faults.bitflip_reg, emu.faults.bitflip_count, emu.faults.bitflip_chip = R.OUT_X_L_M + 1, 1, "m"
    res = _run(emu, d, 4_000_000_000, t0=3_500_000_000)
    assert sum(r.rejected for r in res) == 1
    assert np.all(np.abs(np.vstack([r.mag for r in res])) < 1e-4)
    # device reset: configuration gone, detected by the read-back
    emu.power_cycle()
    assert not d.config_ok()
    d.configure()
    assert d.config_ok() and emu.ag.odr() == 119.0
