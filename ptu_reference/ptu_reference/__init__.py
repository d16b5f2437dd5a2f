"""ptu_reference: Simulated PTU-C46 pan-tilt reference bench, the suite bringup, and the BROAD evaluation harness."""
