"""Workspace-wide pytest setup: every test run gets its own DDS domain, localhost only."""
import os
import random

os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(100, 199)))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("MPLBACKEND", "Agg")
