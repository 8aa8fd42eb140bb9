"""Motion capture in place of the planner: captured hands read, retargeted onto the chain, timed.

- ``landmarks``: MediaPipe Hands world landmarks (21 points) -> the 25 joints (:func:`retarget`).
- ``smoothing``: the zero-lag low-pass that takes tracking jitter off.
- ``resample``: frames at any rate onto the simulation step, short gaps interpolated, long ones held.
- ``jointcsv``: the one joint-CSV reader (a log of this project, or any CSV of ``t`` and joints).
- ``landmark_files``: landmark recordings (JSON, JSON lines, CSV) read and checked.
- ``captured``: a recording as joints on the simulation step (retarget, resample, smooth).
- ``synthetic``: landmarks from known joint angles, of a hand of other proportions (test recordings).
"""
