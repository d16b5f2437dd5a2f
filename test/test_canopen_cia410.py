"""CiA 410 over CANopen: the suite's device (oacp_inclinometer) <-> the reader (imu_driver), no ROS.

In-process python-can ``virtual`` buses (one per test); every wait is bounded.  udp_multicast is never opened
here (it sends to a multicast group, not loopback): only its lazy construction is checked.
"""

import struct
import time
import uuid
from pathlib import Path

import can
import canopen
import pytest

from imu_driver.canbus.canopen410 import (
    IDX,
    LOAD_SIGNATURE,
    SAVE_SIGNATURE,
    displayed_raw,
    emcy_meaning,
    preset_offset,
    profile_od,
    slope_to_raw,
)
from imu_driver.canbus.reader import ERROR, OK, STALE, WARN, CanopenReaderParams, Cia410Reader
from oacp_inclinometer.canopen_device import Cia410Device, EMCY_MONITOR, EMCY_SENSOR

ROOT = Path(__file__).resolve().parents[1]
VENDOR_EDS = ROOT / "test" / "data" / "siko_ik360_fixture.eds"
OUR_EDS = ROOT / "oacp_inclinometer" / "eds" / "oacp_inclinometer.eds"


def wait(pred, timeout=3.0, step=0.005):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(step)
    return bool(pred())


class Rig:
    """A device and a reader on one virtual bus; samples collected as (roll, pitch)."""

    def __init__(self, node_id=5, reader_id=None, eds=None, reader_eds="", store="", **rp):
        self.channel = "t-" + uuid.uuid4().hex[:10]
        self.node_id = node_id
        self.eds = eds
        self.store = store
        self.dev_net = self._net()
        self.dev = None
        self.samples = []
        kw = dict(
            interface="virtual",
            channel=self.channel,
            node_id=reader_id or node_id,
            eds_file=reader_eds,
            event_timer_ms=0,
            heartbeat_ms=50,
            reconnect_period=0.1,
        )
        kw.update(rp)
        self.params = CanopenReaderParams.from_dict(kw)
        self.reader = None

    def _net(self):
        n = canopen.Network()
        n.connect(interface="virtual", channel=self.channel, receive_own_messages=False)
        return n

    def start_device(self, sample=(1.0, 2.0)):
        self.dev = Cia410Device(self.node_id, self.eds, store_path=self.store)
        self.dev.attach(self.dev_net)
        if sample is not None:
            self.dev.update(*sample)
        self.dev.boot()
        return self.dev

    def start_reader(self, **over):
        p = self.params.replace(**over) if over else self.params
        self.reader = Cia410Reader(p, lambda r, q, t: self.samples.append((r, q)))
        self.reader.start()
        return self.reader

    def configured(self, timeout=3.0):
        # configured by SDO, and the reader's NMT start has reached the device (TPDOs only in OPERATIONAL):
        # on a loaded machine the NMT frame can still be in flight when the SDO configuration has finished
        return wait(lambda: self.reader.configured and (self.dev is None or self.dev.state == "OPERATIONAL"), timeout)

    def raw_bus(self):
        return can.Bus(interface="virtual", channel=self.channel, receive_own_messages=False)

    def close(self):
        if self.reader is not None:
            self.reader.close()
        if self.dev is not None:
            self.dev.detach()
        self.dev_net.disconnect()


@pytest.fixture
def rig():
    rigs = []

    def make(**kw):
        r = Rig(**kw)
        rigs.append(r)
        return r

    yield make
    for r in rigs:
        r.close()


def send_and_get(r, roll, pitch, timeout=2.0):
    n = len(r.samples)
    r.dev.update(roll, pitch)
    assert wait(lambda: len(r.samples) > n, timeout), "no TPDO1 for the sample"
    return r.samples[-1]


# ---- semantics (pure) ---------------------------------------------------------------------------------
def test_value_semantics_per_0x6011_to_0x6014():
    assert displayed_raw(100, 0, 7, 3) == 100  # no scaling: offsets ignored
    assert displayed_raw(100, 1, 7, 3) == -100  # inversion
    assert displayed_raw(100, 2, 7, 3) == 110  # physical + offset + differential offset
    assert displayed_raw(100, 3, 7, 3) == -90  # -X + offsets
    assert displayed_raw(32767, 2, 1, 0) == -32768  # 16-bit two's complement arithmetic
    off = preset_offset(500, 100, 2, 3)
    assert displayed_raw(100, 2, off, 3) == 500
    off = preset_offset(-40, 100, 3, 3)
    assert displayed_raw(100, 3, off, 3) == -40
    assert slope_to_raw(12.3456, 1) == (12346, False)
    assert slope_to_raw(-12.3456, 10) == (-1235, False)
    assert slope_to_raw(40.0, 1) == (32767, True)  # INTEGER16 saturates at 0.001 deg
    with pytest.raises(ValueError):
        slope_to_raw(float("nan"), 10)
    with pytest.raises(ValueError):
        slope_to_raw(1.0, 7)
    assert "device hardware" in emcy_meaning(0x5000) and emcy_meaning(0x4210) == "temperature"


