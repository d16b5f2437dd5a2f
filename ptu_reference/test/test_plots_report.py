"""The redesigned BROAD figures and the --report file: synthetic results (known best peer / best project filter,
known per-trial wins), every figure decodes as a PNG of a sane size, the HTML report is self-contained and holds
the tables' numbers, the markdown report links its figure files; bad report names fail before any work; with the
shared BROAD data, `ptu-bench broad --plots --report` end to end on one trial."""

import base64
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from ptu_reference.evaluation import plots
from ptu_reference.evaluation.report_doc import markdown_table_to_html, report_path, write_report

TRIALS = ["t01", "t02", "t03"]
GROUPS = {"t01": ("all_trials", "slow"), "t02": ("all_trials", "slow"), "t03": ("all_trials", "fast")}
ORDER = ["all_trials", "slow", "fast"]


def _m(total):
    return {
        "total_rmse_deg": total,
        "heading_rmse_deg": total * 0.8,
        "inclination_rmse_deg": total * 0.3,
        "rest_drift_deg_per_min": 0.1,
    }


def _synthetic():
    # ours beats vqf on t01 and t03, loses on t02; imufusion is a worse peer; madgwick plain is far worse
    totals = {
        "nmni_madgwick_improved": [1.0, 2.5, 1.5],
        "nmni_madgwick": [2.0, 3.0, 2.2],
        "madgwick": [8, 9, 10],
        "vqf": [1.2, 2.0, 1.8],
        "vqf_offline": [0.9, 1.9, 1.4],
        "imufusion": [5.0, 6.0, 7.0],
    }
    results = {f"{a}/6d": {t: _m(v) for t, v in zip(TRIALS, vals)} for a, vals in totals.items()}
    t = np.linspace(0, 10, 200)
    mv = (t > 2) & (t < 8)
    errors = {
        k: {
            tr: {
                "t": t,
                "total": np.abs(np.sin(t)) * per[tr]["total_rmse_deg"] + 0.01,
                "heading": np.abs(np.cos(t)),
                "inclination": np.full_like(t, 0.2),
                "movement": mv,
            }
            for tr in TRIALS
        }
        for k, per in results.items()
    }
    return results, errors


def test_helpers():
    assert plots.family_of("nmni_madgwick_improved") == "madgwick" and plots.family_of("vqf") == "peers"
    assert plots.variant_of("nmni_mahony_improved") == "nmni_improved" and plots.variant_of("mahony") == "plain"
    results, _ = _synthetic()
    assert (
        plots.best_key(
            results, [k for k in results if k.split("/")[0] in plots.PEERS and not k.startswith("vqf_offline")]
        )
        == "vqf/6d"
    )
    assert (
        plots.best_key(results, [k for k in results if k.split("/")[0] not in plots.PEERS])
        == "nmni_madgwick_improved/6d"
    )


@pytest.mark.slow
def test_figures_decode(tmp_path):
    import matplotlib.image as mpimg

    results, errors = _synthetic()
    files = plots.write_plots(results, errors, GROUPS, str(tmp_path), ORDER)
    names = sorted(os.path.basename(f) for f in files)
    assert names == sorted(
        [f"errors_{t}.png" for t in TRIALS] + ["groups_6d_total.png", "groups_6d_inclination.png", "ours_vs_vqf_6d.png"]
    )
    for f in files:
        img = mpimg.imread(f)
        assert img.ndim == 3 and 150 < img.shape[0] < 2500 and 300 < img.shape[1] < 2500, (f, img.shape)
        assert os.path.getsize(f) < 400_000
    # the thesis-style figure: reference vs measured and error over time
    t = np.linspace(0, 20, 500)
    ref = np.where(t > 5, 30.0, 0.0)
    p = plots.plot_reference_vs_measured(
        t,
        ref,
        {"channel A": ref + 0.1, "channel B": ref - 0.2},
        str(tmp_path / "thesis.png"),
        title="tilt step",
        rest=t < 5,
    )
    assert mpimg.imread(p).shape[0] > 200


def test_html_report_self_contained(tmp_path):
    results, errors = _synthetic()
    out = tmp_path / "r" / "report.html"
    rep = write_report(str(out), results, errors, GROUPS, ORDER, title="synthetic")
    assert rep["figures"] == 6
    html = out.read_text()
    assert html.count("data:image/png;base64,") == 6 and "<img" in html and "src='http" not in html
    b64 = re.search(r"data:image/png;base64,([A-Za-z0-9+/=]+)", html).group(1)
    assert base64.b64decode(b64)[:8] == b"\x89PNG\r\n\x1a\n"
    assert "<table>" in html and "nmni_madgwick_improved/6d" in html
    # the mean total of ours over the three trials, (1.0 + 2.5 + 1.5) / 3, is in the table
    assert "1.667" in html
    assert not list((tmp_path / "r").glob("*.png"))  # nothing next to it: self-contained


def test_markdown_report_links_figures(tmp_path):
    results, errors = _synthetic()
    out = tmp_path / "report.md"
    rep = write_report(str(out), results, errors, GROUPS, ORDER)
    md = out.read_text()
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert len(links) == rep["figures"] == 6
    assert all((tmp_path / link).is_file() for link in links)
    assert "| nmni_madgwick_improved/6d | 3 |" in md


def test_bad_report_names_and_table_conversion():
    import argparse

    with pytest.raises(argparse.ArgumentTypeError, match="must end in .html or .md"):
        report_path("out/report.pdf")
    assert report_path("out/r.HTML") == "out/r.HTML"
    h = markdown_table_to_html("#### x\n\n| a | b |\n|---|---:|\n| 1 | <2> |\n")
    assert "<h4>x</h4>" in h and "<th>a</th>" in h and "<td>&lt;2&gt;</td>" in h
    exe = os.path.join(os.path.dirname(sys.executable), "ptu-bench")
    if os.path.exists(exe):
        r = subprocess.run([exe, "broad", "--report", "x.pdf"], capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and "must end in .html or .md" in r.stderr


@pytest.mark.slow
def test_cli_plots_and_report_on_broad(tmp_path):
    from ptu_reference.evaluation.broad import default_data_dir

    data = default_data_dir()
    trial = "07_undisturbed_fast_rotation_B"
    if not os.path.isfile(os.path.join(data, trial + ".hdf5")):
        pytest.skip(f"BROAD trial {trial} not available in {data}")
    exe = os.path.join(os.path.dirname(sys.executable), "ptu-bench")
    cmd = [exe] if os.path.exists(exe) else [sys.executable, "-m", "ptu_reference.evaluation.cli"]
    r = subprocess.run(
        cmd
        + [
            "broad",
            "--data",
            data,
            "--trials",
            trial,
            "--mode",
            "6d",
            "--no-progress",
            "--head",
            "60",
            "--algos",
            "nmni_madgwick_improved,madgwick,vqf,vqf_offline",
            "--plots",
            str(tmp_path / "p"),
            "--report",
            str(tmp_path / "r.html"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert (tmp_path / "p" / f"errors_{trial}.png").is_file() and (tmp_path / "p" / "ours_vs_vqf_6d.png").is_file()
    html = (tmp_path / "r.html").read_text()
    assert "report written to" in r.stdout and html.count("data:image/png;base64,") >= 4
