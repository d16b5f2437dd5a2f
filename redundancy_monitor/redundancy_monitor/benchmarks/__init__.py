"""Benchmark scripts of redundancy_monitor (print figures; not timed tests)."""