# ---- round trip -----------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("resolution", [1, 10, 100, 1000])
def test_round_trip_exact_to_one_step(rig, resolution):
    r = rig()
    r.start_device()
    r.start_reader(resolution=resolution)
    assert r.configured()
    step = resolution / 1000.0
    import random

    rnd = random.Random(resolution)
    for _ in range(40):
        roll, pitch = rnd.uniform(-32.0, 32.0), rnd.uniform(-30.0, 30.0)
        got = send_and_get(r, roll, pitch)
        assert abs(got[0] - roll) <= step / 2 + 1e-9 and abs(got[1] - pitch) <= step / 2 + 1e-9, (got, roll, pitch)
    assert r.reader.resolution == resolution and r.reader.counts["malformed"] == 0


# ---- SDO semantics and their effect on the PDO stream ---------------------------------------------------
def test_preset_offset_inversion_by_sdo_and_in_tpdo(rig):
    r = rig()
    r.start_device(sample=(10.0, -5.0))
    r.start_reader(resolution=10)
    assert r.configured()
    sdo = r.reader.node.sdo
    assert sdo[0x6010].raw == 1000 and sdo[0x6020].raw == -500
    sdo[0x6011].raw = 0x01  # inversion only
    assert sdo[0x6010].raw == -1000
    assert send_and_get(r, 10.0, -5.0)[0] == pytest.approx(-10.0)
    sdo[0x6014].raw = 25  # differential offset, no effect without scaling
    sdo[0x6011].raw = 0x02  # scaling: physical + offset + diff offset
    assert sdo[0x6010].raw == 1000 + 0 + 25
    sdo[0x6012].raw = 4321  # preset: offset follows, displayed = preset
    assert sdo[0x6013].raw == 4321 - 1000 - 25
    assert sdo[0x6010].raw == 4321
    assert send_and_get(r, 10.0, -5.0)[0] == pytest.approx(43.21)
    sdo[0x6011].raw = 0x03  # inversion + scaling: -X + offsets
    assert sdo[0x6010].raw == -1000 + (4321 - 1025) + 25
    sdo[0x6021].raw = 0x01
    assert send_and_get(r, 10.0, -5.0)[1] == pytest.approx(5.0)
    with pytest.raises(canopen.SdoAbortedError):
        sdo[0x6011].raw = 0x10  # undefined operating bits are refused
    with pytest.raises(canopen.SdoAbortedError):
        sdo[0x6000].raw = 5  # not a CiA 410 resolution


@pytest.mark.slow
def test_sdo_changes_take_effect_in_the_pdo_stream(rig):
    r = rig()
    r.start_device(sample=(12.34, 1.0))
    r.start_reader(resolution=10, event_timer_ms=50)
    assert r.configured()
    assert wait(lambda: len(r.samples) >= 2)
    assert r.samples[-1][0] == pytest.approx(12.34)
    sdo = r.reader.node.sdo
    assert r.reader.last_sample[2:] == (1234, 100)  # raw TPDO values at 0.01 deg
    sdo[0x6000].raw = 1000  # 1 deg steps -> the stream carries 12
    n = len(r.samples)
    assert wait(lambda: len(r.samples) > n + 1)
    assert r.reader.last_sample[2:] == (12, 1)
    # event timer 50 ms -> 10 ms: the rate goes up about five-fold (bounded loosely: shared CPU)
    n0 = r.reader.counts["tpdo"]
    time.sleep(0.5)
    slow = r.reader.counts["tpdo"] - n0
    sdo[0x1800][5].raw = 10
    time.sleep(0.05)
    n0 = r.reader.counts["tpdo"]
    time.sleep(0.5)
    fast = r.reader.counts["tpdo"] - n0
    assert 5 <= slow <= 12 and fast >= 2.5 * slow, (slow, fast)
    sdo[0x1017].raw = 20  # heartbeat period by SDO
    h0 = r.reader.counts["heartbeats"]
    time.sleep(0.4)
    assert r.reader.counts["heartbeats"] - h0 >= 10


def test_sync_producer_drives_synchronous_tpdos(rig):
    r = rig()
    r.start_device(sample=(3.0, 4.0))
    r.start_reader(transmission_type=1, sync_period_ms=20, event_timer_ms=-1)
    assert r.configured()
    assert wait(lambda: r.reader.counts["tpdo"] >= 10)
    assert r.dev.counts["sync_received"] >= 10
    assert r.samples[-1] == pytest.approx((3.0, 4.0))


# ---- heartbeat, EMCY, restarts ---------------------------------------------------------------------------
def test_heartbeat_loss_stale_then_error_and_recovery(rig):
    r = rig()
    r.start_device()
    r.start_reader(heartbeat_ms=50, heartbeat_timeout=0.2, error_after=0.6)
    assert r.configured()
    assert wait(lambda: r.reader.status()[0] == OK)
    r.dev.detach()  # device silent (unplugged node)
    assert wait(lambda: r.reader.status()[0] == STALE, 1.0)
    assert wait(lambda: r.reader.status()[0] == ERROR, 1.5)
    assert "heartbeat lost" in r.reader.status()[1]
    r.dev.attach(r.dev_net)  # resumes (same device, still operational)
    r.dev.node.nmt.start_heartbeat(50)
    assert wait(lambda: r.reader.status()[0] == OK, 2.0)
    assert r.reader.counts["heartbeat_timeouts"] == 1


