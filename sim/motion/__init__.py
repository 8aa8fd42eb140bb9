"""Motion capture in place of the planner: captured hands read, retargeted onto the chain.

- ``landmarks``: MediaPipe Hands world landmarks (21 points) -> the 25 joints (:func:`retarget`).
- ``synthetic``: landmarks from known joint angles, of a hand of other proportions (test recordings).
"""
