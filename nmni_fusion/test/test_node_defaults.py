"""The node ships the recommended settings (params.RECOMMENDED: the improved variant, β = 0.1), declared as its
defaults and written into config/nmni_fusion.yaml; the batch API keeps the specs' (thesis) defaults; the bench's
four filters run the thesis' settings; the imu_tools drop-ins keep imu_tools' defaults."""

import numpy as np
import pytest
import yaml

from nmni_fusion.batch import estimate
from nmni_fusion.params import RECOMMENDED, THESIS_FILTER, CommonParams, MadgwickParams

rclpy = pytest.importorskip("rclpy")


def test_recommended_differs_from_the_spec_defaults_and_the_yaml_ships_it():
    from nmni_fusion.node import FusionNode, config_yaml

    assert RECOMMENDED["variant"] == "improved" and CommonParams().variant == "thesis"
    assert RECOMMENDED["beta"] != MadgwickParams().beta and THESIS_FILTER["beta"] == MadgwickParams().beta
    assert FusionNode.DEFAULTS == RECOMMENDED
    vals = yaml.safe_load(config_yaml())["/**"]["ros__parameters"]
    for k, v in RECOMMENDED.items():
        assert vals[k] == v, k


def test_node_started_without_parameters_runs_the_recommended_filter():
    from imu_driver.common.ros_testing import ros_context
    from nmni_fusion.node import FusionNode, ImuFilterMadgwickNode

    with ros_context() as ctx:
        node = FusionNode("defaults_probe", context=ctx)
        try:
            assert node.get_parameter("variant").value == "improved"
            assert node.get_parameter("beta").value == pytest.approx(0.1)
            rec = node.filter.config.record
            assert rec.improved == 1 and rec.beta == pytest.approx(0.1)
        finally:
            node.destroy_node()
        drop = ImuFilterMadgwickNode("dropin_probe", context=ctx)
        try:
            assert drop.get_parameter("gain").value == pytest.approx(0.1)  # imu_tools' default
            assert drop.filter.config.record.improved == 0
        finally:
            drop.destroy_node()


def test_bench_filters_run_the_thesis_settings():
    from ptu_reference.bringup.suite_graph import FUSION_INSTANCES

    assert set(FUSION_INSTANCES) == {"madgwick", "nmni_madgwick", "mahony", "nmni_mahony"}
    for p in FUSION_INSTANCES.values():
        assert {k: p[k] for k in THESIS_FILTER} == THESIS_FILTER


def test_recommended_settings_on_broad_switched_on_in_motion():
    """What the recommendation is for: real IMU data with linear accelerations (BROAD), the sensor switched on in
    motion; the thesis' settings (β = 0.40 on the raw accelerometer) follow every acceleration."""
    broad = pytest.importorskip("ptu_reference.evaluation.broad")
    rob = pytest.importorskip("ptu_reference.evaluation.robustness")
    try:
        trials = broad.load_trials(broad.default_data_dir())
    except Exception as e:  # noqa: BLE001 - data absent on this machine
        pytest.skip(f"BROAD data not available: {e}")
    if not trials:
        pytest.skip("BROAD data not available (../shared/data/broad)")
    errs = {"recommended": [], "thesis": []}
    for trial in trials[:3]:
        cut = rob.cut_in_motion(trial)
        for name, kw in (("recommended", RECOMMENDED), ("thesis", THESIS_FILTER)):
            q = estimate(cut.gyr, cut.acc, rate=cut.rate, algorithm="madgwick", nmni=True, **kw)
            errs[name].append(rob.inclination_rmse(q, cut))
    assert np.mean(errs["recommended"]) < 0.5 * np.mean(errs["thesis"]), errs


@pytest.mark.slow
def test_recommended_settings_on_a_simulated_start_in_motion():
    """A simulated LSM9DS1 with a turn-on gyro bias, switched on in motion (0.2 s): finite, and within 2.5° rms
    inclination over the motion (measured: 0.64° and 1.59° for two seeds; the thesis' β = 0.40 gives 0.71° on this
    scene without linear acceleration)."""
    rob = pytest.importorskip("ptu_reference.evaluation.robustness")
    for seed in (0, 1):
        trial = rob.scene(rate=100.0, seconds=30.0, motion_start=0.2, seed=seed)
        q = estimate(trial.gyr, trial.acc, rate=trial.rate, algorithm="madgwick", nmni=True, **RECOMMENDED)
        assert np.all(np.isfinite(q[1:]))
        assert rob.inclination_rmse(q, trial) < 2.5


def test_a_prefixed_name_is_unknown_on_the_full_node():
    """``nmni`` is a parameter of nmni-fusion, so ``nmni.beta`` (the drop-ins' name) must not pass as known there."""
    from rclpy.parameter import Parameter

    from imu_driver.common.ros_testing import ros_context
    from nmni_fusion.node import FusionNode

    with ros_context() as ctx:
        node = FusionNode(
            "prefix_probe",
            context=ctx,
            parameter_overrides=[
                Parameter("nmni.beta", value=0.3),
                Parameter("qos_overrides./imu/data_raw.subscription.depth", value=10),
            ],
        )
        try:
            assert node.params.unknown == ["nmni.beta"]
            assert node.get_parameter("beta").value == pytest.approx(RECOMMENDED["beta"])
        finally:
            node.destroy_node()