def test_emcy_error_register_and_error_field(rig):
    r = rig(reader_eds=str(OUR_EDS))
    r.start_device()
    r.start_reader()
    assert r.configured() and wait(lambda: r.reader.status()[0] == OK)
    r.dev.set_fault(EMCY_SENSOR, "input stale")
    assert wait(lambda: r.reader.status()[0] == ERROR)
    lvl, msg, kv = r.reader.status()
    assert "EMCY 0x5000" in msg and "device hardware" in msg and "register 0x01" in msg
    sdo = r.reader.node.sdo
    assert sdo[IDX.ERROR_REGISTER].raw == 0x01
    r.dev.set_fault(EMCY_MONITOR)
    assert wait(lambda: "0xFF10" in r.reader.status()[1])
    assert sdo[IDX.ERROR_REGISTER].raw == 0x81  # generic + manufacturer specific
    assert sdo[IDX.ERROR_FIELD][0].raw == 2
    assert sdo[IDX.ERROR_FIELD][1].raw == EMCY_MONITOR and sdo[IDX.ERROR_FIELD][2].raw == EMCY_SENSOR
    r.dev.clear_fault(EMCY_SENSOR)
    assert sdo[IDX.ERROR_REGISTER].raw == 0x81
    r.dev.clear_fault(EMCY_MONITOR)  # last one: error reset EMCY
    assert wait(lambda: r.reader.status()[0] == OK)
    assert sdo[IDX.ERROR_REGISTER].raw == 0 and "error reset" in r.reader.last_emcy
    sdo[IDX.ERROR_FIELD][0].raw = 0  # CiA 301: writing 0 clears the history
    assert sdo[IDX.ERROR_FIELD][0].raw == 0


def test_device_input_timeout_and_bad_samples(rig):
    r = rig()
    dev = r.start_device(sample=None)
    assert dev.update(float("nan"), 1.0) is False and dev.update(1.0, 1e9) is False
    assert dev.counts["rejected_samples"] == 2 and dev.physical["long"] is None
    dev.check_input(0.5, now=dev.clock() + 1.0)
    assert EMCY_SENSOR in dev.faults and dev.error_register() == 0x01
    assert dev.update(1.0, 2.0) and EMCY_SENSOR not in dev.faults and dev.error_register() == 0


def test_device_restart_reconfigured_and_reader_restart(rig):
    r = rig()
    r.start_device(sample=(5.0, 6.0))
    r.start_reader(resolution=1)
    assert r.configured()
    assert send_and_get(r, 5.5, 6.5) == pytest.approx((5.5, 6.5))
    # device side: power cycle (a new device with its defaults, resolution 10): boot-up -> reconfigured
    r.dev.detach()
    boots = r.reader.counts["configured"]
    r.start_device(sample=(7.0, 8.0))
    assert wait(lambda: r.reader.counts["configured"] > boots, 3.0)
    # the reader counts "configured" right after sending NMT start; the device applies it when the frame arrives
    assert r.dev.node.sdo[IDX.RESOLUTION].raw == 1 and wait(lambda: r.dev.state == "OPERATIONAL")
    assert send_and_get(r, 7.123, 8.456) == pytest.approx((7.123, 8.456))
    # NMT reset by another master: boot-up, pre-operational -> the reader starts it again
    r.raw_bus().send(can.Message(arbitration_id=0, data=[0x81, 5], is_extended_id=False))
    assert wait(lambda: r.reader.counts["configured"] > boots + 1, 3.0)
    assert wait(lambda: r.dev.state == "OPERATIONAL")
    # reader side: a new reader configures and receives again
    r.reader.close()
    r.samples.clear()
    r.start_reader(resolution=100)
    assert r.configured()
    assert send_and_get(r, 1.26, -2.0) == pytest.approx((1.3, -2.0))


def test_node_id_mismatch_reported(rig):
    r = rig(node_id=5, reader_id=6, sdo_timeout=0.1)
    r.start_device()
    r.dev.node.nmt.start_heartbeat(20)
    r.start_reader()
    assert wait(lambda: "mismatch" in r.reader.status()[1], 3.0)
    lvl, msg, kv = r.reader.status()
    assert lvl == ERROR and "no SDO response from node 6" in msg and "heard node(s) 5" in msg
    assert kv["unknown_cob_id"] > 0 and not r.reader.configured


