"""Workspace test: a BROAD trial converted to an MCAP bag and replayed through the real FusionNode in-process
(sim time: /clock published, stamps from the sampling rate) publishes exactly the orientations of the batch
engine ``nmni_fusion.batch.estimate`` on the same trial (1e-6), with no message lost.

Flow control: every sample is published only after the node answered the previous one (bounded waits), and
the node's input subscriptions are switched to reliable QoS through ``qos_overrides``.
"""

import os

import numpy as np
import pytest

from ptu_reference.evaluation.broad import default_data_dir, load_trial
from ptu_reference.evaluation.convert import TOPIC_IMU, TOPIC_MAG, TOPIC_REF, convert_trial

TRIAL = os.path.join(default_data_dir(), "02_undisturbed_slow_rotation_B.hdf5")
pytestmark = pytest.mark.skipif(not os.path.isfile(TRIAL), reason=f"BROAD trial not available: {TRIAL}")


def _replay(bag, algorithm, nmni, use_mag, rate, extra=(), max_samples=None):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, MagneticField

    from imu_driver.bags.bagio import read_raw
    from imu_driver.common.msg_conv import msg_to_quat, ns_to_stamp, stamp_to_ns
    from imu_driver.common.ros_testing import ros_context, spin_until
    from nmni_fusion.node import FusionNode

    raw = [(topic, t, data) for topic, t, _, data in read_raw(bag, topics=[TOPIC_IMU, TOPIC_MAG])]
    if max_samples is not None:
        last = sorted({t for _, t, _ in raw})[max_samples - 1]
        raw = [r for r in raw if r[1] <= last]
    overrides = [
        Parameter("algorithm", value=algorithm),
        Parameter("nmni", value=nmni),
        Parameter("use_mag", value=use_mag),
        Parameter("use_sim_time", value=True),
        Parameter("max_gap", value=1.0),
    ] + list(extra)
    for topic in ("/imu/data_raw", "/imu/mag"):
        overrides += [
            Parameter(f"qos_overrides.{topic}.subscription.reliability", value="reliable"),
            Parameter(f"qos_overrides.{topic}.subscription.depth", value=100),
        ]
    rel = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    with ros_context() as ctx:
        node = FusionNode(node_name="fusion_replay", context=ctx, parameter_overrides=overrides)
        feeder = rclpy.create_node("bag_feeder", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(feeder)
        try:
            clock = feeder.create_publisher(Clock, "/clock", 10)
            p_imu = feeder.create_publisher(Imu, TOPIC_IMU, rel)
            p_mag = feeder.create_publisher(MagneticField, TOPIC_MAG, rel)
            out = []
            feeder.create_subscription(
                Imu, "imu/data", lambda m: out.append((stamp_to_ns(m.header.stamp), msg_to_quat(m.orientation))), rel
            )
            assert spin_until(
                ex,
                lambda: p_imu.get_subscription_count() > 0 and (not use_mag or p_mag.get_subscription_count() > 0),
                10.0,
            ), "node not discovered"
            n_imu = n_mag = 0
            for topic, t_ns, data in raw:
                if topic.lstrip("/") == TOPIC_MAG:  # bags store fully qualified names
                    if not use_mag:
                        continue
                    p_mag.publish(data)  # serialized CDR straight from the bag
                    n_mag += 1
                    assert spin_until(ex, lambda: node.counts["mag_received"] >= n_mag, 20.0), f"mag {n_mag} lost"
                else:
                    clock.publish(Clock(clock=ns_to_stamp(t_ns)))
                    p_imu.publish(data)
                    n_imu += 1
                    assert spin_until(ex, lambda: len(out) >= n_imu, 20.0), f"no output for sample {n_imu}"
            assert node.counts["received"] == n_imu and node.counts["skipped"] == 0
            assert node.counts["resets"] == 0
            return n_imu, out, node.get_clock().now().nanoseconds, node.filter.config.values()
        finally:
            ex.shutdown()
            feeder.destroy_node()
            node.destroy_node()


@pytest.fixture(scope="module")
def short_bag(tmp_path_factory):
    trial = load_trial(TRIAL).head(20.0)
    bag = str(tmp_path_factory.mktemp("bags") / "broad02_20s")
    r = convert_trial(trial, bag)
    assert r.imu == trial.n and r.reference + r.reference_skipped_nan == trial.n
    return trial, bag


def _batch_from_bag(bag, rate, **kw):
    from imu_driver.bags.bagio import read_arrays
    from nmni_fusion.batch import estimate

    a = read_arrays(bag, topics=[TOPIC_IMU, TOPIC_MAG, TOPIC_REF])
    imu = a[TOPIC_IMU]
    mag = a[TOPIC_MAG]["mag"] if kw.pop("use_mag") else None
    return imu["t_ns"], estimate(imu["gyr"], imu["acc"], mag, rate=rate, **kw), a


def _assert_equal(out, t_ref, q_batch):
    t_out = np.array([t for t, _ in out])
    q_out = np.array([q for _, q in out])
    np.testing.assert_array_equal(t_out, t_ref)  # every sample answered, in order, same stamps
    # same rotation: compare up to the quaternion sign
    sign = np.sign(np.sum(q_out * q_batch, axis=1))[:, None]
    err = np.max(np.abs(q_out - sign * q_batch))
    assert err < 1e-6, f"max |q_node - q_batch| = {err:.3g}"


def test_bag_round_trip_matches_trial(short_bag):
    trial, bag = short_bag
    from imu_driver.bags.bagio import read_arrays

    a = read_arrays(bag)
    np.testing.assert_array_equal(a[TOPIC_IMU]["gyr"], trial.gyr)
    np.testing.assert_array_equal(a[TOPIC_IMU]["acc"], trial.acc)
    np.testing.assert_allclose(a[TOPIC_MAG]["mag"], trial.mag * 1e-6, rtol=1e-15)  # tesla
    dt = np.diff(a[TOPIC_IMU]["t_ns"])
    assert np.all(dt == 3_500_000)  # 1 / 285.714 Hz exactly, from the sampling rate
    ok = np.all(np.isfinite(trial.quat), axis=1)
    np.testing.assert_allclose(
        a[TOPIC_REF]["q"], trial.quat[ok] / np.linalg.norm(trial.quat[ok], axis=1)[:, None], atol=1e-15
    )


@pytest.mark.slow
def test_replay_nmni_madgwick_6d_equals_batch(short_bag):
    """The node with its defaults (the improved variant) against the batch engine with the node's parameters.  The
    node's first sample has no Δt, so its windows in seconds wait for the second; the first sample then runs
    again with them, so the start-up calibration matches the batch's, which knows the rate from the start."""
    trial, bag = short_bag
    n, out, now_ns, params = _replay(bag, "madgwick", True, False, trial.rate)
    assert params["variant"] == "improved"
    t_ref, q_batch, _ = _batch_from_bag(bag, trial.rate, algorithm="madgwick", nmni=True, use_mag=False, **params)
    assert n == trial.n
    _assert_equal(out, t_ref, q_batch)
    assert now_ns == int(t_ref[-1])  # the node's clock is the bag's sim time


@pytest.mark.slow
def test_replay_nmni_mahony_9d_equals_batch(short_bag):
    """9D: the bag holds imu/mag before imu/data_raw for each stamp, so the node fuses the same pairs."""
    trial, bag = short_bag
    k = int(10.0 * trial.rate)  # first 10 s (the batch filter is causal: a prefix of its output)
    n, out, _, params = _replay(bag, "mahony", True, True, trial.rate, max_samples=k)
    assert n == k and params["variant"] == "improved"
    t_ref, q_batch, _ = _batch_from_bag(bag, trial.rate, algorithm="mahony", nmni=True, use_mag=True, **params)
    _assert_equal(out, t_ref[:k], q_batch[:k])
