"""Calibration on the Drake side: views of a calibration board rendered by the simulator."""