# ---- malformed frames, bus errors, unplugged adapter ---------------------------------------------------
def test_malformed_frames_and_unknown_cob_ids_are_counted_not_decoded(rig):
    r = rig()
    r.start_device(sample=(1.0, 1.0))
    r.start_reader()
    assert r.configured()
    n = len(r.samples)
    bus = r.raw_bus()
    try:
        bus.send(can.Message(arbitration_id=0x185, data=[1, 2, 3], is_extended_id=False))  # TPDO1, DLC 3
        bus.send(can.Message(arbitration_id=0x185, data=[1, 2, 3, 4, 5, 6], is_extended_id=False))
        bus.send(can.Message(arbitration_id=0x705, data=[5, 0], is_extended_id=False))  # heartbeat DLC 2
        bus.send(can.Message(arbitration_id=0x85, data=[0, 0x50], is_extended_id=False))  # EMCY DLC 2
        bus.send(can.Message(arbitration_id=0x3A5, data=[0] * 8, is_extended_id=False))  # unknown COB-ID
        assert wait(lambda: r.reader.counts["malformed"] == 4 and r.reader.counts["unknown_cob_id"] >= 1)
    finally:
        bus.shutdown()
    time.sleep(0.1)
    assert len(r.samples) == n  # nothing decoded from the bad frames
    assert not r.reader.emcy_active
    assert "0x3A5" in r.reader.status()[2]["unknown_cob_ids"]
    assert send_and_get(r, 2.0, 3.0) == pytest.approx((2.0, 3.0))  # still decoding good frames


def test_error_passive_and_bus_off_reported_and_reconnected(rig):
    r = rig()
    r.start_device()
    r.start_reader()
    assert r.configured() and wait(lambda: r.reader.status()[0] == OK)
    bus = r.raw_bus()
    try:
        bus.send(
            can.Message(
                arbitration_id=0x004, data=[0, 0x10, 0, 0, 0, 0, 0, 0], is_error_frame=True, is_extended_id=True
            )
        )
        assert wait(lambda: r.reader.bus_state == "error_passive")
        assert r.reader.status()[0] == WARN and "error passive" in r.reader.status()[1]
        connects = r.reader.counts["connects"]
        bus.send(can.Message(arbitration_id=0x040, data=[0] * 8, is_error_frame=True, is_extended_id=True))
        assert wait(lambda: r.reader.counts["bus_off"] == 1)
        assert wait(lambda: r.reader.counts["connects"] > connects, 3.0)  # reopened the bus
        assert r.configured()
    finally:
        bus.shutdown()


def test_unplugged_adapter_reported_and_retried(rig):
    r = rig()
    r.start_device()
    calls = {"n": 0}

    def factory():
        calls["n"] += 1
        if calls["n"] <= 2:
            raise OSError(19, "No such device")  # what socketcan raises for a removed adapter
        return can.Bus(interface="virtual", channel=r.channel, receive_own_messages=False)

    r.reader = Cia410Reader(r.params, lambda a, b, t: r.samples.append((a, b)), bus_factory=factory)
    r.reader.start()
    assert wait(lambda: calls["n"] >= 1)
    lvl, msg, kv = r.reader.status()
    assert lvl == ERROR and "No such device" in msg
    assert wait(lambda: r.reader.configured, 3.0) and calls["n"] == 3
    assert r.reader.counts["connect_failures"] == 2


def test_socketcan_missing_interface_is_an_error_not_a_crash():
    p = CanopenReaderParams(interface="socketcan", channel="nocan9", reconnect_period=0.1)
    rd = Cia410Reader(p, lambda *a: None)
    rd.poll()
    lvl, msg, _ = rd.status()
    assert lvl == ERROR and msg.startswith("cannot open socketcan nocan9")
    rd.close()


def test_udp_multicast_is_constructed_lazily():
    p = CanopenReaderParams.from_dict({"interface": "udp_multicast", "channel": "239.74.163.2"})
    opened = []
    rd = Cia410Reader(p, lambda *a: None, bus_factory=lambda: opened.append(1))
    assert opened == [] and not rd.connected  # nothing opened until start()/poll()
    with pytest.raises(ValueError, match="multicast"):
        CanopenReaderParams.from_dict({"interface": "udp_multicast"})
    from oacp_inclinometer.canopen_cli import parse

    a = parse(["--interface", "udp_multicast", "--channel", "239.74.163.2", "--node-id", "3", "--source", "sim"])
    assert a.interface == "udp_multicast" and a.node_id == 3


# ---- interoperability ---------------------------------------------------------------------------------
def test_reader_against_a_device_built_from_a_vendor_eds(rig):
    r = rig(eds=str(VENDOR_EDS), reader_eds=str(VENDOR_EDS))
    dev = r.start_device(sample=(4.0, -4.0))
    assert not any(a.bits == 32 for a in dev.axes)  # the vendor table has 16-bit slopes only
    r.start_reader(resolution=100)
    assert r.configured()
    assert r.reader.node.sdo[0x1008].raw == "IK360"
    assert send_and_get(r, 4.04, -4.06) == pytest.approx((4.0, -4.1))
    with pytest.raises(canopen.SdoAbortedError):
        r.reader.node.sdo[0x6000].raw = 3


