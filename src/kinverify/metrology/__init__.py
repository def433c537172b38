"""The measuring instrument: an industrial robot used as a coordinate-measuring machine.

TCP calibration (:mod:`.tcp`), work-object frames (:mod:`.workobject`), the frame check with
a known artefact (:mod:`.artefact`), repeatability (:mod:`.repeatability`), and the robot's own
files (:mod:`.rapid`, :mod:`.inputs`). Positions in mm; orientations cross in and out as RAPID
quaternions through :mod:`kinverify.rotations`.
"""
