"""PTU-C46 driver <-> emulator end to end over a real pseudo-terminal (pyserial), fault recovery, the
emulator console script, and an independent plain-pyserial client that knows only the manual's protocol."""

import os
import subprocess
import sys
import time

import pytest
import serial

from ptu_reference.ptu.driver import PtuDriver, PtuLimitHit, PtuRangeError, PtuTimeout, SerialTransport
from ptu_reference.ptu.emulator import EmulatorServer, PtuModel

BIN = os.path.join(os.path.dirname(sys.executable), "ptu-emulator")


@pytest.fixture
def emu():
    srv = EmulatorServer(PtuModel(time_scale=10.0, reset_duration_s=0.5), mode="pty").start()
    yield srv
    srv.stop()


def connect(srv, **kw):
    # the emulator's motion runs time_scale x faster than the speed the unit reports
    kw.setdefault("speed_margin", 1.5 * srv.model.time_scale)
    return PtuDriver(SerialTransport(srv.path, 9600), **kw).connect()


@pytest.mark.parametrize("echo,verbose", [(True, True), (False, False), (True, False), (False, True)])
def test_connect_from_any_mode_and_uses_reported_resolution(echo, verbose):
    m = PtuModel(time_scale=10.0, resolution_arcsec=92.5714)  # a half-resolution unit
    m.echo, m.verbose = echo, verbose
    with EmulatorServer(m, mode="pty") as srv:
        d = connect(srv)
        assert not m.echo and not m.verbose and m.immediate  # known mode after connect
        assert d.axis["P"].resolution_arcsec == pytest.approx(92.5714)
        assert (d.axis["P"].lo, d.axis["P"].hi, d.axis["T"].lo, d.axis["T"].hi) == (-3090, 3090, -907, 604)
        assert "Pan-Tilt Controller" in d.version
        p, t = d.move_deg(pan=30.0, tilt=-10.0)
        assert p == round(30.0 * 3600 / 92.5714) and t == round(-10.0 * 3600 / 92.5714)
        assert d.wait(10.0) == (p, t)
        pan, tilt = d.positions_deg()
        assert abs(pan - 30.0) <= 92.5714 / 3600 / 2 + 1e-12 and abs(tilt + 10.0) <= 92.5714 / 7200 + 1e-12
        assert d.stats.timeouts == 0 and d.stats.errors == 0
        d.close()


def test_refused_before_sending_and_unit_errors(emu):
    d = connect(emu)
    n = len(emu.model.log)
    with pytest.raises(PtuRangeError, match="outside the unit's limits"):
        d.move_deg(pan=170.0)
    with pytest.raises(PtuRangeError):
        d.move_deg(tilt=-60.0)
    with pytest.raises(PtuRangeError):
        d.move_deg(pan=float("nan"))
    with pytest.raises(PtuRangeError):
        d.set_speed("P", 99999)
    assert len(emu.model.log) == n and d.stats.refused == 4  # nothing reached the unit
    d.max_speed = 10**6  # the unit itself refuses this one
    with pytest.raises(Exception, match="unit refused PS9999"):
        d.set_speed("P", 9999)
    assert d.stats.errors == 1


@pytest.mark.slow
def test_wait_await_and_poll_with_deadline(emu):
    d = connect(emu)
    d.set_speed("P", 500)
    target = d.move_deg(pan=100.0)
    t0 = time.monotonic()
    pos = d.wait(20.0, method="poll", target=target)
    assert pos == (target[0], 0)
    d.move_deg(pan=-100.0)
    with pytest.raises(PtuTimeout, match="not complete"):
        d.wait(0.05)  # 3889 positions at 5000/s unit time
    assert d.wait(20.0)[0] == target[0] * -1
    assert time.monotonic() - t0 < 15.0
    d.move_deg(pan=5.0)
    with pytest.raises(PtuTimeout):
        d.wait(0.02)  # times out; the unit still owes the reply to A ...
    assert d.positions() == (round(5.0 * 3600 / 185.1428), 0)  # ... consumed before the next command
    assert d.positions() == (round(5.0 * 3600 / 185.1428), 0)