@pytest.mark.slow
def test_our_device_answers_a_plain_cia410_client(rig):
    r = rig(node_id=9)
    r.start_device(sample=(-1.5, 2.25))
    net = canopen.Network()
    net.connect(interface="virtual", channel=r.channel, receive_own_messages=False)
    try:
        node = net.add_node(9, profile_od(9))  # knows only CiA 301 + CiA 410
        assert node.sdo[0x1000].raw & 0xFFFF == 410
        assert node.sdo[0x6000].raw == 10
        assert node.sdo[0x6010].raw == -150 and node.sdo[0x6020].raw == 225
        node.tpdo.read(from_od=True)  # the profile's default TPDO1
        got = []
        node.tpdo[1].add_callback(lambda m: got.append((m[0x6010].raw, m[0x6020].raw)))
        node.nmt.state = "OPERATIONAL"
        assert wait(lambda: len(got) >= 3)  # default event timer 10 ms
        assert got[-1] == (-150, 225)
        node.nmt.state = "STOPPED"
        assert wait(lambda: r.dev.state == "STOPPED")
        n = len(got)
        time.sleep(0.1)
        assert len(got) == n  # no TPDO while stopped
        node.sdo.RESPONSE_TIMEOUT = 0.1
        with pytest.raises(canopen.SdoCommunicationError):
            node.sdo[0x6000].raw  # no SDO in STOPPED (CiA 301)
        node.nmt.state = "PRE-OPERATIONAL"
        assert wait(lambda: r.dev.state == "PRE-OPERATIONAL")
        assert node.sdo[0x6000].raw == 10
    finally:
        net.disconnect()


def test_our_eds_matches_the_profile_objects():
    ours = canopen.import_od(str(OUR_EDS), 1)
    prof = profile_od(1)
    for idx in (
        0x1000,
        0x1001,
        0x1017,
        0x6000,
        0x6010,
        0x6011,
        0x6012,
        0x6013,
        0x6014,
        0x6020,
        0x6021,
        0x6022,
        0x6023,
        0x6024,
    ):
        assert ours[idx].data_type == prof[idx].data_type, hex(idx)
    assert ours[0x1000].default & 0xFFFF == 410
    assert ours[0x1A00][1].default == 0x60100010 and ours[0x1A00][2].default == 0x60200010
    for idx in (0x1003, 0x1010, 0x1011, 0x1018, 0x6110, 0x6120):
        assert idx in ours


# ---- store ---------------------------------------------------------------------------------------------
def test_store_save_restore_and_corrupt_store(rig, tmp_path):
    store = str(tmp_path / "cia410.cal")
    r = rig(store=store, reader_eds=str(OUR_EDS))
    r.start_device(sample=(1.0, 1.0))
    r.start_reader(resolution=100, event_timer_ms=25)
    assert r.configured()
    sdo = r.reader.node.sdo
    sdo[0x6011].raw = 0x03
    sdo[0x6014].raw = -7
    sdo[IDX.STORE][1].raw = SAVE_SIGNATURE
    with pytest.raises(canopen.SdoAbortedError):
        sdo[IDX.STORE][1].raw = 0x12345678  # wrong signature
    assert Path(store).exists()
    # a fresh device (power cycle) loads the saved values
    r.reader.close()
    r.dev.detach()
    dev = Cia410Device(5, store_path=store)
    assert dev._raw(0x6000) == 100 and dev._raw(0x6011) == 3 and dev._raw(0x6014) == -7
    assert dev._raw(0x1800, 5) == 25 and dev._raw(0x1017) == 50
    # restore defaults ("load"): effective after the next reset
    dev.node.set_data(IDX.RESTORE, 1, struct.pack("<I", LOAD_SIGNATURE), check_writable=True)
    assert not Path(store).exists() and dev._raw(0x6000) == 100
    dev._load_params(comm_only=False)
    assert dev._raw(0x6000) == 10 and dev._raw(0x6011) == 0
    # a corrupt store is refused (CRC): EMCY 0x6300, defaults
    dev.node.set_data(0x6000, 0, struct.pack("<H", 1000))
    dev._save_params()
    data = bytearray(Path(store).read_bytes())
    data[-3] ^= 0x01
    Path(store).write_bytes(bytes(data))
    dev2 = Cia410Device(5, store_path=store)
    assert 0x6300 in dev2.faults and "refused" in dev2.store_status and dev2._raw(0x6000) == 10
    assert dev2.error_register() == 0x01


def test_32_bit_slopes_mapped_by_sdo(rig):
    r = rig(reader_eds=str(OUR_EDS))
    r.start_device(sample=(40.0, -41.5))  # beyond INTEGER16 at 0.001 deg
    r.start_reader(resolution=1)
    assert r.configured()
    sdo = r.reader.node.sdo
    r.dev.update(40.0, -41.5)  # the next sample at the new resolution
    assert sdo[0x6010].raw == 32767 and 0xFF01 in r.dev.faults  # 16-bit saturates: EMCY 0xFF01
    assert sdo[0x6110].raw == 40000 and sdo[0x6120].raw == -41500
    comm, mp = sdo[0x1800], sdo[0x1A00]
    comm[1].raw = 0x80000185  # CiA 301: disable, remap, enable
    mp[0].raw = 0
    mp[1].raw = 0x61100020
    mp[2].raw = 0x61200020
    mp[0].raw = 2
    comm[1].raw = 0x185
    r.reader.close()
    r.samples.clear()
    r.start_reader(resolution=1)
    assert r.configured() and "0x6110" in r.reader.mapping and r.reader.tpdo_len == 8
    assert send_and_get(r, 40.0, -41.5) == pytest.approx((40.0, -41.5))


