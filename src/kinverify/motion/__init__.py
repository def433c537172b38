"""Driving the device: cutting paths, motion profiles, encoder setpoints, servo simulation and
measurement plans (the paper's Sections III and IV.4.2)."""
