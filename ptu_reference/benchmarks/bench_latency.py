#!/usr/bin/env python3
"""Node latency benchmark: FusionNode in its own process, fed imu/data_raw at a fixed rate.

For each input rate: latency = arrival time of imu/data at a subscriber (system clock) minus the stamp of the
input message (system clock at publish), matched by stamp; p50/p99/max over >= 30 s; the node's CPU % from
/proc/<pid>/stat over the same window; dropped = inputs without an output.

    .venv/bin/python ptu_reference/benchmarks/bench_latency.py --rates 1000,119 --seconds 30
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import threading
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import cpu_seconds, percentile, start_node, stop_node, wait_matched  # noqa: E402


def run_rate(rate: float, seconds: float, warmup: float, target: str, params: list[str]) -> dict:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Imu

    from imu_driver.common.msg_conv import make_imu, ns_to_stamp, stamp_to_ns

    proc = start_node(target, "fusion", params)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("latency_bench", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    pub = node.create_publisher(Imu, "imu/data_raw", qos_profile_sensor_data)
    arrivals: dict[int, int] = {}

    def on_out(msg):
        arrivals[stamp_to_ns(msg.header.stamp)] = time.time_ns()

    sub = node.create_subscription(Imu, "imu/data", on_out, qos_profile_sensor_data)
    from diagnostic_msgs.msg import DiagnosticArray

    diag = {"n": 0, "received": None}

    def on_diag(msg):
        for st in msg.status:
            if st.name.startswith("fusion"):
                kv = {v.key: v.value for v in st.values}
                if "received" in kv:
                    diag["received"] = int(kv["received"])
                    diag["n"] += 1

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 50)

    def fresh_diag(timeout=3.0):
        n0 = diag["n"]
        end = time.monotonic() + timeout
        while diag["n"] == n0 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        return diag["received"] if diag["n"] != n0 else None
    try:
        if not wait_matched(ex, pub, sub, 30.0):
            raise RuntimeError("fusion node did not come up: " + stop_node(proc))
        # first output = the node is ready (numba kernels loaded/compiled); bounded wait
        end = time.monotonic() + 180.0
        while not arrivals and time.monotonic() < end:
            pub.publish(make_imu(ns_to_stamp(time.time_ns()), "imu_link", [0.0, 0.0, 0.0], [0.0, 0.0, 9.81]))
            ex.spin_once(timeout_sec=0.1)
        if not arrivals:
            raise RuntimeError("fusion node gave no output within 180 s: " + stop_node(proc))
        arrivals.clear()
        rx0 = fresh_diag()
        sent: list[int] = []
        state = {"measure_from": None, "cpu0": None, "stop": False}
        period = 1.0 / rate
        total = warmup + seconds

        def publisher():
            t0 = time.perf_counter()
            i = 0
            rng = np.random.default_rng(0)
            while not state["stop"]:
                target_t = t0 + i * period
                now = time.perf_counter()
                if now < target_t:
                    time.sleep(max(0.0, target_t - now - 0.0002))
                    while time.perf_counter() < target_t:
                        pass
                el = i * period
                if el >= total:
                    break
                wz = 0.5 * math.sin(0.5 * el)
                ns = time.time_ns()
                msg = make_imu(ns_to_stamp(ns), "imu_link", [0.01 * rng.normal(), 0.01 * rng.normal(), wz],
                               [0.05 * rng.normal(), 0.05 * rng.normal(), 9.81])
                if el >= warmup:
                    if state["measure_from"] is None:
                        state["measure_from"] = ns
                        state["cpu0"] = (cpu_seconds(proc.pid), time.monotonic())
                    sent.append(ns)
                pub.publish(msg)
                i += 1
                state["all"] = i
            state["cpu1"] = (cpu_seconds(proc.pid), time.monotonic())
            state["stop"] = True

        th = threading.Thread(target=publisher, daemon=True)
        th.start()
        while not state["stop"]:
            ex.spin_once(timeout_sec=0.01)
        end = time.monotonic() + 1.0  # drain
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        th.join(5)
        rx1 = fresh_diag()
        node_rx = (rx1 - rx0) if (rx0 is not None and rx1 is not None) else None
        lat = [(arrivals[s] - s) * 1e-6 for s in sent if s in arrivals]
        c0, w0 = state["cpu0"]
        c1, w1 = state["cpu1"]
        return {"rate": rate, "sent": len(sent), "received": len(lat), "dropped": len(sent) - len(lat),
                "node_rx": node_rx, "sent_all": state.get("all", 0),
                "p50_ms": percentile(lat, 50), "p99_ms": percentile(lat, 99),
                "max_ms": float(max(lat)) if lat else float("nan"), "cpu_pct": 100.0 * (c1 - c0) / (w1 - w0),
                "seconds": seconds}
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        stop_node(proc)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rates", default="1000,119")
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--warmup", type=float, default=3.0)
    ap.add_argument("--node", default="nmni_fusion.node:FusionNode")
    ap.add_argument("-p", action="append", default=[], help="node parameter k=v (repeatable)")
    a = ap.parse_args(argv)
    rows = [run_rate(float(r), a.seconds, a.warmup, a.node, a.p) for r in a.rates.split(",")]
    print(f"Node latency ({a.node} {' '.join(a.p)}), stamp -> arrival at a subscriber, {a.seconds:.0f} s per rate, "
          f"{os.cpu_count()} CPU(s)\n")
    print("| input rate [Hz] | sent | dropped at subscriber | lost at node input | p50 [ms] | p99 [ms] | max [ms] "
          "| node CPU [%] |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        din = "?" if r["node_rx"] is None else f"{100.0 * (r['sent_all'] - r['node_rx']) / r['sent_all']:.1f} %"
        print(f"| {r['rate']:g} | {r['sent']} | {r['dropped']} | {din} | {r['p50_ms']:.3f} | {r['p99_ms']:.3f} | "
              f"{r['max_ms']:.3f} | {r['cpu_pct']:.1f} |")
    print("\nDropped = inputs without an output at the subscriber; 'lost at node input' = share of all published inputs "
          "(warm-up included) that the node's /diagnostics 'received' counter never saw. QoS: sensor data (best effort) "
          "both ways.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