def test_invalid_calibration_file_raises_emcy_at_boot(rig, tmp_path):
    bad = tmp_path / "bad.cal"
    bad.write_bytes(b"OACP-CAL 1 5 00000000\nhello")
    r = rig()
    r.dev = Cia410Device(5, calibration_file=str(bad))
    r.dev.attach(r.dev_net)
    r.dev.update(0.0, 0.0)
    r.dev.boot()
    assert 0x6300 in r.dev.faults and r.dev.error_register() == 0x01
    r.start_reader()
    assert r.configured()
    # the active fault is re-announced at each boot; a reader started later still sees the error register
    assert r.reader.node.sdo[IDX.ERROR_REGISTER].raw == 0x01


# ---- supervision: range, TPDO rate, NMT of other masters, configuration changed by others, EMCY floods ----
def third_party(r):
    """Another CANopen master on the bus (its SDO writes and NMT commands are seen by the reader)."""
    net = canopen.Network()
    net.connect(interface="virtual", channel=r.channel, receive_own_messages=False)
    node = net.add_node(r.node_id, profile_od(r.node_id))
    node.sdo.RESPONSE_TIMEOUT = 0.5
    return net, node


def sdo_write(node, index, sub, value, attempts=5):
    """A second master's SDO download.  Both masters use the device's one default SDO channel (0x600/0x580), so
    the second master can receive the reply to the reader's own re-read ("Unexpected response"); like a real
    master it tries again."""
    for k in range(attempts):
        try:
            (node.sdo[index][sub] if sub is not None else node.sdo[index]).raw = value
            return
        except canopen.SdoCommunicationError:
            if k == attempts - 1:
                raise
            time.sleep(0.05)


def level_within(r, level, text, timeout=2.0):
    """The reader's status reaches ``level`` with ``text`` in its message within ``timeout`` s."""
    ok = wait(lambda: r.reader.status()[0] == level and text in r.reader.status()[1], timeout)
    assert ok, (level, text, r.reader.status()[:2])
    return r.reader.status()


@pytest.mark.slow
def test_out_of_range_and_saturated_slopes_are_dropped_counted_and_reported(rig):
    r = rig()
    r.start_device(sample=(1.0, 2.0))
    r.start_reader(resolution=10, measuring_range_deg=30.0)
    assert r.configured() and wait(lambda: r.reader.status()[0] == OK)
    n = len(r.samples)
    bus = r.raw_bus()
    try:
        # a TPDO1 with the INTEGER16 limits: 327.67 / -327.68 deg at 0.01 deg
        bus.send(can.Message(arbitration_id=0x185, data=struct.pack("<hh", 32767, -32768), is_extended_id=False))
        lvl, msg, kv = level_within(r, WARN, "out of range dropped")
        assert "saturated" in msg and kv["saturated"] == 1
    finally:
        bus.shutdown()
    assert len(r.samples) == n  # nothing published
    send_and_get(r, 20.0, -5.0)
    r.dev.update(40.0, 0.0)  # beyond the sensor's +-30 deg (not saturated)
    lvl, msg, kv = level_within(r, WARN, "beyond the measuring range +-30 deg")
    assert kv["out_of_range"] == 1
    assert all(abs(a) <= 30.0 and abs(b) <= 30.0 for a, b in r.samples)
    assert send_and_get(r, -12.0, 3.0) == pytest.approx((-12.0, 3.0))
    assert wait(lambda: r.reader.status()[0] == OK, 2.0), r.reader.status()[:2]  # recovers after the hold
    # only bad samples: ERROR (no valid sample for longer than the hold)
    r.reader.p = r.reader.p.replace(pdo_timeout=10.0)
    for _ in range(30):
        r.dev.update(45.0, 0.0)
        time.sleep(0.05)
        if r.reader.status()[0] == ERROR:
            break
    assert r.reader.status()[0] == ERROR and "out of range" in r.reader.status()[1]


@pytest.mark.slow
def test_tpdo_disabled_or_synchronous_without_sync_is_reported_while_the_heartbeat_lives(rig):
    r = rig()
    r.start_device(sample=(1.0, 2.0))
    r.start_reader(event_timer_ms=20, heartbeat_ms=50)
    assert r.configured() and wait(lambda: r.reader.status()[0] == OK and len(r.samples) > 5)
    net, other = third_party(r)
    try:
        sdo_write(other, 0x1800, 1, 0x80000185)  # another master disables TPDO1
        level_within(r, ERROR, "TPDO1 disabled on the device (0x1800:01 = 0x80000185")
        assert r.reader.heartbeat_age() < 0.3  # while the heartbeat is alive
        sdo_write(other, 0x1800, 1, 0x185)
        level_within(r, OK, "receiving from node 5")
        sdo_write(other, 0x1800, 2, 1)  # synchronous, and nobody produces SYNC
        lvl, msg, _ = level_within(r, ERROR, "no SYNC on the bus")
        assert "synchronous every 1 SYNC" in msg and "TPDO1 transmission changed" in msg
        sdo_write(other, 0x1800, 2, 254)
        level_within(r, OK, "receiving from node 5")
    finally:
        net.disconnect()
    # a change the reader cannot see on the bus (the device's own panel, a second CAN port): the rate watch
    t0 = time.monotonic()
    r.dev.node.set_data(0x1800, 1, struct.pack("<I", 0x80000185))
    level_within(r, WARN, "no TPDO1 from node 5 for", 2.0)
    lvl, msg, kv = level_within(r, ERROR, "no TPDO1 from node 5 for", 2.0)
    assert time.monotonic() - t0 < 2.0 and "expected every 20 ms" in msg and kv["pdo_timeouts"] >= 1
    r.dev.node.set_data(0x1800, 1, struct.pack("<I", 0x185))
    n = len(r.samples)
    level_within(r, OK, "receiving from node 5")
    assert len(r.samples) > n


