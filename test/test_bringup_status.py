"""suite-bringup's status line and end-of-run report: at most 80 columns with whole fields only (a field that
does not fit is left out, never cut mid-word), the default real-time factor 1x, a one-time WARN when the machine
does not keep the requested factor, and one summary (samples, drops, diagnostics levels seen, bag path + size)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from rclpy.node import Node  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

from imu_driver.common.msg_conv import ns_to_stamp  # noqa: E402
from imu_driver.common.ros_testing import ros_context  # noqa: E402
from ptu_reference.bringup import run as B  # noqa: E402
from ptu_reference.bringup.paths import DEFAULT_CONFIG  # noqa: E402
from ptu_reference.bringup.suite_graph import SUITE_NODES  # noqa: E402

EXE = Path(sys.executable).parent / "suite-bringup"


def _fields(line):
    return [f.strip() for f in line.split(" | ")]


def test_fit_drops_whole_fields_never_cuts():
    head = "t=  12.0s x1.0/1"
    rates = ["imu 476", "mag 80", "ref 476", "cha 100", "chb 100", "cha/imu 100"]
    diag = "diag OK (14 nodes)"
    cal = "cal LUT (sim bench)"
    ref = "ref 10/-5/0"
    full = B.StatusLine.fit(head, rates, diag, cal, ref)
    assert len(full) <= 80
    fs = _fields(full)
    assert fs[0] == head and diag in fs and cal in fs
    rate_field = next(f for f in fs if f.endswith(" Hz"))
    shown = rate_field[:-3].split(" ")
    # whole "name value" pairs only, a prefix of the rates
    pairs = [" ".join(shown[i : i + 2]) for i in range(0, len(shown), 2)]
    assert pairs == rates[: len(pairs)] and len(pairs) < len(rates)
    for width in (40, 60, 80, 120):
        B.StatusLine.WIDTH = width
        try:
            line = B.StatusLine.fit(head, rates, diag, cal, ref)
        finally:
            B.StatusLine.WIDTH = 80
        assert len(line) <= max(width, len(head + " | " + diag)), (width, line)
        for f in _fields(line):  # every field is one of the inputs, whole
            assert f in (head, diag, cal, ref) or (f.endswith(" Hz") and " ".join(rates).startswith(f[:-3])), (width, f)
        assert head in line and diag in line
    assert B.StatusLine.fit(head, ["imu 476"], diag, None, ref) == " | ".join([head, "imu 476 Hz", diag, ref])
    # 86 columns with every field: the reference (last priority) is left out whole
    assert B.StatusLine.fit(head, ["imu 476"], diag, cal, ref) == " | ".join([head, "imu 476 Hz", diag, cal])


def test_status_line_factor_warning_and_summary(tmp_path):
    with ros_context() as ctx:
        node = Node("status_probe2", context=ctx)
        try:
            sl = B.StatusLine(node, SUITE_NODES)
            # before the first sensor sample: a node waiting for input; kept apart from the run's levels
            sl._diag(
                DiagnosticArray(
                    status=[
                        DiagnosticStatus(
                            name="/madgwick: orientation filter", level=DiagnosticStatus.ERROR, message="no input"
                        )
                    ]
                )
            )
            first = Imu()
            first.header.stamp = ns_to_stamp(999_000_000)
            sl._count("/imu/data_raw", first)
            arr = DiagnosticArray(
                header=Header(stamp=ns_to_stamp(1_000_000_000)),
                status=[
                    DiagnosticStatus(
                        name="/channel_a/inclinometer: inclination", level=DiagnosticStatus.WARN, message="x"
                    ),
                    DiagnosticStatus(name="/nmni_madgwick: orientation filter", level=DiagnosticStatus.OK, message="y"),
                ],
            )
            sl._diag(arr)
            sl._diag(
                DiagnosticArray(
                    header=Header(stamp=ns_to_stamp(2_000_000_000)),
                    status=[
                        DiagnosticStatus(
                            name="/channel_a/inclinometer: inclination", level=DiagnosticStatus.OK, message="x"
                        )
                    ],
                )
            )
            # after the first sample, a node whose clock has not started yet (stamp 0) is still before the data
            sl._diag(
                DiagnosticArray(
                    status=[DiagnosticStatus(name="/lsm9ds1_sim: clock", level=DiagnosticStatus.WARN, message="no")]
                )
            )
            # a sample stream at 100 Hz with 3 samples missing
            for i in list(range(60)) + list(range(63, 80)):
                m = Imu()
                m.header.stamp = ns_to_stamp(1_000_000_000 + i * 10_000_000)
                sl._count("/imu/data_raw", m)
            # the machine keeps x1.2 of x2: one WARN after 5 slow status seconds, then never again
            warns = []
            for k in range(12):
                sl.achieved = 1.2
                w = sl.check_factor(2.0, 3.0 + k)
                if w:
                    warns.append(w)
            assert len(warns) == 1 and warns[0].startswith("WARN:") and "x2" in warns[0] and "x1.2" in warns[0]
            sl2 = B.StatusLine(node, SUITE_NODES)
            for k in range(12):
                sl2.achieved = 0.97  # x1 kept within 10 %: no warning
                assert sl2.check_factor(1.0, 3.0 + k) is None
            bag = tmp_path / "bag"
            bag.mkdir()
            (bag / "bag_0.mcap").write_bytes(b"\0" * 3000)
            lines = sl.summary(bag)
            text = "\n".join(lines)
            assert re.search(r"samples: .*imu/data_raw 78", text)
            assert "drops: imu/data_raw 3" in text
            assert "diagnostics seen: OK 2 status; WARN 1 (ch_a/inclinometer: inclination)" in text
            assert (
                "diagnostics before the data (nodes waiting for the bench or its clock): WARN 1 (lsm9ds1_sim: clock); "
                "ERROR 1 (madgwick" in text
            )
            # at the end: the inclinometer recovered, the madgwick status last said ERROR (before the data)
            assert "diagnostics at the end: OK 2 status; WARN 1 (lsm9ds1_sim: clock); ERROR 1 (madgwick" in text
            assert f"bag: {bag} (2.9 KiB)" in text
        finally:
            node.destroy_node()


def test_default_real_time_factor_is_1():
    cfg = yaml.safe_load(DEFAULT_CONFIG.read_text())
    assert cfg["ptu_bench"]["ros__parameters"]["real_time_factor"] == 1.0
    assert (
        "--rate-factor"
        not in (Path(__file__).resolve().parents[1] / "scripts" / "bench.sh").read_text().split("exec", 1)[1]
    )


@pytest.mark.slow
def test_bringup_prints_one_summary(tmp_path):
    out = tmp_path / "run"
    r = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys; from ptu_reference.bringup.run import main; sys.exit(main(sys.argv[1:]))",
            "--duration",
            "3",
            "--output",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    err = r.stderr
    for key in ("samples: ", "drops: ", "diagnostics seen: ", f"bag: {out} ("):
        assert sum(ln.startswith(f"suite-bringup: {key}") for ln in err.splitlines()) == 1, (key, err[-3000:])
    status = [ln for ln in err.splitlines() if ln.startswith("t=")]
    assert status and all(len(ln) <= 80 for ln in status)
    assert all(re.match(r"t=\s*[\d.]+s x[\d.]+/1 ", ln) for ln in status), status[:3]
