"""Workspace: the shipped bags open in standard readers, hold the reference, replay offline, and regenerate from
their seeds to the same decoded content (exact stamps, counts, schemas; floats to 1e-9 relative, so that an ulp of
libm/SIMD difference between CPUs does not fail the test, while any real change of the generator does)."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from imu_driver.bags.bagio import bag_info, read_arrays
from imu_driver.common import quaternion as Q
from imu_driver.bags.replay import replay_offline

ROOT = Path(__file__).resolve().parent.parent
BAGS = ROOT / "bags"
NAMES = ["static", "dynamic", "vibration"]
REQUIRED = ["/imu/data_raw", "/imu/mag", "/imu/temperature", "/ptu/orientation", "/ptu/rpy"]


@pytest.mark.parametrize("name", NAMES)
def test_shipped_bag_small_complete_and_standard(name):
    d = BAGS / name
    size = sum(f.stat().st_size for f in d.iterdir())
    assert size < 5_000_000
    info = bag_info(d)
    assert not info.truncated
    for t in REQUIRED:
        assert info.topics[t][1] > 0, t
    from rosbags.highlevel import AnyReader  # the standard rosbags reader (metadata.yaml + MCAP)

    with AnyReader([d]) as r:
        assert {c.topic for c in r.connections} >= set(REQUIRED)
        assert r.message_count == info.messages
        conn = [c for c in r.connections if c.topic == "/imu/data_raw"]
        c, t, raw = next(r.messages(connections=conn))
        m = r.deserialize(raw, c.msgtype)
        assert m.header.frame_id == "imu_link" and m.orientation_covariance[0] == -1.0


def test_static_bag_statistics():
    a = read_arrays(BAGS / "static")
    imu = a["imu/data_raw"]
    assert imu["t"][-1] - imu["t"][0] == pytest.approx(60.0, abs=0.01)
    np.testing.assert_allclose(np.diff(imu["t_ns"]).mean(), 1e9 / 119, rtol=1e-6)
    np.testing.assert_allclose(imu["acc"].mean(axis=0), [0, 0, 9.80665], atol=0.01)
    np.testing.assert_allclose(imu["gyr"].std(axis=0), 0.0018, rtol=0.1)  # ErrorParams default noise
    mag = a["imu/mag"]["mag"]
    np.testing.assert_allclose(mag.mean(axis=0), np.array([1.43, 18.24, -46.43]) * 1e-6, atol=0.05e-6)
    np.testing.assert_allclose(a["ptu/orientation"]["q"], np.tile([1.0, 0, 0, 0], (len(a["ptu/orientation"]["q"]), 1)))


def test_dynamic_bag_reference_and_gyro_agree():
    a = read_arrays(BAGS / "dynamic")
    rpy = a["ptu/rpy"]["vec"]
    assert math.degrees(rpy[:, 1].max()) == pytest.approx(90.0, abs=0.06)
    assert math.degrees(rpy[:, 1].min()) == pytest.approx(0.0, abs=1e-9)
    # integrate the gyro offline (strapdown) from the first reference pose and follow the reference
    imu = a["imu/data_raw"]
    q = a["ptu/orientation"]["q"][0]
    t = imu["t"]
    est = [q]
    for k in range(1, len(t)):
        q = Q.quat_mul(q, Q.quat_from_rotvec(0.5 * (imu["gyr"][k - 1] + imu["gyr"][k]) * (t[k] - t[k - 1])))
        est.append(q)
    est = np.array(est)
    ref = a["ptu/orientation"]
    idx = np.searchsorted(ref["t_ns"], imu["t_ns"])
    idx = np.clip(idx, 0, len(ref["t_ns"]) - 1)
    same = ref["t_ns"][idx] == imu["t_ns"]
    err = np.degrees(Q.quat_angle(Q.quat_mul(Q.quat_conj(ref["q"][idx[same]]), est[same])))
    assert same.mean() > 0.99
    assert err.max() < 2.0  # 5 cycles of 0<->90 deg with white gyro noise only


def test_vibration_bag_spectrum():
    a = read_arrays(BAGS / "vibration")
    acc = a["imu/data_raw"]["acc"]
    f = np.fft.rfftfreq(len(acc), 1 / 119.0)
    for axis, freq in ((0, 8.0), (1, 12.0), (2, 17.0)):
        s = np.abs(np.fft.rfft(acc[:, axis] - acc[:, axis].mean()))
        band = (f > 15) if axis == 2 else (f > 0)
        assert f[band][np.argmax(s[band])] == pytest.approx(freq, abs=0.1)
    ch = a["channel_a/imu/data_raw"]
    assert np.allclose(np.diff(ch["t_ns"]), 20_000_000)
    assert ch["acc"].std(axis=0)[0] > 0.5  # the LIS2DW12 channels see the vibration too


def test_offline_replay_feeds_the_cores_without_dds():
    seen = {"imu": 0, "mag": 0, "last": -1, "ordered": True}

    def on_imu(t_ns, msg):
        seen["imu"] += 1
        seen["ordered"] &= t_ns >= seen["last"]
        seen["last"] = t_ns

    def on_mag(t_ns, msg):
        seen["mag"] += 1

    n = replay_offline(BAGS / "dynamic", {"/imu/data_raw": on_imu, "imu/mag": on_mag})
    info = bag_info(BAGS / "dynamic")
    assert n == seen["imu"] + seen["mag"] == info.topics["/imu/data_raw"][1] + info.topics["/imu/mag"][1]
    assert seen["ordered"]


def _generator():
    import importlib.util

    spec = importlib.util.spec_from_file_location("generate_bags", BAGS / "generate_bags.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
def test_bags_regenerate_to_the_same_decoded_content():
    r = subprocess.run(
        [sys.executable, str(BAGS / "generate_bags.py"), "--check"], capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.count("same (decoded, to tolerance)") == 3, r.stdout


def test_bag_comparison_tolerates_an_ulp_and_catches_real_changes():
    g = _generator()
    out: list = []
    x = 0.123456789
    g._diff_values(x, np.nextafter(x, 1.0), "ulp", out)  # one ulp: a CPU difference
    g._diff_values(np.array([1.0, np.nan]), np.array([1.0 + 2e-16, np.nan]), "arr", out)
    assert out == []
    g._diff_values(x, x * (1 + 1e-7), "real", out)  # a real change of a value
    g._diff_values(np.array([1.0, 2.0]), np.array([1.0, 2.001]), "arr", out)
    g._diff_values(5, 6, "int", out)
    g._diff_values("imu_link", "imu", "str", out)
    assert [d.split(":")[0] for d in out] == ["real", "arr", "int", "str"]
    assert g.compare_bags(BAGS / "dynamic", BAGS / "dynamic") == []
    assert g.compare_bags(BAGS / "static", BAGS / "dynamic") != []