@pytest.mark.slow
def test_foreign_nmt_stop_is_undone_after_the_delay(rig):
    r = rig()
    r.start_device(sample=(1.0, 2.0))
    r.start_reader(event_timer_ms=20, nmt_restart_delay=0.6)
    assert r.configured() and wait(lambda: r.reader.status()[0] == OK)
    bus = r.raw_bus()
    try:
        bus.send(can.Message(arbitration_id=0, data=[0x02, 5], is_extended_id=False))  # NMT stop, node 5
        lvl, msg, _ = level_within(r, WARN, "node 5 STOPPED by another NMT master; NMT start in")
        assert r.dev.state == "STOPPED"
        n = len(r.samples)
        level_within(r, OK, "receiving from node 5", 0.6 + 2.0)
        assert r.dev.state == "OPERATIONAL" and wait(lambda: len(r.samples) > n + 5)
        assert r.reader.counts["nmt_restarts"] >= 1 and r.reader.counts["configured"] == 1  # no reconfiguration
        # PRE-OPERATIONAL by another master: started again as well
        bus.send(can.Message(arbitration_id=0, data=[0x80, 0], is_extended_id=False))  # all nodes
        level_within(r, WARN, "node 5 PRE-OPERATIONAL by another NMT master")
        level_within(r, OK, "receiving from node 5", 0.6 + 2.0)
    finally:
        bus.shutdown()
    assert "no SDO response" not in r.reader.status()[1]


@pytest.mark.slow
def test_foreign_nmt_stop_undone_without_heartbeat(rig):
    r = rig()
    r.start_device(sample=(1.0, 2.0))
    r.start_reader(event_timer_ms=20, heartbeat_ms=0, nmt_restart_delay=0.3)
    assert r.configured() and wait(lambda: r.reader.status()[0] == OK)
    bus = r.raw_bus()
    try:
        bus.send(can.Message(arbitration_id=0, data=[0x02, 5], is_extended_id=False))  # seen as the NMT frame
        level_within(r, WARN, "node 5 STOPPED by another NMT master")
        level_within(r, OK, "receiving from node 5")
        assert r.dev.state == "OPERATIONAL" and r.reader.counts["nmt_restarts"] == 1
        n = len(r.samples)
        assert wait(lambda: len(r.samples) > n + 5)
    finally:
        bus.shutdown()


@pytest.mark.slow
def test_node_found_stopped_is_started_then_configured(rig):
    r = rig()
    dev = r.start_device(sample=(1.0, 2.0))
    dev.node.nmt.start_heartbeat(50)
    dev.node.nmt.state = "STOPPED"  # stopped by someone before this reader came up: it answers no SDO
    r.start_reader(event_timer_ms=20, nmt_restart_delay=0.3)
    level_within(r, WARN, "node 5 STOPPED by another NMT master; NMT start")
    assert r.configured(5.0) and wait(lambda: r.reader.status()[0] == OK, 3.0), r.reader.status()[:2]
    assert r.reader.counts["nmt_restarts"] >= 1 and wait(lambda: len(r.samples) > 5)
    assert "no SDO response" not in r.reader.status()[1]


@pytest.mark.slow
def test_foreign_nmt_stop_respected_when_asked(rig):
    r = rig()
    r.start_device(sample=(1.0, 2.0))
    r.start_reader(event_timer_ms=20, nmt_restart_delay=0.2, respect_nmt_stop=True)
    assert r.configured() and wait(lambda: r.reader.status()[0] == OK)
    bus = r.raw_bus()
    try:
        bus.send(can.Message(arbitration_id=0, data=[0x02, 5], is_extended_id=False))
        level_within(r, WARN, "node 5 STOPPED by another NMT master (left so: respect_nmt_stop)")
        time.sleep(1.0)
        assert r.dev.state == "STOPPED" and r.reader.counts["nmt_restarts"] == 0
        assert r.reader.status()[0] == WARN  # plainly stopped: no TPDO/SDO errors on top
        bus.send(can.Message(arbitration_id=0, data=[0x01, 5], is_extended_id=False))  # its master starts it
        level_within(r, OK, "receiving from node 5")
    finally:
        bus.shutdown()