@pytest.mark.slow
def test_resync_after_garbage_dropped_bytes_and_silence(emu):
    d = connect(emu, timeout=0.2)
    d.move_deg(pan=45.0, tilt=-10.0)
    truth = d.wait(10.0)
    f = emu.model.faults
    for fault in ("garbage_next", "drop_next", "mute_next"):
        for _ in range(15):
            setattr(f, fault, 1)
            assert d.positions() == truth  # never a corrupted value
    assert d.stats.timeouts > 0 and d.stats.retries > 0 and d.stats.garbage_lines > 0
    assert d.stats.inconsistent > 0  # a lost digit was caught
    # random faults at a rate: every reading still right
    f.drop_rate, f.garbage_rate, f.mute_rate = 0.01, 0.05, 0.02
    for _ in range(40):
        assert d.positions() == truth
    f.drop_rate = f.garbage_rate = f.mute_rate = 0.0


def test_async_limit_hit_reported_and_reset(emu):
    d = connect(emu)
    emu.model.faults.limit_hit_next_move = "P"
    d.move_deg(pan=60.0)
    with pytest.raises(PtuLimitHit, match="pan"):
        d.wait(10.0)
    assert d.stats.limit_hits == 1
    d.reset(30.0)
    assert d.positions() == (0, 0)
    d.move_deg(pan=10.0)
    assert d.wait(10.0)[0] == round(10.0 * 3600 / 185.1428)


def test_power_reset_detected_and_state_restored(emu):
    d = connect(emu)
    d.set_speed("P", 700)
    target = d.move_deg(pan=20.0)[0]
    d.wait(10.0)
    emu.model.faults.reset_after_commands = 1  # the next command meets a reset
    d.positions()
    assert d.stats.resets_detected == 1
    m = emu.model
    assert not m.echo and not m.verbose and m.axes["P"].speed == 700  # mode and speed restored
    assert d.wait(20.0)[0] == target  # the target was commanded again


def test_socket_transport_loopback_only():
    with EmulatorServer(PtuModel(time_scale=10.0), mode="socket") as srv:
        assert srv.path.startswith("socket://127.0.0.1:")
        d = connect(srv)
        d.move_deg(tilt=15.0)
        assert d.wait(10.0)[1] == round(15.0 * 3600 / 185.1428)
        d.close()


def test_plain_pyserial_client_with_only_the_manual():
    """Independent check: the manual's examples (PTU-D46 User's Manual v2.14.0, §4.3-4.5) typed by a plain
    pyserial client on the emulator's pty, factory modes (echo on, verbose feedback)."""
    proc = subprocess.Popen(
        [BIN, "--pty", "--baud", "0", "--time-scale", "5", "--quiet"], stdout=subprocess.PIPE, text=True
    )
    try:
        path = proc.stdout.readline().strip()
        assert path.startswith("/dev/")
        s = serial.Serial(path, 9600, bytesize=8, parity="N", stopbits=1, timeout=2.0)

        def say(cmd):
            s.write(cmd.encode())
            return s.read_until(b"\n").decode().strip()

        assert say("PP ") == "PP * Current Pan position is 0"
        assert say("PR ") == "PR * 185.1428 seconds arc per Pan position"
        assert say("PP3200 ") == "PP3200 ! Maximum allowable Pan position is 3090"
        assert say("PP-500 ") == "PP-500 *"
        assert say("A ") == "A *"
        assert say("PO ") == "PO * Current Pan position is -500"
        assert say("PO1500 ") == "PO1500 *"
        assert say("A ") == "A *"
        assert say("PP ") == "PP * Current Pan position is 1000"
        assert say("ED ") == "ED *"
        assert say("pp\r") == "* Current Pan position is 1000"  # no echo, CR, lower case
        assert say("FT ") == "*"
        assert say("PP ") == "* 1000"
        assert say("TX ") == "* 604"
        assert say("V ").startswith("* Pan-Tilt Controller")
        s.close()
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_emulator_cli_errors_are_one_line():
    for args in (
        ["--pan-limits", "5"],
        ["--drop-rate", "2"],
        ["--bogus"],
        ["--port", "99999"],
        ["--time-scale", "nan"],
    ):
        r = subprocess.run([BIN] + args, capture_output=True, text=True, timeout=30)
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and r.stderr.startswith("ptu-emulator: error:")
        assert "Traceback" not in r.stderr
