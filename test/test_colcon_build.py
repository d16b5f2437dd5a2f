"""The five packages build with colcon as on a ROS 2 Jazzy machine, and install every console script
where `ros2 run` looks for it (lib/<pkg>/<executable>)."""

import ast
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ["imu_driver", "nmni_fusion", "oacp_inclinometer", "redundancy_monitor", "ptu_reference"]


def entry_points(pkg: str) -> list[str]:
    tree = ast.parse((ROOT / pkg / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "ENTRY_POINTS" for t in node.targets):
            return [ast.literal_eval(e).split("=")[0].strip() for e in node.value.elts]
    raise AssertionError(f"{pkg}/setup.py has no ENTRY_POINTS list")


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["plain", "symlink"])
def test_colcon_build(tmp_path, mode):
    """As the README writes it: ``colcon build`` and ``colcon build --symlink-install`` (the latter needs
    setuptools < 80, pinned in requirements.txt: colcon-core#696)."""
    colcon = shutil.which("colcon") or str(Path(sys.executable).with_name("colcon"))
    if not Path(colcon).exists():
        pytest.skip("colcon is not installed (it is pinned in requirements.txt; run scripts/setup.sh)")
    src = tmp_path / "src"
    src.mkdir()
    for p in PACKAGES:
        shutil.copytree(ROOT / p, src / p, ignore=shutil.ignore_patterns("*.egg-info", "__pycache__", "build"))
    # as on a ROS machine: byte-compiling on (PYTHONDONTWRITEBYTECODE makes setuptools warn that it is off)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    r = subprocess.run(
        [
            colcon,
            "build",
            "--base-paths",
            str(src),
            "--build-base",
            str(tmp_path / "build"),
            "--install-base",
            str(tmp_path / "install"),
        ]
        + (["--symlink-install"] if mode == "symlink" else []),
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    # no warnings: colcon reports every package with stderr output (setuptools deprecations, e.g. tests_require)
    out = r.stdout + r.stderr
    warnings = [ln for ln in out.splitlines() if "warning" in ln.lower() or "stderr output" in ln]
    assert not warnings, "\n".join(warnings[:20])
    logs = (
        "".join(p.read_text(errors="replace") for p in (tmp_path / "log").rglob("stderr.log"))
        if (tmp_path / "log").is_dir()
        else ""
    )
    assert "warning" not in logs.lower(), logs[-3000:]
    inst = tmp_path / "install"
    for p in PACKAGES:
        assert (inst / p / "share" / p / "package.xml").is_file()
        assert (inst / p / "share" / "ament_index" / "resource_index" / "packages" / p).is_file()
        for exe in entry_points(p):
            assert (inst / p / "lib" / p / exe).is_file(), f"{p}: executable {exe} not installed in lib/{p}"
    # the installed metadata declares package.xml's runtime dependencies (imu_driver.packaging)
    sys.path.insert(0, str(ROOT / "imu_driver"))
    from imu_driver.packaging import package_requirements

    for p in PACKAGES:
        want, _ = package_requirements(str(ROOT / p / "package.xml"))
        reqs = list((inst / p).rglob("requires.txt")) or list((tmp_path / "build" / p).rglob("requires.txt"))
        assert reqs, f"{p}: no requires.txt in the install or build space"
        text = reqs[0].read_text()  # unconditional lines, then "[:marker]" / "[extra]" sections
        got = [ln.strip() for ln in text.split("\n[")[0].splitlines() if ln.strip()]
        assert sorted(got) == sorted(w for w in want if ";" not in w), (p, got, want)
        for w in want:
            if ";" in w:
                name, marker = (x.strip() for x in w.split(";"))
                assert f"[:{marker}]\n{name}" in text, (p, w, text)
    share = inst / "ptu_reference" / "share" / "ptu_reference" / "config"  # data the bringup and launch read
    for f in (
        "calibration/channel_a_sim.oacpcal",
        "calibration/channel_b_sim.oacpcal",
        "foxglove/imu_suite_layout.json",
    ):
        assert (share / f).is_file(), f"ptu_reference: {f} not installed in share/ptu_reference/config"
    if mode == "symlink":  # the source is used in place: an edit of a source file shows in the install space
        cfg = inst / "ptu_reference" / "share" / "ptu_reference" / "config" / "bringup.yaml"
        assert cfg.is_symlink() and cfg.resolve() == (src / "ptu_reference" / "config" / "bringup.yaml").resolve()
        links = list((inst / "imu_driver" / "lib").rglob("*.egg-link"))
        assert (
            links
            and Path(links[0].read_text().splitlines()[0]).resolve() == (tmp_path / "build" / "imu_driver").resolve()
            or str(src / "imu_driver") in links[0].read_text()
        )