@pytest.mark.slow
def test_foreign_resolution_write_is_detected_and_the_scale_follows_the_device(rig):
    r = rig()
    r.start_device(sample=(12.34, 1.0))
    r.start_reader(resolution=10, event_timer_ms=20)
    assert r.configured() and wait(lambda: r.reader.status()[0] == OK)
    net, other = third_party(r)
    try:
        sdo_write(other, 0x6000, None, 1000)  # 1 deg steps behind the reader's back
        lvl, msg, kv = level_within(r, WARN, "resolution changed on the device: 0x6000 = 1000")
        assert "configured 10" in msg and r.reader.resolution == 1000
        n = len(r.samples)
        assert wait(lambda: len(r.samples) > n + 3)
        # no sample was ever published 100x too small: every one is within a 1 deg step of the truth
        assert all(abs(a - 12.34) <= 0.5 + 1e-9 and abs(b - 1.0) <= 0.5 + 1e-9 for a, b in r.samples), r.samples
        assert r.samples[-1] == pytest.approx((12.0, 1.0))
        sdo_write(other, 0x6000, None, 10)
        level_within(r, OK, "receiving from node 5")
        assert wait(lambda: r.samples[-1] == pytest.approx((12.34, 1.0)))
        sdo_write(other, 0x1017, None, 200)  # the heartbeat period the supervision expects
        level_within(r, WARN, "producer heartbeat changed on the device: 0x1017 = 200 ms, configured 50 ms")
        sdo_write(other, 0x1017, None, 50)
        level_within(r, OK, "receiving from node 5")
    finally:
        net.disconnect()
    # a change not seen on the bus: found by the periodic re-read
    r.reader.p = r.reader.p.replace(verify_period=0.5)
    r.reader._next_verify = 0.0  # test shortcut: apply the shorter period now  # noqa: SLF001
    r.dev.node.set_data(0x6000, 0, struct.pack("<H", 100))
    level_within(r, WARN, "resolution changed on the device: 0x6000 = 100", 2.0)
    assert wait(lambda: r.samples[-1] == pytest.approx((12.3, 1.0)))


def test_emcy_flood_does_not_stall_tpdo_reception(rig):
    lines = []
    r = rig()
    r.start_device(sample=(3.0, 4.0))
    r.reader = Cia410Reader(
        r.params.replace(event_timer_ms=10), lambda a, b, t: r.samples.append(time.monotonic()), log=lines.append
    )
    r.reader.start()
    assert r.configured() and wait(lambda: len(r.samples) > 10)
    bus = r.raw_bus()
    n_log = len(lines)
    try:
        t0 = time.monotonic()
        for _ in range(3000):
            bus.send(can.Message(arbitration_id=0x85, data=[0x10, 0x81, 0x11, 0, 0, 0, 0, 0], is_extended_id=False))
        assert wait(lambda: r.reader.counts["emcy"] == 3000, 5.0), r.reader.counts["emcy"]
        t1 = time.monotonic()
    finally:
        bus.shutdown()
    during = [t for t in r.samples if t0 <= t <= t1 + 0.05]
    gaps = [b - a for a, b in zip(during, during[1:])]
    assert during and max(gaps, default=0.0) < 0.5, (len(during), max(gaps, default=0.0), t1 - t0)
    assert len(lines) - n_log <= 5, lines[n_log:]  # rate-limited: not one line per EMCY
    assert "EMCY 0x8110" in r.reader.status()[1] and r.reader.status()[0] == ERROR
    assert len(r.reader.node.emcy.log) <= 65  # canopen's EMCY log kept bounded


@pytest.mark.slow
def test_device_time_stamp_crosses_the_bus_in_0x1013(rig):
    """device_time_stamp: the reader maps 0x1013 (CiA 301 high-resolution time stamp) into TPDO1 by SDO and
    hands over the device's sample time, which unwraps to the full stamp from either side of the reader's
    clock (receive latency, a coarse sim clock); without it the mapping and the 3-argument callback stay."""
    from imu_driver.canbus.canopen410 import hr_stamp_us, unwrap_hr_stamp

    for eds in ("", str(OUR_EDS)):
        r = rig(device_time_stamp=True, reader_eds=eds)
        r.start_device(sample=(1.0, 2.0))
        got = []
        r.reader = Cia410Reader(r.params, lambda ro, pi, t, us=None: got.append((ro, pi, us)))
        r.reader.start()
        assert r.configured() and "0x1013" in r.reader.mapping and r.reader.tpdo_len == 8
        t_ns = 1_798_034_178_447_016_183
        r.dev.update(3.0, -4.0, stamp_ns=t_ns)
        assert wait(lambda: any(g[2] is not None and g[:2] == pytest.approx((3.0, -4.0)) for g in got), 2.0)
        us = [g for g in got if g[:2] == pytest.approx((3.0, -4.0))][-1][2]
        assert us == hr_stamp_us(t_ns)
        for now in (t_ns + 80_000_000, t_ns - 40_000_000, t_ns + 1_800_000_000_000):  # later, earlier, 30 min
            assert unwrap_hr_stamp(us, now) == t_ns // 1000 * 1000
        r.close()
    # the wrap of the 32-bit µs counter (every 71.6 min)
    t_ns = (1 << 32) * 1000 * 7 - 5_000
    assert unwrap_hr_stamp(hr_stamp_us(t_ns), t_ns + 20_000_000) == t_ns // 1000 * 1000
    # default: receive-time stamps, 4-byte TPDO1, 3-argument callback
    r = rig()
    r.start_device()
    r.start_reader()
    assert r.configured() and "0x1013" not in r.reader.mapping and r.reader.tpdo_len == 4
    assert send_and_get(r, 5.0, 6.0) == pytest.approx((5.0, 6.0))
