"""The candump reference recording (bags/can/cia410_reference.log) replays through the reader exactly."""

import pytest
import json
from pathlib import Path

import can

from oacp_inclinometer.canopen_log import record_reference, replay

ROOT = Path(__file__).resolve().parents[1]
LOG = ROOT / "bags" / "can" / "cia410_reference.log"
REF = ROOT / "bags" / "can" / "cia410_reference.json"


def _check(got, ref):
    want = ref["inclinations_deg"]
    assert len(got) == len(want) > 50
    step = ref["resolution"] / 1000.0
    for (r, p), (wr, wp) in zip(got, want):
        assert abs(r - wr) < 1e-9 and abs(p - wp) < 1e-9
        assert abs(r / step - round(r / step)) < 1e-6  # on the resolution grid


def test_shipped_log_is_candump_format_and_replays_to_the_recorded_inclinations():
    lines = LOG.read_text().splitlines()
    assert lines[0].startswith("(") and " can0 " in lines[0] and "#" in lines[0]
    ids = {m.arbitration_id for m in can.LogReader(str(LOG))}
    assert {0x705, 0x605, 0x585, 0x000, 0x185} <= ids  # boot-up/heartbeat, SDO, NMT start, TPDO1
    ref = json.loads(REF.read_text())
    got, counts = replay(str(LOG), node_id=ref["node_id"], resolution=ref["resolution"])
    _check(got, ref)
    assert counts["malformed"] == 0 and counts["unknown_cob_id"] == 0


@pytest.mark.slow
def test_regenerated_recording_replays_identically(tmp_path):
    out = tmp_path / "ref.log"
    ref = record_reference(str(out), samples=60, resolution=1)
    got, _ = replay(str(out), resolution=1)
    _check(got, ref)
    shipped = json.loads(REF.read_text())["inclinations_deg"]
    # the same profile at another resolution: equal to within one 0.01 deg step of the shipped values
    assert all(abs(a - b) <= 0.005 + 1e-9 for (a, _), (b, _) in zip(ref["inclinations_deg"], shipped[:60]))


def test_replay_of_a_corrupted_log_counts_malformed_frames(tmp_path):
    text = LOG.read_text().splitlines()
    bad = [l.replace("185#", "185#00", 1) if "185#" in l and i % 10 == 0 else l for i, l in enumerate(text)]
    p = tmp_path / "bad.log"
    p.write_text("\n".join(bad) + "\n")
    ref = json.loads(REF.read_text())
    got, counts = replay(str(p), resolution=ref["resolution"])
    n_bad = sum(1 for i, l in enumerate(text) if "185#" in l and i % 10 == 0)
    assert n_bad > 0 and counts["malformed"] == n_bad and len(got) == len(ref["inclinations_deg"]) - n_bad
